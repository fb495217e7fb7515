//! The node's end of authenticated control ([`protocol::secoc`]).
//!
//! A node runs in one of three modes ([`Security`]): *insecure*, the
//! unauthenticated protocol (version 1) for benches and the existing tests;
//! *secured* with the node's keys, where every host command, every sensor
//! message it acts on and every verdict it sends carries a truncated
//! AES-128-CMAC and a freshness value; and *secured without a key*, where it
//! refuses every secured message and says so with a fault. `Stop` is the one
//! exception: it is obeyed with or without a valid MAC, because stopping
//! the arm must never depend on the key, and counted either way.
//!
//! The node keeps one [`RxStreams`] per sender (host, camera, robot) and one
//! [`TxStreams`] for its own verdicts. An accepted `Hello` (a valid MAC and a
//! hello freshness above every one accepted since start) opens a new session:
//! a session number drawn from the node's entropy, every counter back to 0.
//! So a recorded session replayed later fails every MAC, and a replayed
//! `Hello` is stale. The policy image's tag is computed chunk by chunk as
//! the upload arrives, so the commit only finishes it.

use protocol::id::Kind;
use protocol::secoc::{
    self, AuthError, Key, MacKey, Parts, Profile, Role, RxStreams, TxStreams, IMAGE_TAG_LEN,
    SECURED_PROTOCOL_VERSION,
};
use protocol::PROTOCOL_VERSION;
use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg32;

use crate::storage::SlotSeal;

/// `detail` of the `Fault(UnexpectedMessage)` a node without a key answers
/// a secured command with: ASCII `NOKY`.
pub const FAULT_DETAIL_NO_KEY: u32 = 0x4E4F_4B59;

/// The node's keys, one per sender, in [`Role::ALL`] order.
#[derive(Clone, PartialEq, Eq)]
pub struct KeySet(pub [Key; 4]);

impl core::fmt::Debug for KeySet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("KeySet(..)")
    }
}

impl KeySet {
    /// The key of `role`.
    pub fn of(&self, role: Role) -> &Key {
        // `Role::index` is below 4 by construction.
        self.0.get(role.index()).unwrap_or(&[0; 16])
    }
}

/// How a node authenticates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// The unauthenticated protocol, version 1.
    Insecure,
    /// Authenticated control, version 2, with these keys (`None`: no key was
    /// provisioned; secured messages are refused). `entropy` seeds the
    /// session numbers: from a hardware RNG or the OS on a real core, a
    /// fixed seed in tests.
    Secured {
        /// The keys, if provisioned.
        keys: Option<KeySet>,
        /// Seed of the session numbers.
        entropy: u64,
    },
}

/// What the node's authentication did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AuthStats {
    /// Secured messages accepted.
    pub accepted: u32,
    /// Refused: the MAC did not match (forged, or another key).
    pub bad_mac: u32,
    /// Refused: freshness not ahead of the last accepted, or out of the window (replay).
    pub stale: u32,
    /// Refused: no session yet.
    pub no_session: u32,
    /// Refused: shorter than the trailer.
    pub truncated: u32,
    /// Refused because the node has no key.
    pub no_key: u32,
    /// `Stop`s obeyed without a valid MAC.
    pub unauthenticated_stops: u32,
    /// Uploads refused because the image tag did not match.
    pub bad_images: u32,
    /// Sessions opened by an accepted `Hello`.
    pub sessions: u32,
}

// No allocator to box the keys into: the key schedules live in the node,
// as its other fixed-size state does (on the M4F about 1.7 KiB).
#[allow(clippy::large_enum_variant)]
enum Mode {
    Insecure,
    NoKey,
    Keyed([MacKey; 4]),
}

