//! AES-128 encryption with one 1 KiB lookup table, for cores without a data
//! cache (the Cortex-M4F), where it is about three times cheaper than the
//! `aes` crate's constant-time bitsliced software AES.
//!
//! Why a table is constant-time *there*, and only there: a table lookup
//! leaks its index through the time it takes when the memory system has a
//! cache (a hit is faster than a miss) or wait states that depend on the
//! address. The Cortex-M4 has no data cache, and its SRAM answers every
//! load in the same number of cycles, whatever the address; so on an M4
//! whose table lies in SRAM a lookup takes the same time for every index.
//! The table is therefore placed in RAM on a bare-metal target (section
//! `.data`, copied there at start), never in flash: the STM32F4's flash
//! sits behind the ART accelerator, whose small data cache would make
//! lookups from flash timing-dependent. A core *with* a data cache (a
//! Cortex-M7, any application processor) must not use this module, which
//! is why it is a feature (`aes-table`) that only the Cortex-M4F builds
//! turn on; everywhere else `protocol::secoc` uses the `aes` crate (AES-NI on
//! x86-64, bitsliced elsewhere).
//!
//! Only encryption is here: CMAC needs no decryption. [`Aes128Table`]
//! implements the `cipher` crate's block-encryption traits, so the `cmac`
//! crate (and anything else built on `cipher`) computes with it as with
//! `aes::Aes128`; the tests check both against FIPS-197 and RFC 4493 and
//! against the `aes` crate on random keys and blocks.
//!
//! The layout is the usual 32-bit one: the state is four little-endian
//! column words, and one round of SubBytes, ShiftRows and MixColumns of a
//! column is four lookups in `T0` (the S-box entry times the MixColumns
//! column `2, 1, 1, 3`), three of them rotated, which the M4 does for free
//! in the `eor` that combines them.

use cipher::consts::{U1, U16};
use cipher::inout::InOut;
use cipher::{
    Block, BlockBackend, BlockCipher, BlockClosure, BlockEncrypt, BlockSizeUser, KeyInit,
    KeySizeUser, ParBlocksSizeUser,
};

/// Multiplication by `x` in GF(2⁸) modulo the AES polynomial.
const fn xtime(b: u8) -> u8 {
    (b << 1) ^ if b & 0x80 != 0 { 0x1B } else { 0 }
}

/// The AES S-box, computed (FIPS-197 5.1.1): the multiplicative inverse,
/// walked as powers of the generator 3 and its inverse, then the affine map.
// Evaluated at compile time only: an index out of bounds would fail the build.
#[allow(clippy::indexing_slicing)]
const fn sbox() -> [u8; 256] {
    let mut s = [0u8; 256];
    let mut p: u8 = 1;
    let mut q: u8 = 1;
    loop {
        // p ← p · 3
        p ^= xtime(p);
        // q ← q / 3 (multiplication by 0xF6)
        q ^= q << 1;
        q ^= q << 2;
        q ^= q << 4;
        if q & 0x80 != 0 {
            q ^= 0x09;
        }
        let affine = q ^ q.rotate_left(1) ^ q.rotate_left(2) ^ q.rotate_left(3) ^ q.rotate_left(4);
        s[p as usize] = affine ^ 0x63;
        if p == 1 {
            break;
        }
    }
    s[0] = 0x63;
    s
}

/// `T0[x]` = the column `(2·S(x), S(x), S(x), 3·S(x))` as a little-endian
/// word; `S(x)` is its second byte, which the last round uses.
#[allow(clippy::indexing_slicing)]
const fn t0() -> [u32; 256] {
    let s = sbox();
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let v = s[i];
        let v2 = xtime(v);
        t[i] = v2 as u32 | (v as u32) << 8 | (v as u32) << 16 | ((v2 ^ v) as u32) << 24;
        i += 1;
    }
    t
}

/// The round table, in SRAM on a bare-metal target (see the module header).
// `link_section` counts as unsafe code; it only chooses where the table
// lies (`.data`, which `cortex-m-rt` copies to RAM before `main`).
#[allow(unsafe_code)]
#[cfg_attr(target_os = "none", link_section = ".data.aes_table_t0")]
static T0: [u32; 256] = t0();

