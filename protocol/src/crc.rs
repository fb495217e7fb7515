//! CRC-32 of every message: CRC-32/ISO-HDLC (the Ethernet and zlib CRC).
//!
//! Polynomial 0x04C11DB7 (reflected 0xEDB88320), initial value 0xFFFFFFFF,
//! input and output reflected, final XOR 0xFFFFFFFF; check value of
//! `"123456789"` is 0xCBF43926. The table is built at compile time (1 KiB).

// Every index into the 256-entry table is masked to 0..=255.
#[allow(clippy::indexing_slicing)]
const TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
};

/// An incremental CRC-32.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crc32(u32);

impl Crc32 {
    /// A CRC over nothing yet.
    pub const fn new() -> Self {
        Self(0xFFFF_FFFF)
    }

    /// Adds `bytes`.
    ///
    /// Four bytes at a time where it can: for a reflected CRC, XORing a
    /// little-endian word into the register and then taking four table
    /// steps is the four byte steps (each step consumes the low byte, and
    /// the word's later bytes only move down with the register), with one
    /// load and no loop control per byte: about four instructions a byte
    /// on the Cortex-M4F instead of seven, with the same 1 KiB table.
    #[allow(clippy::indexing_slicing, reason = "the index is masked to 0..=255")]
    pub fn update(&mut self, bytes: &[u8]) {
        let step = |c: u32| TABLE[(c & 0xFF) as usize] ^ (c >> 8);
        let mut c = self.0;
        let mut words = bytes.chunks_exact(4);
        for word in &mut words {
            let mut w = [0u8; 4];
            w.copy_from_slice(word);
            c ^= u32::from_le_bytes(w);
            c = step(step(step(step(c))));
        }
        for &b in words.remainder() {
            c = step(c ^ u32::from(b));
        }
        self.0 = c;
    }

    /// The CRC of everything added.
    pub const fn finish(&self) -> u32 {
        self.0 ^ 0xFFFF_FFFF
    }
}

impl Default for Crc32 {
    fn default() -> Self {
        Self::new()
    }
}

/// The CRC-32 of `bytes`, usable in constants.
#[allow(
    clippy::indexing_slicing,
    reason = "the table index is masked to 0..=255 and `i < bytes.len()`; `get` is not const"
)]
pub const fn crc32_const(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    let mut i = 0;
    while i < bytes.len() {
        c = TABLE[((c ^ bytes[i] as u32) & 0xFF) as usize] ^ (c >> 8);
        i += 1;
    }
    c ^ 0xFFFF_FFFF
}

/// The CRC-32 of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = Crc32::new();
    c.update(bytes);
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CRC a byte at a time, as `crc32_const` computes it.
    fn bytewise(bytes: &[u8]) -> u32 {
        crc32_const(bytes)
    }

    #[test]
    fn four_bytes_at_a_time_is_the_bytewise_crc() {
        let data: [u8; 67] = core::array::from_fn(|i| (i as u8).wrapping_mul(151).wrapping_add(7));
        for start in 0..5 {
            for end in start..data.len() {
                let bytes = &data[start..end];
                assert_eq!(crc32(bytes), bytewise(bytes), "{start}..{end}");
                // Split anywhere, the increments give the same CRC.
                for cut in 0..bytes.len() {
                    let mut c = Crc32::new();
                    c.update(&bytes[..cut]);
                    c.update(&bytes[cut..]);
                    assert_eq!(c.finish(), bytewise(bytes), "{start}..{end} cut at {cut}");
                }
            }
        }
    }

    #[test]
    fn check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        let mut c = Crc32::new();
        c.update(b"1234");
        c.update(b"56789");
        assert_eq!(c.finish(), 0xCBF4_3926);
        assert_eq!(crc32_const(b"123456789"), 0xCBF4_3926);
    }
}