/// The node's authentication state.
pub(crate) struct NodeAuth {
    mode: Mode,
    profile: Profile,
    /// Last accepted counters of the host, the camera and the robot, by [`Role::index`].
    rx: [RxStreams; 4],
    tx: TxStreams,
    last_hello: Option<u64>,
    hello: u64,
    rng: Pcg32,
    /// The image tag's CMAC over the upload so far, with its session and upload.
    image: Option<SlotSeal>,
    /// The last verified upload's, not finished: the slot tag is finished from it.
    sealed: Option<SlotSeal>,
    tag: [u8; IMAGE_TAG_LEN],
    pub(crate) stats: AuthStats,
}

impl NodeAuth {
    pub(crate) fn new(security: Security, mtu: usize) -> Self {
        let (mode, entropy) = match security {
            Security::Insecure => (Mode::Insecure, 0),
            Security::Secured {
                keys: None,
                entropy,
            } => (Mode::NoKey, entropy),
            Security::Secured {
                keys: Some(keys),
                entropy,
            } => (
                Mode::Keyed(Role::ALL.map(|r| MacKey::new(keys.of(r)))),
                entropy,
            ),
        };
        Self {
            mode,
            profile: Profile::for_mtu(mtu),
            rx: [RxStreams::new(); 4],
            tx: TxStreams::new(),
            last_hello: None,
            hello: 0,
            rng: Pcg32::seed_from_u64(entropy),
            image: None,
            sealed: None,
            tag: [0; IMAGE_TAG_LEN],
            stats: AuthStats::default(),
        }
    }

    /// The protocol version this node speaks and expects in `Hello`.
    pub(crate) fn version(&self) -> u16 {
        match self.mode {
            Mode::Insecure => PROTOCOL_VERSION,
            _ => SECURED_PROTOCOL_VERSION,
        }
    }

    /// The session number, once a `Hello` was accepted.
    pub(crate) fn session(&self) -> Option<u32> {
        self.tx.session()
    }

    fn count(&mut self, e: AuthError) -> AuthError {
        let s = &mut self.stats;
        let c = match e {
            AuthError::BadMac => &mut s.bad_mac,
            AuthError::Stale => &mut s.stale,
            AuthError::NoSession => &mut s.no_session,
            AuthError::NoKey => &mut s.no_key,
            _ => &mut s.truncated,
        };
        *c = c.saturating_add(1);
        e
    }

    /// Checks the received message `bytes` of `kind` on `id`; returns how
    /// many of its bytes are the postcard payload. Refusals are counted.
    pub(crate) fn open(&mut self, kind: Kind, id: u16, bytes: &[u8]) -> Result<usize, AuthError> {
        let Some(role) = secoc::sender(kind).filter(|r| *r != Role::Core) else {
            return Ok(bytes.len());
        };
        let keys = match &self.mode {
            Mode::Insecure => return Ok(bytes.len()),
            Mode::NoKey if kind == Kind::Stop => None,
            Mode::NoKey => return Err(self.count(AuthError::NoKey)),
            Mode::Keyed(keys) => Some(keys),
        };
        if kind == Kind::Stop {
            // Safety first: the payload `Stop` is one byte, obeyed whatever
            // follows it; only the count tells a MAC'd one from a bare one.
            let profile = self.profile;
            let authentic = match (
                keys.and_then(|k| k.get(role.index())),
                self.rx.get_mut(role.index()),
            ) {
                (Some(key), Some(rx)) => rx.open(key, &profile, kind, id, bytes).is_ok(),
                _ => false,
            };
            if authentic {
                self.stats.accepted = self.stats.accepted.saturating_add(1);
            } else {
                self.stats.unauthenticated_stops =
                    self.stats.unauthenticated_stops.saturating_add(1);
            }
            return Ok(bytes.len().min(1));
        }
        let Some(key) = keys.and_then(|k| k.get(role.index())) else {
            return Err(self.count(AuthError::NoKey));
        };
        let opened = if kind == Kind::Hello {
            Self::open_hello(key, &self.profile, id, bytes, self.last_hello)
        } else {
            match self.rx.get_mut(role.index()) {
                Some(rx) => rx.open(key, &self.profile, kind, id, bytes).map(|p| (p, 0)),
                None => Err(AuthError::NoSession),
            }
        };
        let (parts, hello) = opened.map_err(|e| self.count(e))?;
        if kind == Kind::Hello {
            self.start_session(hello);
        }
        if let Ok(tag) = <[u8; IMAGE_TAG_LEN]>::try_from(parts.extra) {
            self.tag = tag;
        }
        self.stats.accepted = self.stats.accepted.saturating_add(1);
        Ok(parts.payload.len())
    }

