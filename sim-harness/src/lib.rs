//! The simulated side of the project: the demonstration format and synthetic
//! demonstrations standing in for kinesthetic teach-in.
//!
//! - [`bus`]: an in-memory CAN bus with seeded fault injection.
//! - [`robot`]: the simulated robot and its vision as a node on a CAN bus.
//! - [`demo`]: the demonstration CSV format (read with line-and-column errors, and write).
//! - [`synthetic`]: generated demonstrations (minimum-jerk and multi-hump
//!   movements) and the files bundled under `sim-harness/demos/`.
//!
//! The closed-loop tasks of the thesis (reaching, via-point, swing-up,
//! ball-in-a-cup) will live here too, running `firmware-core` itself.

pub mod bus;
pub mod demo;
pub mod optimum;
pub mod robot;
pub mod rollout;
pub mod synthetic;
pub mod task;
pub mod tasks;

pub use demo::{Channel, DemoError, DemoErrorKind, Demonstration, WriteOptions};
pub use rollout::{rollout, RolloutError, RolloutOptions, RolloutResult, Trace, VisionModel, DT};
pub use task::{ExternalState, Outcome, Plant, RewardTransform, Task, TaskInfo, TaskParameter};
