//! The host trainer: fits motor primitives to demonstrations, improves them
//! by trial and error, and runs them on the same core that is deployed.
//!
//! The layers, each a module, each depending only on those listed before it:
//!
//! - [`policy`]: the policy file (versioned JSON), its wire image, and its
//!   open-loop reproduction by the core.
//! - [`imitation`]: fitting a policy to a demonstration by locally weighted
//!   regression (§3.2, §3.4), the kernel count by cross-validation.
//! - [`tasks`]: the simulated tasks as the trainer uses them (options, the
//!   policy a run starts from, the known optimum).
//! - [`learn`]: the learners of §2 behind one ask/tell trait, and their
//!   tuned settings per task.
//! - [`experiment`]: executors that run candidates, learning runs with
//!   checkpoints, comparisons, evaluation, and the named seed streams.
//! - [`can`]: the trainer's end of the CAN bus: the link to a core, deploy,
//!   the bus executor, `candump` logs.
//! - [`pipeline`]: the ball-in-a-cup pipeline end to end and the study over
//!   many runs; the swing-up end to end.
//! - [`report`]: plots, the animated replay, and the demo's files.
//!
//! The binary `host-trainer` is a thin CLI over these modules (its
//! subcommands are in `src/cli/`). There is no motor-primitive math here:
//! phases, kernels and the transformation system all come from
//! `firmware-core`; the tasks and their plants from `sim-harness`.

pub mod can;
pub mod experiment;
pub mod imitation;
pub mod learn;
pub mod pipeline;
pub mod policy;
pub mod report;
pub mod tasks;

pub use imitation::{imitate, BasisChoice, Imitation, ImitationError, ImitationOptions};
pub use policy::{reproduce, PolicyFile, PolicyFileError};
