//! The messages between the host trainer, the core and the robot.
//!
//! Each message is a variant of [`Message`], postcard-encoded (the variant's
//! index as a varint, then its fields in order; `f32` as 4 bytes little
//! endian, integers as varints, see postcard's wire specification), and sent
//! on the CAN identifier of its [`Kind`]. The set is append-only: new
//! variants go at the end and [`SCHEMA_HASH`] changes with any change, so a
//! peer with another schema is refused at the handshake.
//!
//! Cyclic messages (heartbeats, observations, joint commands and states,
//! status) carry an alive counter ([`crate::alive`]).

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use crate::id::Kind;
use crate::policy::PolicyShape;

/// Dofs a joint message carries.
pub const JOINTS: usize = 8;

/// The controller's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, MaxSize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ControllerState {
    /// No policy, or waiting for one to be armed.
    Idle,
    /// Receiving a policy upload.
    Loading,
    /// Ready to start a rollout.
    Armed,
    /// Running a rollout.
    Running,
    /// Holding position (host lost, stop, or the end of a rollout).
    Hold,
    /// Stopped by a fault; needs a new arm.
    Fault,
}

/// A policy a core keeps in non-volatile storage, as its HelloAck reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, MaxSize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StoredPolicy {
    /// The storage's sequence number of the commit, counting from 1.
    pub sequence: u32,
    /// CRC-32 of the stored image: the `crc` its upload's `PolicyBegin` carried.
    pub image_crc: u32,
}

/// Why the core faulted or refused something.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, MaxSize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FaultCode {
    /// No fault.
    None,
    /// The host's heartbeat stopped during a rollout.
    HeartbeatLost,
    /// A joint limit was exceeded with the fault policy in force.
    LimitExceeded,
    /// A command would have been non-finite.
    NonFinite,
    /// A message arrived that the current state does not accept.
    UnexpectedMessage,
    /// A frame or message could not be decoded.
    BadMessage,
    /// The uploaded policy's CRC did not match.
    UploadCrc,
    /// The uploaded policy did not fit or failed validation.
    UploadInvalid,
    /// The upload's bytes did not arrive in order or completely.
    UploadIncomplete,
    /// The peer speaks another protocol version or schema.
    VersionMismatch,
    /// A committed policy was staged but could not be written to storage
    /// (the detail says why); it is lost at the next power cycle.
    StorageFailed,
}

/// A message on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Message<'a> {
    /// Host → core: protocol version and schema hash.
    Hello {
        /// [`crate::PROTOCOL_VERSION`].
        protocol: u16,
        /// [`SCHEMA_HASH`].
        schema: u32,
    },
    /// Core → host: its version, schema, policy capacity and the policy it
    /// keeps in non-volatile storage.
    HelloAck {
        /// The core's protocol version.
        protocol: u16,
        /// The core's schema hash.
        schema: u32,
        /// The largest policy the core holds.
        capacity: PolicyShape,
        /// The newest policy in the core's storage (loaded at boot or stored
        /// since); `None` for a core without storage or with nothing stored.
        stored: Option<StoredPolicy>,
    },
    /// Host → core: a policy image of `length` bytes with CRC-32 `crc` follows.
    PolicyBegin {
        /// Upload number, echoed in the result.
        upload: u16,
        /// Bytes of the image.
        length: u32,
        /// CRC-32 of the whole image.
        crc: u32,
    },
    /// Host → core: bytes of the image at `offset`.
    PolicyData {
        /// Upload number.
        upload: u16,
        /// Offset of these bytes in the image.
        offset: u32,
        /// The bytes (at most [`POLICY_CHUNK`]).
        #[serde(borrow)]
        bytes: &'a [u8],
    },
    /// Host → core: the image is complete; check and stage it.
    PolicyCommit {
        /// Upload number.
        upload: u16,
    },
    /// Core → host: the verdict on an upload.
    PolicyResult {
        /// Upload number.
        upload: u16,
        /// `None` if the policy was accepted and staged.
        error: FaultCode,
    },
    /// Host → core: make the staged policy active and get ready.
    Arm,
    /// Host → core: start a rollout.
    StartRollout {
        /// Rollout number, echoed in the report.
        rollout: u32,
        /// Ticks to run.
        ticks: u32,
        /// Seed of per-step exploration noise.
        seed: u64,
        /// Its σ (0 for none).
        sigma: f32,
    },
    /// Host → core: stop and hold.
    Stop,
    /// Host → core: the host is alive.
    HostHeartbeat {
        /// Alive counter.
        counter: u8,
    },
    /// Core → host: the core is alive.
    CoreHeartbeat {
        /// Alive counter.
        counter: u8,
        /// The controller's state.
        state: ControllerState,
    },
    /// Vision → core: the perceived object relative to the effector.
    Observation {
        /// Alive counter.
        counter: u8,
        /// Position.
        position: [f32; 3],
        /// Velocity.
        velocity: [f32; 3],
    },
    /// Core → robot: the desired state of this tick.
    JointCommand {
        /// Alive counter.
        counter: u8,
        /// Tick of the rollout.
        tick: u32,
        /// Joints used.
        dofs: u8,
        /// Desired positions.
        position: [f32; JOINTS],
        /// Desired velocities.
        velocity: [f32; JOINTS],
        /// Desired accelerations.
        acceleration: [f32; JOINTS],
    },
    /// Robot → core: the measured state.
    JointState {
        /// Alive counter.
        counter: u8,
        /// Tick the state belongs to.
        tick: u32,
        /// Joints used.
        dofs: u8,
        /// Positions.
        position: [f32; JOINTS],
        /// Velocities.
        velocity: [f32; JOINTS],
    },
    /// Core → host: controller status.
    Status {
        /// Alive counter.
        counter: u8,
        /// The controller's state.
        state: ControllerState,
        /// Ticks of the current rollout.
        tick: u32,
        /// Deadline overruns so far.
        overruns: u32,
        /// The last fault.
        last_fault: FaultCode,
    },
    /// Core → host: a finished rollout.
    RolloutReport {
        /// Rollout number.
        rollout: u32,
        /// Ticks run.
        ticks: u32,
        /// Limit clamps and held observations.
        faults: u32,
        /// Deadline overruns.
        overruns: u32,
    },
    /// Core → host: a fault.
    Fault {
        /// What.
        code: FaultCode,
        /// Extra detail (e.g. the joint).
        detail: u32,
    },
    /// Core → host: statistics of the measured control period since start.
    Timing {
        /// Alive counter.
        counter: u8,
        /// Shortest period, µs.
        min_us: u32,
        /// Mean period, µs.
        mean_us: u32,
        /// Longest period, µs.
        max_us: u32,
        /// 99th percentile, µs.
        p99_us: u32,
        /// Missed release points.
        overruns: u32,
    },
}

