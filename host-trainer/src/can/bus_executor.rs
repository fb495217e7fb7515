//! Running candidates on a core node over a CAN bus, with the simulated robot
//! and its vision on the same bus.
//!
//! For every candidate the trainer's [`Link`] uploads the policy (with
//! retries), arms the core and starts the rollout; every tick it sends a
//! heartbeat, the [`BusRobot`] sends the camera's samples, the core node runs
//! its tick and commands the joints, and the robot applies the command to the
//! task's plant. Over the fault-free loopback bus this gives, bit for bit,
//! the rollout the in-process executor gives, so learning over the bus ends
//! with the same policy.

use std::cell::RefCell;

use can_ports::bus::{BusPort, BusStats, FaultModel, VirtualBus};
use embedded_can::nb::Can;
use firmware_core::node::{HostNode, NodeConfig};
use firmware_core::DesiredState;
use protocol::can::CanFrame;
use protocol::framing::FD_MTU;
use protocol::message::ControllerState;
use protocol::message::Message;
use sim_harness::robot::{BusRobot, SensorAuth};
use sim_harness::{RolloutOptions, Task, VisionModel};

use super::link::{Link, LinkError, UploadPolicy};
use crate::experiment::seeds::{rollout_seed, Stream};
use crate::experiment::{Executor, ExperimentError};
use crate::learn::{Candidate, Feedback};

/// Why a rollout over the bus failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BusError {
    /// The candidate's policy image could not be made.
    #[error("cannot encode the candidate's policy image")]
    Image(#[source] protocol::policy::ImageError),
    /// The link failed: a frame was refused, or the core refused the upload.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The core was armed and told to start, and did not.
    #[error("the core did not start the rollout (state {0:?})")]
    NotStarted(ControllerState),
    /// Joint commands were lost on the way to the robot.
    #[error("the robot received {received} of {expected} commands")]
    CommandsLost {
        /// Commands the robot applied.
        received: usize,
        /// Ticks of the rollout.
        expected: usize,
    },
}

/// The core node the trainer talks to in simulation: host capacity, a 32 KiB
/// upload buffer.
pub type SimCore = HostNode<32768>;

/// The node number of the simulated core.
pub const CORE: u8 = 1;

struct World<P: Can<Frame = CanFrame>> {
    /// Lets frames travel: advances the in-memory bus, or waits a moment on a real one.
    settle: Box<dyn FnMut()>,
    bus: Option<VirtualBus>,
    core_port: P,
    robot_port: P,
    node: Box<SimCore>,
    counters: (protocol::alive::AliveCounter, protocol::alive::AliveCounter),
    /// The camera's and joint sensors' senders on a secured bus.
    sensors: Option<SensorAuth>,
    now: u32,
}

impl<P: Can<Frame = CanFrame>> World<P> {
    /// One control tick of everything but the trainer, with the robot
    /// there during a rollout.
    fn step(&mut self, mut robot: Option<&mut BusRobot>) {
        if let Some(robot) = robot.as_deref_mut() {
            robot.before_tick(&mut self.robot_port);
        }
        (self.settle)();
        while let Ok(frame) = self.core_port.receive() {
            self.node
                .receive(frame.raw_id(), embedded_can::Frame::data(&frame), self.now);
        }
        self.node.tick(self.now);
        while let Some(out) = self.node.pop_frame() {
            if let Some(frame) = CanFrame::standard(out.id, out.data()) {
                let _ = self.core_port.transmit(&frame);
            }
        }
        (self.settle)();
        match robot {
            Some(robot) => robot.after_tick(&mut self.robot_port),
            // Between rollouts the sensors only listen for the session.
            None => {
                while let Ok(frame) = self.robot_port.receive() {
                    if let Some(s) = self.sensors.as_mut() {
                        s.watch(&frame);
                    }
                }
            }
        }
        self.now = self.now.wrapping_add(1);
    }

    /// What the in-memory bus carried so far (zero on SocketCAN).
    fn stats(&self) -> BusStats {
        self.bus.as_ref().map(VirtualBus::stats).unwrap_or_default()
    }
}

/// The trainer's side and the simulated world, with the running numbers.
struct Session<P: Can<Frame = CanFrame>> {
    link: Link<P>,
    world: World<P>,
    upload: u16,
    rollout: u32,
    heartbeat: u8,
}

/// Runs candidates on a simulated core over a CAN bus whose ports are `P`:
/// the in-memory bus ([`BusPort`]) or, on Linux, SocketCAN.
pub struct BusExecutor<'a, P: Can<Frame = CanFrame> = BusPort> {
    task: &'a dyn Task,
    perturbation_scale: f64,
    vision: VisionModel,
    seed: u64,
    state: RefCell<Session<P>>,
    mtu: usize,
    rollout_traffic: RefCell<BusStats>,
}

