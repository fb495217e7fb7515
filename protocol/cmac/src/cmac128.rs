//! AES-128-CMAC (RFC 4493) whose subkeys are computed once per key.
//!
//! The `cmac` crate derives the subkey `L = AES_K(0)` again in every
//! finalisation: one more AES block per message, a third of the work of an
//! observation's MAC on classic CAN (36 bytes of MAC input, three blocks)
//! and half of a heartbeat's. Here the key schedule and both subkeys are
//! computed once, when the key is loaded, and a message costs exactly
//! `⌈len / 16⌉` blocks (one for the empty message). A running MAC is its
//! chaining value and one buffered block (32 bytes and a count), fed by
//! reference to its key, so nothing is copied per message.
//!
//! Over either AES-128 ([`Encrypt16`]): the `aes` crate's `Aes128` on hosts
//! (AES-NI on x86-64, bitsliced elsewhere), [`crate::aes_table::Aes128Table`]
//! on the Cortex-M4F. Tested against RFC 4493 and against the `cmac` crate.

use cipher::consts::U16;
use cipher::{BlockEncrypt, KeyInit};

use crate::aes_table::Aes128Table;

/// The one thing CMAC asks of its cipher: encrypt a block in place. Not
/// generic, so that the CMAC's loops are compiled here, in this crate (a
/// firmware builds it for speed), and call the cipher through it.
pub trait Encrypt16 {
    /// Encrypts `block` in place.
    fn encrypt16(&self, block: &mut [u8; BLOCK]);
}

impl Encrypt16 for Aes128Table {
    fn encrypt16(&self, block: &mut [u8; BLOCK]) {
        self.encrypt(block);
    }
}

impl Encrypt16 for aes::Aes128 {
    fn encrypt16(&self, block: &mut [u8; BLOCK]) {
        let mut b = (*block).into();
        self.encrypt_block(&mut b);
        *block = b.into();
    }
}

/// Bytes of a block and of the tag.
pub const BLOCK: usize = 16;

/// The doubling of RFC 4493 2.3: a left shift by one bit, and `0x87` into
/// the last byte if the top bit fell out (in constant time).
fn dbl(b: &[u8; BLOCK]) -> [u8; BLOCK] {
    let v = u128::from_be_bytes(*b);
    let carry = (v >> 127) as u8;
    let mut out = (v << 1).to_be_bytes();
    out[BLOCK - 1] ^= 0x87 & carry.wrapping_neg();
    out
}

fn xor(acc: &mut [u8; BLOCK], other: &[u8; BLOCK]) {
    // Word-wide: a byte loop is 16 loads, XORs and stores a block on the
    // Cortex-M4F, and this runs twice per block of every MAC.
    *acc = (u128::from_ne_bytes(*acc) ^ u128::from_ne_bytes(*other)).to_ne_bytes();
}

/// A CMAC key: the cipher's key schedule and the subkeys `K1`, `K2`.
#[derive(Clone)]
pub struct CmacKey<C> {
    cipher: C,
    k1: [u8; BLOCK],
    k2: [u8; BLOCK],
}

impl<C> core::fmt::Debug for CmacKey<C> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        // Never print key material.
        f.write_str("CmacKey(..)")
    }
}

impl<C: Encrypt16 + KeyInit<KeySize = U16>> CmacKey<C> {
    /// The key schedule and subkeys of `key`.
    pub fn new(key: &[u8; 16]) -> Self {
        let cipher = C::new(&(*key).into());
        let mut l = [0u8; BLOCK];
        cipher.encrypt16(&mut l);
        let k1 = dbl(&l);
        let k2 = dbl(&k1);
        Self { cipher, k1, k2 }
    }
}

/// A CMAC being computed: the chaining value and the last block received,
/// held back until it is known whether more follows (the last block is
/// masked with a subkey).
#[derive(Clone, Default)]
pub struct CmacState {
    x: [u8; BLOCK],
    buf: [u8; BLOCK],
    /// Bytes in `buf`, 0 to 16.
    pos: usize,
}

impl core::fmt::Debug for CmacState {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("CmacState(..)")
    }
}

impl CmacState {
    /// A MAC of nothing yet.
    pub const fn new() -> Self {
        Self {
            x: [0; BLOCK],
            buf: [0; BLOCK],
            pos: 0,
        }
    }

    /// Feeds `data` under `key`.
    pub fn update<C: Encrypt16>(&mut self, key: &CmacKey<C>, data: &[u8]) {
        self.feed(&key.cipher, data);
    }

