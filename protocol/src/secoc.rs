//! Authenticated messages after AUTOSAR SecOC: a truncated AES-128-CMAC over
//! the identifier, the message and a freshness value, per sender and key.
//!
//! The CRC, the alive counters and the kind check guard against accidents;
//! this module guards against a node that should not be on the bus. A
//! *secured* message is its postcard bytes followed by a trailer, and the
//! whole is then framed and CRC'd as before ([`crate::framing`]):
//!
//! ```text
//! payload ‖ extra ‖ freshness (truncated) ‖ MAC (truncated)
//! ```
//!
//! - The MAC is AES-128-CMAC ([RFC 4493]) under the *sender's* key over
//!   `identifier (u16 LE) ‖ payload ‖ extra ‖ freshness value (u64 LE)`,
//!   its leftmost [`Profile::mac_len`] bytes sent.
//! - The freshness value of an ordinary message is `session << 32 | counter`:
//!   the core's session number, drawn at each accepted `Hello`, and the
//!   sender's counter of that identifier, 1 for its first message of the
//!   session. Only the counter's low [`Profile::freshness_len`] bytes travel;
//!   the receiver rebuilds the rest from the last counter it accepted on that
//!   identifier ([`RxStreams::check`]) within [`Profile::window`].
//! - `Hello` is the resynchronisation point: it carries the host's full
//!   64-bit *hello freshness* ([`HELLO_FRESHNESS_LEN`] bytes), which must
//!   exceed every one the core accepted since it started. `HelloAck`
//!   carries the new session number, the hello freshness it answers and a
//!   session tag for each sensor ([`sensor_tag`]) as `extra`, and no
//!   freshness of its own: its MAC is over the hello freshness.
//! - `PolicyCommit` carries the image tag as `extra`: the CMAC of the whole
//!   policy image ([`image_tag_prefix`]), so the image is authenticated as
//!   a whole before it is accepted.
//!
//! Which kinds are secured and whose key signs them is [`sender`]. `protocol/SPEC.md`
//! section 9 is the same, for a peer; the test vectors below are its examples.
//!
//! [RFC 4493]: https://www.rfc-editor.org/rfc/rfc4493

use crate::id::Kind;
use secoc_cmac::cmac128::{self, CmacKey, CmacState};

/// Bytes of a key: AES-128.
pub const KEY_LEN: usize = 16;
/// A 128-bit key.
pub type Key = [u8; KEY_LEN];
/// Bytes of the hello freshness `Hello` carries in full.
pub const HELLO_FRESHNESS_LEN: usize = 8;
/// Bytes of the session number `HelloAck` carries.
pub const SESSION_LEN: usize = 4;
/// Bytes of a sensor's session tag in `HelloAck` ([`sensor_tag`]).
pub const SENSOR_TAG_LEN: usize = 4;
/// Bytes of `HelloAck`'s extra: session, hello freshness, the camera's and
/// the robot's session tags.
pub const HELLO_ACK_EXTRA: usize = SESSION_LEN + HELLO_FRESHNESS_LEN + 2 * SENSOR_TAG_LEN;
/// Bytes of the image tag `PolicyCommit` carries.
pub const IMAGE_TAG_LEN: usize = 8;
/// The largest trailer of any profile: FD's `HelloAck` (20 + 8).
pub const MAX_TRAILER: usize = HELLO_ACK_EXTRA + 8;
/// The `protocol` field a secured peer puts in `Hello` and `HelloAck`: a
/// core in one mode refuses a host in the other with `VersionMismatch`.
pub const SECURED_PROTOCOL_VERSION: u16 = 2;
/// Variant index of `PolicyCommit`, the first byte of its payload.
const POLICY_COMMIT_INDEX: u8 = 4;

/// Who signs a message: each has its own key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Role {
    /// The host trainer: its commands to the core.
    Host,
    /// The core: its verdicts to the host.
    Core,
    /// The camera: observations.
    Camera,
    /// The robot's joint sensors: joint states.
    Robot,
}

impl Role {
    /// Every role, in the order of a key file and of the flash key block.
    pub const ALL: [Role; 4] = [Role::Host, Role::Core, Role::Camera, Role::Robot];

    /// Its position in [`Role::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Its name in a key file.
    pub const fn name(self) -> &'static str {
        match self {
            Role::Host => "host",
            Role::Core => "core",
            Role::Camera => "camera",
            Role::Robot => "robot",
        }
    }
}