/// Largest image chunk of one [`Message::PolicyData`].
pub const POLICY_CHUNK: usize = 48;

/// Hash of the message schema: CRC-32 of a description of every message and
/// field, in order, and of what a [`Message::StartRollout`]'s `seed` names:
/// the exploration noise the core draws and a learner replays from that
/// seed (PCG32 on the stream `"mp_noise"`, normal deviates by a 128-layer
/// ziggurat with a 24-bit magnitude, `firmware_core::exploration`). Any
/// change to either changes it, so a host that would replay another stream
/// than the core draws is refused at Hello.
pub const SCHEMA_HASH: u32 = crate::crc::crc32_const(
    b"Hello{protocol:u16,schema:u32};HelloAck{protocol:u16,schema:u32,capacity:PolicyShape{dofs:u8,kernels:u16,coupling_kernels:u16,ext_dims:u8},\
stored:Option<StoredPolicy{sequence:u32,image_crc:u32}>};\
PolicyBegin{upload:u16,length:u32,crc:u32};PolicyData{upload:u16,offset:u32,bytes:[u8]};PolicyCommit{upload:u16};\
PolicyResult{upload:u16,error:FaultCode};Arm;StartRollout{rollout:u32,ticks:u32,seed:u64,sigma:f32};Stop;\
HostHeartbeat{counter:u8};CoreHeartbeat{counter:u8,state:ControllerState};Observation{counter:u8,position:[f32;3],velocity:[f32;3]};\
JointCommand{counter:u8,tick:u32,dofs:u8,position:[f32;8],velocity:[f32;8],acceleration:[f32;8]};\
JointState{counter:u8,tick:u32,dofs:u8,position:[f32;8],velocity:[f32;8]};\
Status{counter:u8,state:ControllerState,tick:u32,overruns:u32,last_fault:FaultCode};\
RolloutReport{rollout:u32,ticks:u32,faults:u32,overruns:u32};Fault{code:FaultCode,detail:u32};\
Timing{counter:u8,min_us:u32,mean_us:u32,max_us:u32,p99_us:u32,overruns:u32};\
ControllerState{Idle,Loading,Armed,Running,Hold,Fault};FaultCode{None,HeartbeatLost,LimitExceeded,NonFinite,\
UnexpectedMessage,BadMessage,UploadCrc,UploadInvalid,UploadIncomplete,VersionMismatch,StorageFailed};\
StartRollout.seed:Pcg32(seed,0x6d705f6e6f697365)->ziggurat(layers:128,magnitude:24,tail:3.442619855899)",
);

