//! The simulated robot and its vision on a CAN bus.
//!
//! A [`BusRobot`] plays the part of the real arm and camera for a core node
//! on the same bus: it sends the vision model's samples as `Observation`
//! messages when a new one is taken (200 Hz by default), applies every
//! `JointCommand` it receives to the task's plant, answers with
//! `JointState`, and records the rewards. With the same seed and options it
//! produces exactly the rollout [`crate::rollout`](mod@crate::rollout) produces in process.
//!
//! On a secured bus ([`protocol::secoc`]) the camera and the joint sensors
//! each sign with their own key ([`SensorAuth`]) and join the session that
//! the core's `HelloAck` announces.

/// The camera's and the joint sensors' secured senders, carried from
/// rollout to rollout like their alive counters.
#[derive(Debug, Clone)]
pub struct SensorAuth {
    camera: Sender,
    robot: Sender,
    node: Node,
    hello_ack: Reassembler<96>,
}

impl SensorAuth {
    /// The camera with `camera` and the joint sensors with `robot` as keys,
    /// for core `node` on frames of `mtu` bytes; in a session once they
    /// have seen the core's `HelloAck` ([`SensorAuth::watch`]).
    pub fn new(camera: &Key, robot: &Key, node: Node, mtu: usize) -> Self {
        Self {
            camera: Sender::new(Role::Camera, camera, mtu),
            robot: Sender::new(Role::Robot, robot, mtu),
            node,
            hello_ack: Reassembler::new(),
        }
    }

    /// The session the sensors are in.
    pub fn session(&self) -> Option<u32> {
        self.camera.session()
    }

    /// Looks at a frame on the bus: a `HelloAck` of the core whose sensor
    /// tags hold and that answers a newer `Hello` puts both sensors in its
    /// session ([`Sender::follow_hello_ack`]).
    pub fn watch(&mut self, frame: &CanFrame) {
        if standard_id(frame).and_then(parse_id) != Some((Kind::HelloAck, self.node)) {
            return;
        }
        if let Ok(Progress::Complete(bytes)) =
            self.hello_ack.push(embedded_can::Frame::data(frame), 0)
        {
            let id = can_id(Kind::HelloAck, self.node);
            self.camera.follow_hello_ack(id, bytes);
            self.robot.follow_hello_ack(id, bytes);
        }
    }

    /// `payload` of `kind` (an observation or a joint state) on `id`,
    /// secured by its sensor's key into `out`; `None` for another kind or
    /// before the sensors are in a session.
    pub fn seal<'b>(
        &mut self,
        kind: Kind,
        id: u16,
        payload: &[u8],
        out: &'b mut [u8],
    ) -> Option<&'b [u8]> {
        self.sender(kind)?.seal(kind, id, payload, out).ok()
    }

    fn sender(&mut self, kind: Kind) -> Option<&mut Sender> {
        match kind {
            Kind::Observation => Some(&mut self.camera),
            Kind::JointState => Some(&mut self.robot),
            _ => None,
        }
    }
}

use embedded_can::nb::Can;
use firmware_core::DesiredState;
use protocol::alive::AliveCounter;
use protocol::can::{standard_id, CanFrame};
use protocol::framing::{segment, Progress, Reassembler};
use protocol::id::{can_id, parse_id, Kind, Node};
use protocol::message::{Message, JOINTS};
use protocol::secoc::{Key, Role, Sender};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::rollout::{RolloutOptions, Vision, DT};
use crate::task::{ExternalState, Outcome, Plant, Task};

/// One rollout's robot side.
pub struct BusRobot {
    plant: Box<dyn Plant>,
    vision: Vision,
    history: Vec<ExternalState>,
    ext_dims: usize,
    dofs: usize,
    node: Node,
    mtu: usize,
    reassembly: Reassembler<160>,
    observations: AliveCounter,
    states: AliveCounter,
    last_sample: Option<i64>,
    next_tick: u32,
    rewards: Vec<f64>,
    commands: Vec<Vec<DesiredState>>,
    auth: Option<SensorAuth>,
}

impl std::fmt::Debug for BusRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BusRobot")
            .field("ticks", &self.rewards.len())
            .finish()
    }
}

impl BusRobot {
    /// A robot for one rollout of `task` with `options` (seed, perturbation,
    /// vision), starting at `start`, serving core `node` with frames of `mtu`
    /// bytes; `ext_dims` is how many external dimensions the core couples to.
    /// `counters` are the camera's and the joint sensors' alive counters,
    /// which run on from rollout to rollout (see [`BusRobot::finish`]).
    pub fn new(
        task: &dyn Task,
        options: &RolloutOptions,
        start: &[DesiredState],
        ext_dims: usize,
        node: Node,
        mtu: usize,
        counters: (AliveCounter, AliveCounter),
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
        let mut plant = task.plant(&mut rng, options.perturbation_scale);
        plant.begin(start);
        Self {
            plant,
            vision: Vision::new(options.vision, options.seed),
            history: Vec::new(),
            ext_dims,
            dofs: start.len(),
            node,
            mtu,
            reassembly: Reassembler::new(),
            observations: counters.0,
            states: counters.1,
            last_sample: None,
            next_tick: 0,
            rewards: Vec::new(),
            commands: Vec::new(),
            auth: None,
        }
    }