/// Whose key signs messages of `kind`, or `None` if the kind is not secured
/// (cyclic telemetry the trainer only displays, and the core's commands to
/// the robot, which the robot bounds by its own limits).
pub const fn sender(kind: Kind) -> Option<Role> {
    match kind {
        Kind::Hello
        | Kind::PolicyUpload
        | Kind::Arm
        | Kind::StartRollout
        | Kind::HostHeartbeat
        | Kind::Stop => Some(Role::Host),
        Kind::HelloAck | Kind::PolicyResult | Kind::RolloutReport => Some(Role::Core),
        Kind::Observation => Some(Role::Camera),
        Kind::JointState => Some(Role::Robot),
        _ => None,
    }
}

/// Truncation lengths and acceptance window, by frame size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Profile {
    /// Bytes of the counter sent (its low bytes, little endian).
    pub freshness_len: usize,
    /// Bytes of the MAC sent (its leftmost).
    pub mac_len: usize,
    /// The largest counter step a receiver accepts: how many messages of one
    /// identifier may be lost in a row before a new `Hello` is needed.
    pub window: u32,
}

impl Profile {
    /// Classic CAN: 1 byte of counter and a 32-bit MAC (SPEC.md 9.4 says why).
    pub const CLASSIC: Self = Self {
        freshness_len: 1,
        mac_len: 4,
        window: 128,
    };
    /// CAN FD: 2 bytes of counter and a 64-bit MAC.
    pub const FD: Self = Self {
        freshness_len: 2,
        mac_len: 8,
        window: 4096,
    };

    /// The profile of frames of `mtu` bytes: classic at 8, FD above.
    pub const fn for_mtu(mtu: usize) -> Self {
        if mtu <= crate::framing::CLASSIC_MTU {
            Self::CLASSIC
        } else {
            Self::FD
        }
    }

    /// Bytes of freshness a message of `kind` carries.
    pub const fn freshness_of(&self, kind: Kind) -> usize {
        match kind {
            Kind::Hello => HELLO_FRESHNESS_LEN,
            Kind::HelloAck => 0,
            _ => self.freshness_len,
        }
    }

    /// Bytes of `extra` a message of `kind` whose payload starts with
    /// `first` carries.
    pub const fn extra_of(kind: Kind, first: u8) -> usize {
        match kind {
            Kind::HelloAck => HELLO_ACK_EXTRA,
            Kind::PolicyUpload if first == POLICY_COMMIT_INDEX => IMAGE_TAG_LEN,
            _ => 0,
        }
    }

    /// Trailer bytes of a secured message of `kind` starting with `first`.
    pub const fn trailer_of(&self, kind: Kind, first: u8) -> usize {
        Self::extra_of(kind, first) + self.freshness_of(kind) + self.mac_len
    }
}

/// Why a secured message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum AuthError {
    /// The receiver has no key: it refuses every secured message.
    NoKey,
    /// Shorter than its trailer.
    Truncated,
    /// No session yet (no `Hello` accepted, or no `HelloAck` seen).
    NoSession,
    /// The freshness value is not ahead of the last accepted one, or too far.
    Stale,
    /// The MAC does not match.
    BadMac,
    /// The sender's counter of this identifier ran out; a new `Hello` is needed.
    Exhausted,
    /// The output buffer is too small for the secured message.
    Overflow,
}

impl core::fmt::Display for AuthError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NoKey => "no key: secured messages are refused",
            Self::Truncated => "message shorter than its security trailer",
            Self::NoSession => "no session: a Hello must be accepted first",
            Self::Stale => "stale or out-of-window freshness value",
            Self::BadMac => "MAC mismatch",
            Self::Exhausted => "freshness counter exhausted",
            Self::Overflow => "secured message does not fit the buffer",
        })
    }
}

impl core::error::Error for AuthError {}

/// The block cipher under the MACs: the table AES on a Cortex-M4F build
/// (feature `aes-table`, see [`crate::aes_table`] for why it is
/// constant-time there and nowhere with a data cache), the `aes` crate
/// everywhere else. Both give the same bits (tested).
#[cfg(feature = "aes-table")]
type Cipher = secoc_cmac::aes_table::Aes128Table;
#[cfg(not(feature = "aes-table"))]
type Cipher = aes::Aes128;

/// A keyed AES-128-CMAC, its key schedule and subkeys computed once
/// ([`crate::cmac128`]): a message costs its blocks and nothing more.
#[derive(Clone)]
pub struct MacKey(CmacKey<Cipher>);

