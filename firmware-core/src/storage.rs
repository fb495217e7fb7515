//! The last committed policy in NorFlash, in two slots, so that it survives
//! power loss, a cut in the middle of writing it included.
//!
//! [`PolicySlots`] keeps policy images in two equal slots of any flash that
//! implements `embedded-storage`'s [`NorFlash`] (the STM32F407's sectors, a
//! RAM-backed region under QEMU, the power-cut simulator of the tests). A
//! node hands its storage the image of every committed upload
//! ([`PolicyStore::store`]) and loads the newest one at boot
//! ([`PolicyStore::load`]).
//!
//! # Slot layout
//! Little endian; a slot is `slot_len` bytes, a multiple of the erase size.
//!
//! | offset | bytes | what |
//! |---|---|---|
//! | 0 | 4 | [`MAGIC`] |
//! | 4 | 4 | sequence number, 1 for the first commit, +1 for each |
//! | 8 | 4 | image length `n` |
//! | 12 | 4 | CRC-32 of bytes 4–11, the tag and the image |
//! | 16 | 16 | authentication tag of the sequence number and the image ([`SlotAuth`]) |
//! | 32 | `n` | the policy image (`protocol/SPEC.md` §6), padded with `0xFF` to the write size |
//!
//! A slot is valid when its magic is right, its length fits, its CRC matches
//! and its tag verifies. The newest valid slot (highest sequence number)
//! is the stored policy.
//!
//! # Why a power cut never loses the policy
//! A store writes into the slot that does *not* hold the newest valid
//! policy, so the newest one is never touched. It erases that slot, programs
//! the image, then the header, and the header's first word (the magic) last.
//! A cut during the erase or the image leaves the target without its magic or
//! with data its CRC refuses; a cut while programming the magic leaves a
//! word whose bits are partly still erased, so not the magic, unless every
//! bit made it (then the slot is whole, because it was written last). Either
//! way the next boot finds the old policy or the new one. What a cut in an
//! erase can leave, old data with some bits set, is refused by the CRC-32
//! and the tag (the one case not refused deterministically: a random
//! leftover that matches both, odds of 2⁻³² for the CRC alone). After
//! programming, the slot is read back and checked, so a store that returns
//! `Ok` has really been committed. The power-cut test
//! (`tests/power_cut.rs`) cuts 10,000 stores at random program or erase
//! steps and checks every boot.
//!
//! Nothing here allocates or panics; every flash error is passed on as a
//! [`StorageError`].

use embedded_storage::nor_flash::{NorFlash, NorFlashError, NorFlashErrorKind};
use protocol::crc::{crc32, Crc32};
pub use protocol::message::StoredPolicy;

/// A slot's first word: `DMP1`.
pub const MAGIC: u32 = u32::from_le_bytes(*b"DMP1");
/// Bytes of a slot's header, before the image.
pub const HEADER_LEN: usize = 32;
/// Bytes of a slot's authentication tag (an AES-CMAC's).
pub const TAG_LEN: usize = 16;
/// Flash is read and programmed through a buffer of this many bytes: read,
/// write and the header's size must divide it.
const CHUNK: usize = HEADER_LEN;

/// The authentication of a slot: a tag over its sequence number and image,
/// written with it and checked at load, so that only images from whoever
/// holds the key are loaded. The CRC-32 of every slot is checked as well
/// and catches what a cut leaves; the tag is what stops a forged slot.
pub trait SlotAuth {
    /// The tag of `image` stored under `sequence`.
    fn tag(&self, sequence: u32, image: &[u8]) -> [u8; TAG_LEN];

    /// Whether `tag` is the tag of `image` under `sequence`. Compares every
    /// byte (no early exit), so the time taken says nothing about the tag.
    fn verify(&self, sequence: u32, image: &[u8], tag: &[u8; TAG_LEN]) -> bool {
        let expected = self.tag(sequence, image);
        expected
            .iter()
            .zip(tag)
            .fold(0u8, |acc, (a, b)| acc | (a ^ b))
            == 0
    }

