//! The policy image: a whole policy (shape, constants, parameters) as postcard bytes.
//!
//! Layout, in postcard's encoding (see `postcard`'s wire specification):
//!
//! | field | type | encoding |
//! |---|---|---|
//! | `format` | `u8` | one byte, [`POLICY_IMAGE_FORMAT`] or [`POLICY_IMAGE_FORMAT_BOUNDARY`] |
//! | `shape.dofs` | `u8` | one byte |
//! | `shape.kernels` | `u16` | varint |
//! | `shape.coupling_kernels` | `u16` | varint |
//! | `shape.ext_dims` | `u8` | one byte |
//! | `constants.alpha_g`, `beta_g`, `alpha_z`, `tau`, `dt` | `f32` ×5 | 4 bytes little endian each |
//! | parameter count | `usize` | varint |
//! | parameters | `f32` × count | 4 bytes little endian each |
//!
//! The order of the parameters is the canonical order defined by
//! `firmware-core` (`PolicyParams::visit`); this crate only carries them.
//! Format 2 ([`POLICY_IMAGE_FORMAT_BOUNDARY`]) has the same layout; its count
//! also covers the boundary velocities that follow the parameters: for every
//! active system (the dofs, then the external dimensions) its start velocity
//! and its final (goal) velocity, in unit/s. A policy that starts at rest and
//! has fixed goals is always written in format 1, so its image is the same
//! bytes as before format 2 existed.
//! The image has no checksum of its own: the transport adds a CRC.

use serde::{Deserialize, Serialize};

/// Version of the policy image layout; bumped on any change to the table above.
pub const POLICY_IMAGE_FORMAT: u8 = 1;

/// The layout with boundary velocities after the parameters (see the
/// module docs); read by this build next to [`POLICY_IMAGE_FORMAT`].
pub const POLICY_IMAGE_FORMAT_BOUNDARY: u8 = 2;

/// The runtime shape of a policy: how many of each thing it has.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    postcard::experimental::max_size::MaxSize,
)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PolicyShape {
    /// Degrees of freedom (one transformation system each).
    pub dofs: u8,
    /// Shape kernels per degree of freedom (`N` of eq. 3.5).
    pub kernels: u16,
    /// Coupling kernels per degree of freedom (`M` of eq. 3.13); 0 for an uncoupled policy.
    pub coupling_kernels: u16,
    /// Dimensions of the external variable `y`; 0 for an uncoupled policy.
    pub ext_dims: u8,
}

/// The constants of the dynamical systems, shared by every degree of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DmpConstants {
    /// Damping of the transformation system, `α_g`.
    pub alpha_g: f32,
    /// Stiffness of the transformation system, `β_g`.
    pub beta_g: f32,
    /// Decay of the canonical system, `α_z` (`α_h` in the thesis).
    pub alpha_z: f32,
    /// Temporal scaling `τ` in 1/s.
    pub tau: f32,
    /// Integration step in seconds.
    pub dt: f32,
}

/// Everything in an image but the parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PolicyHeader {
    /// Layout version, [`POLICY_IMAGE_FORMAT`] or [`POLICY_IMAGE_FORMAT_BOUNDARY`].
    pub format: u8,
    /// The runtime shape.
    pub shape: PolicyShape,
    /// The constants.
    pub constants: DmpConstants,
}

/// Why a policy image could not be encoded or decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ImageError {
    /// The output buffer is too small for the image.
    BufferTooSmall,
    /// The bytes end before the header does.
    TruncatedHeader,
    /// The header's bytes are not a valid postcard header.
    MalformedHeader,
    /// The image declares a layout this build does not read.
    UnsupportedFormat(u8),
    /// The parameter count is missing or not a valid varint.
    MalformedCount,
    /// The declared parameter count does not match the bytes that follow.
    LengthMismatch {
        /// Parameters the image declares.
        declared: u32,
        /// Whole parameters the remaining bytes hold.
        available: u32,
    },
}

impl core::fmt::Display for ImageError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::BufferTooSmall => write!(f, "output buffer too small for the policy image"),
            Self::TruncatedHeader => write!(f, "policy image ends inside its header"),
            Self::MalformedHeader => write!(f, "policy image header is malformed"),
            Self::UnsupportedFormat(v) => write!(
                f,
                "policy image format {v} is not supported (this build reads {POLICY_IMAGE_FORMAT} and {POLICY_IMAGE_FORMAT_BOUNDARY})"
            ),
            Self::MalformedCount => write!(f, "policy image parameter count is malformed"),
            Self::LengthMismatch {
                declared,
                available,
            } => write!(
                f,
                "policy image declares {declared} parameters but carries {available}"
            ),
        }
    }
}

impl core::error::Error for ImageError {}

/// Upper bound of the encoded size of an image carrying `params` values
/// (parameters, and in format 2 the boundary velocities too).
pub const fn max_image_len(params: usize) -> usize {
    // format + dofs + 2 varint(u16) + ext_dims + 5 f32 + varint(usize) + params.
    1 + 1 + 3 + 3 + 1 + 5 * 4 + 10 + 4 * params
}

