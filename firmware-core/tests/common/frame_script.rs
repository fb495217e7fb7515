//! The frame script: the CAN bus of the benchmark rollout as a file, and its
//! replay through a core node, shared by the host test and the Cortex-M4F
//! firmware (which has no CAN peripheral under QEMU).
//!
//! # Format
//! Little endian throughout:
//!
//! | bytes | what |
//! |---|---|
//! | 4 | magic `DMPF` |
//! | 4 | `u32`: ticks to run the node for |
//! | then, repeated | one frame: `u32` tick it is delivered at, `u16` standard identifier, `u8` data length (0–64), the data bytes |
//!
//! Frames are in delivery order and their ticks never decrease. A frame of
//! tick `t` is handed to [`Node::receive`] at tick `t`, before that tick's
//! [`Node::tick`]. [`Script::parse`] checks the whole file once; after that
//! iterating it cannot fail, and nothing here panics on any bytes.
//!
//! The script is generated from the protocol crate by
//! `cargo run -p firmware-core --example frame_script` (see
//! `tests/frame_script.rs`, which checks the committed file is current).
#![deny(
    clippy::indexing_slicing,
    clippy::panic,
    clippy::unwrap_used,
    clippy::expect_used
)]

use core::iter::Peekable;

use firmware_core::limits::{JointLimits, LimitAction};
use firmware_core::node::{Node, NodeConfig, NodeTick};
use firmware_core::{Policy, PolicyParams};

/// The file's first four bytes.
pub const MAGIC: [u8; 4] = *b"DMPF";
/// Bytes before the first frame.
pub const HEADER_LEN: usize = 8;
/// Bytes of a frame record before its data.
pub const RECORD_HEADER_LEN: usize = 7;
/// Largest data length of a frame (CAN FD).
pub const MAX_DATA: usize = 64;

/// The benchmark policy's capacity: 7 dofs, 32 kernels, 16 coupling kernels, 3-D.
pub type BenchPolicy = Policy<7, 32, 16, 3>;
/// The upload buffer: the largest image a [`BenchPolicy`] can hold.
pub const IMAGE: usize = protocol::policy::max_image_len(
    PolicyParams::<7, 32, 16, 3>::param_count(&BenchPolicy::CAPACITY),
);
/// The node the firmware runs and the host test replays.
pub type BenchNode = Node<7, 32, 16, 3, IMAGE>;
/// Its node number on the bus.
pub const NODE: u8 = 1;
/// Frame size: classic CAN, what the STM32F4's bxCAN carries.
pub const MTU: usize = protocol::framing::CLASSIC_MTU;

/// The benchmark node's configuration (the values of the SocketCAN scenario;
/// no joint limits, so its commands are the policy's own).
pub fn bench_config() -> NodeConfig<7> {
    NodeConfig {
        node: NODE,
        mtu: MTU,
        heartbeat_timeout: 50,
        heartbeat_period: 100,
        reassembly_timeout: 50,
        observation_timeout: 10,
        limits: [JointLimits::UNLIMITED; 7],
        limit_action: LimitAction::Clamp,
    }
}

/// Why bytes are not a frame script.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ScriptError {
    /// The file does not start with [`MAGIC`] and a tick count.
    BadHeader,
    /// The frame record starting at this byte offset is cut short.
    Truncated(usize),
    /// The frame record at this offset has more than [`MAX_DATA`] bytes.
    TooLong(usize),
    /// The frame record at this offset is delivered before the one before it.
    OutOfOrder(usize),
}

impl core::fmt::Display for ScriptError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::BadHeader => write!(f, "not a frame script (magic or tick count missing)"),
            Self::Truncated(at) => write!(f, "frame record at byte {at} is cut short"),
            Self::TooLong(at) => write!(f, "frame record at byte {at} has more than 64 data bytes"),
            Self::OutOfOrder(at) => write!(f, "frame record at byte {at} goes back in time"),
        }
    }
}

impl core::error::Error for ScriptError {}

/// One scripted frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScriptFrame<'a> {
    /// Tick it is delivered at.
    pub tick: u32,
    /// Standard identifier.
    pub id: u16,
    /// Data bytes.
    pub data: &'a [u8],
}

/// A checked frame script.
#[derive(Debug, Clone, Copy)]
pub struct Script<'a> {
    ticks: u32,
    records: &'a [u8],
}

impl<'a> Script<'a> {
    /// Checks every record of `bytes`.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, ScriptError> {
        let (Some(magic), Some(ticks), Some(records)) = (
            bytes.get(..4),
            bytes.get(4..HEADER_LEN).and_then(le_u32),
            bytes.get(HEADER_LEN..),
        ) else {
            return Err(ScriptError::BadHeader);
        };
        if magic != MAGIC {
            return Err(ScriptError::BadHeader);
        }
        let mut rest = records;
        let mut last = 0;
        while !rest.is_empty() {
            let at = HEADER_LEN + records.len() - rest.len();
            let (frame, next) = split_record(rest, at)?;
            if frame.tick < last {
                return Err(ScriptError::OutOfOrder(at));
            }
            last = frame.tick;
            rest = next;
        }
        Ok(Self { ticks, records })
    }

    /// Ticks to run the node for.
    pub fn ticks(&self) -> u32 {
        self.ticks
    }

    /// The frames in delivery order.
    pub fn frames(&self) -> Frames<'a> {
        Frames { rest: self.records }
    }
}