    /// The tag of the image whose upload `seal` authenticated, stored under
    /// `sequence`, finished from the upload's running MAC instead of
    /// computed over the image again; `None` if this check cannot (then
    /// [`SlotAuth::tag`] is used).
    fn sealed_tag(&self, _seal: &SlotSeal, _sequence: u32) -> Option<[u8; TAG_LEN]> {
        None
    }
}

/// What a secured node knows of a committed upload when it stores it: the
/// image tag's CMAC under the host key (`protocol/SPEC.md` 9.6) run over
/// the tag's prefix and the whole image, not yet finished, with the session
/// and upload number of the prefix. [`UploadMac`] finishes a slot tag from
/// it with a block or two of AES instead of the whole image's 260.
#[derive(Debug, Clone)]
pub struct SlotSeal {
    /// The CMAC state after `prefix ‖ image`.
    pub state: protocol::secoc::MacState,
    /// The session of the upload.
    pub session: u32,
    /// The upload's number.
    pub upload: u16,
}

/// Bytes of the truncated CMAC in an [`UploadMac`] slot tag.
pub const UPLOAD_MAC_LEN: usize = 8;

/// The slot tag of a keyed node that reuses the upload's image tag: the
/// first 8 bytes of
/// `AES-128-CMAC(K_host, S (u32 LE) ‖ upload (u16 LE) ‖ n (u32 LE) ‖ image ‖ "DMPS" ‖ sequence (u32 LE))`,
/// then `S` and `upload` (so that a boot can compute it again) and two zero
/// bytes. Its input is the image tag's input extended by 8 bytes: the commit
/// has run the CMAC over the image already, so storing costs one or two
/// AES blocks, not one per 16 bytes of the image. No message MAC of the host
/// has this input: an image tag's input is exactly `n + 10` bytes long, a
/// slot's `n + 18` with the same `n` in it, and a message's is shorter than
/// any policy image. The boot's check recomputes it over the whole image
/// (about 125,000 M4F instructions for the benchmark policy, once, outside
/// the control loop). A slot written without the host key, or by a core
/// with another one, does not load.
#[derive(Debug, Clone)]
pub struct UploadMac(protocol::secoc::MacKey);

impl UploadMac {
    /// The slot tags of the core whose host key is `host_key`.
    pub fn new(host_key: &protocol::secoc::Key) -> Self {
        Self(protocol::secoc::MacKey::new(host_key))
    }

    fn finish(&self, mut state: protocol::secoc::MacState, sequence: u32) -> [u8; 16] {
        self.0.feed(&mut state, b"DMPS");
        self.0.feed(&mut state, &sequence.to_le_bytes());
        self.0.end(state)
    }

    fn encode(mac: &[u8; 16], session: u32, upload: u16) -> [u8; TAG_LEN] {
        let mut tag = [0u8; TAG_LEN];
        let fields = mac
            .iter()
            .take(UPLOAD_MAC_LEN)
            .copied()
            .chain(session.to_le_bytes())
            .chain(upload.to_le_bytes());
        for (dst, b) in tag.iter_mut().zip(fields) {
            *dst = b;
        }
        tag
    }
}

impl SlotAuth for UploadMac {
    /// A slot stored without an upload (a tool writing the store directly):
    /// session 0, upload 0, over the whole image.
    fn tag(&self, sequence: u32, image: &[u8]) -> [u8; TAG_LEN] {
        let mut state = self.0.begin();
        self.0.feed(
            &mut state,
            &protocol::secoc::image_tag_prefix(0, 0, image.len() as u32),
        );
        self.0.feed(&mut state, image);
        Self::encode(&self.finish(state, sequence), 0, 0)
    }

