//! The simulated side of the project: the thesis's tasks with the deployed
//! core (`firmware-core`) running inside at 500 Hz, the demonstration format,
//! and the demonstrations that ship with the project.
//!
//! - [`task`]: what a task is (a plant the core drives, its reward, its
//!   constants for people); [`tasks`]: the tasks by [`tasks::TaskId`]
//!   (`reach`, `via-point`, `swing-up`, `ball-in-cup`, `ball-in-cup-joint`).
//! - [`rollout`](mod@rollout): the closed loop, one 2 ms tick at a time, with the 200 Hz
//!   vision model; a rollout is a function of its seed.
//! - [`optimum`]: the best return the benchmark tasks' primitive can represent.
//! - [`robot`]: the simulated robot and its camera as a node on a CAN bus
//!   (any `embedded_can::nb::Can` port; the ports are in `can-ports`).
//! - [`keys`]: the simulated sensors' keys from a key file (`sim-robot --key`).
//! - [`demo`]: the demonstration CSV format (read with line-and-column
//!   errors, and write).
//! - [`synthetic`]: movement profiles and generated demonstrations;
//!   [`bundled`]: the files under `sim-harness/demos/`, compiled in.
//!
//! Dependencies point one way: `tasks` use `synthetic` and `demo`;
//! `bundled` uses the tasks; `rollout` and `robot` use `task`. Nothing here
//! learns: the learners are the host trainer's.

pub mod bundled;
pub mod demo;
pub mod keys;
pub mod optimum;
pub mod robot;
pub mod rollout;
pub mod synthetic;
pub mod task;
pub mod tasks;

pub use demo::{Channel, DemoError, DemoErrorKind, Demonstration, WriteOptions};
pub use rollout::{
    rollout, rollout_cached, rollout_cached_into, rollout_pair_cached_into, PhaseCache,
    RolloutBuffers, RolloutError, RolloutOptions, RolloutResult, RolloutSummary, Trace,
    VisionModel, DT,
};
pub use task::{
    ticks_for, ExternalState, Outcome, Plant, PlantPair, RewardTransform, Task, TaskInfo,
    TaskLayout, TaskParameter,
};
pub use tasks::TaskId;
