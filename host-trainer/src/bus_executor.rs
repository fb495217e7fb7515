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

struct World {
    bus: VirtualBus,
    core_port: BusPort,
    robot_port: BusPort,
    node: Box<SimCore>,
    robot: Option<BusRobot>,
    counters: (protocol::alive::AliveCounter, protocol::alive::AliveCounter),
    now: u32,
}

impl World {
    /// One control tick of everything but the trainer.
    fn step(&mut self) {
        if let Some(robot) = self.robot.as_mut() {
            robot.before_tick(&mut self.robot_port);
        }
        self.bus.advance();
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
        self.bus.advance();
        if let Some(robot) = self.robot.as_mut() {
            robot.after_tick(&mut self.robot_port);
        }
        self.now = self.now.wrapping_add(1);
    }
}

/// Runs candidates on a simulated core over an in-memory CAN bus.
pub struct BusExecutor<'a> {
    task: &'a dyn Task,
    perturbation_scale: f64,
    vision: VisionModel,
    seed: u64,
    state: RefCell<(Link<BusPort>, World, u16, u32, u8)>,
    mtu: usize,
    rollout_traffic: RefCell<sim_harness::bus::BusStats>,
}

impl std::fmt::Debug for BusExecutor<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BusExecutor")
            .field("task", &self.task.info().name)
            .finish()
    }
}

impl<'a> BusExecutor<'a> {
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
        let config = NodeConfig {
            node: CORE,
            mtu,
            heartbeat_timeout: 25,
            heartbeat_period: 250,
            reassembly_timeout: 25,
            observation_timeout: 10,
            limits: [JointLimits::UNLIMITED; 8],
            limit_action: LimitAction::Clamp,
        };
        let world = World {
            bus,
            core_port,
            robot_port,
            node: Box::new(SimCore::new(config)),
            robot: None,
            counters: Default::default(),
            now: 0,
        };
        Self {
            task,
            perturbation_scale,
            vision,
            seed,
            state: RefCell::new((Link::new(host, mtu), world, 0, 0, 0)),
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
        let (link, world, upload, rollout_id, heartbeat) = &mut *state;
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
        let before = world.bus.stats();
        link.send(CORE, &Message::Arm).map_err(link_error)?;
        link.send(
            CORE,
            &Message::StartRollout {
                rollout: *rollout_id,
                ticks,
                seed,
                sigma,
            },
        )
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
        let after = world.bus.stats();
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
        Ok(Feedback { rewards })
    }
}

impl BusExecutor<'_> {
    /// What the bus carried during the last rollout (start to last command,
    /// upload excluded).
    pub fn last_rollout_traffic(&self) -> sim_harness::bus::BusStats {
        *self.rollout_traffic.borrow()
    }

    /// What the bus carried so far.
    pub fn bus_stats(&self) -> sim_harness::bus::BusStats {
        self.state.borrow().1.bus.stats()
    }
}

impl Executor for BusExecutor<'_> {
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        batch
            .iter()
            .enumerate()
            .map(|(i, c)| self.run_one(c, first + i as u64))
            .collect()
    }
}