    fn verify(&self, sequence: u32, image: &[u8], tag: &[u8; TAG_LEN]) -> bool {
        let word = |at: usize| tag.get(at..at + 4).and_then(|b| b.try_into().ok());
        let (Some(session), Some(upload)) = (
            word(UPLOAD_MAC_LEN).map(u32::from_le_bytes),
            tag.get(12..14)
                .and_then(|b| b.try_into().ok())
                .map(u16::from_le_bytes),
        ) else {
            return false;
        };
        let mut state = self.0.begin();
        self.0.feed(
            &mut state,
            &protocol::secoc::image_tag_prefix(session, upload, image.len() as u32),
        );
        self.0.feed(&mut state, image);
        let expected = Self::encode(&self.finish(state, sequence), session, upload);
        expected
            .iter()
            .zip(tag)
            .fold(0u8, |acc, (a, b)| acc | (a ^ b))
            == 0
    }

    fn sealed_tag(&self, seal: &SlotSeal, sequence: u32) -> Option<[u8; TAG_LEN]> {
        let mac = self.finish(seal.state.clone(), sequence);
        Some(Self::encode(&mac, seal.session, seal.upload))
    }
}

/// A check chosen when the node starts: `None` is [`Unauthenticated`] (a
/// core without a key), `Some` the check it holds.
impl<A: SlotAuth> SlotAuth for Option<A> {
    fn tag(&self, sequence: u32, image: &[u8]) -> [u8; TAG_LEN] {
        match self {
            Some(a) => a.tag(sequence, image),
            None => Unauthenticated.tag(sequence, image),
        }
    }

    fn verify(&self, sequence: u32, image: &[u8], tag: &[u8; TAG_LEN]) -> bool {
        match self {
            Some(a) => a.verify(sequence, image, tag),
            None => Unauthenticated.verify(sequence, image, tag),
        }
    }

    fn sealed_tag(&self, seal: &SlotSeal, sequence: u32) -> Option<[u8; TAG_LEN]> {
        self.as_ref().and_then(|a| a.sealed_tag(seal, sequence))
    }
}

/// The slot tag of a keyed core: AES-128-CMAC (the protocol's
/// [`protocol::secoc::MacKey`]) over `"DMPS" ‖ sequence (u32 LE) ‖ image`,
/// under a storage key derived from the core's key as the CMAC of
/// `"motor-primitives slot key 1"`, so a slot tag can never pass for a
/// message MAC or the other way round. A slot written by anyone without the
/// core's key, or a slot of another core, does not load.
#[derive(Debug, Clone)]
pub struct SlotMac(protocol::secoc::MacKey);

impl SlotMac {
    /// The slot tags of the core whose key is `core_key`.
    pub fn new(core_key: &protocol::secoc::Key) -> Self {
        let mut derive = protocol::secoc::MacKey::new(core_key).start();
        derive.update(b"motor-primitives slot key 1");
        Self(protocol::secoc::MacKey::new(&derive.finish()))
    }
}

impl SlotAuth for SlotMac {
    fn tag(&self, sequence: u32, image: &[u8]) -> [u8; TAG_LEN] {
        let mut m = self.0.start();
        m.update(b"DMPS");
        m.update(&sequence.to_le_bytes());
        m.update(image);
        m.finish()
    }

    fn verify(&self, sequence: u32, image: &[u8], tag: &[u8; TAG_LEN]) -> bool {
        let mut m = self.0.start();
        m.update(b"DMPS");
        m.update(&sequence.to_le_bytes());
        m.update(image);
        m.verify(tag)
    }
}

/// No authentication: the tag is all zeros, and only the CRC-32 checks a
/// slot. Integrity against power cuts and bit errors, not against a forged
/// slot; for a build without a key (the QEMU firmware, the tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Unauthenticated;

impl SlotAuth for Unauthenticated {
    fn tag(&self, _sequence: u32, _image: &[u8]) -> [u8; TAG_LEN] {
        [0; TAG_LEN]
    }
}

/// Why storage could not be set up, read or written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum StorageError {
    /// The two slots do not fit the flash, are not aligned to its erase
    /// size, or its read or write size does not divide 32 bytes.
    Geometry,
    /// The image is longer than a slot holds.
    TooLong,
    /// The sequence numbers are used up (after 2³² − 1 commits).
    SequenceExhausted,
    /// The slot just written did not read back as the image.
    Verify,
    /// The flash reported an error of this kind.
    Flash(NorFlashErrorKind),
}