impl core::fmt::Debug for MacKey {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        // Never print key material.
        f.write_str("MacKey(..)")
    }
}

impl MacKey {
    /// The CMAC under `key`.
    pub fn new(key: &Key) -> Self {
        Self(CmacKey::new(key))
    }

    /// A running CMAC, to feed bytes to.
    pub fn start(&self) -> Running {
        Running {
            key: self.clone(),
            state: CmacState::new(),
        }
    }

    /// The full 16-byte CMAC of the secured message's MAC input
    /// `id ‖ payload ‖ extra ‖ freshness`.
    pub fn tag(&self, id: u16, payload: &[u8], extra: &[u8], freshness: u64) -> [u8; 16] {
        let mut m = CmacState::new();
        m.update(&self.0, &id.to_le_bytes());
        m.update(&self.0, payload);
        m.update(&self.0, extra);
        m.update(&self.0, &freshness.to_le_bytes());
        m.finish(&self.0)
    }

    /// Whether `mac` (truncated) is the leftmost bytes of the message's MAC,
    /// compared in constant time.
    pub fn verify(&self, id: u16, parts: &Parts<'_>, freshness: u64) -> bool {
        let full = self.tag(id, parts.payload, parts.extra, freshness);
        cmac128::verify_truncated(&full, parts.mac)
    }
}

/// A CMAC being computed under a [`MacKey`] held elsewhere: its chaining
/// value and one buffered block (36 bytes), no copy of the key. What a
/// node keeps of an image tag while the upload arrives ([`MacKey::feed`]).
#[derive(Clone, Default)]
pub struct MacState(CmacState);

impl core::fmt::Debug for MacState {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("MacState(..)")
    }
}

impl MacKey {
    /// A CMAC of nothing yet, to feed under this key.
    pub fn begin(&self) -> MacState {
        MacState(CmacState::new())
    }

    /// Feeds `bytes` to `state`, a CMAC under this key.
    pub fn feed(&self, state: &mut MacState, bytes: &[u8]) {
        state.0.update(&self.0, bytes);
    }

    /// The 16-byte CMAC of `state`, a CMAC under this key.
    pub fn end(&self, state: MacState) -> [u8; 16] {
        state.0.finish(&self.0)
    }

    /// Whether `tag` is the leftmost bytes of `state`'s CMAC under this
    /// key, in constant time.
    pub fn end_verify(&self, state: MacState, tag: &[u8]) -> bool {
        cmac128::verify_truncated(&self.end(state), tag)
    }
}

/// A CMAC being computed, e.g. over a policy image chunk by chunk, with its
/// own copy of the key.
#[derive(Clone)]
pub struct Running {
    key: MacKey,
    state: CmacState,
}

impl core::fmt::Debug for Running {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Running(..)")
    }
}

impl Running {
    /// Feeds `bytes`.
    pub fn update(&mut self, bytes: &[u8]) {
        self.state.update(&self.key.0, bytes);
    }

    /// The 16-byte CMAC.
    pub fn finish(self) -> [u8; 16] {
        self.state.finish(&self.key.0)
    }

    /// Whether `tag` is the leftmost bytes of the CMAC, in constant time.
    pub fn verify(self, tag: &[u8]) -> bool {
        let full = self.finish();
        cmac128::verify_truncated(&full, tag)
    }
}

/// The bytes the image tag starts with, before the image itself:
/// `session (u32 LE) ‖ upload (u16 LE) ‖ length (u32 LE)`.
pub fn image_tag_prefix(session: u32, upload: u16, length: u32) -> [u8; 10] {
    let mut p = [0u8; 10];
    let (s, rest) = p.split_at_mut(4);
    let (u, l) = rest.split_at_mut(2);
    s.copy_from_slice(&session.to_le_bytes());
    u.copy_from_slice(&upload.to_le_bytes());
    l.copy_from_slice(&length.to_le_bytes());
    p
}

/// The image tag of `image` uploaded as `upload` in `session`, truncated.
pub fn image_tag(key: &MacKey, session: u32, upload: u16, image: &[u8]) -> [u8; IMAGE_TAG_LEN] {
    let mut m = key.start();
    m.update(&image_tag_prefix(session, upload, image.len() as u32));
    m.update(image);
    let full = m.finish();
    let mut tag = [0u8; IMAGE_TAG_LEN];
    tag.copy_from_slice(full.get(..IMAGE_TAG_LEN).unwrap_or(&[0; IMAGE_TAG_LEN]));
    tag
}

