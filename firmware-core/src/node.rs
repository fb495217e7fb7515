//! The core node: frames in, controller actions and frames out.
//!
//! A [`Node`] owns the controller state machine (idle, loading, armed,
//! running, hold, fault), the active policy and a second, staged one, the
//! reassembly buffers of every identifier it listens to, the host-heartbeat
//! watchdog and the safety limits. The caller feeds it received frames
//! ([`Node::receive`]), calls [`Node::tick`] once per control period, and
//! sends what [`Node::pop_frame`] hands out, or, for a CAN driver whose
//! mailboxes may be full, what [`Node::peek_frame`] shows until it calls
//! [`Node::frame_sent`] (frames stay in place in the node's outbox, so a
//! 7-joint command's 16 classic frames are not copied around). The
//! identifiers it receives are [`LISTENS`] on its node number. Time is the
//! caller's tick count; the node reads no clock, allocates nothing, and no
//! frame can make it panic.
//!
//! Transitions:
//!
//! | from | event | to |
//! |---|---|---|
//! | idle, armed, hold, fault | `PolicyBegin` | loading |
//! | loading | `PolicyCommit`, image whole and valid | idle, the policy staged |
//! | loading | anything wrong with the upload | back where it was, active policy untouched |
//! | idle, hold, fault, armed | `Arm` with a staged or active policy | armed (a staged policy becomes active) |
//! | armed | `StartRollout` | running |
//! | running | the rollout's last tick | armed, `RolloutReport` sent |
//! | running | `Stop`, or no host heartbeat for `heartbeat_timeout` ticks | hold |
//! | running | a limit exceeded with [`LimitAction::Fault`] | fault |
//!
//! Entering hold or fault starts a stop ([`crate::stopping`]): every joint
//! brakes from the last command at its acceleration limit, one
//! `JointCommand` per tick, until it is at rest, then the node sends no
//! more commands (the last one, at rest, is what the robot holds). A stop
//! runs to rest whatever the node does meanwhile, until a rollout starts.
//!
//! A runner with time to spare after a tick's frames are out may call
//! [`Node::idle`]: the node then encodes the next heartbeat tick's messages
//! ahead, so that tick (which also runs the policy) costs less; the frames
//! on the bus are the same either way.
//!
//! A node booted with storage ([`Node::with_storage`]) loads the newest
//! stored policy as its active one, writes every committed upload to the
//! storage ([`crate::storage`]), and reports the stored policy in
//! `HelloAck`.

use protocol::alive::{AliveCheck, AliveCounter};
use protocol::framing::{segment_in_place, Progress, Reassembler, CRC_LEN};
use protocol::id::{can_id, parse_id, Kind};
use protocol::message::{ControllerState, FaultCode, Message, JOINTS, SCHEMA_HASH};

use crate::auth::NodeAuth;
pub use crate::auth::{AuthStats, KeySet, Security};
use crate::coupling::Observation;
use crate::exploration::Exploration;
use crate::limits::{JointLimits, LimitAction};
pub use crate::outbox::OutFrame;
use crate::outbox::Outbox;
use crate::params::PolicyParams;
use crate::phase_table::{PhaseEntry, PhaseTable};
use crate::policy::{Policy, TickOutput};
use crate::stopping;
use crate::storage::{NoStorage, PolicyStore, StorageError, StoredPolicy};
use crate::transform::DesiredState;

/// How a node behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeConfig<const D: usize> {
    /// This core's node number (0–15).
    pub node: u8,
    /// Frame size: 8 (classic CAN) or 64 (CAN FD).
    pub mtu: usize,
    /// Ticks without an accepted host heartbeat after which a running
    /// rollout goes to hold.
    pub heartbeat_timeout: u32,
    /// Ticks between the core's own heartbeats (and status messages).
    pub heartbeat_period: u32,
    /// Ticks after which a partly received message is dropped.
    pub reassembly_timeout: u32,
    /// Ticks an observation is used for after it arrived (vision samples are
    /// held between frames, as a camera's are); older ones count as missing.
    pub observation_timeout: u32,
    /// Limits per joint.
    pub limits: [JointLimits; D],
    /// What an out-of-limits command does.
    pub limit_action: LimitAction,
}

/// A node at the host tools' policy capacity ([`crate::HostPolicy`]) with an
/// upload buffer of `IMAGE` bytes: the core the trainer, the simulation and
/// the Linux runner run.
pub type HostNode<const IMAGE: usize> = Node<
    { crate::HOST_DOFS },
    { crate::HOST_KERNELS },
    { crate::HOST_COUPLING_KERNELS },
    { crate::HOST_EXT_DIMS },
    IMAGE,
>;

impl<const D: usize> NodeConfig<D> {
    /// Host heartbeat timeout of [`NodeConfig::new`]: 50 ticks (100 ms).
    pub const DEFAULT_HEARTBEAT_TIMEOUT: u32 = 50;
    /// The core's heartbeat and status period of [`NodeConfig::new`]: 100 ticks (200 ms).
    pub const DEFAULT_HEARTBEAT_PERIOD: u32 = 100;
    /// Reassembly timeout of [`NodeConfig::new`]: 50 ticks (100 ms).
    pub const DEFAULT_REASSEMBLY_TIMEOUT: u32 = 50;
    /// Observation hold of [`NodeConfig::new`]: 10 ticks (20 ms), four
    /// samples of a 200 Hz camera.
    pub const DEFAULT_OBSERVATION_TIMEOUT: u32 = 10;