impl StorageError {
    /// A number for the detail of a `Fault(StorageFailed)`: 1 geometry, 2 too
    /// long, 3 sequence exhausted, 4 verify, 5–7 flash not aligned, out of
    /// bounds, other.
    pub fn code(&self) -> u32 {
        match self {
            Self::Geometry => 1,
            Self::TooLong => 2,
            Self::SequenceExhausted => 3,
            Self::Verify => 4,
            Self::Flash(NorFlashErrorKind::NotAligned) => 5,
            Self::Flash(NorFlashErrorKind::OutOfBounds) => 6,
            Self::Flash(_) => 7,
        }
    }
}

impl core::fmt::Display for StorageError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Geometry => write!(f, "the policy slots do not fit the flash's geometry"),
            Self::TooLong => write!(f, "the image is longer than a slot"),
            Self::SequenceExhausted => write!(f, "the slots' sequence numbers are used up"),
            Self::Verify => write!(f, "the written slot did not read back as the image"),
            Self::Flash(kind) => write!(f, "flash error: {kind}"),
        }
    }
}

impl core::error::Error for StorageError {}

// By hand: `embedded-storage` 0.3.1 has no defmt support for its error kind.
#[cfg(feature = "defmt")]
impl defmt::Format for StorageError {
    fn format(&self, f: defmt::Formatter<'_>) {
        match self {
            Self::Geometry => defmt::write!(f, "Geometry"),
            Self::TooLong => defmt::write!(f, "TooLong"),
            Self::SequenceExhausted => defmt::write!(f, "SequenceExhausted"),
            Self::Verify => defmt::write!(f, "Verify"),
            Self::Flash(NorFlashErrorKind::NotAligned) => defmt::write!(f, "Flash(NotAligned)"),
            Self::Flash(NorFlashErrorKind::OutOfBounds) => defmt::write!(f, "Flash(OutOfBounds)"),
            Self::Flash(_) => defmt::write!(f, "Flash(Other)"),
        }
    }
}

fn flash_error<E: NorFlashError>(e: E) -> StorageError {
    StorageError::Flash(e.kind())
}

/// Where a node keeps the last committed policy.
pub trait PolicyStore {
    /// The newest stored image, copied into `buf`: what it is and its
    /// length, or `None` when nothing valid is stored.
    fn load(&mut self, buf: &mut [u8]) -> Result<Option<(StoredPolicy, usize)>, StorageError>;

    /// Stores `image` as the newest policy: what was stored, or `None` for a
    /// store that keeps nothing.
    fn store(&mut self, image: &[u8]) -> Result<Option<StoredPolicy>, StorageError> {
        self.store_sealed(image, None)
    }

    /// [`PolicyStore::store`] of an image whose upload `seal` authenticated
    /// (if any), for a slot tag finished from the upload's MAC
    /// ([`SlotAuth::sealed_tag`]).
    fn store_sealed(
        &mut self,
        image: &[u8],
        seal: Option<&SlotSeal>,
    ) -> Result<Option<StoredPolicy>, StorageError>;
}

/// A node without non-volatile storage: nothing is kept across a power
/// cycle (the host tools, the simulation, the Linux runner).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoStorage;

impl PolicyStore for NoStorage {
    fn load(&mut self, _buf: &mut [u8]) -> Result<Option<(StoredPolicy, usize)>, StorageError> {
        Ok(None)
    }

    fn store_sealed(
        &mut self,
        _image: &[u8],
        _seal: Option<&SlotSeal>,
    ) -> Result<Option<StoredPolicy>, StorageError> {
        Ok(None)
    }
}

/// A slot's header, as read.
#[derive(Clone, Copy)]
struct Header {
    sequence: u32,
    len: usize,
    crc: u32,
    tag: [u8; TAG_LEN],
}