/// A sensor's session tag: the first 4 bytes of the CMAC under the
/// sensor's key of `id ‖ session (u32 LE) ‖ hello freshness (u64 LE)`. The
/// camera and the robot hold no core key; this tag, with a hello freshness
/// above the last one they adopted, is how they know a `HelloAck`'s session
/// is the core's and new.
pub fn sensor_tag(key: &MacKey, id: u16, session: u32, hello: u64) -> [u8; SENSOR_TAG_LEN] {
    let full = key.tag(id, &session.to_le_bytes(), &[], hello);
    let mut t = [0u8; SENSOR_TAG_LEN];
    t.copy_from_slice(full.get(..SENSOR_TAG_LEN).unwrap_or(&[0; SENSOR_TAG_LEN]));
    t
}

/// The `extra` of a `HelloAck` on `id` opening `session` in answer to hello
/// freshness `hello`, with the camera's and the robot's tags.
pub fn hello_ack_extra(
    camera: &MacKey,
    robot: &MacKey,
    id: u16,
    session: u32,
    hello: u64,
) -> [u8; HELLO_ACK_EXTRA] {
    let mut e = [0u8; HELLO_ACK_EXTRA];
    let parts = session
        .to_le_bytes()
        .into_iter()
        .chain(hello.to_le_bytes())
        .chain(sensor_tag(camera, id, session, hello))
        .chain(sensor_tag(robot, id, session, hello));
    for (dst, src) in e.iter_mut().zip(parts) {
        *dst = src;
    }
    e
}

/// The full freshness value of `counter` in `session`.
pub const fn freshness(session: u32, counter: u32) -> u64 {
    ((session as u64) << 32) | counter as u64
}

/// A secured message split into its parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parts<'a> {
    /// The postcard bytes.
    pub payload: &'a [u8],
    /// Extra authenticated data (session number, image tag), per kind.
    pub extra: &'a [u8],
    /// The truncated freshness value, little endian.
    pub freshness: &'a [u8],
    /// The truncated MAC.
    pub mac: &'a [u8],
}

impl<'a> Parts<'a> {
    /// Splits the secured message `bytes` of `kind` under `profile`.
    pub fn split(bytes: &'a [u8], kind: Kind, profile: &Profile) -> Result<Self, AuthError> {
        let first = *bytes.first().ok_or(AuthError::Truncated)?;
        let extra = Profile::extra_of(kind, first);
        let fresh = profile.freshness_of(kind);
        let trailer = extra + fresh + profile.mac_len;
        let body = bytes
            .len()
            .checked_sub(trailer)
            .filter(|n| *n > 0)
            .ok_or(AuthError::Truncated)?;
        let (payload, rest) = bytes.split_at(body);
        let (extra, rest) = rest.split_at(extra);
        let (freshness, mac) = rest.split_at(fresh);
        Ok(Self {
            payload,
            extra,
            freshness,
            mac,
        })
    }

    /// The truncated freshness value as a number.
    pub fn freshness_value(&self) -> u64 {
        let mut v = [0u8; 8];
        let n = self.freshness.len().min(8);
        if let (Some(dst), Some(src)) = (v.get_mut(..n), self.freshness.get(..n)) {
            dst.copy_from_slice(src);
        }
        u64::from_le_bytes(v)
    }
}

/// Writes the secured message `payload ‖ extra ‖ freshness ‖ MAC` of `kind`
/// on identifier `id` into `out`, with full freshness value `freshness`
/// (its low bytes sent, per `profile`).
#[allow(clippy::too_many_arguments)]
pub fn seal<'b>(
    key: &MacKey,
    profile: &Profile,
    kind: Kind,
    id: u16,
    payload: &[u8],
    extra: &[u8],
    freshness: u64,
    out: &'b mut [u8],
) -> Result<&'b [u8], AuthError> {
    let fresh = profile.freshness_of(kind);
    let total = payload.len() + extra.len() + fresh + profile.mac_len;
    let out = out.get_mut(..total).ok_or(AuthError::Overflow)?;
    let tag = key.tag(id, payload, extra, freshness);
    let (p, rest) = out.split_at_mut(payload.len());
    let (e, rest) = rest.split_at_mut(extra.len());
    let (f, m) = rest.split_at_mut(fresh);
    p.copy_from_slice(payload);
    e.copy_from_slice(extra);
    let fv = freshness.to_le_bytes();
    f.copy_from_slice(fv.get(..fresh).ok_or(AuthError::Overflow)?);
    m.copy_from_slice(tag.get(..m.len()).ok_or(AuthError::Overflow)?);
    Ok(out)
}

