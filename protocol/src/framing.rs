//! Carrying a message in CAN frames: segmentation and reassembly.
//!
//! A *message* on the wire is its postcard bytes followed by their CRC-32
//! (little endian, [`crate::crc`]). It travels in frames of at most `MTU`
//! data bytes (8 for classic CAN, 64 for CAN FD); the first data byte of
//! every frame says what the frame is:
//!
//! | first byte | frame | rest of the frame |
//! |---|---|---|
//! | `0b00LL_LLLL` | single frame, `L` message bytes follow (1 ≤ L ≤ MTU − 1) | the whole message |
//! | `0b0100_0000` | first frame | message length `u16` little endian, then the first `MTU − 3` message bytes |
//! | `0b10SS_SSSS` | consecutive frame number `S` (1, 2, … 63, 0, 1, …) | the next `MTU − 1` message bytes (fewer in the last) |
//!
//! A message that fits in one frame is sent as a single frame, any other one
//! as a first frame and consecutive frames. A receiver keeps one
//! [`Reassembler`] per CAN identifier: a new first frame, a sequence gap or a
//! timeout abandons a partial message, and a complete one is delivered only
//! if its CRC matches. Buffers are fixed size; nothing here allocates or
//! panics, whatever the bytes.

use crate::crc::crc32;

/// Data bytes of a classic CAN frame.
pub const CLASSIC_MTU: usize = 8;
/// Data bytes of a CAN FD frame.
pub const FD_MTU: usize = 64;

const SINGLE: u8 = 0b0000_0000;
const FIRST: u8 = 0b0100_0000;
const CONSECUTIVE: u8 = 0b1000_0000;
const TYPE_MASK: u8 = 0b1100_0000;
const LOW_MASK: u8 = 0b0011_1111;

/// Bytes the CRC adds to a message.
pub const CRC_LEN: usize = 4;

/// Why a message could not be framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum FrameError {
    /// The message is longer than a first frame can announce (65,535 bytes).
    TooLong(usize),
    /// The MTU is not between 8 and 64.
    BadMtu(usize),
    /// The buffer of [`segment_in_place`] has no room for the CRC after
    /// the message.
    NoRoom(usize),
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooLong(n) => write!(f, "message of {n} bytes is too long to segment"),
            Self::BadMtu(n) => write!(f, "frame size {n} is not between 8 and 64 bytes"),
            Self::NoRoom(n) => write!(f, "no room for the CRC after the {n}-byte message"),
        }
    }
}

impl core::error::Error for FrameError {}

/// Splits `payload` (postcard bytes, without CRC) into frames of at most
/// `mtu` bytes and hands each to `emit`; returns the number of frames.
pub fn segment(
    payload: &[u8],
    mtu: usize,
    mut emit: impl FnMut(&[u8]),
) -> Result<usize, FrameError> {
    if !(CLASSIC_MTU..=FD_MTU).contains(&mtu) {
        return Err(FrameError::BadMtu(mtu));
    }
    let crc = crc32(payload).to_le_bytes();
    let total = payload.len() + CRC_LEN;
    let mut frame = [0u8; FD_MTU];
    // Writes `n` message bytes from `from` after a `header`-byte header and
    // emits the frame; `mtu` ≤ FD_MTU was checked, so every range is in `frame`.
    let mut put = |frame: &mut [u8; FD_MTU], header: usize, n: usize, from: usize| {
        if let Some(dst) = frame.get_mut(header..header + n) {
            fill(dst, payload, &crc, from);
        }
        if let Some(bytes) = frame.get(..header + n) {
            emit(bytes);
        }
    };
    if total < mtu && total <= usize::from(LOW_MASK) {
        frame[0] = SINGLE | total as u8;
        put(&mut frame, 1, total, 0);
        return Ok(1);
    }
    let announced = u16::try_from(total).map_err(|_| FrameError::TooLong(total))?;
    frame[0] = FIRST;
    frame[1..3].copy_from_slice(&announced.to_le_bytes());
    let first = (mtu - 3).min(total);
    put(&mut frame, 3, first, 0);
    let mut sent = first;
    let mut frames = 1;
    let mut sequence: u8 = 1;
    while sent < total {
        let n = (mtu - 1).min(total - sent);
        frame[0] = CONSECUTIVE | (sequence & LOW_MASK);
        put(&mut frame, 1, n, sent);
        sent += n;
        frames += 1;
        sequence = sequence.wrapping_add(1) & LOW_MASK;
    }
    Ok(frames)
}