impl Header {
    fn encode(&self) -> [u8; HEADER_LEN] {
        let mut out = [0xFF; HEADER_LEN];
        let fields = [MAGIC, self.sequence, self.len as u32, self.crc];
        for (dst, field) in out.chunks_exact_mut(4).zip(fields) {
            dst.copy_from_slice(&field.to_le_bytes());
        }
        if let Some(dst) = out.get_mut(16..HEADER_LEN) {
            dst.copy_from_slice(&self.tag);
        }
        out
    }

    /// The header in `bytes`, if its magic is right.
    fn decode(bytes: &[u8; HEADER_LEN]) -> Option<Self> {
        let word = |at: usize| -> Option<u32> {
            Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
        };
        if word(0)? != MAGIC {
            return None;
        }
        Some(Self {
            sequence: word(4)?,
            len: word(8)? as usize,
            crc: word(12)?,
            tag: bytes.get(16..HEADER_LEN)?.try_into().ok()?,
        })
    }

    /// The CRC the header must carry for `image`.
    fn crc_of(sequence: u32, image: &[u8], tag: &[u8; TAG_LEN]) -> u32 {
        let mut crc = Crc32::new();
        crc.update(&sequence.to_le_bytes());
        crc.update(&(image.len() as u32).to_le_bytes());
        crc.update(tag);
        crc.update(image);
        crc.finish()
    }
}

/// Two slots of `slot_len` bytes from `base` on a NorFlash `F`, checked by
/// `A`. See the [module](self) for the layout and the commit order.
#[derive(Debug)]
pub struct PolicySlots<F, A> {
    flash: F,
    auth: A,
    base: u32,
    slot_len: u32,
    /// The slot holding the newest valid policy, and what it holds.
    newest: Option<(u32, StoredPolicy)>,
}

impl<F: NorFlash, A: SlotAuth> PolicySlots<F, A> {
    /// Slots 0 and 1 at `base` and `base + slot_len` of `flash`. Nothing is
    /// read yet: [`PolicyStore::load`] finds the newest slot.
    pub fn new(flash: F, auth: A, base: u32, slot_len: u32) -> Result<Self, StorageError> {
        let (read, write, erase) = (F::READ_SIZE, F::WRITE_SIZE, F::ERASE_SIZE);
        let fits = u64::from(base) + 2 * u64::from(slot_len) <= flash.capacity() as u64;
        let aligned = read > 0
            && write > 0
            && erase > 0
            && CHUNK % read == 0
            && CHUNK % write == 0
            && base as usize % erase == 0
            && slot_len as usize % erase == 0
            && slot_len as usize > HEADER_LEN;
        if !(fits && aligned) {
            return Err(StorageError::Geometry);
        }
        Ok(Self {
            flash,
            auth,
            base,
            slot_len,
            newest: None,
        })
    }

    /// The longest image a slot holds.
    pub fn capacity(&self) -> usize {
        self.slot_len as usize - HEADER_LEN
    }

    /// The newest stored policy, as found by the last load or store.
    pub fn newest(&self) -> Option<StoredPolicy> {
        self.newest.map(|(_, s)| s)
    }

    /// The flash, given back.
    pub fn into_flash(self) -> F {
        self.flash
    }

    fn slot_start(&self, slot: u32) -> u32 {
        self.base + slot * self.slot_len
    }

    fn read_header(&mut self, start: u32) -> Result<Option<Header>, StorageError> {
        let mut bytes = [0u8; HEADER_LEN];
        self.flash.read(start, &mut bytes).map_err(flash_error)?;
        Ok(Header::decode(&bytes).filter(|h| h.len <= self.capacity()))
    }