    fn open_hello<'a>(
        key: &MacKey,
        profile: &Profile,
        id: u16,
        bytes: &'a [u8],
        last: Option<u64>,
    ) -> Result<(Parts<'a>, u64), AuthError> {
        let parts = Parts::split(bytes, Kind::Hello, profile)?;
        let hello = parts.freshness_value();
        if last.is_some_and(|l| hello <= l) {
            return Err(AuthError::Stale);
        }
        if !key.verify(id, &parts, hello) {
            return Err(AuthError::BadMac);
        }
        Ok((parts, hello))
    }

    fn start_session(&mut self, hello: u64) {
        let session = self.rng.next_u32();
        self.last_hello = Some(hello);
        self.hello = hello;
        for rx in self.rx.iter_mut() {
            rx.start(session);
        }
        self.tx.start(session);
        self.image = None;
        self.sealed = None;
        self.stats.sessions = self.stats.sessions.saturating_add(1);
    }

    /// The message of `kind` on `id` whose payload is the first `len` bytes
    /// of `buf`, as it goes on the bus: secured in place if the kind is the
    /// core's and the node has keys. Returns its length.
    pub(crate) fn seal(
        &mut self,
        kind: Kind,
        id: u16,
        buf: &mut [u8],
        len: usize,
    ) -> Result<usize, AuthError> {
        let Mode::Keyed(keys) = &self.mode else {
            return Ok(len);
        };
        if secoc::sender(kind) != Some(Role::Core) {
            return Ok(len);
        }
        let key = keys.get(Role::Core.index()).ok_or(AuthError::NoKey)?;
        let session = self.tx.session().ok_or(AuthError::NoSession)?;
        let p = &self.profile;
        if kind == Kind::HelloAck {
            let (Some(camera), Some(robot)) = (
                keys.get(Role::Camera.index()),
                keys.get(Role::Robot.index()),
            ) else {
                return Err(AuthError::NoKey);
            };
            let extra = secoc::hello_ack_extra(camera, robot, id, session, self.hello);
            return secoc::seal_in_place(key, p, kind, id, buf, len, &extra, self.hello);
        }
        let freshness = self.tx.next(kind)?;
        secoc::seal_in_place(key, p, kind, id, buf, len, &[], freshness)
    }

    fn host_key(&self) -> Option<&MacKey> {
        match &self.mode {
            Mode::Keyed(keys) => keys.get(Role::Host.index()),
            _ => None,
        }
    }

    /// An upload of `length` bytes numbered `upload` begins: its image tag
    /// starts.
    pub(crate) fn image_begin(&mut self, upload: u16, length: u32) {
        self.sealed = None;
        self.image = match (self.host_key(), self.tx.session()) {
            (Some(k), Some(session)) => {
                let mut state = k.begin();
                k.feed(
                    &mut state,
                    &secoc::image_tag_prefix(session, upload, length),
                );
                Some(SlotSeal {
                    state,
                    session,
                    upload,
                })
            }
            _ => None,
        };
    }

    /// The next in-order chunk of the image.
    pub(crate) fn image_data(&mut self, bytes: &[u8]) {
        if let (Mode::Keyed(keys), Some(m)) = (&self.mode, self.image.as_mut()) {
            if let Some(k) = keys.get(Role::Host.index()) {
                k.feed(&mut m.state, bytes);
            }
        }
    }

    /// Whether the whole image matches the tag the commit carried (always
    /// in insecure mode). Counted when it does not. A verified image's
    /// running CMAC is kept for its slot tag ([`NodeAuth::take_seal`]).
    pub(crate) fn image_verified(&mut self) -> bool {
        let image = self.image.take();
        let ok = match (&self.mode, image) {
            (Mode::Keyed(keys), Some(seal)) => {
                let ok = keys
                    .get(Role::Host.index())
                    .is_some_and(|k| k.end_verify(seal.state.clone(), &self.tag));
                self.sealed = ok.then_some(seal);
                ok
            }
            (Mode::Keyed(_), None) => false,
            _ => true,
        };
        if !ok {
            self.stats.bad_images = self.stats.bad_images.saturating_add(1);
        }
        ok
    }

    /// The running CMAC of the upload just verified, once.
    pub(crate) fn take_seal(&mut self) -> Option<SlotSeal> {
        self.sealed.take()
    }

    /// Whether secured commands are refused for want of a key.
    pub(crate) fn lacks_key(&self) -> bool {
        matches!(self.mode, Mode::NoKey)
    }
}