/// [`seal`] in place: `buf` holds the payload in its first `len` bytes; the
/// trailer is written after it. Returns the secured message's length. What
/// the core uses, so that its send path keeps one buffer on the stack.
#[allow(clippy::too_many_arguments)]
pub fn seal_in_place(
    key: &MacKey,
    profile: &Profile,
    kind: Kind,
    id: u16,
    buf: &mut [u8],
    len: usize,
    extra: &[u8],
    freshness: u64,
) -> Result<usize, AuthError> {
    let fresh = profile.freshness_of(kind);
    let total = len + extra.len() + fresh + profile.mac_len;
    let (payload, rest) = buf
        .get_mut(..total)
        .ok_or(AuthError::Overflow)?
        .split_at_mut(len);
    let tag = key.tag(id, payload, extra, freshness);
    let (e, rest) = rest.split_at_mut(extra.len());
    let (f, m) = rest.split_at_mut(fresh);
    e.copy_from_slice(extra);
    f.copy_from_slice(
        freshness
            .to_le_bytes()
            .get(..fresh)
            .ok_or(AuthError::Overflow)?,
    );
    m.copy_from_slice(tag.get(..m.len()).ok_or(AuthError::Overflow)?);
    Ok(total)
}

/// The position of `kind` in [`Kind::ALL`]: a stream's index.
fn stream(kind: Kind) -> usize {
    Kind::ALL.iter().position(|k| *k == kind).unwrap_or(0)
}

/// A sender's counters, one per identifier, in one session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TxStreams {
    session: Option<u32>,
    counters: [u32; 16],
}

impl Default for TxStreams {
    fn default() -> Self {
        Self::new()
    }
}

impl TxStreams {
    /// No session yet.
    pub const fn new() -> Self {
        Self {
            session: None,
            counters: [0; 16],
        }
    }

    /// Starts `session`: every counter back to 0.
    pub fn start(&mut self, session: u32) {
        self.session = Some(session);
        self.counters = [0; 16];
    }

    /// The session, if any.
    pub fn session(&self) -> Option<u32> {
        self.session
    }

    /// The full freshness value of the next message of `kind`.
    pub fn next(&mut self, kind: Kind) -> Result<u64, AuthError> {
        let session = self.session.ok_or(AuthError::NoSession)?;
        let c = self
            .counters
            .get_mut(stream(kind))
            .ok_or(AuthError::NoSession)?;
        *c = c.checked_add(1).ok_or(AuthError::Exhausted)?;
        Ok(freshness(session, *c))
    }
}

/// A receiver's last accepted counters of one sender, per identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RxStreams {
    session: Option<u32>,
    last: [u32; 16],
}

impl Default for RxStreams {
    fn default() -> Self {
        Self::new()
    }
}

impl RxStreams {
    /// No session yet.
    pub const fn new() -> Self {
        Self {
            session: None,
            last: [0; 16],
        }
    }

    /// Starts `session`: nothing accepted yet.
    pub fn start(&mut self, session: u32) {
        self.session = Some(session);
        self.last = [0; 16];
    }

    /// The session, if any.
    pub fn session(&self) -> Option<u32> {
        self.session
    }

    /// The counter a truncated freshness `value` of `bits` bits stands for on
    /// `kind`'s stream: the smallest one above the last accepted with those
    /// low bits, if it is at most `window` ahead. Returns the full freshness
    /// value and the counter; nothing is recorded until [`RxStreams::accept`].
    pub fn check(
        &self,
        kind: Kind,
        value: u64,
        bits: u32,
        window: u32,
    ) -> Result<(u64, u32), AuthError> {
        let session = self.session.ok_or(AuthError::NoSession)?;
        let last = u64::from(*self.last.get(stream(kind)).ok_or(AuthError::NoSession)?);
        let modulus = 1u64.checked_shl(bits).unwrap_or(0);
        let low = if modulus == 0 {
            value
        } else {
            value & (modulus - 1)
        };
        let mut counter = (last & !(modulus.wrapping_sub(1))) | low;
        if modulus == 0 {
            counter = low;
        } else if counter <= last {
            counter += modulus;
        }
        if counter <= last || counter - last > u64::from(window) {
            return Err(AuthError::Stale);
        }
        let counter = u32::try_from(counter).map_err(|_| AuthError::Stale)?;
        Ok((freshness(session, counter), counter))
    }