/// [`segment`] for a caller whose buffer has room for the CRC after the
/// message: the first `len` bytes of `buf` are the postcard bytes, their
/// CRC is written in place after them, and each frame goes to `emit` as
/// its header bytes and its share of the message, both borrowed. The
/// frames are [`segment`]'s, byte for byte (tested); a caller that writes
/// frames into their slots, as the core's outbox does, so copies every
/// byte once instead of three times. On the Cortex-M4F this is most of a
/// 7-joint command's cost after the policy: 16 classic frames each tick.
pub fn segment_in_place(
    buf: &mut [u8],
    len: usize,
    mtu: usize,
    mut emit: impl FnMut(&[u8], &[u8]),
) -> Result<usize, FrameError> {
    if !(CLASSIC_MTU..=FD_MTU).contains(&mtu) {
        return Err(FrameError::BadMtu(mtu));
    }
    let total = len.saturating_add(CRC_LEN);
    let crc = crc32(buf.get(..len).ok_or(FrameError::NoRoom(len))?).to_le_bytes();
    buf.get_mut(len..total)
        .ok_or(FrameError::NoRoom(len))?
        .copy_from_slice(&crc);
    let message = buf.get(..total).ok_or(FrameError::NoRoom(len))?;
    if total < mtu && total <= usize::from(LOW_MASK) {
        emit(&[SINGLE | total as u8], message);
        return Ok(1);
    }
    let [low, high] = u16::try_from(total)
        .map_err(|_| FrameError::TooLong(total))?
        .to_le_bytes();
    let (first, rest) = message.split_at((mtu - 3).min(total));
    emit(&[FIRST, low, high], first);
    let mut frames = 1;
    let mut sequence: u8 = 1;
    for chunk in rest.chunks(mtu - 1) {
        emit(&[CONSECUTIVE | (sequence & LOW_MASK)], chunk);
        frames += 1;
        sequence = sequence.wrapping_add(1) & LOW_MASK;
    }
    Ok(frames)
}

/// Fills `dst` with the message's bytes from `from` on, the message being
/// `payload` then its `crc`. By slices, not byte by byte: segmentation is
/// on the core's 500 Hz path.
fn fill(dst: &mut [u8], payload: &[u8], crc: &[u8; CRC_LEN], from: usize) {
    let head = payload.get(from..).unwrap_or(&[]);
    let n = head.len().min(dst.len());
    let (body, tail) = dst.split_at_mut(n);
    if let Some(src) = head.get(..n) {
        body.copy_from_slice(src);
    }
    let at = (from + n).saturating_sub(payload.len());
    if let Some(src) = crc.get(at..at + tail.len()) {
        tail.copy_from_slice(src);
    }
}

/// Why a frame did not (yet) complete a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ReassemblyError {
    /// A frame with no data bytes.
    Empty,
    /// The first byte is not a known frame type.
    UnknownFrameType(u8),
    /// A single frame's length byte disagrees with the frame.
    BadLength,
    /// A message announced longer than this receiver's buffer.
    TooLong(u16),
    /// A message shorter than its CRC.
    TooShort,
    /// A consecutive frame arrived with no message in progress.
    Unexpected,
    /// A consecutive frame's number is not the next one; the partial message is dropped.
    SequenceGap {
        /// The number expected.
        expected: u8,
        /// The number received.
        got: u8,
    },
    /// The CRC of a complete message does not match.
    BadCrc,
}