    /// Node `node` on frames of `mtu` bytes with the default timeouts
    /// (`DEFAULT_…` above), no joint limits, and [`LimitAction::Clamp`]; set
    /// `limits` for a robot that relies on the core's. Override any field
    /// with struct update syntax: `NodeConfig { heartbeat_timeout: 25, ..NodeConfig::new(1, 64) }`.
    pub const fn new(node: u8, mtu: usize) -> Self {
        Self {
            node,
            mtu,
            heartbeat_timeout: Self::DEFAULT_HEARTBEAT_TIMEOUT,
            heartbeat_period: Self::DEFAULT_HEARTBEAT_PERIOD,
            reassembly_timeout: Self::DEFAULT_REASSEMBLY_TIMEOUT,
            observation_timeout: Self::DEFAULT_OBSERVATION_TIMEOUT,
            limits: [JointLimits::UNLIMITED; D],
            limit_action: LimitAction::Clamp,
        }
    }
}

/// What a node found in its storage at boot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Boot {
    /// No storage, or nothing valid stored.
    Empty,
    /// This policy was loaded and is the active one.
    Loaded(StoredPolicy),
    /// A valid slot whose image is not a policy this core can run (another
    /// capacity, say); nothing was loaded.
    NotAPolicy(StoredPolicy),
    /// The storage could not be read.
    Failed(StorageError),
}

/// The tick period a stop uses when no policy says otherwise, s.
const DEFAULT_DT: f32 = 0.002;

/// What the node did with a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeTick<const D: usize> {
    /// The controller's state after the tick.
    pub state: ControllerState,
    /// The command of this tick (hold or the policy's), limited.
    pub command: [DesiredState; D],
    /// Whether a policy tick ran.
    pub ran_policy: bool,
}

/// Control-period statistics measured by whoever runs the node's ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TimingReport {
    /// Shortest period, µs.
    pub min_us: u32,
    /// Mean period, µs.
    pub mean_us: u32,
    /// Longest period, µs.
    pub max_us: u32,
    /// 99th percentile, µs.
    pub p99_us: u32,
    /// Missed release points.
    pub overruns: u32,
}

/// Counters of what happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeStats {
    /// Frames or messages that could not be decoded.
    pub bad_frames: u32,
    /// Cyclic messages dropped as repeated or stale.
    pub stale: u32,
    /// Uploads staged.
    pub uploads_accepted: u32,
    /// Uploads refused.
    pub uploads_rejected: u32,
    /// Commands clamped into the limits.
    pub clamps: u32,
    /// Rollouts finished.
    pub rollouts: u32,
    /// Frames that did not fit the outbox.
    pub dropped_out: u32,
}

struct Upload<const IMAGE: usize> {
    id: u16,
    length: usize,
    crc: u32,
    received: usize,
    bytes: [u8; IMAGE],
    resume: ControllerState,
}

struct Rollout {
    id: u32,
    ticks: u32,
    done: u32,
    faults: u32,
}

/// What the heartbeat period's messages say: the same values give the
/// same frames.
#[derive(Clone, Copy, PartialEq)]
struct PeriodSays {
    state: ControllerState,
    tick: u32,
    timing: Option<TimingReport>,
    last_fault: FaultCode,
    /// The alive counters before them.
    counters: [AliveCounter; 4],
}

/// The most frames the heartbeat period's messages take: on classic CAN
/// one `CoreHeartbeat`, three of `Status` and five of `Timing`.
const PERIOD_FRAMES: usize = 9;

/// The heartbeat period's frames encoded ahead ([`Node::idle`]) and
/// hidden in the outbox: for which tick, saying what, and the alive
/// counters after them.
#[derive(Clone, Copy)]
struct Ahead {
    at: u32,
    says: PeriodSays,
    counters: [AliveCounter; 4],
}

/// The kinds a node receives, each with its reassembly buffer; a CAN
/// driver's acceptance filters let exactly these through for its node number.
pub const LISTENS: [Kind; 8] = [
    Kind::Stop,
    Kind::JointState,
    Kind::Observation,
    Kind::HostHeartbeat,
    Kind::Arm,
    Kind::StartRollout,
    Kind::PolicyUpload,
    Kind::Hello,
];

/// The position of `kind` in [`LISTENS`], by a `match` (a jump table)
/// rather than a search: it runs for every frame received, six a tick on
/// classic CAN. A test checks it against `LISTENS`.
fn listen_slot(kind: Kind) -> Option<usize> {
    match kind {
        Kind::Stop => Some(0),
        Kind::JointState => Some(1),
        Kind::Observation => Some(2),
        Kind::HostHeartbeat => Some(3),
        Kind::Arm => Some(4),
        Kind::StartRollout => Some(5),
        Kind::PolicyUpload => Some(6),
        Kind::Hello => Some(7),
        _ => None,
    }
}

