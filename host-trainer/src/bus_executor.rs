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

use embedded_can::nb::Can;
use firmware_core::limits::{JointLimits, LimitAction};
use firmware_core::node::{Node, NodeConfig};
use firmware_core::DesiredState;
use protocol::can::CanFrame;
use protocol::framing::FD_MTU;
use protocol::message::Message;
use sim_harness::bus::{BusPort, FaultModel, VirtualBus};
use sim_harness::robot::BusRobot;
use sim_harness::{RolloutOptions, Task, VisionModel, DT};

use crate::experiment::{derive_seed, Executor, ExperimentError};
use crate::learn::{Candidate, Feedback};
use crate::link::{Link, LinkError};

/// The core node the trainer talks to in simulation: host capacity, a 32 KiB
/// upload buffer.
pub type SimCore = Node<8, 128, 32, 6, 32768>;

/// The node number of the simulated core.
pub const CORE: u8 = 1;

struct World<P: Can<Frame = CanFrame>> {
    /// Lets frames travel: advances the in-memory bus, or waits a moment on a real one.
    settle: Box<dyn FnMut()>,
    bus: Option<VirtualBus>,
    core_port: P,
    robot_port: P,
    node: Box<SimCore>,
    robot: Option<BusRobot>,
    counters: (protocol::alive::AliveCounter, protocol::alive::AliveCounter),
    now: u32,
}

impl<P: Can<Frame = CanFrame>> World<P> {
    /// One control tick of everything but the trainer.
    fn step(&mut self) {
        if let Some(robot) = self.robot.as_mut() {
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
        if let Some(robot) = self.robot.as_mut() {
            robot.after_tick(&mut self.robot_port);
        }
        self.now = self.now.wrapping_add(1);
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
    rollout_traffic: RefCell<sim_harness::bus::BusStats>,
}

impl<P: Can<Frame = CanFrame>> std::fmt::Debug for BusExecutor<'_, P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BusExecutor")
            .field("task", &self.task.info().name)
            .finish()
    }
}

fn node_config(mtu: usize) -> NodeConfig<8> {
    NodeConfig {
        node: CORE,
        mtu,
        heartbeat_timeout: 25,
        heartbeat_period: 250,
        reassembly_timeout: 25,
        observation_timeout: 10,
        limits: [JointLimits::UNLIMITED; 8],
        limit_action: LimitAction::Clamp,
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
        let bus = VirtualBus::new(faults, derive_seed(seed, 0xB05));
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
            robot: None,
            counters: Default::default(),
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

    /// What the bus carried so far.
    pub fn bus_stats(&self) -> sim_harness::bus::BusStats {
        self.state
            .borrow()
            .world
            .bus
            .as_ref()
            .map(VirtualBus::stats)
            .unwrap_or_default()
    }
}

#[cfg(target_os = "linux")]
impl<'a> BusExecutor<'a, crate::socketcan_port::SocketCanPort> {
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
        use crate::socketcan_port::SocketCanPort;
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
            robot: None,
            counters: Default::default(),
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
        let link_error = |e: LinkError| ExperimentError::Transport {
            rollout: number,
            message: e.to_string(),
        };
        let mut state = self.state.borrow_mut();
        let Session {
            link,
            world,
            upload,
            rollout: rollout_id,
            heartbeat,
        } = &mut *state;
        let mut image = vec![
            0u8;
            protocol::policy::max_image_len(
                firmware_core::HostParams::param_count(&candidate.params.shape)
            )
        ];
        let n =
            candidate
                .params
                .encode_image(&mut image)
                .map_err(|e| ExperimentError::Transport {
                    rollout: number,
                    message: e.to_string(),
                })?;
        link.upload(CORE, &image[..n], upload, 5, 50, || world.step())
            .map_err(link_error)?;
        let info = self.task.info();
        let ticks = (info.duration / DT).round() as u32 + 1;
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
            seed: derive_seed(self.seed, number),
            perturbation_scale: self.perturbation_scale,
            exploration: candidate.exploration,
            vision: self.vision,
            record: false,
        };
        let ext = usize::from(candidate.params.shape.ext_dims);
        // The robot is there before the start, so the camera's first sample
        // reaches the core with the start and the first tick sees it.
        world.robot = Some(BusRobot::new(
            self.task,
            &options,
            &start,
            ext,
            CORE,
            self.mtu,
            world.counters,
        ));
        let before = world
            .bus
            .as_ref()
            .map(VirtualBus::stats)
            .unwrap_or_default();
        link.arm_and_start(CORE, *rollout_id, ticks, seed, sigma)
            .map_err(link_error)?;
        for tick in 0..ticks {
            *heartbeat = heartbeat.wrapping_add(1);
            link.send(
                CORE,
                &Message::HostHeartbeat {
                    counter: *heartbeat,
                },
            )
            .map_err(link_error)?;
            world.step();
            if tick == 0
                && world.node.state() != protocol::message::ControllerState::Running
                && ticks > 1
            {
                return Err(ExperimentError::Transport {
                    rollout: number,
                    message: format!(
                        "the core did not start the rollout (state {:?})",
                        world.node.state()
                    ),
                });
            }
            link.poll();
            link.tick();
        }
        let robot = world
            .robot
            .take()
            .ok_or_else(|| ExperimentError::Transport {
                rollout: number,
                message: "the robot vanished".into(),
            })?;
        if robot.ticks() != ticks as usize {
            return Err(ExperimentError::Transport {
                rollout: number,
                message: format!("the robot received {} of {ticks} commands", robot.ticks()),
            });
        }
        let after = world
            .bus
            .as_ref()
            .map(VirtualBus::stats)
            .unwrap_or_default();
        *self.rollout_traffic.borrow_mut() = sim_harness::bus::BusStats {
            sent: after.sent - before.sent,
            classic: after.classic - before.classic,
            bytes: after.bytes - before.bytes,
            lost: after.lost - before.lost,
            corrupted: after.corrupted - before.corrupted,
            duplicated: after.duplicated - before.duplicated,
            delayed: after.delayed - before.delayed,
        };
        let (rewards, _, counters) = robot.finish();
        world.counters = counters;
        Ok(Feedback::rewards(rewards))
    }
}

impl<P: Can<Frame = CanFrame>> BusExecutor<'_, P> {
    /// What the in-memory bus carried during the last rollout (start to last
    /// command, upload excluded); zero on SocketCAN.
    pub fn last_rollout_traffic(&self) -> sim_harness::bus::BusStats {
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