/// The session numbers a node with `entropy` draws, in order, one per
/// accepted `Hello`: what a peer that scripts a whole session ahead (the
/// firmware's frame script) needs to know.
pub fn session_numbers(entropy: u64) -> impl Iterator<Item = u32> {
    let mut rng = Pcg32::seed_from_u64(entropy);
    core::iter::repeat_with(move || rng.next_u32())
}

/// The session entropy of boot number `boot` of a core provisioned with
/// `keys` and the key block's `seed`: the first 8 bytes (LE) of
/// `AES-128-CMAC(K_core, "DMPE" ‖ seed (u64 LE) ‖ boot (u32 LE))`. A core
/// without a random source counts its boots in flash
/// ([`crate::boot_count::BootCounter`]), so each boot draws other session
/// numbers, which nobody without the core key can predict.
pub fn boot_entropy(keys: &KeySet, seed: u64, boot: u32) -> u64 {
    let key = MacKey::new(keys.of(Role::Core));
    let mut m = key.begin();
    key.feed(&mut m, b"DMPE");
    key.feed(&mut m, &seed.to_le_bytes());
    key.feed(&mut m, &boot.to_le_bytes());
    let tag = key.end(m);
    let mut e = [0u8; 8];
    if let Some(src) = tag.get(..8) {
        e.copy_from_slice(src);
    }
    u64::from_le_bytes(e)
}

/// Bytes of the key block a Cortex-M4F core reads from its key flash area.
pub const KEY_BLOCK_LEN: usize = 96;
/// The key block's first four bytes.
pub const KEY_BLOCK_MAGIC: [u8; 4] = *b"DMPK";
/// The key block's format.
pub const KEY_BLOCK_FORMAT: u32 = 1;

/// Why a key flash area holds no usable keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum KeyBlockError {
    /// No magic: the area was never provisioned (erased or zero).
    Unprovisioned,
    /// Another format than [`KEY_BLOCK_FORMAT`], or too short.
    BadFormat,
    /// The CRC does not match: a damaged or partly written block.
    BadCrc,
}

impl core::fmt::Display for KeyBlockError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Unprovisioned => "the key flash area was never provisioned",
            Self::BadFormat => "the key block has an unknown format",
            Self::BadCrc => "the key block is damaged (CRC mismatch)",
        })
    }
}

impl core::error::Error for KeyBlockError {}

