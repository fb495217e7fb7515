//! The host's end of the CAN link to a core: messages out, messages in, and
//! the policy upload with retries.
//!
//! Written against `embedded_can::nb::Can`, so it runs over the in-memory
//! bus of the simulation and over SocketCAN alike. Time is the caller's: the
//! blocking steps take a `pump` closure that advances the rest of the world
//! (the bus, the core, the robot) by one control tick and are bounded in ticks.

use std::collections::HashMap;

use embedded_can::nb::Can;
use protocol::can::{standard_id, CanFrame};
use protocol::framing::{segment, Progress, Reassembler};
use protocol::id::{can_id, parse_id, Kind, Node};
use protocol::message::{FaultCode, Message, POLICY_CHUNK};

use super::secure::{HostAuth, HostKeys};

/// Why a link operation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The message could not be encoded or framed.
    #[error("cannot encode the message")]
    Encode,
    /// The command cannot be secured: no session with the core yet (no
    /// accepted `HelloAck`), or its counter ran out.
    #[error("cannot secure the message for core {node}: {reason}")]
    Unsecured {
        /// The core.
        node: Node,
        /// Why.
        reason: protocol::secoc::AuthError,
    },
    /// The transport refused a frame.
    #[error("the CAN transport refused a frame")]
    Transmit,
    /// No answer within the allowed ticks.
    #[error("no answer from core {node} within {ticks} ticks")]
    Timeout {
        /// The core.
        node: Node,
        /// Ticks waited.
        ticks: u32,
    },
    /// The core refused the upload every time.
    #[error("core {node} refused the upload {attempts} times, last: {last:?}")]
    Refused {
        /// The core.
        node: Node,
        /// Attempts made.
        attempts: u32,
        /// The last reason.
        last: FaultCode,
    },
}

/// A received message, owned.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    /// Its kind.
    pub kind: Kind,
    /// The core it came from.
    pub node: Node,
    /// Its postcard bytes (decode with [`Message::decode`]).
    pub bytes: Vec<u8>,
}

/// The host's link over one CAN port.
pub struct Link<C: Can<Frame = CanFrame>> {
    port: C,
    mtu: usize,
    reassembly: HashMap<u16, Reassembler<512>>,
    /// Frames or messages the host could not decode.
    pub bad_frames: u64,
    now: u32,
    auth: Option<HostAuth>,
}

impl<C: Can<Frame = CanFrame>> std::fmt::Debug for Link<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("mtu", &self.mtu)
            .field("bad_frames", &self.bad_frames)
            .finish()
    }
}

/// What a core's HelloAck said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HelloAnswer {
    /// Its protocol version.
    pub protocol: u16,
    /// Its schema hash.
    pub schema: u32,
    /// Its policy capacity.
    pub capacity: protocol::policy::PolicyShape,
    /// The newest policy in its storage, if it keeps one.
    pub stored: Option<protocol::message::StoredPolicy>,
}

/// How hard an upload tries: the attempts before it gives up, and the
/// ticks it waits for the core's verdict after each commit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UploadPolicy {
    /// Attempts, each from the start with a new upload number.
    pub attempts: u32,
    /// Ticks to wait for the verdict after each commit.
    pub wait: u32,
}

impl UploadPolicy {
    /// Five attempts, 50 ticks (100 ms) each: what the trainer uses on a
    /// healthy bus.
    pub const DEFAULT: Self = Self {
        attempts: 5,
        wait: 50,
    };
}

impl Default for UploadPolicy {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// How an upload went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UploadOutcome {
    /// Attempts until the core accepted (1 = first try).
    pub attempts: u32,
}

impl<C: Can<Frame = CanFrame>> Link<C> {
    /// A link over `port` with frames of `mtu` bytes (8 or 64).
    pub fn new(port: C, mtu: usize) -> Self {
        Self {
            port,
            mtu,
            reassembly: HashMap::new(),
            bad_frames: 0,
            now: 0,
            auth: None,
        }
    }

    /// A link that secures its commands with `keys` and checks the core's
    /// verdicts ([`super::secure`]); its first `Hello` carries hello
    /// freshness `hello_start`, which must be above every one the core
    /// accepted since it started.
    pub fn secured(port: C, mtu: usize, keys: &HostKeys, hello_start: u64) -> Self {
        Self {
            auth: Some(HostAuth::new(keys, mtu, hello_start)),
            ..Self::new(port, mtu)
        }
    }

    /// The protocol version this link speaks: 2 secured, 1 not.
    pub fn version(&self) -> u16 {
        if self.auth.is_some() {
            protocol::secoc::SECURED_PROTOCOL_VERSION
        } else {
            protocol::PROTOCOL_VERSION
        }
    }

    /// The security state, if the link is secured.
    pub fn auth(&self) -> Option<&HostAuth> {
        self.auth.as_ref()
    }

    /// Verdicts dropped for a bad MAC or stale freshness.
    pub fn rejected_verdicts(&self) -> u64 {
        self.auth.as_ref().map_or(0, |a| a.rejected)
    }

    /// Sends `message` to core `node`.
    pub fn send(&mut self, node: Node, message: &Message<'_>) -> Result<(), LinkError> {
        let mut buf = [0u8; 256];
        let bytes = message.encode(&mut buf).map_err(|_| LinkError::Encode)?;
        let id = can_id(message.kind(), node);
        let sealed = match self.auth.as_mut() {
            Some(auth) => auth
                .seal(node, message.kind(), id, bytes)
                .map_err(|reason| LinkError::Unsecured { node, reason })?,
            None => bytes.to_vec(),
        };
        let mut frames = Vec::new();
        segment(&sealed, self.mtu, |f| {
            frames.push(CanFrame::standard(id, f))
        })
        .map_err(|_| LinkError::Encode)?;
        for frame in frames {
            let frame = frame.ok_or(LinkError::Encode)?;
            nb::block!(self.port.transmit(&frame)).map_err(|_| LinkError::Transmit)?;
        }
        Ok(())
    }