    /// The same robot on a secured bus: its camera and joint sensors sign
    /// their messages.
    pub fn with_auth(mut self, auth: SensorAuth) -> Self {
        self.auth = Some(auth);
        self
    }

    /// The sensors' secured senders, to carry on to the next rollout.
    pub fn take_auth(&mut self) -> Option<SensorAuth> {
        self.auth.take()
    }

    fn send<C: Can<Frame = CanFrame>>(&mut self, port: &mut C, message: &Message<'_>) {
        let mut buf = [0u8; 160];
        let Ok(bytes) = message.encode(&mut buf) else {
            return;
        };
        let id = can_id(message.kind(), self.node);
        let mut sealed = [0u8; 160 + protocol::secoc::MAX_TRAILER];
        let bytes = match self.auth.as_mut().and_then(|a| a.sender(message.kind())) {
            // Not in a session yet: nothing the core would accept to send.
            Some(sender) => match sender.seal(message.kind(), id, bytes, &mut sealed) {
                Ok(b) => b,
                Err(_) => return,
            },
            None => bytes,
        };
        let _ = segment(bytes, self.mtu, |data| {
            if let Some(frame) = CanFrame::standard(id, data) {
                let _ = port.transmit(&frame);
            }
        });
    }

    /// Before the core's next tick: the camera's view, sent when it is a new
    /// sample. Rollout time is the number of ticks the plant has run.
    pub fn before_tick<C: Can<Frame = CanFrame>>(&mut self, port: &mut C) {
        if self.ext_dims == 0 {
            return;
        }
        self.history.push(self.plant.external().unwrap_or_default());
        let tick = self.rewards.len();
        let Some(&o) = self.vision.observe(tick, &self.history, self.ext_dims) else {
            return;
        };
        if self.vision.sample() == self.last_sample {
            return;
        }
        self.last_sample = self.vision.sample();
        let mut position = [0.0; 3];
        let mut velocity = [0.0; 3];
        position.copy_from_slice(&o.position[..3]);
        velocity.copy_from_slice(&o.velocity[..3]);
        let counter = self.observations.advance();
        self.send(
            port,
            &Message::Observation {
                counter,
                position,
                velocity,
            },
        );
    }

    /// After the core's tick: applies the next command that arrived (at most
    /// one, so the camera can look again before the next).
    pub fn after_tick<C: Can<Frame = CanFrame>>(&mut self, port: &mut C) {
        while let Ok(frame) = port.receive() {
            let Some(id) = standard_id(&frame) else {
                continue;
            };
            if let Some(auth) = self.auth.as_mut() {
                auth.watch(&frame);
            }
            if parse_id(id) != Some((Kind::JointCommand, self.node)) {
                continue;
            }
            let Ok(Progress::Complete(bytes)) =
                self.reassembly.push(embedded_can::Frame::data(&frame), 0)
            else {
                continue;
            };
            let Ok(Message::JointCommand {
                tick,
                dofs,
                position,
                velocity,
                acceleration,
                ..
            }) = Message::decode(Kind::JointCommand, bytes)
            else {
                continue;
            };
            if tick != self.next_tick || usize::from(dofs) != self.dofs {
                continue;
            }
            let mut command = [DesiredState::default(); JOINTS];
            for (k, c) in command.iter_mut().enumerate().take(self.dofs) {
                *c = DesiredState {
                    position: position[k],
                    velocity: velocity[k],
                    acceleration: acceleration[k],
                };
            }
            self.commands.push(command[..self.dofs].to_vec());
            let reward = self.plant.step(&command[..self.dofs], DT, tick as usize);
            self.rewards.push(reward);
            self.next_tick += 1;
            let counter = self.states.advance();
            self.send(
                port,
                &Message::JointState {
                    counter,
                    tick,
                    dofs,
                    position,
                    velocity,
                },
            );
            return;
        }
    }

    /// Every command applied, per tick.
    pub fn commands(&self) -> &[Vec<DesiredState>] {
        &self.commands
    }

    /// Ticks the plant has run.
    pub fn ticks(&self) -> usize {
        self.rewards.len()
    }

    /// The rewards, the outcome, and the alive counters to carry on with.
    pub fn finish(self) -> (Vec<f64>, Outcome, (AliveCounter, AliveCounter)) {
        (
            self.rewards,
            self.plant.outcome(),
            (self.observations, self.states),
        )
    }
}