/// `T0` of the low byte of `x`.
#[inline(always)]
fn t(x: u32) -> u32 {
    // The index is below 256: the bound check is optimised away.
    T0.get((x & 0xFF) as usize).copied().unwrap_or(0)
}

/// The S-box of the low byte of `x`, in the low byte of the result.
#[inline(always)]
fn s(x: u32) -> u32 {
    (t(x) >> 8) & 0xFF
}

/// An AES-128 key schedule (the 44 round-key words), for encryption.
#[derive(Clone)]
pub struct Aes128Table {
    rk: [[u32; 4]; 11],
}

impl core::fmt::Debug for Aes128Table {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        // Never print key material.
        f.write_str("Aes128Table(..)")
    }
}

impl Aes128Table {
    /// The key schedule of `key` (FIPS-197 5.2).
    pub fn new_from(key: &[u8; 16]) -> Self {
        let mut rk = [[0u32; 4]; 11];
        let mut prev = [0u32; 4];
        for (w, b) in prev.iter_mut().zip(key.chunks_exact(4)) {
            *w = u32::from_le_bytes([
                b.first().copied().unwrap_or(0),
                b.get(1).copied().unwrap_or(0),
                b.get(2).copied().unwrap_or(0),
                b.get(3).copied().unwrap_or(0),
            ]);
        }
        rk[0] = prev;
        let mut rcon: u8 = 1;
        for round in rk.iter_mut().skip(1) {
            // RotWord is a right rotation of the little-endian word.
            let r = prev[3].rotate_right(8);
            let sub = s(r) | s(r >> 8) << 8 | s(r >> 16) << 16 | s(r >> 24) << 24;
            let w0 = prev[0] ^ sub ^ u32::from(rcon);
            let w1 = prev[1] ^ w0;
            let w2 = prev[2] ^ w1;
            let w3 = prev[3] ^ w2;
            prev = [w0, w1, w2, w3];
            *round = prev;
            rcon = xtime(rcon);
        }
        Self { rk }
    }

    /// Encrypts one block in place.
    #[inline]
    pub fn encrypt(&self, block: &mut [u8; 16]) {
        let word = |i: usize| -> u32 {
            let mut w = [0u8; 4];
            if let Some(src) = block.get(4 * i..4 * i + 4) {
                w.copy_from_slice(src);
            }
            u32::from_le_bytes(w)
        };
        let k = self.rk[0];
        let (mut c0, mut c1, mut c2, mut c3) = (
            word(0) ^ k[0],
            word(1) ^ k[1],
            word(2) ^ k[2],
            word(3) ^ k[3],
        );
        for k in self.rk.iter().skip(1).take(9) {
            // Column j takes row r from column j + r (ShiftRows).
            let round = |a: u32, b: u32, c: u32, d: u32, k: u32| {
                t(a) ^ t(b >> 8).rotate_left(8)
                    ^ t(c >> 16).rotate_left(16)
                    ^ t(d >> 24).rotate_left(24)
                    ^ k
            };
            let n0 = round(c0, c1, c2, c3, k[0]);
            let n1 = round(c1, c2, c3, c0, k[1]);
            let n2 = round(c2, c3, c0, c1, k[2]);
            let n3 = round(c3, c0, c1, c2, k[3]);
            (c0, c1, c2, c3) = (n0, n1, n2, n3);
        }
        // The last round has no MixColumns: the S-box bytes alone.
        let last = |a: u32, b: u32, c: u32, d: u32, k: u32| {
            (s(a) | s(b >> 8) << 8 | s(c >> 16) << 16 | s(d >> 24) << 24) ^ k
        };
        let k = self.rk[10];
        let out = [
            last(c0, c1, c2, c3, k[0]),
            last(c1, c2, c3, c0, k[1]),
            last(c2, c3, c0, c1, k[2]),
            last(c3, c0, c1, c2, k[3]),
        ];
        for (dst, w) in block.chunks_exact_mut(4).zip(out) {
            dst.copy_from_slice(&w.to_le_bytes());
        }
    }
}