    #[inline(never)]
    fn feed(&mut self, cipher: &dyn Encrypt16, mut data: &[u8]) {
        while !data.is_empty() {
            if self.pos == BLOCK {
                // A full block and more to come: it is not the last.
                xor(&mut self.x, &self.buf);
                cipher.encrypt16(&mut self.x);
                self.pos = 0;
            }
            let n = (BLOCK - self.pos).min(data.len());
            let (head, rest) = data.split_at(n);
            if let Some(dst) = self.buf.get_mut(self.pos..self.pos + n) {
                dst.copy_from_slice(head);
            }
            self.pos += n;
            data = rest;
        }
    }

    /// The 16-byte tag.
    pub fn finish<C: Encrypt16>(self, key: &CmacKey<C>) -> [u8; BLOCK] {
        self.end(&key.cipher, &key.k1, &key.k2)
    }

    #[inline(never)]
    fn end(mut self, cipher: &dyn Encrypt16, k1: &[u8; BLOCK], k2: &[u8; BLOCK]) -> [u8; BLOCK] {
        if self.pos == BLOCK {
            xor(&mut self.buf, k1);
        } else {
            // Padding 10…0, then K2.
            if let Some(rest) = self.buf.get_mut(self.pos..) {
                rest.fill(0);
            }
            if let Some(b) = self.buf.get_mut(self.pos) {
                *b = 0x80;
            }
            xor(&mut self.buf, k2);
        }
        xor(&mut self.x, &self.buf);
        cipher.encrypt16(&mut self.x);
        self.x
    }
}

/// Whether `tag` (1 to 16 bytes) is the leftmost bytes of `full`, in
/// constant time for a given length.
pub fn verify_truncated(full: &[u8; BLOCK], tag: &[u8]) -> bool {
    if tag.is_empty() || tag.len() > BLOCK {
        return false;
    }
    full.iter().zip(tag).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use cmac::Mac;

    fn hex(s: &str) -> std::vec::Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    }

    fn ours<C: Encrypt16 + KeyInit<KeySize = U16>>(key: &[u8; 16], pieces: &[&[u8]]) -> [u8; 16] {
        let k = CmacKey::<C>::new(key);
        let mut m = CmacState::new();
        for p in pieces {
            m.update(&k, p);
        }
        m.finish(&k)
    }

    /// RFC 4493 section 4, with both ciphers, fed whole and byte by byte.
    #[test]
    fn rfc_4493_vectors() {
        let key: [u8; 16] = hex("2b7e151628aed2a6abf7158809cf4f3c").try_into().unwrap();
        let msg = hex("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e5130c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710");
        let k = CmacKey::<aes::Aes128>::new(&key);
        assert_eq!(k.k1.to_vec(), hex("fbeed618357133667c85e08f7236a8de"));
        assert_eq!(k.k2.to_vec(), hex("f7ddac306ae266ccf90bc11ee46d513b"));
        for (len, tag) in [
            (0, "bb1d6929e95937287fa37d129b756746"),
            (16, "070a16b46b4d4144f79bdd9dd04a287c"),
            (40, "dfa66747de9ae63030ca32611497c827"),
            (64, "51f0bebf7e3b9d92fc49741779363cfe"),
        ] {
            let m = &msg[..len];
            let bytes: std::vec::Vec<&[u8]> = m.chunks(1).collect();
            assert_eq!(ours::<aes::Aes128>(&key, &[m]).to_vec(), hex(tag));
            assert_eq!(ours::<Aes128Table>(&key, &[m]).to_vec(), hex(tag));
            assert_eq!(ours::<Aes128Table>(&key, &bytes).to_vec(), hex(tag));
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(1_000))]
        /// The same tags as the `cmac` crate over `aes::Aes128`, for any key,
        /// message and split into pieces.
        #[test]
        fn same_as_the_cmac_crate(
            key in proptest::array::uniform16(0u8..),
            msg in proptest::collection::vec(0u8.., 0..100),
            cut in 0usize..100,
        ) {
            let cut = cut.min(msg.len());
            let (a, b) = msg.split_at(cut);
            let mut theirs = <cmac::Cmac<aes::Aes128> as KeyInit>::new(&key.into());
            theirs.update(&msg);
            let theirs: [u8; 16] = theirs.finalize().into_bytes().into();
            proptest::prop_assert_eq!(ours::<aes::Aes128>(&key, &[a, b]), theirs);
            proptest::prop_assert_eq!(ours::<Aes128Table>(&key, &[a, b]), theirs);
            proptest::prop_assert!(verify_truncated(&theirs, &theirs[..4]));
            let mut wrong = theirs;
            wrong[3] ^= 1;
            proptest::prop_assert!(!verify_truncated(&theirs, &wrong[..4]));
        }
    }
}