    /// Records `counter` as the last accepted one of `kind`.
    pub fn accept(&mut self, kind: Kind, counter: u32) {
        if let Some(l) = self.last.get_mut(stream(kind)) {
            *l = counter;
        }
    }

    /// Checks a secured message of `kind` on `id` from the sender of `key`:
    /// freshness within the window, then the MAC; records the counter if both
    /// hold and returns the payload and extra bytes.
    pub fn open<'a>(
        &mut self,
        key: &MacKey,
        profile: &Profile,
        kind: Kind,
        id: u16,
        bytes: &'a [u8],
    ) -> Result<Parts<'a>, AuthError> {
        let parts = Parts::split(bytes, kind, profile)?;
        let bits = (parts.freshness.len() * 8) as u32;
        let (fv, counter) = self.check(kind, parts.freshness_value(), bits, profile.window)?;
        if !key.verify(id, &parts, fv) {
            return Err(AuthError::BadMac);
        }
        self.accept(kind, counter);
        Ok(parts)
    }
}

/// The session, hello freshness and sensor tags of a secured `HelloAck`'s
/// `extra`, read without the core's MAC (which a sensor cannot check).
pub fn hello_ack_fields(bytes: &[u8], profile: &Profile) -> Option<(u32, u64, [[u8; 4]; 2])> {
    let parts = Parts::split(bytes, Kind::HelloAck, profile).ok()?;
    let e: &[u8; HELLO_ACK_EXTRA] = parts.extra.try_into().ok()?;
    let (s, rest) = e.split_first_chunk::<4>()?;
    let (h, rest) = rest.split_first_chunk::<8>()?;
    let (c, r) = rest.split_first_chunk::<4>()?;
    let r: [u8; 4] = r.try_into().ok()?;
    Some((u32::from_le_bytes(*s), u64::from_le_bytes(*h), [*c, r]))
}

/// The keys of a key file's text, by [`Role::ALL`] position: lines
/// `ROLE HEX` (`host`, `core`, `camera` or `robot`, then 32 hex digits), `#`
/// starting a comment. The error is the number (from 1) of the first line
/// that is neither.
pub fn parse_key_file(text: &str) -> Result<[Option<Key>; 4], usize> {
    let mut keys = [None; 4];
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(role), Some(hex), None) = (words.next(), words.next(), words.next()) else {
            return Err(i + 1);
        };
        let role = Role::ALL
            .into_iter()
            .find(|r| r.name() == role)
            .ok_or(i + 1)?;
        let key = parse_hex_key(hex).ok_or(i + 1)?;
        if let Some(slot) = keys.get_mut(role.index()) {
            *slot = Some(key);
        }
    }
    Ok(keys)
}

fn parse_hex_key(hex: &str) -> Option<Key> {
    if hex.len() != 2 * KEY_LEN || !hex.is_ascii() {
        return None;
    }
    let mut key = [0u8; KEY_LEN];
    for (i, b) in key.iter_mut().enumerate() {
        *b = u8::from_str_radix(hex.get(2 * i..2 * i + 2)?, 16).ok()?;
    }
    Some(key)
}

/// A sensor's end: its key, its counters and the session it is in. What
/// the camera and the robot's joint sensors use to secure their messages.
#[derive(Debug, Clone)]
pub struct Sender {
    role: Role,
    key: MacKey,
    profile: Profile,
    tx: TxStreams,
    last_hello: Option<u64>,
}

impl Sender {
    /// The sender of `role` (camera or robot) with `key` on frames of `mtu`
    /// bytes, in no session yet.
    pub fn new(role: Role, key: &Key, mtu: usize) -> Self {
        Self {
            role,
            key: MacKey::new(key),
            profile: Profile::for_mtu(mtu),
            tx: TxStreams::new(),
            last_hello: None,
        }
    }

    /// The session it is in.
    pub fn session(&self) -> Option<u32> {
        self.tx.session()
    }

    /// Joins `session` (counters from 0) unless it is already in it.
    pub fn join(&mut self, session: u32) {
        if self.tx.session() != Some(session) {
            self.tx.start(session);
        }
    }