    /// Reads the `len` image bytes at `at` into `dst` (`dst.len() == len`):
    /// whole read-size units directly, the rest through a small buffer.
    fn read_into(&mut self, at: u32, dst: &mut [u8]) -> Result<(), StorageError> {
        let whole = dst.len() - dst.len() % F::READ_SIZE;
        let (head, tail) = dst.split_at_mut(whole);
        self.flash.read(at, head).map_err(flash_error)?;
        if !tail.is_empty() {
            let mut unit = [0u8; CHUNK];
            let unit = unit.get_mut(..F::READ_SIZE).ok_or(StorageError::Geometry)?;
            self.flash
                .read(at + whole as u32, unit)
                .map_err(flash_error)?;
            let rest = unit.get(..tail.len()).ok_or(StorageError::Geometry)?;
            tail.copy_from_slice(rest);
        }
        Ok(())
    }

    /// Slot `slot` checked, with its image left in `buf`: what it holds and
    /// its length, or `None` if it is not valid (or longer than `buf`).
    fn check(
        &mut self,
        slot: u32,
        buf: &mut [u8],
    ) -> Result<Option<(StoredPolicy, usize)>, StorageError> {
        let start = self.slot_start(slot);
        let Some(header) = self.read_header(start)? else {
            return Ok(None);
        };
        let Some(image) = buf.get_mut(..header.len) else {
            return Ok(None);
        };
        self.read_into(start + HEADER_LEN as u32, image)?;
        let valid = Header::crc_of(header.sequence, image, &header.tag) == header.crc
            && self.auth.verify(header.sequence, image, &header.tag);
        Ok(valid.then(|| {
            let stored = StoredPolicy {
                sequence: header.sequence,
                image_crc: crc32(image),
            };
            (stored, header.len)
        }))
    }

    /// Programs `bytes` at `at`, padding the last write unit with `0xFF`.
    fn program(&mut self, at: u32, bytes: &[u8]) -> Result<(), StorageError> {
        let whole = bytes.len() - bytes.len() % F::WRITE_SIZE;
        let (head, tail) = bytes.split_at(whole);
        if !head.is_empty() {
            self.flash.write(at, head).map_err(flash_error)?;
        }
        if !tail.is_empty() {
            let mut unit = [0xFFu8; CHUNK];
            let unit = unit
                .get_mut(..F::WRITE_SIZE)
                .ok_or(StorageError::Geometry)?;
            if let Some(dst) = unit.get_mut(..tail.len()) {
                dst.copy_from_slice(tail);
            }
            self.flash
                .write(at + whole as u32, unit)
                .map_err(flash_error)?;
        }
        Ok(())
    }

    /// Whether slot `slot` reads back as `header` and `image`, compared
    /// chunk by chunk (no buffer of the image's size).
    fn reads_back(
        &mut self,
        start: u32,
        header: &[u8; HEADER_LEN],
        image: &[u8],
    ) -> Result<bool, StorageError> {
        let mut chunk = [0u8; CHUNK];
        self.flash.read(start, &mut chunk).map_err(flash_error)?;
        if chunk != *header {
            return Ok(false);
        }
        let mut at = start + HEADER_LEN as u32;
        for part in image.chunks(CHUNK) {
            let got = chunk.get_mut(..part.len()).ok_or(StorageError::Geometry)?;
            self.read_into(at, got)?;
            if got != part {
                return Ok(false);
            }
            at += part.len() as u32;
        }
        Ok(true)
    }
}

impl<F: NorFlash, A: SlotAuth> PolicyStore for PolicySlots<F, A> {
    /// Checks both slots and loads the newest valid one (slot 0 on a tie,
    /// which no store makes).
    fn load(&mut self, buf: &mut [u8]) -> Result<Option<(StoredPolicy, usize)>, StorageError> {
        let first = self.check(0, buf)?;
        let second = self.check(1, buf)?;
        let newest = match (first, second) {
            (Some(a), Some(b)) if b.0.sequence > a.0.sequence => Some((1, b)),
            (Some(a), _) => Some((0, a)),
            (None, Some(b)) => Some((1, b)),
            (None, None) => None,
        };
        self.newest = newest.map(|(slot, (stored, _))| (slot, stored));
        match newest {
            // The second slot's image is in `buf` already.
            Some((1, found)) => Ok(Some(found)),
            // The first's was overwritten by the second's check: read it again.
            Some((slot, _)) => self.check(slot, buf),
            None => Ok(None),
        }
    }