/// The key block of `keys` and `entropy`: magic, format (`u32` LE), the four
/// keys in [`Role::ALL`] order, the entropy seed (`u64` LE), 12 zero bytes,
/// and the CRC-32 of the 92 bytes before it (LE). What the provisioning
/// step writes to the key flash area.
pub fn key_block(keys: &KeySet, entropy: u64) -> [u8; KEY_BLOCK_LEN] {
    let mut b = [0u8; KEY_BLOCK_LEN];
    let mut parts = b.chunks_exact_mut(4);
    for (dst, src) in parts.by_ref().zip(
        KEY_BLOCK_MAGIC
            .chunks(4)
            .chain(KEY_BLOCK_FORMAT.to_le_bytes().chunks(4))
            .chain(keys.0.iter().flat_map(|k| k.chunks(4)))
            .chain(entropy.to_le_bytes().chunks(4)),
    ) {
        dst.copy_from_slice(src);
    }
    let crc = protocol::crc::crc32(b.get(..KEY_BLOCK_LEN - 4).unwrap_or(&[]));
    if let Some(dst) = b.get_mut(KEY_BLOCK_LEN - 4..) {
        dst.copy_from_slice(&crc.to_le_bytes());
    }
    b
}

/// The keys and entropy seed of a key block.
pub fn read_key_block(b: &[u8]) -> Result<(KeySet, u64), KeyBlockError> {
    let block: &[u8; KEY_BLOCK_LEN] = b
        .get(..KEY_BLOCK_LEN)
        .and_then(|b| b.try_into().ok())
        .ok_or(KeyBlockError::BadFormat)?;
    let (head, crc) = block.split_at(KEY_BLOCK_LEN - 4);
    if head.get(..4) != Some(&KEY_BLOCK_MAGIC[..]) {
        return Err(KeyBlockError::Unprovisioned);
    }
    let word = |at: usize| -> Option<[u8; 4]> { head.get(at..at + 4)?.try_into().ok() };
    if word(4).map(u32::from_le_bytes) != Some(KEY_BLOCK_FORMAT) {
        return Err(KeyBlockError::BadFormat);
    }
    if crc != protocol::crc::crc32(head).to_le_bytes() {
        return Err(KeyBlockError::BadCrc);
    }
    let mut keys = [[0u8; 16]; 4];
    for (i, k) in keys.iter_mut().enumerate() {
        let src = head
            .get(8 + 16 * i..24 + 16 * i)
            .ok_or(KeyBlockError::BadFormat)?;
        k.copy_from_slice(src);
    }
    let entropy = head
        .get(72..80)
        .and_then(|b| b.try_into().ok())
        .map(u64::from_le_bytes)
        .ok_or(KeyBlockError::BadFormat)?;
    Ok((KeySet(keys), entropy))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_block_round_trips_and_damage_is_caught() {
        let keys = KeySet([[1; 16], [2; 16], [3; 16], [4; 16]]);
        let block = key_block(&keys, 0x1234_5678_9ABC_DEF0);
        assert_eq!(&block[..8], b"DMPK\x01\x00\x00\x00");
        let (read, entropy) = read_key_block(&block).unwrap();
        assert_eq!((read, entropy), (keys, 0x1234_5678_9ABC_DEF0));
        let mut damaged = block;
        damaged[40] ^= 1;
        assert_eq!(read_key_block(&damaged), Err(KeyBlockError::BadCrc));
        assert_eq!(
            read_key_block(&[0xFF; 96]),
            Err(KeyBlockError::Unprovisioned)
        );
        assert_eq!(read_key_block(&block[..50]), Err(KeyBlockError::BadFormat));
    }

    #[test]
    fn sessions_are_drawn_in_order_from_the_entropy() {
        let mut a = NodeAuth::new(
            Security::Secured {
                keys: Some(KeySet([[0; 16]; 4])),
                entropy: 9,
            },
            8,
        );
        let expected: std::vec::Vec<u32> = session_numbers(9).take(2).collect();
        a.start_session(1);
        assert_eq!(a.session(), Some(expected[0]));
        a.start_session(2);
        assert_eq!(a.session(), Some(expected[1]));
        assert_ne!(expected[0], expected[1]);
    }
}
