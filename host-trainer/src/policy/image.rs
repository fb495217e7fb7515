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
}