impl BlockSizeUser for Aes128Table {
    type BlockSize = U16;
}

impl KeySizeUser for Aes128Table {
    type KeySize = U16;
}

impl KeyInit for Aes128Table {
    fn new(key: &cipher::Key<Self>) -> Self {
        Self::new_from(&(*key).into())
    }
}

impl BlockCipher for Aes128Table {}

impl BlockEncrypt for Aes128Table {
    fn encrypt_with_backend(&self, f: impl BlockClosure<BlockSize = U16>) {
        f.call(&mut Backend(self));
    }
}

/// One block at a time: a table AES gains nothing from batches.
struct Backend<'a>(&'a Aes128Table);

impl BlockSizeUser for Backend<'_> {
    type BlockSize = U16;
}

impl ParBlocksSizeUser for Backend<'_> {
    type ParBlocksSize = U1;
}

impl BlockBackend for Backend<'_> {
    #[inline]
    fn proc_block(&mut self, mut block: InOut<'_, '_, Block<Self>>) {
        let mut b: [u8; 16] = (*block.get_in()).into();
        self.0.encrypt(&mut b);
        block.get_out().copy_from_slice(&b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex16(s: &str) -> [u8; 16] {
        let mut b = [0u8; 16];
        for (i, o) in b.iter_mut().enumerate() {
            *o = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap();
        }
        b
    }

    #[test]
    fn the_sbox_is_fips_197s() {
        let s = sbox();
        // FIPS-197 figure 7: a few entries, and a permutation.
        assert_eq!(
            (s[0x00], s[0x01], s[0x53], s[0xFF]),
            (0x63, 0x7C, 0xED, 0x16)
        );
        let mut seen = [false; 256];
        for v in s {
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|x| *x));
    }

    /// FIPS-197 appendix B and C.1.
    #[test]
    fn fips_197_vectors() {
        for (key, plain, cipher) in [
            (
                "2b7e151628aed2a6abf7158809cf4f3c",
                "3243f6a8885a308d313198a2e0370734",
                "3925841d02dc09fbdc118597196a0b32",
            ),
            (
                "000102030405060708090a0b0c0d0e0f",
                "00112233445566778899aabbccddeeff",
                "69c4e0d86a7b0430d8cdb78070b4c55a",
            ),
        ] {
            let mut b = hex16(plain);
            Aes128Table::new_from(&hex16(key)).encrypt(&mut b);
            assert_eq!(b, hex16(cipher));
        }
        // FIPS-197 A.1: the last round key of the appendix-B key.
        let last = Aes128Table::new_from(&hex16("2b7e151628aed2a6abf7158809cf4f3c")).rk[10];
        assert_eq!(
            last.map(u32::swap_bytes),
            [0xd014f9a8, 0xc9ee2589, 0xe13f0cc8, 0xb6630ca6]
        );
    }

    /// RFC 4493 section 4 through the `cmac` crate with this cipher.
    #[test]
    fn cmac_crate_over_the_table_gives_rfc_4493() {
        use cmac::Mac;
        let key = hex16("2b7e151628aed2a6abf7158809cf4f3c");
        let mut m = <cmac::Cmac<Aes128Table> as KeyInit>::new(&key.into());
        m.update(&hex16("6bc1bee22e409f96e93d7e117393172a"));
        let tag: [u8; 16] = m.finalize().into_bytes().into();
        assert_eq!(tag, hex16("070a16b46b4d4144f79bdd9dd04a287c"));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2_000))]
        /// Bit-identical to the `aes` crate on random keys and blocks.
        #[test]
        fn same_as_the_aes_crate(key in proptest::array::uniform16(0u8..), block in proptest::array::uniform16(0u8..)) {
            let mut ours = block;
            Aes128Table::new_from(&key).encrypt(&mut ours);
            let mut theirs = block.into();
            <aes::Aes128 as KeyInit>::new(&key.into()).encrypt_block(&mut theirs);
            let theirs: [u8; 16] = theirs.into();
            proptest::prop_assert_eq!(ours, theirs);
        }
    }
}
