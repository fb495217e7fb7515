//! The policy image: a policy in its wire form, the postcard encoding the
//! core's upload accepts (byte layout in `protocol::policy`, parameters in
//! the canonical order of `firmware_core::PolicyParams::visit`).

use firmware_core::HostParams;

use super::file::{PolicyFile, PolicyFileError};

/// The image of `params`, exactly as long as it encodes.
pub fn image_of(params: &HostParams) -> Result<Vec<u8>, protocol::policy::ImageError> {
    let count = HostParams::image_values(&params.shape);
    let mut buf = vec![0u8; protocol::policy::max_image_len(count)];
    let n = params.encode_image(&mut buf)?;
    buf.truncate(n);
    Ok(buf)
}

impl PolicyFile {
    /// The postcard policy image, the form a policy takes on the wire:
    /// format 1 for a policy from rest to a fixed goal, format 2 (with the
    /// boundary velocities) for one that starts or ends moving.
    pub fn to_image(&self) -> Result<Vec<u8>, PolicyFileError> {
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
    fn boundary_velocities_travel_in_a_format_2_image_and_only_then() {
        let rest = sample().to_image().unwrap();
        assert_eq!(rest[0], protocol::policy::POLICY_IMAGE_FORMAT);
        let mut file = sample();
        file.dofs[1].start_velocity = 0.5;
        file.dofs[0].final_velocity = -1.25;
        let image = file.to_image().unwrap();
        assert_eq!(image[0], protocol::policy::POLICY_IMAGE_FORMAT_BOUNDARY);
        let systems = file.dofs.len() + file.external.len();
        assert_eq!(image.len(), rest.len() + 4 * 2 * systems);
        let params = HostParams::decode_image(&image).unwrap();
        assert_eq!(params, file.to_params().unwrap());
        assert_eq!(params.dofs[1].start_velocity, 0.5);
        assert_eq!(params.dofs[0].final_velocity, -1.25);
    }
}