impl<P: Can<Frame = CanFrame>> std::fmt::Debug for BusExecutor<'_, P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BusExecutor")
            .field("task", &self.task.layout().id)
            .finish()
    }
}

fn node_config(mtu: usize) -> NodeConfig<8> {
    NodeConfig {
        heartbeat_timeout: 25,
        heartbeat_period: 250,
        reassembly_timeout: 25,
        ..NodeConfig::new(CORE, mtu)
    }
}

impl<'a> BusExecutor<'a, BusPort> {
    /// An executor for `task` over a fresh bus with `faults` (none for the
    /// loopback transport), CAN FD frames.
    pub fn new(
        task: &'a dyn Task,
        perturbation_scale: f64,
        vision: VisionModel,
        seed: u64,
        faults: FaultModel,
    ) -> Self {
        Self::with_mtu(task, perturbation_scale, vision, seed, faults, FD_MTU)
    }

    /// The same with frames of `mtu` bytes (8 for classic CAN, 64 for CAN FD).
    pub fn with_mtu(
        task: &'a dyn Task,
        perturbation_scale: f64,
        vision: VisionModel,
        seed: u64,
        faults: FaultModel,
        mtu: usize,
    ) -> Self {
        let bus = VirtualBus::new(faults, Stream::BusFaults.of(seed));
        let host = bus.port();
        let core_port = bus.port();
        let robot_port = bus.port();
        let clock = bus.clone();
        let world = World {
            settle: Box::new(move || clock.advance()),
            bus: Some(bus),
            core_port,
            robot_port,
            node: Box::new(SimCore::new(node_config(mtu))),
            counters: Default::default(),
            sensors: None,
            now: 0,
        };
        Self::assemble(
            task,
            perturbation_scale,
            vision,
            seed,
            Link::new(host, mtu),
            world,
            mtu,
        )
    }

    /// The same on a secured bus ([`protocol::secoc`]): the trainer, the
    /// core, the camera and the joint sensors each sign with their key of
    /// `keys` ([`protocol::secoc::Role::ALL`] order); the core draws its
    /// session numbers from `entropy`. The first rollout opens the session.
    #[allow(clippy::too_many_arguments)]
    pub fn secured(
        task: &'a dyn Task,
        perturbation_scale: f64,
        vision: VisionModel,
        seed: u64,
        faults: FaultModel,
        mtu: usize,
        keys: [protocol::secoc::Key; 4],
        entropy: u64,
    ) -> Self {
        let bus = VirtualBus::new(faults, Stream::BusFaults.of(seed));
        let host = bus.port();
        let core_port = bus.port();
        let robot_port = bus.port();
        let clock = bus.clone();
        let security = firmware_core::node::Security::Secured {
            keys: Some(firmware_core::node::KeySet(keys)),
            entropy,
        };
        let world = World {
            settle: Box::new(move || clock.advance()),
            bus: Some(bus),
            core_port,
            robot_port,
            node: Box::new(SimCore::with_security(node_config(mtu), security)),
            counters: Default::default(),
            sensors: Some(SensorAuth::new(&keys[2], &keys[3], CORE, mtu)),
            now: 0,
        };
        let host_keys = super::secure::HostKeys {
            host: keys[0],
            core: keys[1],
        };
        Self::assemble(
            task,
            perturbation_scale,
            vision,
            seed,
            Link::secured(host, mtu, &host_keys, 1),
            world,
            mtu,
        )
    }

    /// The core node's authentication figures.
    pub fn core_auth(&self) -> firmware_core::node::AuthStats {
        self.state.borrow().world.node.auth_stats()
    }

    /// What the bus carried so far.
    pub fn bus_stats(&self) -> BusStats {
        self.state.borrow().world.stats()
    }
}

#[cfg(target_os = "linux")]
impl<'a> BusExecutor<'a, can_ports::socketcan::SocketCanPort> {
    /// An executor for `task` over the SocketCAN interface `iface`: the
    /// trainer, the core node and the simulated robot each on their own
    /// socket of it (CAN FD frames: the interface's MTU must be 72).
    pub fn socketcan(
        task: &'a dyn Task,
        perturbation_scale: f64,
        vision: VisionModel,
        seed: u64,
        iface: &str,
    ) -> std::io::Result<Self> {
        use can_ports::socketcan::SocketCanPort;
        let (host, core_port, robot_port) = (
            SocketCanPort::open(iface)?,
            SocketCanPort::open(iface)?,
            SocketCanPort::open(iface)?,
        );
        let world = World {
            settle: Box::new(|| std::thread::sleep(std::time::Duration::from_micros(150))),
            bus: None,
            core_port,
            robot_port,
            node: Box::new(SimCore::new(node_config(FD_MTU))),
            counters: Default::default(),
            sensors: None,
            now: 0,
        };
        Ok(Self::assemble(
            task,
            perturbation_scale,
            vision,
            seed,
            Link::new(host, FD_MTU),
            world,
            FD_MTU,
        ))
    }
}