    /// Arms core `node` and starts rollout `rollout` of `ticks` ticks with
    /// exploration `sigma` drawn from `seed`: the two messages every rollout
    /// begins with (the core starts only from `Armed`).
    pub fn arm_and_start(
        &mut self,
        node: Node,
        rollout: u32,
        ticks: u32,
        seed: u64,
        sigma: f32,
    ) -> Result<(), LinkError> {
        self.send(node, &Message::Arm)?;
        self.send(
            node,
            &Message::StartRollout {
                rollout,
                ticks,
                seed,
                sigma,
            },
        )
    }

    /// Sends `Hello` to core `node` (again every 50 ticks, as one can be
    /// lost or sent before the core listens) and waits up to `wait` ticks
    /// for its `HelloAck`: the core's version, schema and capacity. On a
    /// secured link an accepted `HelloAck` opens the session.
    pub fn handshake(
        &mut self,
        node: Node,
        wait: u32,
        mut pump: impl FnMut(),
    ) -> Result<Option<HelloAnswer>, LinkError> {
        for i in 0..wait.max(1) {
            if i % 50 == 0 {
                self.send(
                    node,
                    &Message::Hello {
                        protocol: self.version(),
                        schema: protocol::message::SCHEMA_HASH,
                    },
                )?;
            }
            pump();
            self.tick();
            for r in self.poll() {
                if r.kind == Kind::HelloAck && r.node == node {
                    if let Ok(Message::HelloAck {
                        protocol,
                        schema,
                        capacity,
                        stored,
                    }) = Message::decode(r.kind, &r.bytes)
                    {
                        return Ok(Some(HelloAnswer {
                            protocol,
                            schema,
                            capacity,
                            stored,
                        }));
                    }
                }
            }
        }
        Ok(None)
    }

    /// Every complete message received so far.
    pub fn poll(&mut self) -> Vec<Received> {
        let mut out = Vec::new();
        while let Ok(frame) = self.port.receive() {
            let Some(id) = standard_id(&frame) else {
                continue;
            };
            let Some((kind, node)) = parse_id(id) else {
                self.bad_frames += 1;
                continue;
            };
            let r = self.reassembly.entry(id).or_default();
            match r.push(embedded_can::Frame::data(&frame), self.now) {
                Ok(Progress::Complete(bytes)) => {
                    let opened = match self.auth.as_mut() {
                        Some(auth) => auth.open(node, kind, id, bytes),
                        None => Some(bytes),
                    };
                    // A verdict that fails its MAC is counted by the
                    // authentication and never reaches the trainer.
                    let Some(bytes) = opened else { continue };
                    match Message::decode(kind, bytes) {
                        Ok(_) => out.push(Received {
                            kind,
                            node,
                            bytes: bytes.to_vec(),
                        }),
                        Err(_) => self.bad_frames += 1,
                    }
                }
                Ok(Progress::Partial) => {}
                Err(_) => self.bad_frames += 1,
            }
        }
        out
    }

    /// Advances the host's notion of time by one tick.
    pub fn tick(&mut self) {
        self.now = self.now.wrapping_add(1);
        for r in self.reassembly.values_mut() {
            r.expire(self.now, 50);
        }
    }

    /// Uploads `image` to core `node`: begin, data chunks, commit, then waits
    /// up to `policy.wait` ticks for the verdict; retries from the start, with
    /// a new upload number, up to `policy.attempts` times. `upload` is the
    /// last upload number used (each attempt takes the next); `pump` advances
    /// the world one tick.
    pub fn upload(
        &mut self,
        node: Node,
        image: &[u8],
        upload: &mut u16,
        policy: UploadPolicy,
        mut pump: impl FnMut(),
    ) -> Result<UploadOutcome, LinkError> {
        let UploadPolicy { attempts, wait } = policy;
        let crc = protocol::crc::crc32(image);
        let mut last = FaultCode::UploadIncomplete;
        for attempt in 1..=attempts {
            *upload = upload.wrapping_add(1);
            let id = *upload;
            if let Some(auth) = self.auth.as_mut() {
                auth.set_image_tag(node, id, image);
            }
            self.send(
                node,
                &Message::PolicyBegin {
                    upload: id,
                    length: image.len() as u32,
                    crc,
                },
            )?;
            pump();
            self.tick();
            for (i, chunk) in image.chunks(POLICY_CHUNK).enumerate() {
                let offset = (i * POLICY_CHUNK) as u32;
                self.send(
                    node,
                    &Message::PolicyData {
                        upload: id,
                        offset,
                        bytes: chunk,
                    },
                )?;
                pump();
                self.tick();
            }
            self.send(node, &Message::PolicyCommit { upload: id })?;
            let mut verdict = None;
            for _ in 0..wait {
                pump();
                self.tick();
                for r in self.poll() {
                    if r.kind == Kind::PolicyResult && r.node == node {
                        if let Ok(Message::PolicyResult { upload: u, error }) =
                            Message::decode(r.kind, &r.bytes)
                        {
                            if u == id {
                                verdict = Some(error);
                            }
                        }
                    }
                }
                if verdict.is_some() {
                    break;
                }
            }
            match verdict {
                Some(FaultCode::None) => return Ok(UploadOutcome { attempts: attempt }),
                Some(code) => last = code,
                None => last = FaultCode::UploadIncomplete,
            }
        }
        Err(LinkError::Refused {
            node,
            attempts,
            last,
        })
    }
}