/// Why bytes are not a message of the expected kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum DecodeError {
    /// Not a valid postcard message of this schema.
    Malformed,
    /// Bytes left after the message.
    TrailingBytes,
    /// A valid message of another kind than its CAN identifier says (masquerade).
    WrongKind {
        /// The identifier's kind.
        expected: Kind,
        /// The message's kind.
        found: Kind,
    },
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Malformed => write!(f, "malformed message"),
            Self::TrailingBytes => write!(f, "bytes after the message"),
            Self::WrongKind { expected, found } => {
                write!(f, "a {found:?} message on a {expected:?} identifier")
            }
        }
    }
}

impl core::error::Error for DecodeError {}

impl<'a> Message<'a> {
    /// The kind (and so the CAN identifier) this message travels on.
    pub fn kind(&self) -> Kind {
        match self {
            Self::Hello { .. } => Kind::Hello,
            Self::HelloAck { .. } => Kind::HelloAck,
            Self::PolicyBegin { .. } | Self::PolicyData { .. } | Self::PolicyCommit { .. } => {
                Kind::PolicyUpload
            }
            Self::PolicyResult { .. } => Kind::PolicyResult,
            Self::Arm => Kind::Arm,
            Self::StartRollout { .. } => Kind::StartRollout,
            Self::Stop => Kind::Stop,
            Self::HostHeartbeat { .. } => Kind::HostHeartbeat,
            Self::CoreHeartbeat { .. } => Kind::CoreHeartbeat,
            Self::Observation { .. } => Kind::Observation,
            Self::JointCommand { .. } => Kind::JointCommand,
            Self::JointState { .. } => Kind::JointState,
            Self::Status { .. } => Kind::Status,
            Self::RolloutReport { .. } => Kind::RolloutReport,
            Self::Fault { .. } => Kind::Fault,
            Self::Timing { .. } => Kind::Timing,
        }
    }

    /// The postcard bytes of the message, written into `out`.
    pub fn encode<'b>(&self, out: &'b mut [u8]) -> Result<&'b [u8], postcard::Error> {
        postcard::to_slice(self, out).map(|s| &*s)
    }

    /// The message in `bytes`, received on an identifier of `kind`.
    pub fn decode(kind: Kind, bytes: &'a [u8]) -> Result<Self, DecodeError> {
        let (message, rest): (Message<'a>, &[u8]) =
            postcard::take_from_bytes(bytes).map_err(|_| DecodeError::Malformed)?;
        if !rest.is_empty() {
            return Err(DecodeError::TrailingBytes);
        }
        if message.kind() != kind {
            return Err(DecodeError::WrongKind {
                expected: kind,
                found: message.kind(),
            });
        }
        Ok(message)
    }
}

/// Largest encoded size of each cyclic message, checked against the frames
/// they must fit at compile time.
pub mod bounds {
    use super::*;

    /// Variant index (1 byte) + counter + one `ControllerState`.
    pub const CORE_HEARTBEAT: usize =
        1 + u8::POSTCARD_MAX_SIZE + ControllerState::POSTCARD_MAX_SIZE;
    /// Variant index + counter.
    pub const HOST_HEARTBEAT: usize = 1 + u8::POSTCARD_MAX_SIZE;
    /// Variant index + counter + 6 `f32`.
    pub const OBSERVATION: usize = 1 + u8::POSTCARD_MAX_SIZE + 6 * 4;
    /// Variant index + counter + tick + dofs + 24 `f32`.
    pub const JOINT_COMMAND: usize = 1 + 1 + u32::POSTCARD_MAX_SIZE + 1 + 3 * JOINTS * 4;
    /// Variant index + counter + tick + dofs + 16 `f32`.
    pub const JOINT_STATE: usize = 1 + 1 + u32::POSTCARD_MAX_SIZE + 1 + 2 * JOINTS * 4;
    /// Variant index + counter + state + tick + overruns + fault.
    pub const STATUS: usize = 1
        + 1
        + ControllerState::POSTCARD_MAX_SIZE
        + 2 * u32::POSTCARD_MAX_SIZE
        + FaultCode::POSTCARD_MAX_SIZE;

    const SINGLE_CLASSIC: usize = crate::framing::CLASSIC_MTU - 1 - crate::framing::CRC_LEN;
    const SINGLE_FD: usize = crate::framing::FD_MTU - 1 - crate::framing::CRC_LEN;