impl core::fmt::Display for ReassemblyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Empty => write!(f, "empty frame"),
            Self::UnknownFrameType(b) => write!(f, "unknown frame type byte {b:#04x}"),
            Self::BadLength => write!(f, "single frame length disagrees with the frame"),
            Self::TooLong(n) => write!(f, "message of {n} bytes exceeds the reassembly buffer"),
            Self::TooShort => write!(f, "message shorter than its CRC"),
            Self::Unexpected => write!(f, "consecutive frame without a first frame"),
            Self::SequenceGap { expected, got } => {
                write!(f, "consecutive frame {got} where {expected} was expected")
            }
            Self::BadCrc => write!(f, "message CRC mismatch"),
        }
    }
}

impl core::error::Error for ReassemblyError {}

/// What one frame did.
#[derive(Debug, PartialEq, Eq)]
pub enum Progress<'a> {
    /// More frames are needed.
    Partial,
    /// A whole message (postcard bytes, CRC checked and removed).
    Complete(&'a [u8]),
}

/// Reassembles the messages of one CAN identifier into a fixed buffer of
/// `N` bytes (message plus CRC).
#[derive(Debug, Clone)]
pub struct Reassembler<const N: usize> {
    buffer: [u8; N],
    expected: usize,
    received: usize,
    next: u8,
    in_progress: bool,
    last_frame_at: u32,
    /// Partial messages abandoned (new first frame, gap or timeout).
    pub abandoned: u32,
}

impl<const N: usize> Default for Reassembler<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Reassembler<N> {
    /// An idle reassembler.
    pub const fn new() -> Self {
        Self {
            buffer: [0; N],
            expected: 0,
            received: 0,
            next: 0,
            in_progress: false,
            last_frame_at: 0,
            abandoned: 0,
        }
    }

    /// Whether a message is partly received.
    pub fn in_progress(&self) -> bool {
        self.in_progress
    }

    /// Drops a partial message whose last frame is older than `timeout` at
    /// time `now` (any monotonic unit, the caller's); returns whether it did.
    pub fn expire(&mut self, now: u32, timeout: u32) -> bool {
        if self.in_progress && now.wrapping_sub(self.last_frame_at) > timeout {
            self.abandon();
            return true;
        }
        false
    }

    fn abandon(&mut self) {
        if self.in_progress {
            self.abandoned = self.abandoned.saturating_add(1);
        }
        self.in_progress = false;
        self.received = 0;
        self.expected = 0;
    }

