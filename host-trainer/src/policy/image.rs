//! The policy image: a policy in its wire form, the postcard encoding the
//! core's upload accepts (byte layout in `protocol::policy`, parameters in
//! the canonical order of `firmware_core::PolicyParams::visit`).

use firmware_core::HostParams;

use super::file::{PolicyFile, PolicyFileError};

/// The image of `params`, exactly as long as it encodes.
pub fn image_of(params: &HostParams) -> Result<Vec<u8>, protocol::policy::ImageError> {
    let count = HostParams::param_count(&params.shape);
    let mut buf = vec![0u8; protocol::policy::max_image_len(count)];
    let n = params.encode_image(&mut buf)?;
    buf.truncate(n);
    Ok(buf)
}

impl PolicyFile {
    /// The postcard policy image, the form a policy takes on the wire.
    ///
    /// The image (format 1) carries no start velocities, so a policy that
    /// starts moving is refused rather than deployed to start at rest.
    pub fn to_image(&self) -> Result<Vec<u8>, PolicyFileError> {
        if let Some(d) = self.dofs.iter().find(|d| d.start_velocity != 0.0) {
            return Err(PolicyFileError::StartVelocityNotInImage(d.name.clone()));
        }
        image_of(&self.to_params()?).map_err(PolicyFileError::Image)
    }
}

#[cfg(test)]
mod tests {
    use firmware_core::HostParams;

    use crate::policy::file::tests::sample;

    #[test]
    fn image_round_trip_is_exact() {
        let file = sample();
        let image = file.to_image().unwrap();
        let params = HostParams::decode_image(&image).unwrap();
        assert_eq!(params, file.to_params().unwrap());
    }

    #[test]
    fn a_policy_that_starts_moving_has_no_image() {
        let mut file = sample();
        file.dofs[1].start_velocity = 0.5;
        let e = file.to_image().unwrap_err().to_string();
        assert!(e.contains("`b`") && e.contains("start velocity"), "{e}");
    }
}