fn le_u32(b: &[u8]) -> Option<u32> {
    Some(u32::from_le_bytes(b.try_into().ok()?))
}

/// One record at the front of `rest` (at byte `at` of the file), and what follows it.
fn split_record(rest: &[u8], at: usize) -> Result<(ScriptFrame<'_>, &[u8]), ScriptError> {
    let (Some(tick), Some(id), Some(&len)) = (
        rest.get(..4).and_then(le_u32),
        rest.get(4..6)
            .and_then(|b| Some(u16::from_le_bytes(b.try_into().ok()?))),
        rest.get(6),
    ) else {
        return Err(ScriptError::Truncated(at));
    };
    let len = usize::from(len);
    if len > MAX_DATA {
        return Err(ScriptError::TooLong(at));
    }
    let end = RECORD_HEADER_LEN + len;
    let (Some(data), Some(next)) = (rest.get(RECORD_HEADER_LEN..end), rest.get(end..)) else {
        return Err(ScriptError::Truncated(at));
    };
    Ok((ScriptFrame { tick, id, data }, next))
}

/// The frames of a checked script.
#[derive(Debug, Clone)]
pub struct Frames<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for Frames<'a> {
    type Item = ScriptFrame<'a>;

    fn next(&mut self) -> Option<ScriptFrame<'a>> {
        // Checked by `Script::parse`; an error here cannot happen and ends the script.
        let (frame, next) = split_record(self.rest, 0).ok()?;
        self.rest = next;
        Some(frame)
    }
}

/// `hash` extended by one sent frame: its identifier (little endian), its
/// length and its data, so frames cannot run into each other.
pub fn hash_frame(hash: u64, id: u16, data: &[u8]) -> u64 {
    let hash = super::fnv(hash, &id.to_le_bytes());
    let hash = super::fnv(hash, &[data.len() as u8]);
    super::fnv(hash, data)
}

/// A script being replayed through a node, with the hashes of what came out.
#[derive(Debug)]
pub struct Replay<'a> {
    frames: Peekable<Frames<'a>>,
    /// FNV-1a over every frame the node sent ([`hash_frame`]).
    pub frame_hash: u64,
    /// FNV-1a over every command of the ticks that ran the policy
    /// (`super::hash_commands`, the golden hash's encoding).
    pub command_hash: u64,
    /// Frames the node sent.
    pub frames_out: u32,
    /// Ticks that ran the policy.
    pub policy_ticks: u32,
}

impl<'a> Replay<'a> {
    /// The start of `script`.
    pub fn new(script: &Script<'a>) -> Self {
        Self {
            frames: script.frames().peekable(),
            frame_hash: super::FNV_OFFSET,
            command_hash: super::FNV_OFFSET,
            frames_out: 0,
            policy_ticks: 0,
        }
    }

    /// Tick `now` of the node: this tick's scripted frames in, the node's
    /// tick, what it commanded and sent hashed, its frames taken as a bus
    /// would take them.
    pub fn step<const D: usize, const N: usize, const M: usize, const E: usize, const I: usize>(
        &mut self,
        node: &mut Node<D, N, M, E, I>,
        now: u32,
    ) -> NodeTick<D> {
        self.deliver(node, now);
        let tick = node.tick(now);
        self.record(node, &tick);
        Self::take_frames(node);
        tick
    }

    /// The frames scripted for tick `now` (and any still due) into `node`.
    pub fn deliver<
        const D: usize,
        const N: usize,
        const M: usize,
        const E: usize,
        const I: usize,
    >(
        &mut self,
        node: &mut Node<D, N, M, E, I>,
        now: u32,
    ) {
        while let Some(frame) = self.frames.next_if(|f| f.tick <= now) {
            node.receive(frame.id, frame.data, now);
        }
    }

    /// After `node`'s tick: hashes its command (if the policy ran) and every
    /// frame it has queued, leaving them queued. This is the test's work,
    /// kept apart so that the firmware can leave it out of its measurement.
    pub fn record<
        const D: usize,
        const N: usize,
        const M: usize,
        const E: usize,
        const I: usize,
    >(
        &mut self,
        node: &Node<D, N, M, E, I>,
        tick: &NodeTick<D>,
    ) {
        if tick.ran_policy {
            let dofs = node
                .active_params()
                .map_or(0, |p| usize::from(p.shape.dofs));
            self.command_hash =
                super::hash_commands(self.command_hash, tick.command.get(..dofs).unwrap_or(&[]));
            self.policy_ticks = self.policy_ticks.saturating_add(1);
        }
        for frame in node.queued_frames() {
            self.frame_hash = hash_frame(self.frame_hash, frame.id, frame.data());
            self.frames_out = self.frames_out.saturating_add(1);
        }
    }

    /// Takes every queued frame out of `node` as a CAN driver does (read in
    /// place, then forgotten); the bus here is the hash [`Self::record`] kept.
    pub fn take_frames<
        const D: usize,
        const N: usize,
        const M: usize,
        const E: usize,
        const I: usize,
    >(
        node: &mut Node<D, N, M, E, I>,
    ) {
        while let Some(frame) = node.peek_frame() {
            core::hint::black_box(frame);
            node.frame_sent();
        }
    }

    /// Whether scripted frames remain undelivered.
    pub fn pending(&mut self) -> bool {
        self.frames.peek().is_some()
    }
}
