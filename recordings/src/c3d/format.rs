//! The number formats of a C3D file: which processor wrote it, and its
//! 16-bit words and 32-bit floats read at a byte offset.
//!
//! Intel (84) files are little-endian IEEE; DEC (85) files have
//! little-endian integers and VAX F-floats; MIPS (86) files are big-endian
//! and not read here (they are rare and cannot be checked against a writer).

/// Bytes of a C3D block.
pub const BLOCK: usize = 512;

/// The processor type byte of the parameter section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// 84: Intel, little-endian IEEE floats.
    Intel,
    /// 85: DEC (VAX), little-endian words, F-floats.
    Dec,
}

impl Processor {
    /// The processor of type byte `code`, or `None` for MIPS and unknown codes.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            84 => Some(Self::Intel),
            85 => Some(Self::Dec),
            _ => None,
        }
    }
}

/// A view of the file that reads numbers in its processor's format; every
/// read is bounds-checked and out-of-range reads give `None`.
#[derive(Debug, Clone, Copy)]
pub struct Words<'a> {
    /// The whole file.
    pub data: &'a [u8],
    /// The file's number format.
    pub processor: Processor,
}

impl Words<'_> {
    fn bytes<const N: usize>(&self, offset: usize) -> Option<[u8; N]> {
        let slice = self.data.get(offset..offset.checked_add(N)?)?;
        let mut out = [0; N];
        out.copy_from_slice(slice);
        Some(out)
    }

    /// The byte at `offset`.
    pub fn u8(&self, offset: usize) -> Option<u8> {
        self.data.get(offset).copied()
    }

    /// The signed 16-bit word at `offset`.
    pub fn i16(&self, offset: usize) -> Option<i16> {
        self.bytes(offset).map(i16::from_le_bytes)
    }

    /// The unsigned 16-bit word at `offset`.
    pub fn u16(&self, offset: usize) -> Option<u16> {
        self.bytes(offset).map(u16::from_le_bytes)
    }

    /// The 32-bit float at `offset`.
    pub fn f32(&self, offset: usize) -> Option<f64> {
        let b = self.bytes::<4>(offset)?;
        Some(match self.processor {
            Processor::Intel => f64::from(f32::from_le_bytes(b)),
            Processor::Dec => dec_to_f64(b),
        })
    }
}

/// A VAX F-float as stored by a DEC processor: two little-endian 16-bit
/// words, the high one (sign, 8-bit exponent with bias 128, the top 7
/// fraction bits) first. Its value is `0.1f × 2^(e−128)` = `1.f × 2^(e−129)`,
/// computed in `f64` so that exponents that would leave `f32`'s range after
/// rebiasing stay exact.
pub fn dec_to_f64(b: [u8; 4]) -> f64 {
    let bits = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
    let exponent = (bits >> 23) & 0xff;
    if exponent == 0 {
        // True zero, or the "reserved operand" when the sign is set: neither
        // is a coordinate; zero is the safe reading of both.
        return 0.0;
    }
    let fraction = f64::from(bits & 0x7f_ffff) / f64::from(1u32 << 23);
    let magnitude = (1.0 + fraction) * 2f64.powi(exponent as i32 - 129);
    if bits >> 31 == 1 {
        -magnitude
    } else {
        magnitude
    }
}

/// `value` as a DEC F-float's bytes (for tests and test files): the inverse
/// of [`dec_to_f64`] for normal `f32` values whose exponent fits.
pub fn f32_to_dec(value: f32) -> [u8; 4] {
    if value == 0.0 {
        return [0; 4];
    }
    // Multiplying by 4 raises the IEEE exponent by 2: bias 127 → 128 and the
    // hidden bit moving from 1.f to 0.1f.
    let bits = (value * 4.0).to_bits();
    let b = bits.to_le_bytes();
    [b[2], b[3], b[0], b[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dec_floats_decode() {
        for v in [1.0f32, -1.0, 0.5, 1000.25, -0.001, 3.0e-30, 1.0e30, 0.0] {
            assert_eq!(dec_to_f64(f32_to_dec(v)), f64::from(v), "{v}");
        }
        // 1.0 in VAX F-float is 0x4080 0x0000 (high word first).
        assert_eq!(dec_to_f64([0x80, 0x40, 0x00, 0x00]), 1.0);
    }

    #[test]
    fn reads_past_the_end_are_none() {
        let w = Words {
            data: &[1, 2, 3],
            processor: Processor::Intel,
        };
        assert_eq!(w.u16(1), Some(0x0302));
        assert_eq!(w.u16(2), None);
        assert_eq!(w.f32(usize::MAX - 1), None);
    }
}