    fn store_sealed(
        &mut self,
        image: &[u8],
        seal: Option<&SlotSeal>,
    ) -> Result<Option<StoredPolicy>, StorageError> {
        if image.len() > self.capacity() {
            return Err(StorageError::TooLong);
        }
        let (slot, sequence) = match self.newest {
            Some((slot, stored)) => (
                1 - slot,
                stored
                    .sequence
                    .checked_add(1)
                    .ok_or(StorageError::SequenceExhausted)?,
            ),
            None => (0, 1),
        };
        let start = self.slot_start(slot);
        let tag = match seal.and_then(|s| self.auth.sealed_tag(s, sequence)) {
            Some(tag) => tag,
            None => self.auth.tag(sequence, image),
        };
        let header = Header {
            sequence,
            len: image.len(),
            crc: Header::crc_of(sequence, image, &tag),
            tag,
        }
        .encode();
        self.flash
            .erase(start, start + self.slot_len)
            .map_err(flash_error)?;
        self.program(start + HEADER_LEN as u32, image)?;
        // The header after the image, its first write unit (the magic) last.
        let (first, rest) = header.split_at(F::WRITE_SIZE.min(HEADER_LEN));
        self.program(start + first.len() as u32, rest)?;
        self.program(start, first)?;
        if !self.reads_back(start, &header, image)? {
            return Err(StorageError::Verify);
        }
        let stored = StoredPolicy {
            sequence,
            image_crc: crc32(image),
        };
        self.newest = Some((slot, stored));
        Ok(Some(stored))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::convert::Infallible;
    use embedded_storage::nor_flash::{ErrorType, ReadNorFlash};

    /// A plain, fault-free NorFlash in memory (the power-cut simulator is in
    /// the fixtures): erase to `0xFF`, program clears bits.
    struct Mem<const W: usize>([u8; 1024]);

    impl<const W: usize> ErrorType for Mem<W> {
        type Error = Infallible;
    }

    impl<const W: usize> ReadNorFlash for Mem<W> {
        const READ_SIZE: usize = W;
        fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Infallible> {
            assert!(offset as usize % W == 0 && bytes.len() % W == 0);
            let o = offset as usize;
            bytes.copy_from_slice(&self.0[o..o + bytes.len()]);
            Ok(())
        }
        fn capacity(&self) -> usize {
            self.0.len()
        }
    }

    impl<const W: usize> NorFlash for Mem<W> {
        const WRITE_SIZE: usize = W;
        const ERASE_SIZE: usize = 256;
        fn erase(&mut self, from: u32, to: u32) -> Result<(), Infallible> {
            self.0[from as usize..to as usize].fill(0xFF);
            Ok(())
        }
        fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Infallible> {
            assert!(offset as usize % W == 0 && bytes.len() % W == 0);
            for (d, s) in self.0[offset as usize..].iter_mut().zip(bytes) {
                *d &= *s;
            }
            Ok(())
        }
    }

    /// A keyed tag for the tests: the slot check is pluggable, and a slot
    /// written under another key must not load.
    struct Keyed(u8);

    impl SlotAuth for Keyed {
        fn tag(&self, sequence: u32, image: &[u8]) -> [u8; TAG_LEN] {
            let mut tag = [self.0; TAG_LEN];
            let crc = crc32(image) ^ sequence;
            tag[..4].copy_from_slice(&crc.to_le_bytes());
            tag
        }
    }

    fn round_trip<const W: usize>() {
        let mut slots =
            PolicySlots::new(Mem::<W>([0xFF; 1024]), Unauthenticated, 256, 256).unwrap();
        let mut buf = [0u8; 300];
        assert_eq!(slots.load(&mut buf), Ok(None));
        for (n, len) in [5usize, 224, 1, 77, 0, 3].into_iter().enumerate() {
            let image: [u8; 224] = core::array::from_fn(|i| (i * 7 + n) as u8);
            let stored = slots.store(&image[..len]).unwrap().unwrap();
            assert_eq!(stored.sequence, n as u32 + 1);
            assert_eq!(stored.image_crc, crc32(&image[..len]));
            slots = PolicySlots::new(slots.into_flash(), Unauthenticated, 256, 256).unwrap();
            let (found, got) = slots.load(&mut buf).unwrap().unwrap();
            assert_eq!(
                (found, &buf[..got]),
                (stored, &image[..len]),
                "W={W} len {len}"
            );
        }
        assert_eq!(slots.store(&[0; 225]), Err(StorageError::TooLong));
    }

    #[test]
    fn stores_and_loads_the_newest_at_every_write_size() {
        round_trip::<1>();
        round_trip::<4>();
        round_trip::<8>();
        round_trip::<32>();
    }

    #[test]
    fn the_geometry_is_checked() {
        let bad = [(0, 100), (100, 256), (0, 768), (512, 512)];
        for (base, len) in bad {
            assert_eq!(
                PolicySlots::new(Mem::<4>([0xFF; 1024]), Unauthenticated, base, len).err(),
                Some(StorageError::Geometry),
                "{base} {len}"
            );
        }
    }

    #[test]
    fn a_slot_under_another_key_or_with_a_flipped_bit_does_not_load() {
        let mut slots = PolicySlots::new(Mem::<4>([0xFF; 1024]), Keyed(1), 0, 512).unwrap();
        slots.store(b"first policy").unwrap();
        slots.store(b"second policy").unwrap();
        let flash = slots.into_flash();
        let mut buf = [0u8; 64];
        let mut other = PolicySlots::new(flash, Keyed(2), 0, 512).unwrap();
        assert_eq!(other.load(&mut buf), Ok(None));
        let mut flash = other.into_flash();
        // The newest (second) slot corrupted: the first one loads.
        flash.0[512 + HEADER_LEN + 3] ^= 0x10;
        let mut slots = PolicySlots::new(flash, Keyed(1), 0, 512).unwrap();
        let (found, len) = slots.load(&mut buf).unwrap().unwrap();
        assert_eq!((found.sequence, &buf[..len]), (1, &b"first policy"[..]));
        // The next store goes over the corrupt slot, not the good one, and
        // counts on from the newest valid commit.
        slots.store(b"third").unwrap();
        let mut slots = PolicySlots::new(slots.into_flash(), Keyed(1), 0, 512).unwrap();
        let (found, len) = slots.load(&mut buf).unwrap().unwrap();
        assert_eq!((found.sequence, &buf[..len]), (2, &b"third"[..]));
        assert_eq!(slots.check(0, &mut buf).unwrap().unwrap().0.sequence, 1);
    }

    #[test]
    fn cmac_tagged_slots_load_only_under_the_core_key_that_wrote_them() {
        let key = [7u8; 16];
        let mut slots =
            PolicySlots::new(Mem::<4>([0xFF; 1024]), SlotMac::new(&key), 0, 512).unwrap();
        slots.store(b"a policy image").unwrap();
        let mut buf = [0u8; 64];
        let flash = slots.into_flash();
        let mut same = PolicySlots::new(flash, SlotMac::new(&key), 0, 512).unwrap();
        let (_, n) = same.load(&mut buf).unwrap().unwrap();
        assert_eq!(&buf[..n], b"a policy image");
        let mut other =
            PolicySlots::new(same.into_flash(), SlotMac::new(&[8u8; 16]), 0, 512).unwrap();
        assert_eq!(
            other.load(&mut buf),
            Ok(None),
            "another core's key finds nothing valid"
        );
        let mut plain = PolicySlots::new(other.into_flash(), Unauthenticated, 0, 512).unwrap();
        assert_eq!(
            plain.load(&mut buf),
            Ok(None),
            "an all-zero tag is not the CMAC"
        );
    }
}
