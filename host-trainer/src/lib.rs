//! The host trainer: fits motor primitives to demonstrations and runs them on
//! the same core that is deployed.
//!
//! - [`policy_file`]: the versioned JSON policy file and its wire image.
//! - [`derivatives`]: velocity and acceleration estimates from positions.
//! - [`imitation`]: locally weighted regression of the shape weights (§3.2, §3.4).
//! - [`cross_validation`]: the kernel count chosen by cross-validation.
//! - [`reproduce`]: the open-loop reproduction of a policy by the core.
//! - [`bus_executor`]: running candidates on a core over a (simulated) CAN bus.
//! - [`candump`]: reading `candump -L` logs and decoding the protocol in them.
//! - `socketcan_port` (Linux): SocketCAN as an `embedded_can::nb::Can` port.
//! - [`deploy`]: handshake and policy upload to a core.
//! - [`evaluation`]: success rates on perturbations never seen in training.
//! - [`link`]: the host's end of the CAN link to a core (messages, policy upload).
//! - [`pipeline`]: the ball-in-a-cup pipeline end to end and the study over many runs.
//! - [`tasks`]: the simulated tasks by name; [`plot`]: pictures of rollouts.
//!
//! The binary `host-trainer` is a thin CLI over these modules. There is no
//! motor-primitive math here: phases, kernels and the transformation system
//! all come from `firmware-core`.

pub mod bus_executor;
pub mod candump;
pub mod cross_validation;
pub mod deploy;
pub mod derivatives;
pub mod evaluation;
pub mod experiment;
pub mod imitation;
pub mod learn;
pub mod link;
pub mod pipeline;
pub mod plot;
pub mod policy_file;
pub mod reproduce;
/// SocketCAN as an `embedded_can::nb::Can` port (Linux), shared with the core's runner.
#[cfg(target_os = "linux")]
pub use core_linux::socketcan_port;
pub mod tasks;
pub mod tuning;

pub use imitation::{imitate, BasisChoice, Imitation, ImitationError, ImitationOptions};
pub use policy_file::{PolicyFile, PolicyFileError};
pub use reproduce::reproduce;