/// Frames the node holds for sending: three 7-joint commands on classic CAN.
pub const OUTBOX: usize = 48;

/// The send buffer: the largest outgoing message (160 bytes), its secured
/// trailer and its CRC.
const SEND_BUF: usize = 160 + protocol::secoc::MAX_TRAILER + CRC_LEN;

/// Reassembly buffer size: the largest incoming message plus its CRC.
const REASSEMBLY: usize = 96;

/// A core node with a policy of capacity `D, N, M, E`, an upload buffer of
/// `IMAGE` bytes, and the policy storage `S` (none by default).
pub struct Node<
    const D: usize,
    const N: usize,
    const M: usize,
    const E: usize,
    const IMAGE: usize,
    S = NoStorage,
> {
    config: NodeConfig<D>,
    state: ControllerState,
    active: Option<Policy<D, N, M, E>>,
    staged: Option<Policy<D, N, M, E>>,
    upload: Upload<IMAGE>,
    reassembly: [Reassembler<REASSEMBLY>; 8],
    host: AliveCheck,
    observation_alive: AliveCheck,
    last_host_heartbeat: u32,
    observation: Option<(Observation<E>, u32)>,
    rollout: Option<Rollout>,
    last_command: [DesiredState; D],
    counters: [AliveCounter; 4],
    timing: Option<TimingReport>,
    last_fault: FaultCode,
    outbox: Outbox<OUTBOX>,
    stats: NodeStats,
    /// Dofs of the last command sent, the ones a stop brakes.
    command_dofs: usize,
    /// A stop in progress: the tick number of its next command.
    stop: Option<u32>,
    storage: S,
    stored: Option<StoredPolicy>,
    boot: Boot,
    auth: NodeAuth,
    ahead: Option<Ahead>,
}

impl<const D: usize, const N: usize, const M: usize, const E: usize, const IMAGE: usize, S>
    core::fmt::Debug for Node<D, N, M, E, IMAGE, S>
{
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Node")
            .field("state", &self.state)
            .field("stats", &self.stats)
            .finish()
    }
}

impl<const D: usize, const N: usize, const M: usize, const E: usize, const IMAGE: usize>
    Node<D, N, M, E, IMAGE, NoStorage>
{
    /// An idle node without a policy or storage, speaking the
    /// unauthenticated protocol.
    pub fn new(config: NodeConfig<D>) -> Self {
        Self::empty(config, NoStorage)
    }

    /// An idle node without a policy or storage that authenticates as
    /// `security` says ([`crate::auth`]).
    pub fn with_security(config: NodeConfig<D>, security: Security) -> Self {
        Self::empty_secured(config, NoStorage, security)
    }
}