    // Heartbeats fit one classic frame; every other cyclic message fits one
    // CAN FD frame except the joint command, which takes two.
    const _: () = assert!(HOST_HEARTBEAT <= SINGLE_CLASSIC);
    const _: () = assert!(CORE_HEARTBEAT <= SINGLE_CLASSIC);
    const _: () = assert!(OBSERVATION <= SINGLE_FD);
    const _: () = assert!(STATUS <= SINGLE_FD);
    const _: () = assert!(JOINT_STATE + crate::framing::CRC_LEN <= 2 * crate::framing::FD_MTU - 4);
    const _: () =
        assert!(JOINT_COMMAND + crate::framing::CRC_LEN <= 2 * crate::framing::FD_MTU - 4);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_bytes_pin_the_encoding() {
        let mut buf = [0u8; 128];
        let cases: [(Message<'_>, &[u8]); 5] = [
            (Message::Stop, &[8]),
            (Message::HostHeartbeat { counter: 200 }, &[9, 200]),
            (
                Message::CoreHeartbeat {
                    counter: 3,
                    state: ControllerState::Running,
                },
                &[10, 3, 3],
            ),
            (
                Message::StartRollout {
                    rollout: 300,
                    ticks: 750,
                    seed: 1,
                    sigma: 0.5,
                },
                &[7, 0xAC, 0x02, 0xEE, 0x05, 1, 0x00, 0x00, 0x00, 0x3F],
            ),
            (
                Message::PolicyData {
                    upload: 1,
                    offset: 96,
                    bytes: &[0xDE, 0xAD],
                },
                &[3, 1, 96, 2, 0xDE, 0xAD],
            ),
        ];
        for (message, bytes) in cases {
            assert_eq!(message.encode(&mut buf).unwrap(), bytes, "{message:?}");
            assert_eq!(Message::decode(message.kind(), bytes).unwrap(), message);
        }
    }

    #[test]
    fn hello_ack_reports_the_stored_policy_as_an_option_after_the_capacity() {
        let mut buf = [0u8; 32];
        let capacity = PolicyShape {
            dofs: 7,
            kernels: 32,
            coupling_kernels: 16,
            ext_dims: 3,
        };
        let stored = StoredPolicy {
            sequence: 2,
            image_crc: 0x0102_0304,
        };
        let cases: [(Message<'_>, &[u8]); 2] = [
            (
                Message::HelloAck {
                    protocol: 1,
                    schema: 5,
                    capacity,
                    stored: None,
                },
                &[1, 1, 5, 7, 32, 16, 3, 0],
            ),
            (
                Message::HelloAck {
                    protocol: 1,
                    schema: 5,
                    capacity,
                    stored: Some(stored),
                },
                &[1, 1, 5, 7, 32, 16, 3, 1, 2, 0x84, 0x86, 0x88, 0x08],
            ),
        ];
        for (message, bytes) in cases {
            assert_eq!(message.encode(&mut buf).unwrap(), bytes, "{message:?}");
            assert_eq!(Message::decode(Kind::HelloAck, bytes).unwrap(), message);
        }
    }

    #[test]
    fn a_message_on_the_wrong_identifier_is_a_masquerade() {
        let mut buf = [0u8; 16];
        let bytes = Message::Arm.encode(&mut buf).unwrap();
        assert_eq!(
            Message::decode(Kind::Stop, bytes),
            Err(DecodeError::WrongKind {
                expected: Kind::Stop,
                found: Kind::Arm
            })
        );
        assert_eq!(
            Message::decode(Kind::Arm, &[6, 0]),
            Err(DecodeError::TrailingBytes)
        );
        assert_eq!(
            Message::decode(Kind::Arm, &[200]),
            Err(DecodeError::Malformed)
        );
    }

    #[test]
    fn the_bounds_hold_for_the_largest_values() {
        let mut buf = [0u8; 256];
        let big = Message::JointCommand {
            counter: 255,
            tick: u32::MAX,
            dofs: 8,
            position: [f32::MAX; 8],
            velocity: [f32::MIN; 8],
            acceleration: [1.0; 8],
        };
        assert!(big.encode(&mut buf).unwrap().len() <= bounds::JOINT_COMMAND);
        let status = Message::Status {
            counter: 255,
            state: ControllerState::Fault,
            tick: u32::MAX,
            overruns: u32::MAX,
            last_fault: FaultCode::VersionMismatch,
        };
        assert!(status.encode(&mut buf).unwrap().len() <= bounds::STATUS);
    }

    /// Cases of the decoder fuzz: 1,000,000 in the test command;
    /// `DECODER_CASES=N` runs more.
    fn decoder_cases() -> u32 {
        std::env::var("DECODER_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1_000_000)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(decoder_cases()))]
        #[test]
        fn no_bytes_make_the_decoder_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..120), code in 0u8..0x70) {
            if let Some(kind) = Kind::from_code(code) {
                let _ = Message::decode(kind, &bytes);
            }
        }
    }

    /// The hash names the exploration noise's generator besides the
    /// messages (see [`SCHEMA_HASH`]): re-pinned knowingly, with the
    /// generator's test in `firmware_core::exploration`.
    #[test]
    fn the_schema_hash_is_pinned() {
        assert_eq!(SCHEMA_HASH, 0xbb85_f0e1);
    }
}