    fn finish(&mut self) -> Result<Progress<'_>, ReassemblyError> {
        self.in_progress = false;
        let total = self.expected;
        let body = total
            .checked_sub(CRC_LEN)
            .ok_or(ReassemblyError::TooShort)?;
        let (payload, crc) = self
            .buffer
            .get(..total)
            .ok_or(ReassemblyError::TooShort)?
            .split_at(body);
        let mut sent = [0u8; 4];
        sent.copy_from_slice(crc);
        if crc32(payload) != u32::from_le_bytes(sent) {
            return Err(ReassemblyError::BadCrc);
        }
        Ok(Progress::Complete(payload))
    }

    /// Takes one frame's data bytes, received at time `now`.
    pub fn push(&mut self, data: &[u8], now: u32) -> Result<Progress<'_>, ReassemblyError> {
        let (&head, rest) = data.split_first().ok_or(ReassemblyError::Empty)?;
        match head & TYPE_MASK {
            SINGLE => {
                let len = usize::from(head & LOW_MASK);
                let message = rest.get(..len).ok_or(ReassemblyError::BadLength)?;
                if len < CRC_LEN {
                    return Err(ReassemblyError::TooShort);
                }
                if len > N {
                    return Err(ReassemblyError::TooLong(len as u16));
                }
                self.abandon();
                self.buffer[..len].copy_from_slice(message);
                self.expected = len;
                self.finish()
            }
            FIRST => {
                if head != FIRST {
                    return Err(ReassemblyError::UnknownFrameType(head));
                }
                let (len_bytes, first) = rest
                    .split_first_chunk::<2>()
                    .ok_or(ReassemblyError::BadLength)?;
                let total = u16::from_le_bytes(*len_bytes);
                self.abandon();
                if usize::from(total) > N {
                    return Err(ReassemblyError::TooLong(total));
                }
                if usize::from(total) < CRC_LEN {
                    return Err(ReassemblyError::TooShort);
                }
                let total = usize::from(total);
                let n = first.len().min(total);
                let (Some(dst), Some(src)) = (self.buffer.get_mut(..n), first.get(..n)) else {
                    return Err(ReassemblyError::TooLong(total as u16));
                };
                dst.copy_from_slice(src);
                self.expected = total;
                self.received = n;
                self.next = 1;
                self.in_progress = true;
                self.last_frame_at = now;
                if self.received == self.expected {
                    return self.finish();
                }
                Ok(Progress::Partial)
            }
            CONSECUTIVE => {
                if !self.in_progress {
                    return Err(ReassemblyError::Unexpected);
                }
                let got = head & LOW_MASK;
                if got != self.next {
                    let expected = self.next;
                    self.abandon();
                    return Err(ReassemblyError::SequenceGap { expected, got });
                }
                let n = rest.len().min(self.expected - self.received);
                let (Some(dst), Some(src)) = (
                    self.buffer.get_mut(self.received..self.received + n),
                    rest.get(..n),
                ) else {
                    return Err(ReassemblyError::TooLong(self.expected as u16));
                };
                dst.copy_from_slice(src);
                self.received += n;
                self.next = self.next.wrapping_add(1) & LOW_MASK;
                self.last_frame_at = now;
                if self.received == self.expected {
                    return self.finish();
                }
                Ok(Progress::Partial)
            }
            _ => Err(ReassemblyError::UnknownFrameType(head)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(payload: &[u8], mtu: usize) -> ([[u8; 64]; 64], [usize; 64], usize) {
        let mut out = [[0u8; 64]; 64];
        let mut lens = [0usize; 64];
        let mut n = 0;
        segment(payload, mtu, |f| {
            out[n][..f.len()].copy_from_slice(f);
            lens[n] = f.len();
            n += 1;
        })
        .unwrap();
        (out, lens, n)
    }

    #[test]
    fn in_place_segmentation_gives_the_same_frames() {
        let payload: [u8; 300] = core::array::from_fn(|i| (i * 37 + 11) as u8);
        for mtu in [CLASSIC_MTU, 12, 20, 48, FD_MTU] {
            for len in 0..=payload.len() {
                let (want, want_lens, want_n) = frames(&payload[..len], mtu);
                let mut buf = [0u8; 304];
                buf[..len].copy_from_slice(&payload[..len]);
                let mut n = 0;
                let count = segment_in_place(&mut buf, len, mtu, |head, body| {
                    let frame = [head, body].concat();
                    assert_eq!(
                        &frame[..],
                        &want[n][..want_lens[n]],
                        "mtu {mtu} len {len} frame {n}"
                    );
                    n += 1;
                })
                .unwrap();
                assert_eq!((count, n), (want_n, want_n), "mtu {mtu} len {len}");
            }
        }
        // No room for the CRC, or a bad MTU: an error, never a panic.
        let mut short = [0u8; 6];
        assert_eq!(
            segment_in_place(&mut short, 3, CLASSIC_MTU, |_, _| {}),
            Err(FrameError::NoRoom(3))
        );
        assert_eq!(
            segment_in_place(&mut short, 9, CLASSIC_MTU, |_, _| {}),
            Err(FrameError::NoRoom(9))
        );
        assert_eq!(
            segment_in_place(&mut short, 1, 7, |_, _| {}),
            Err(FrameError::BadMtu(7))
        );
    }

    #[test]
    fn exact_bytes_of_a_single_frame() {
        let (f, l, n) = frames(&[0x2A, 0x07], CLASSIC_MTU);
        assert_eq!(n, 1);
        let crc = crc32(&[0x2A, 0x07]).to_le_bytes();
        assert_eq!(
            &f[0][..l[0]],
            &[0x06, 0x2A, 0x07, crc[0], crc[1], crc[2], crc[3]]
        );
    }

    #[test]
    fn exact_bytes_of_a_segmented_message() {
        let payload: [u8; 10] = core::array::from_fn(|i| i as u8 + 1);
        let (f, l, n) = frames(&payload, CLASSIC_MTU);
        let crc = crc32(&payload).to_le_bytes();
        assert_eq!(n, 3);
        assert_eq!(&f[0][..l[0]], &[0x40, 14, 0, 1, 2, 3, 4, 5]);
        assert_eq!(&f[1][..l[1]], &[0x81, 6, 7, 8, 9, 10, crc[0], crc[1]]);
        assert_eq!(&f[2][..l[2]], &[0x82, crc[2], crc[3]]);
    }

    #[test]
    fn every_size_round_trips_on_classic_and_fd() {
        let payload: [u8; 300] = core::array::from_fn(|i| (i * 7 + 3) as u8);
        for mtu in [CLASSIC_MTU, 12, 16, 32, FD_MTU] {
            for len in 0..payload.len() {
                let (f, l, n) = frames(&payload[..len], mtu);
                let mut r = Reassembler::<512>::new();
                let mut done = None;
                for i in 0..n {
                    if let Progress::Complete(m) = r.push(&f[i][..l[i]], 0).unwrap() {
                        assert!(done.is_none() && i == n - 1);
                        done = Some(m.to_vec());
                    }
                }
                assert_eq!(
                    done.as_deref(),
                    Some(&payload[..len]),
                    "mtu {mtu} len {len}"
                );
            }
        }
    }

    #[test]
    fn corruption_gaps_and_restarts_are_caught() {
        let payload: [u8; 20] = core::array::from_fn(|i| i as u8);
        let (mut f, l, n) = frames(&payload, CLASSIC_MTU);
        let mut r = Reassembler::<64>::new();
        // A flipped bit anywhere in the message is a CRC error.
        f[2][3] ^= 0x10;
        let mut last = None;
        for i in 0..n {
            last = Some(r.push(&f[i][..l[i]], 0).map(|_| ()));
        }
        assert_eq!(last, Some(Err(ReassemblyError::BadCrc)));
        f[2][3] ^= 0x10;
        // A lost frame is a gap; the partial message is abandoned.
        r.push(&f[0][..l[0]], 0).unwrap();
        assert_eq!(
            r.push(&f[2][..l[2]], 0),
            Err(ReassemblyError::SequenceGap {
                expected: 1,
                got: 2
            })
        );
        assert_eq!(r.abandoned, 1);
        assert_eq!(r.push(&f[3][..l[3]], 0), Err(ReassemblyError::Unexpected));
        // A new first frame restarts; a stale partial message times out.
        r.push(&f[0][..l[0]], 0).unwrap();
        r.push(&f[0][..l[0]], 5).unwrap();
        assert_eq!(r.abandoned, 2);
        assert!(!r.expire(50, 100));
        assert!(r.expire(200, 100));
        assert!(!r.in_progress());
        // Too long for the buffer.
        let mut small = Reassembler::<16>::new();
        assert_eq!(
            small.push(&f[0][..l[0]], 0),
            Err(ReassemblyError::TooLong(24))
        );
    }

    /// Frame sequences of the reassembly fuzz: 150,000 in the test command;
    /// `DECODER_CASES=N` runs more.
    fn frame_cases() -> u32 {
        std::env::var("DECODER_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(150_000)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(frame_cases()))]
        #[test]
        fn no_frame_sequence_panics(frames in proptest::collection::vec(proptest::collection::vec(proptest::num::u8::ANY, 0..65), 1..8)) {
            let mut r = Reassembler::<128>::new();
            for (t, f) in frames.iter().enumerate() {
                let _ = r.push(f, t as u32);
                let _ = r.expire(t as u32, 3);
            }
        }
    }
}