/// Encodes `header` and `params` into `out`; returns the number of bytes written.
pub fn encode_image<I>(
    header: &PolicyHeader,
    params: I,
    out: &mut [u8],
) -> Result<usize, ImageError>
where
    I: ExactSizeIterator<Item = f32>,
{
    let mut len = postcard::to_slice(header, out)
        .map_err(|_| ImageError::BufferTooSmall)?
        .len();
    let count = params.len();
    let rest = out.get_mut(len..).ok_or(ImageError::BufferTooSmall)?;
    len += postcard::to_slice(&count, rest)
        .map_err(|_| ImageError::BufferTooSmall)?
        .len();
    for value in params {
        let dst = out
            .get_mut(len..len + 4)
            .ok_or(ImageError::BufferTooSmall)?;
        dst.copy_from_slice(&value.to_le_bytes());
        len += 4;
    }
    Ok(len)
}

/// Decodes an image into its header and an iterator over its parameters.
///
/// The whole image is checked before this returns, so the iterator cannot fail.
pub fn decode_image(bytes: &[u8]) -> Result<(PolicyHeader, ImageParams<'_>), ImageError> {
    let (header, rest): (PolicyHeader, &[u8]) =
        postcard::take_from_bytes(bytes).map_err(|e| match e {
            postcard::Error::DeserializeUnexpectedEnd => ImageError::TruncatedHeader,
            _ => ImageError::MalformedHeader,
        })?;
    if header.format != POLICY_IMAGE_FORMAT && header.format != POLICY_IMAGE_FORMAT_BOUNDARY {
        return Err(ImageError::UnsupportedFormat(header.format));
    }
    let (count, rest): (u32, &[u8]) =
        postcard::take_from_bytes(rest).map_err(|_| ImageError::MalformedCount)?;
    let available = rest.len() / 4;
    if rest.len() % 4 != 0 || available != count as usize {
        return Err(ImageError::LengthMismatch {
            declared: count,
            available: u32::try_from(available).unwrap_or(u32::MAX),
        });
    }
    Ok((header, ImageParams { rest }))
}

/// The parameters of a decoded image, in canonical order.
#[derive(Debug, Clone)]
pub struct ImageParams<'a> {
    rest: &'a [u8],
}

impl Iterator for ImageParams<'_> {
    type Item = f32;

    fn next(&mut self) -> Option<f32> {
        let (head, tail) = self.rest.split_first_chunk::<4>()?;
        self.rest = tail;
        Some(f32::from_le_bytes(*head))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.rest.len() / 4;
        (n, Some(n))
    }
}

impl ExactSizeIterator for ImageParams<'_> {}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> PolicyHeader {
        PolicyHeader {
            format: POLICY_IMAGE_FORMAT,
            shape: PolicyShape {
                dofs: 1,
                kernels: 300,
                coupling_kernels: 0,
                ext_dims: 0,
            },
            constants: DmpConstants {
                alpha_g: 25.0,
                beta_g: 6.25,
                alpha_z: 25.0 / 3.0,
                tau: 0.5,
                dt: 0.002,
            },
        }
    }

    #[test]
    fn exact_bytes_of_a_small_image() {
        let mut buf = [0u8; 64];
        let n = encode_image(&header(), [1.0f32, -2.0].into_iter(), &mut buf).unwrap();
        let expected: &[u8] = &[
            1, // format
            1, // dofs
            0xAC, 0x02, // kernels = 300 as varint
            0,    // coupling kernels
            0,    // ext dims
            0x00, 0x00, 0xC8, 0x41, // 25.0
            0x00, 0x00, 0xC8, 0x40, // 6.25
            0x55, 0x55, 0x05, 0x41, // 8.333333
            0x00, 0x00, 0x00, 0x3F, // 0.5
            0x6F, 0x12, 0x03, 0x3B, // 0.002
            2,    // parameter count
            0x00, 0x00, 0x80, 0x3F, // 1.0
            0x00, 0x00, 0x00, 0xC0, // -2.0
        ];
        assert_eq!(&buf[..n], expected);
        assert!(n <= max_image_len(2));
    }

    #[test]
    fn round_trip_keeps_bits() {
        let params = [f32::MIN_POSITIVE, -0.0, 1.0e-40, 3.5];
        let mut buf = [0u8; 128];
        let n = encode_image(&header(), params.into_iter(), &mut buf).unwrap();
        let (h, it) = decode_image(&buf[..n]).unwrap();
        assert_eq!(h, header());
        let back: [u32; 4] = core::array::from_fn({
            let mut it = it;
            move |_| it.next().unwrap().to_bits()
        });
        assert_eq!(back, params.map(f32::to_bits));
    }

    #[test]
    fn too_small_buffer_is_an_error() {
        let mut buf = [0u8; 30];
        assert_eq!(
            encode_image(&header(), [1.0f32; 8].into_iter(), &mut buf),
            Err(ImageError::BufferTooSmall)
        );
    }

    #[test]
    fn every_truncation_is_an_error() {
        let mut buf = [0u8; 64];
        let n = encode_image(&header(), [1.0f32, 2.0].into_iter(), &mut buf).unwrap();
        for cut in 0..n {
            assert!(decode_image(&buf[..cut]).is_err(), "cut at {cut}");
        }
        buf[0] = 9;
        assert_eq!(
            decode_image(&buf[..n]).unwrap_err(),
            ImageError::UnsupportedFormat(9)
        );
    }

    proptest::proptest! {
        #[test]
        fn decoder_never_panics(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..96)) {
            if let Ok((_, params)) = decode_image(&bytes) {
                let n = params.len();
                proptest::prop_assert_eq!(params.count(), n);
            }
        }
    }
}