impl<
        const D: usize,
        const N: usize,
        const M: usize,
        const E: usize,
        const IMAGE: usize,
        S: PolicyStore,
    > Node<D, N, M, E, IMAGE, S>
{
    /// An idle node that keeps its policy in `storage`, with the newest
    /// stored policy, if any, loaded as the active one ([`Node::boot`] says
    /// what happened); every committed upload is stored.
    pub fn with_storage(config: NodeConfig<D>, storage: S) -> Self {
        let mut node = Self::empty(config, storage);
        node.load_stored();
        node
    }

    /// Loads the newest stored policy as the active one, as
    /// [`Node::with_storage`] does; for a node built in place (a firmware's
    /// `static` or `main` frame) with [`Node::empty`], which saves the copy
    /// of the node a returned value can cost on a microcontroller's stack.
    #[inline(always)]
    pub fn load_stored(&mut self) -> Boot {
        self.boot = self.load();
        self.boot
    }

    #[inline(always)]
    fn load(&mut self) -> Boot {
        let found = match self.storage.load(&mut self.upload.bytes) {
            Ok(Some(found)) => found,
            Ok(None) => return Boot::Empty,
            Err(e) => return Boot::Failed(e),
        };
        let (stored, len) = found;
        if self.stage(len).is_err() {
            return Boot::NotAPolicy(stored);
        }
        // Swapped in place, as `Arm` does: no third policy on the stack.
        core::mem::swap(&mut self.active, &mut self.staged);
        self.staged = None;
        self.stored = Some(stored);
        Boot::Loaded(stored)
    }

    /// Decodes and validates the first `len` bytes of the upload buffer
    /// into the staged policy: the commit's work and the boot's load.
    /// Not inlined, so that its parameters and policy share one frame
    /// below the caller's instead of one copy each in it (on the
    /// Cortex-M4F the caller is `main`, whose frame lives as long as the
    /// node).
    #[inline(always)]
    fn stage(&mut self, len: usize) -> Result<(), FaultCode> {
        let image = self.upload.bytes.get(..len).unwrap_or(&[]);
        // `let … else` rather than combinators or `match`: each of
        // those can keep its own copy of the parameters on the stack.
        let Ok(params) = PolicyParams::<D, N, M, E>::decode_image(image) else {
            return Err(FaultCode::UploadInvalid);
        };
        let Ok(policy) = Policy::new(params) else {
            return Err(FaultCode::UploadInvalid);
        };
        self.staged = Some(policy);
        Ok(())
    }

    /// What the node found in its storage at boot.
    pub fn boot(&self) -> Boot {
        self.boot
    }

    /// The newest policy in storage (loaded at boot or stored since), as
    /// `HelloAck` reports it.
    pub fn stored(&self) -> Option<StoredPolicy> {
        self.stored
    }

    /// An idle node without a policy that will keep its policy in
    /// `storage`, speaking the unauthenticated protocol; nothing is loaded
    /// until [`Node::load_stored`].
    pub fn empty(config: NodeConfig<D>, storage: S) -> Self {
        Self::empty_secured(config, storage, Security::Insecure)
    }

    /// [`Node::empty`], authenticating as `security` says ([`crate::auth`]).
    pub fn empty_secured(config: NodeConfig<D>, storage: S, security: Security) -> Self {
        Self {
            auth: NodeAuth::new(security, config.mtu),
            config,
            state: ControllerState::Idle,
            active: None,
            staged: None,
            upload: Upload {
                id: 0,
                length: 0,
                crc: 0,
                received: 0,
                bytes: [0; IMAGE],
                resume: ControllerState::Idle,
            },
            reassembly: core::array::from_fn(|_| Reassembler::new()),
            host: AliveCheck::new(16),
            observation_alive: AliveCheck::new(16),
            last_host_heartbeat: 0,
            observation: None,
            rollout: None,
            last_command: [DesiredState::default(); D],
            counters: [AliveCounter::default(); 4],
            timing: None,
            last_fault: FaultCode::None,
            outbox: Outbox::new(),
            stats: NodeStats::default(),
            command_dofs: 0,
            stop: None,
            storage,
            stored: None,
            boot: Boot::Empty,
            ahead: None,
        }
    }

    /// The controller's state.
    pub fn state(&self) -> ControllerState {
        self.state
    }

    /// What happened so far.
    pub fn stats(&self) -> NodeStats {
        self.stats
    }

    /// What the authentication accepted and refused so far.
    pub fn auth_stats(&self) -> AuthStats {
        self.auth.stats
    }

    /// The authenticated session's number, once a `Hello` was accepted.
    pub fn session(&self) -> Option<u32> {
        self.auth.session()
    }

    /// The active policy's parameters.
    pub fn active_params(&self) -> Option<&PolicyParams<D, N, M, E>> {
        self.active.as_ref().map(|p| p.params())
    }

    /// The staged policy's parameters, waiting to be armed.
    pub fn staged_params(&self) -> Option<&PolicyParams<D, N, M, E>> {
        self.staged.as_ref().map(|p| p.params())
    }

    /// Whether a validated policy waits to be armed.
    pub fn has_staged(&self) -> bool {
        self.staged.is_some()
    }

    /// Takes the runner's timing figures; they go out with every status.
    pub fn set_timing(&mut self, timing: TimingReport) {
        self.timing = Some(timing);
    }

    /// Holds position now (a clean stop, e.g. on SIGTERM): a running or
    /// armed controller goes to hold, braking to rest first.
    pub fn hold(&mut self) {
        if matches!(
            self.state,
            ControllerState::Running | ControllerState::Armed
        ) {
            self.enter(ControllerState::Hold);
        }
    }

    /// Whether a stop is still braking the joints to rest.
    pub fn stopping(&self) -> bool {
        self.stop.is_some()
    }

    /// The tick period of the joints' motion: the active policy's.
    fn dt(&self) -> f32 {
        self.active
            .as_ref()
            .map_or(DEFAULT_DT, |p| p.params().constants.dt)
    }

    /// Goes to hold or fault, starting a stop from the last command sent
    /// (its acceleration replaced by the braking one).
    fn enter(&mut self, state: ControllerState) {
        self.state = state;
        if self.command_dofs == 0 {
            return;
        }
        let dt = self.dt();
        for (c, limit) in self.last_command.iter_mut().zip(&self.config.limits) {
            *c = stopping::start(c, limit, dt);
        }
        let dofs = self.command_dofs;
        if self.last_command.iter().take(dofs).all(stopping::at_rest) {
            return;
        }
        if self.stop.is_none() {
            self.stop = Some(self.rollout.as_ref().map_or(0, |r| r.done));
        }
    }

    /// One tick of a stop in progress: every joint one braking step on,
    /// the command sent; the stop ends once every joint is at rest.
    fn stop_tick(&mut self) {
        let Some(tick) = self.stop else {
            return;
        };
        let dt = self.dt();
        let dofs = self.command_dofs;
        for (c, limit) in self.last_command.iter_mut().zip(&self.config.limits) {
            *c = stopping::step(c, limit, dt);
        }
        let command = self.last_command;
        self.send_command(tick, &command, dofs);
        let rest = command.iter().take(dofs).all(stopping::at_rest);
        self.stop = (!rest).then_some(tick.wrapping_add(1));
    }

    /// The next frame to send, taken out of the node.
    pub fn pop_frame(&mut self) -> Option<OutFrame> {
        let frame = self.outbox.front().copied();
        self.outbox.discard_front();
        frame
    }

    /// The next frame to send, left in the node until [`Node::frame_sent`]:
    /// a CAN driver whose mailboxes are full keeps it there for later.
    pub fn peek_frame(&self) -> Option<&OutFrame> {
        self.outbox.front()
    }

    /// Every frame waiting to be sent, oldest first, left in the node.
    pub fn queued_frames(&self) -> impl Iterator<Item = &OutFrame> + '_ {
        self.outbox.iter()
    }

    /// The frame [`Node::peek_frame`] showed is on its way; forget it.
    pub fn frame_sent(&mut self) {
        self.outbox.discard_front();
    }

    fn send(&mut self, message: &Message<'_>) {
        // One buffer: the message, then (secured) its trailer in place,
        // then the CRC that the segmentation appends in place.
        let mut buf = [0u8; SEND_BUF];
        let id = can_id(message.kind(), self.config.node);
        let sealed = match buf
            .get_mut(..160)
            .map(|b| message.encode(b).map(|m| m.len()))
        {
            Some(Ok(len)) => self.auth.seal(message.kind(), id, &mut buf, len).ok(),
            _ => None,
        };
        let Some(len) = sealed else {
            self.stats.dropped_out = self.stats.dropped_out.saturating_add(1);
            return;
        };
        let outbox = &mut self.outbox;
        let stats = &mut self.stats;
        let result = segment_in_place(&mut buf, len, self.config.mtu, |head, body| {
            if outbox.push_parts(id, head, body) {
                stats.dropped_out = stats.dropped_out.saturating_add(1);
            }
        });
        if result.is_err() {
            self.stats.dropped_out = self.stats.dropped_out.saturating_add(1);
        }
    }

    fn fault(&mut self, code: FaultCode, detail: u32) {
        self.last_fault = code;
        self.send(&Message::Fault { code, detail });
    }

    /// Takes one received `embedded_can` frame at tick `now` (extended and
    /// remote frames are not the protocol's and are ignored).
    pub fn receive_frame<F: embedded_can::Frame>(&mut self, frame: &F, now: u32) {
        if let (embedded_can::Id::Standard(id), false) = (frame.id(), frame.is_remote_frame()) {
            self.receive(id.as_raw(), frame.data(), now);
        }
    }

    /// Takes one received frame, by identifier and data bytes, at tick `now`.
    pub fn receive(&mut self, id: u16, data: &[u8], now: u32) {
        let Some((kind, node)) = parse_id(id) else {
            return;
        };
        if node != self.config.node {
            return;
        }
        let Some(slot) = listen_slot(kind) else {
            return;
        };
        // The message is copied out of its reassembler (which `handle`
        // cannot borrow beside the node) only once it is complete: the
        // buffer is not even cleared for the frames before.
        let (message_bytes, len) = match self.reassembly.get_mut(slot).map(|r| r.push(data, now)) {
            Some(Ok(Progress::Complete(bytes))) => {
                let mut message_bytes = [0u8; REASSEMBLY];
                let n = bytes.len().min(REASSEMBLY);
                if let (Some(dst), Some(src)) = (message_bytes.get_mut(..n), bytes.get(..n)) {
                    dst.copy_from_slice(src);
                }
                (message_bytes, n)
            }
            Some(Ok(Progress::Partial)) => return,
            _ => {
                self.stats.bad_frames = self.stats.bad_frames.saturating_add(1);
                return;
            }
        };
        let bytes = message_bytes.get(..len).unwrap_or(&[]);
        let bytes = match self.auth.open(kind, id, bytes) {
            Ok(n) => bytes.get(..n).unwrap_or(&[]),
            Err(_) => {
                // Counted by the authentication; a core without a key says
                // why it refuses a command (not the cyclic streams, which
                // would flood the bus with faults).
                if self.auth.lacks_key()
                    && matches!(
                        kind,
                        Kind::Hello | Kind::Arm | Kind::StartRollout | Kind::PolicyUpload
                    )
                {
                    self.fault(
                        FaultCode::UnexpectedMessage,
                        crate::auth::FAULT_DETAIL_NO_KEY,
                    );
                }
                return;
            }
        };
        match Message::decode(kind, bytes) {
            Ok(message) => self.handle(message, now),
            Err(_) => self.stats.bad_frames = self.stats.bad_frames.saturating_add(1),
        }
    }

    fn reject_upload(&mut self, error: FaultCode) {
        self.stats.uploads_rejected = self.stats.uploads_rejected.saturating_add(1);
        let upload = self.upload.id;
        self.state = self.upload.resume;
        self.send(&Message::PolicyResult { upload, error });
    }

    fn handle(&mut self, message: Message<'_>, now: u32) {
        use ControllerState as S;
        match message {
            Message::Hello { protocol, schema } => {
                let capacity = Policy::<D, N, M, E>::CAPACITY;
                let version = self.auth.version();
                self.send(&Message::HelloAck {
                    protocol: version,
                    schema: SCHEMA_HASH,
                    capacity,
                    stored: self.stored,
                });
                if protocol != version || schema != SCHEMA_HASH {
                    self.fault(FaultCode::VersionMismatch, u32::from(protocol));
                }
            }
            Message::HostHeartbeat { counter } => {
                if self.host.check(counter).accepted() {
                    self.last_host_heartbeat = now;
                } else {
                    self.stats.stale = self.stats.stale.saturating_add(1);
                }
            }
            Message::Observation {
                counter,
                position,
                velocity,
            } => {
                if self.observation_alive.check(counter).accepted() {
                    let mut o = Observation::new([0.0; E], [0.0; E]);
                    for (dst, src) in o.position.iter_mut().zip(position) {
                        *dst = src;
                    }
                    for (dst, src) in o.velocity.iter_mut().zip(velocity) {
                        *dst = src;
                    }
                    self.observation = Some((o, now));
                } else {
                    self.stats.stale = self.stats.stale.saturating_add(1);
                }
            }
            Message::Stop => {
                if matches!(self.state, S::Running | S::Armed) {
                    self.enter(S::Hold);
                }
            }
            Message::PolicyBegin {
                upload,
                length,
                crc,
            } => {
                if self.state == S::Running {
                    self.fault(FaultCode::UnexpectedMessage, u32::from(upload));
                    return;
                }
                let resume = if self.state == S::Loading {
                    self.upload.resume
                } else {
                    self.state
                };
                self.upload.id = upload;
                self.upload.resume = resume;
                if length as usize > IMAGE {
                    self.reject_upload(FaultCode::UploadInvalid);
                    return;
                }
                self.upload.length = length as usize;
                self.upload.crc = crc;
                self.upload.received = 0;
                self.auth.image_begin(upload, length);
                self.state = S::Loading;
            }
            Message::PolicyData {
                upload,
                offset,
                bytes,
            } => {
                if self.state != S::Loading || upload != self.upload.id {
                    return;
                }
                let start = offset as usize;
                let end = start.saturating_add(bytes.len());
                let received = self.upload.received;
                if start < received && end <= received {
                    // A repeated chunk already written: harmless, ignore it.
                    return;
                }
                match self.upload.bytes.get_mut(start..end) {
                    Some(dst) if start == received && end <= self.upload.length => {
                        dst.copy_from_slice(bytes);
                        self.upload.received = end;
                        self.auth.image_data(bytes);
                    }
                    _ => self.reject_upload(FaultCode::UploadIncomplete),
                }
            }
            Message::PolicyCommit { upload } => {
                if self.state != S::Loading || upload != self.upload.id {
                    return;
                }
                if self.upload.received != self.upload.length {
                    self.reject_upload(FaultCode::UploadIncomplete);
                    return;
                }
                // Secured: the image as a whole must carry the host's tag.
                if !self.auth.image_verified() {
                    self.reject_upload(FaultCode::UploadInvalid);
                    return;
                }
                let image = self.upload.bytes.get(..self.upload.length).unwrap_or(&[]);
                if protocol::crc::crc32(image) != self.upload.crc {
                    self.reject_upload(FaultCode::UploadCrc);
                    return;
                }
                if let Err(code) = self.stage(self.upload.length) {
                    self.reject_upload(code);
                    return;
                }
                self.stats.uploads_accepted = self.stats.uploads_accepted.saturating_add(1);
                self.state = match self.upload.resume {
                    S::Loading | S::Running => S::Idle,
                    other => other,
                };
                self.send(&Message::PolicyResult {
                    upload,
                    error: FaultCode::None,
                });
                self.persist();
            }
            Message::Arm => {
                if matches!(self.state, S::Running | S::Loading) {
                    self.fault(FaultCode::UnexpectedMessage, 0);
                    return;
                }
                if self.staged.is_some() {
                    // Swapped in place: no third policy on the stack.
                    core::mem::swap(&mut self.active, &mut self.staged);
                    self.staged = None;
                }
                match self.active.as_mut() {
                    Some(p) => {
                        p.reset();
                        self.state = S::Armed;
                        self.last_fault = FaultCode::None;
                    }
                    None => self.fault(FaultCode::UnexpectedMessage, 1),
                }
            }
            Message::StartRollout {
                rollout,
                ticks,
                seed,
                sigma,
            } => {
                if self.state != S::Armed {
                    self.fault(FaultCode::UnexpectedMessage, rollout);
                    return;
                }
                let Some(p) = self.active.as_mut() else {
                    return;
                };
                let exploration = (sigma > 0.0).then_some(Exploration { seed, sigma });
                if !p.set_exploration(exploration) {
                    self.fault(FaultCode::UnexpectedMessage, rollout);
                    return;
                }
                p.reset();
                // The vision stream runs on across rollouts (its counter
                // too); an observation that arrived with this message is used.
                self.last_host_heartbeat = now;
                self.stop = None;
                self.rollout = Some(Rollout {
                    id: rollout,
                    ticks,
                    done: 0,
                    faults: 0,
                });
                self.state = S::Running;
            }
            _ => {}
        }
    }

    /// Writes the committed upload's image to the storage; a failure is
    /// reported as a fault (the policy stays staged for this power cycle).
    fn persist(&mut self) {
        let seal = self.auth.take_seal();
        let image = self.upload.bytes.get(..self.upload.length).unwrap_or(&[]);
        match self.storage.store_sealed(image, seal.as_ref()) {
            Ok(Some(stored)) => self.stored = Some(stored),
            Ok(None) => {}
            Err(e) => self.fault(FaultCode::StorageFailed, e.code()),
        }
    }

    fn hold_command(&self) -> [DesiredState; D] {
        let mut c = self.last_command;
        for d in c.iter_mut() {
            d.velocity = 0.0;
            d.acceleration = 0.0;
        }
        c
    }

    fn send_command(&mut self, tick: u32, command: &[DesiredState; D], dofs: usize) {
        let mut position = [0.0; JOINTS];
        let mut velocity = [0.0; JOINTS];
        let mut acceleration = [0.0; JOINTS];
        // Zipped rather than indexed: no bounds check per joint.
        let joints = position
            .iter_mut()
            .zip(velocity.iter_mut())
            .zip(acceleration.iter_mut());
        for (d, ((p, v), a)) in command.iter().zip(joints).take(dofs) {
            *p = d.position;
            *v = d.velocity;
            *a = d.acceleration;
        }
        let counter = self.counters.get_mut(0).map_or(0, |c| c.advance());
        self.send(&Message::JointCommand {
            counter,
            tick,
            dofs: dofs as u8,
            position,
            velocity,
            acceleration,
        });
    }

    fn is_period_tick(&self, now: u32) -> bool {
        self.config.heartbeat_period > 0 && now % self.config.heartbeat_period == 0
    }

    /// What the heartbeat period's messages would say if sent now.
    fn period_says(&self) -> PeriodSays {
        PeriodSays {
            state: self.state,
            tick: self.rollout.as_ref().map_or(0, |r| r.done),
            timing: self.timing,
            last_fault: self.last_fault,
            counters: self.counters,
        }
    }

    /// The heartbeat period's messages of tick `now`: those encoded ahead
    /// if they still say what the node says and nothing was queued since
    /// (shown as they are), else encoded now. Not inlined: the control
    /// tick's code stays as small as before (the firmware's flash).
    #[inline(never)]
    fn period(&mut self, now: u32) {
        let says = self.period_says();
        match self.ahead.take() {
            Some(a) if a.at == now && a.says == says && self.outbox.reveal() => {
                self.counters = a.counters;
            }
            _ => {
                self.outbox.drop_hidden();
                self.send_period();
            }
        }
    }

    /// The heartbeat period's messages: `CoreHeartbeat`, `Status` and,
    /// with timing figures, `Timing`.
    fn send_period(&mut self) {
        let counter = self.counters.get_mut(1).map_or(0, |c| c.advance());
        self.send(&Message::CoreHeartbeat {
            counter,
            state: self.state,
        });
        let counter = self.counters.get_mut(2).map_or(0, |c| c.advance());
        let tick = self.rollout.as_ref().map_or(0, |r| r.done);
        let overruns = self.timing.map_or(0, |t| t.overruns);
        self.send(&Message::Status {
            counter,
            state: self.state,
            tick,
            overruns,
            last_fault: self.last_fault,
        });
        if let Some(t) = self.timing {
            let counter = self.counters.get_mut(3).map_or(0, |c| c.advance());
            self.send(&Message::Timing {
                counter,
                min_us: t.min_us,
                mean_us: t.mean_us,
                max_us: t.max_us,
                p99_us: t.p99_us,
                overruns: t.overruns,
            });
        }
    }

    /// Work of the next tick done now, in the idle time after tick `now`
    /// (its command is out): a runner with time to spare before the next
    /// release point may call it, one without need not, and what the node
    /// sends is the same either way. For now that is the heartbeat
    /// period's messages of tick `now + 1`, encoded into the outbox behind
    /// the frames waiting there, hidden until that tick shows them, if the
    /// node then still says what they say and nothing was queued since
    /// (else it drops them and encodes anew). On the Cortex-M4F that takes
    /// the ~460 instructions by which a heartbeat tick stood out.
    #[inline(never)]
    pub fn idle(&mut self, now: u32) {
        let next = now.wrapping_add(1);
        if !self.is_period_tick(next)
            || self.ahead.is_some()
            || !self.outbox.has_room(PERIOD_FRAMES)
        {
            return;
        }
        let says = self.period_says();
        let dropped = self.stats.dropped_out;
        let queued = self.outbox.len();
        // None of these kinds is sealed: encoding them ahead draws no
        // freshness value.
        self.send_period();
        let counters = self.counters;
        self.counters = says.counters;
        if self.stats.dropped_out != dropped {
            // Not expected (the room is checked, the messages are bounded);
            // should one be lost, leave no trace: the tick encodes anew.
            self.outbox.hide_from(queued);
            self.outbox.drop_hidden();
            self.stats.dropped_out = dropped;
            return;
        }
        self.outbox.hide_from(queued);
        self.ahead = Some(Ahead {
            at: next,
            says,
            counters,
        });
    }

    /// One control period at tick `now`.
    pub fn tick(&mut self, now: u32) -> NodeTick<D> {
        self.tick_with(now, |policy, seen, out| {
            policy.tick_into(seen, crate::phase_table::NO_TABLE, out)
        })
    }

    /// [`Node::tick`] with the active policy's kernel activations replayed
    /// from `table` where it holds them for this policy
    /// ([`Policy::tick_replaying`]): the same commands and frames, bit for
    /// bit, for any table. The table is built outside the tick from
    /// [`Node::active_policy`] with [`Policy::phase_table`] (on a Linux
    /// core, whose memory holds a movement's table).
    pub fn tick_replaying<V, I>(&mut self, now: u32, table: &PhaseTable<V, I>) -> NodeTick<D>
    where
        V: AsRef<[f32]>,
        I: AsRef<[PhaseEntry]>,
    {
        self.tick_with(now, |policy, seen, out| {
            policy.tick_into(seen, Some(table), out)
        })
    }

    /// The policy a rollout runs, once one is armed.
    pub fn active_policy(&self) -> Option<&Policy<D, N, M, E>> {
        self.active.as_ref()
    }

    #[inline(always)]
    fn tick_with(
        &mut self,
        now: u32,
        step: impl FnOnce(&mut Policy<D, N, M, E>, Option<&Observation<E>>, &mut TickOutput<D>),
    ) -> NodeTick<D> {
        use ControllerState as S;
        for r in self.reassembly.iter_mut() {
            r.expire(now, self.config.reassembly_timeout);
        }
        if self.state == S::Running
            && now.wrapping_sub(self.last_host_heartbeat) > self.config.heartbeat_timeout
        {
            self.enter(S::Hold);
            self.fault(FaultCode::HeartbeatLost, now);
        }
        if self.is_period_tick(now) {
            self.period(now);
        }
        let mut ran_policy = false;
        let running = self.state == S::Running && self.active.is_some() && self.rollout.is_some();
        // A running tick writes the policy's dofs of the command over the
        // last one (a clamp falls back to its position, the hold's); only
        // the dofs past them are held, their velocity and acceleration
        // zeroed below.
        let mut command = if running {
            self.last_command
        } else {
            self.hold_command()
        };
        if self.state == S::Running {
            if let (Some(policy), Some(rollout)) = (self.active.as_mut(), self.rollout.as_mut()) {
                let timeout = self.config.observation_timeout;
                let seen = self
                    .observation
                    .as_ref()
                    .filter(|(_, at)| now.wrapping_sub(*at) <= timeout)
                    .map(|(o, _)| o);
                let mut out = TickOutput::default();
                step(policy, seen, &mut out);
                let dofs = usize::from(policy.shape().dofs);
                for c in command.iter_mut().skip(dofs) {
                    c.velocity = 0.0;
                    c.acceleration = 0.0;
                }
                let mut exceeded = None;
                for (k, ((c, d), limit)) in command
                    .iter_mut()
                    .zip(&out.desired)
                    .zip(&self.config.limits)
                    .enumerate()
                    .take(dofs)
                {
                    if limit.admits(d) {
                        *c = *d;
                    } else {
                        rollout.faults = rollout.faults.saturating_add(1);
                        *c = limit.clamp(d, c.position);
                        exceeded = exceeded.or(Some(k));
                    }
                }
                ran_policy = true;
                let tick = rollout.done;
                rollout.done = rollout.done.saturating_add(1);
                let finished = rollout.done >= rollout.ticks;
                let report = (rollout.id, rollout.done, rollout.faults);
                self.last_command = command;
                self.command_dofs = dofs;
                if let Some(k) = exceeded {
                    self.stats.clamps = self.stats.clamps.saturating_add(1);
                    if self.config.limit_action == LimitAction::Fault {
                        // The stop starts from the clamped command, which is
                        // sent with the braking acceleration.
                        self.enter(S::Fault);
                        self.fault(FaultCode::LimitExceeded, k as u32);
                        command = self.last_command;
                        if self.stop.is_some() {
                            // This tick's command is the stop's first.
                            self.stop = Some(tick.wrapping_add(1));
                        }
                    }
                }
                self.send_command(tick, &command, dofs);
                if finished && self.state == S::Running {
                    self.state = S::Armed;
                    self.stats.rollouts = self.stats.rollouts.saturating_add(1);
                    self.send(&Message::RolloutReport {
                        rollout: report.0,
                        ticks: report.1,
                        faults: report.2,
                        overruns: self.timing.map_or(0, |t| t.overruns),
                    });
                    if let Some(p) = self.active.as_mut() {
                        p.reset();
                    }
                }
            }
        }
        if !ran_policy && self.stop.is_some() && self.state != S::Running {
            self.stop_tick();
            command = self.last_command;
        }
        NodeTick {
            state: self.state,
            command,
            ran_policy,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_listen_slots_are_the_positions_in_listens() {
        for code in 0..=0x7Fu8 {
            let Some(kind) = Kind::from_code(code) else {
                continue;
            };
            assert_eq!(
                listen_slot(kind),
                LISTENS.iter().position(|k| *k == kind),
                "{kind:?}"
            );
        }
    }
}