impl<'a, P: Can<Frame = CanFrame>> BusExecutor<'a, P> {
    fn assemble(
        task: &'a dyn Task,
        perturbation_scale: f64,
        vision: VisionModel,
        seed: u64,
        link: Link<P>,
        world: World<P>,
        mtu: usize,
    ) -> Self {
        Self {
            task,
            perturbation_scale,
            vision,
            seed,
            state: RefCell::new(Session {
                link,
                world,
                upload: 0,
                rollout: 0,
                heartbeat: 0,
            }),
            mtu,
            rollout_traffic: RefCell::default(),
        }
    }

    fn run_one(&self, candidate: &Candidate, number: u64) -> Result<Feedback, ExperimentError> {
        self.run_on_bus(candidate, number)
            .map_err(|e| ExperimentError::Transport {
                rollout: number,
                source: Box::new(e),
            })
    }

    fn run_on_bus(&self, candidate: &Candidate, number: u64) -> Result<Feedback, BusError> {
        let mut state = self.state.borrow_mut();
        let Session {
            link,
            world,
            upload,
            rollout: rollout_id,
            heartbeat,
        } = &mut *state;
        let image = crate::policy::image_of(&candidate.params).map_err(BusError::Image)?;
        if link.auth().is_some_and(|a| a.session(CORE).is_none())
            && link.handshake(CORE, 200, || world.step(None))?.is_none()
        {
            return Err(BusError::Link(LinkError::Timeout {
                node: CORE,
                ticks: 200,
            }));
        }
        link.upload(CORE, &image, upload, UploadPolicy::DEFAULT, || {
            world.step(None)
        })?;
        let ticks = self.task.layout().ticks();
        *rollout_id = rollout_id.wrapping_add(1);
        let (seed, sigma) = candidate
            .exploration
            .map_or((0, 0.0), |e| (e.seed, e.sigma));
        let dofs = usize::from(candidate.params.shape.dofs);
        let start: Vec<DesiredState> = candidate
            .params
            .dofs
            .iter()
            .take(dofs)
            .map(|p| DesiredState {
                position: p.start,
                velocity: 0.0,
                acceleration: 0.0,
            })
            .collect();
        let options = RolloutOptions {
            seed: rollout_seed(self.seed, number),
            perturbation_scale: self.perturbation_scale,
            exploration: candidate.exploration,
            vision: self.vision,
            record: false,
        };
        let ext = usize::from(candidate.params.shape.ext_dims);
        // The robot is there before the start, so the camera's first sample
        // reaches the core with the start and the first tick sees it.
        let mut robot = BusRobot::new(
            self.task,
            &options,
            &start,
            ext,
            CORE,
            self.mtu,
            world.counters,
        );
        if let Some(sensors) = world.sensors.take() {
            robot = robot.with_auth(sensors);
        }
        let before = world.stats();
        link.arm_and_start(CORE, *rollout_id, ticks as u32, seed, sigma)?;
        for tick in 0..ticks {
            *heartbeat = heartbeat.wrapping_add(1);
            link.send(
                CORE,
                &Message::HostHeartbeat {
                    counter: *heartbeat,
                },
            )?;
            world.step(Some(&mut robot));
            if tick == 0 && world.node.state() != ControllerState::Running && ticks > 1 {
                return Err(BusError::NotStarted(world.node.state()));
            }
            link.poll();
            link.tick();
        }
        if robot.ticks() != ticks {
            return Err(BusError::CommandsLost {
                received: robot.ticks(),
                expected: ticks,
            });
        }
        *self.rollout_traffic.borrow_mut() = world.stats() - before;
        world.sensors = robot.take_auth();
        let (rewards, outcome, counters) = robot.finish();
        world.counters = counters;
        Ok(Feedback {
            rewards,
            success: outcome.success,
            exploration_noise: None,
            summed: None,
        })
    }
}

impl<P: Can<Frame = CanFrame>> BusExecutor<'_, P> {
    /// What the in-memory bus carried during the last rollout (start to last
    /// command, upload excluded); zero on SocketCAN.
    pub fn last_rollout_traffic(&self) -> BusStats {
        *self.rollout_traffic.borrow()
    }
}

impl<P: Can<Frame = CanFrame>> Executor for BusExecutor<'_, P> {
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        batch
            .iter()
            .enumerate()
            .map(|(i, c)| self.run_one(c, first + i as u64))
            .collect()
    }
}