    /// Joins the session the secured `HelloAck` `bytes` on `id` announce,
    /// if its tag for this sensor holds and its hello freshness is above
    /// the last one joined (a replayed `HelloAck` is not); returns whether
    /// it did.
    pub fn follow_hello_ack(&mut self, id: u16, bytes: &[u8]) -> bool {
        let Some((session, hello, tags)) = hello_ack_fields(bytes, &self.profile) else {
            return false;
        };
        let tag = match self.role {
            Role::Camera => tags[0],
            Role::Robot => tags[1],
            _ => return false,
        };
        let fresh = self.last_hello.is_none_or(|l| hello > l);
        let expected = sensor_tag(&self.key, id, session, hello);
        // Constant time is not needed for a tag that grants no command, but
        // costs nothing here.
        let same = expected
            .iter()
            .zip(tag)
            .fold(0u8, |acc, (a, b)| acc | (a ^ b))
            == 0;
        if !(fresh && same) {
            return false;
        }
        self.last_hello = Some(hello);
        self.tx.start(session);
        true
    }

    /// `payload` of `kind` on `id`, secured with the next counter, into `out`.
    pub fn seal<'b>(
        &mut self,
        kind: Kind,
        id: u16,
        payload: &[u8],
        out: &'b mut [u8],
    ) -> Result<&'b [u8], AuthError> {
        let fv = self.tx.next(kind)?;
        seal(&self.key, &self.profile, kind, id, payload, &[], fv, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::id::can_id;
    use crate::message::Message;

    fn hex(s: &str) -> std::vec::Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    }

    /// RFC 4493 section 4: the key and messages of its examples.
    #[test]
    fn rfc4493_vectors() {
        let key: Key = hex("2b7e151628aed2a6abf7158809cf4f3c").try_into().unwrap();
        let k = MacKey::new(&key);
        let msg = hex("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e5130c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710");
        for (len, tag) in [
            (0, "bb1d6929e95937287fa37d129b756746"),
            (16, "070a16b46b4d4144f79bdd9dd04a287c"),
            (40, "dfa66747de9ae63030ca32611497c827"),
            (64, "51f0bebf7e3b9d92fc49741779363cfe"),
        ] {
            let mut m = k.start();
            m.update(&msg[..len]);
            assert_eq!(m.finish().to_vec(), hex(tag), "length {len}");
        }
    }

    const HOST_KEY: Key = [
        0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88, 0x99, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE,
        0xFF,
    ];

    /// SPEC.md 9.8's vectors: a host heartbeat in session 0x01020304 with
    /// counter 5, on classic CAN and on CAN FD, and the Hello that opens it.
    #[test]
    fn protocol_vectors_pin_the_secured_bytes() {
        let key = MacKey::new(&HOST_KEY);
        let id = can_id(Kind::HostHeartbeat, 1);
        let mut buf = [0u8; 8];
        let payload = Message::HostHeartbeat { counter: 5 }
            .encode(&mut buf)
            .unwrap()
            .to_vec();
        let fv = freshness(0x0102_0304, 5);
        assert_eq!(fv, 0x0102_0304_0000_0005);
        let tag = key.tag(id, &payload, &[], fv);
        assert_eq!(tag.to_vec(), hex("ec8cf022140dbfde557c863df0284a79"));
        let mut out = [0u8; 32];
        let classic = seal(
            &key,
            &Profile::CLASSIC,
            Kind::HostHeartbeat,
            id,
            &payload,
            &[],
            fv,
            &mut out,
        )
        .unwrap();
        assert_eq!(classic, hex("090505ec8cf022"));
        let mut out = [0u8; 32];
        let fd = seal(
            &key,
            &Profile::FD,
            Kind::HostHeartbeat,
            id,
            &payload,
            &[],
            fv,
            &mut out,
        )
        .unwrap();
        assert_eq!(fd, hex("09050500ec8cf022140dbfde"));

        let hello_id = can_id(Kind::Hello, 1);
        let mut buf = [0u8; 16];
        let payload = Message::Hello {
            protocol: SECURED_PROTOCOL_VERSION,
            schema: crate::message::SCHEMA_HASH,
        }
        .encode(&mut buf)
        .unwrap()
        .to_vec();
        let mut out = [0u8; 40];
        let hello = seal(
            &key,
            &Profile::CLASSIC,
            Kind::Hello,
            hello_id,
            &payload,
            &[],
            1000,
            &mut out,
        )
        .unwrap();
        assert_eq!(hello.len(), payload.len() + 8 + 4);
        assert_eq!(
            &hello[payload.len()..payload.len() + 8],
            &1000u64.to_le_bytes()
        );
    }

    #[test]
    fn a_session_accepts_each_counter_once_within_the_window() {
        let key = MacKey::new(&HOST_KEY);
        let profile = Profile::CLASSIC;
        let id = can_id(Kind::HostHeartbeat, 1);
        let mut tx = TxStreams::new();
        let mut rx = RxStreams::new();
        let mut out = [0u8; 32];
        assert_eq!(tx.next(Kind::HostHeartbeat), Err(AuthError::NoSession));
        tx.start(7);
        rx.start(7);
        let mut recorded = std::vec::Vec::new();
        // 300 messages: the 1-byte counter wraps and is rebuilt.
        for i in 0..300u32 {
            let fv = tx.next(Kind::HostHeartbeat).unwrap();
            assert_eq!(fv, freshness(7, i + 1));
            let m = seal(
                &key,
                &profile,
                Kind::HostHeartbeat,
                id,
                &[9, i as u8],
                &[],
                fv,
                &mut out,
            )
            .unwrap()
            .to_vec();
            // Every other message lost from 100 on: still in the window.
            if i < 100 || i % 2 == 0 {
                assert!(
                    rx.open(&key, &profile, Kind::HostHeartbeat, id, &m).is_ok(),
                    "{i}"
                );
                recorded.push(m);
            }
        }
        // A replay of anything already accepted is stale (a lost one, seen
        // late but within the window, would still be taken once).
        for m in &recorded {
            assert!(rx.open(&key, &profile, Kind::HostHeartbeat, id, m).is_err());
        }
        // A flipped bit, another identifier or another session fail the MAC.
        let fv = tx.next(Kind::HostHeartbeat).unwrap();
        let good = seal(
            &key,
            &profile,
            Kind::HostHeartbeat,
            id,
            &[9, 1],
            &[],
            fv,
            &mut out,
        )
        .unwrap()
        .to_vec();
        let mut bad = good.clone();
        bad[1] ^= 1;
        assert_eq!(
            rx.open(&key, &profile, Kind::HostHeartbeat, id, &bad)
                .map(|_| ()),
            Err(AuthError::BadMac)
        );
        assert_eq!(
            rx.open(&key, &profile, Kind::HostHeartbeat, id + 1, &good)
                .map(|_| ()),
            Err(AuthError::BadMac)
        );
        let mut other = rx;
        other.start(8);
        other.accept(Kind::HostHeartbeat, 300);
        assert_eq!(
            other
                .open(&key, &profile, Kind::HostHeartbeat, id, &good)
                .map(|_| ()),
            Err(AuthError::BadMac)
        );
        assert!(rx
            .open(&key, &profile, Kind::HostHeartbeat, id, &good)
            .is_ok());
        // Too far ahead: out of the window.
        let mut far = TxStreams::new();
        far.start(7);
        for _ in 0..(301 + 200) {
            far.next(Kind::HostHeartbeat).unwrap();
        }
        let fv = far.next(Kind::HostHeartbeat).unwrap();
        let ahead = seal(
            &key,
            &profile,
            Kind::HostHeartbeat,
            id,
            &[9, 1],
            &[],
            fv,
            &mut out,
        )
        .unwrap()
        .to_vec();
        assert!(rx
            .open(&key, &profile, Kind::HostHeartbeat, id, &ahead)
            .is_err());
        assert_eq!(
            rx.open(&key, &profile, Kind::HostHeartbeat, id, &[9])
                .map(|_| ()),
            Err(AuthError::Truncated)
        );
    }

    #[test]
    fn the_image_tag_covers_every_byte() {
        let key = MacKey::new(&HOST_KEY);
        let image: std::vec::Vec<u8> = (0..300u32).map(|i| (i * 13) as u8).collect();
        let tag = image_tag(&key, 3, 1, &image);
        let mut chunked = key.start();
        chunked.update(&image_tag_prefix(3, 1, 300));
        for c in image.chunks(48) {
            chunked.update(c);
        }
        assert!(chunked.clone().verify(&tag));
        let mut changed = image.clone();
        changed[299] ^= 0x80;
        assert_ne!(image_tag(&key, 3, 1, &changed), tag);
        assert_ne!(image_tag(&key, 4, 1, &image), tag);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]
        #[test]
        fn no_bytes_panic_the_opener(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..80), k in 0usize..16) {
            let key = MacKey::new(&HOST_KEY);
            let mut rx = RxStreams::new();
            rx.start(1);
            let kind = Kind::ALL[k];
            for profile in [Profile::CLASSIC, Profile::FD] {
                let _ = rx.open(&key, &profile, kind, 0x601, &bytes);
                let _ = hello_ack_fields(&bytes, &profile);
            }
        }
    }
}
