//! The ball-in-a-cup pipeline of §4.4 and §4.5, end to end.
//!
//! 1. Imitation of the task's bundled demonstration (31 kernels per dof,
//!    uncoupled), which misses the cup.
//! 2. PoWER on the shape weights from the nominal initial state until the
//!    ball goes in (the learning curve scores the mean policy after every
//!    update).
//! 3. Perceptual coupling: `ȳ` fitted to the learned motion
//!    ([`expected`]), then PoWER on the gains `κ`, `δ` from zero (as
//!    imitation leaves them, §3.4; from the hand-tuned gains on request)
//!    with the ball's initial state perturbed at 1× σ, every candidate
//!    scored over a small batch of freshly drawn perturbations in the log
//!    domain; the learning curve scores the mean policy on a fixed test set
//!    of perturbations.
//! 4. The hand-tuned coupling ([`hand_tuned`]) as the baseline to beat.
//! 5. Evaluation on perturbations never seen in training or tuning, at 1×,
//!    2× and 3× σ: no coupling, hand-tuned, learned.
//!
//! Both tasks run every step: the Cartesian one learns the same-axis gains
//! (x→x, y→y, z→z), the joint-space one every gain from the ball's three
//! axes to the seven joints (perception in task space, action in joint
//! space, §4.5). Every stage is a function of the seed.
//!
//! - [`config`]: what a run is; [`run`](mod@run): the stages and their results.
//! - [`expected`]: `ȳ` from the learned motion.
//! - [`hand_tuned`]: the hand-tuned coupling.
//! - [`study`]: many runs of the pipeline and the table of the thesis's figures.
//! - [`swing_up`]: the swing-up end to end.
//! - [`progress`]: progress per stage; [`error`].
//!
//! What `host-trainer demo` writes of it is `crate::report::artifacts`.

pub mod config;
pub mod error;
pub mod expected;
pub mod hand_tuned;
pub mod progress;
pub mod run;
pub mod study;
pub mod swing_up;

pub use crate::learn::tuning::PowerChoices;
pub use config::{coupling_task, coupling_task_on, CouplingConfig, PipelineConfig};
pub use error::PipelineError;
pub use progress::Progress;
pub use run::{converged_after, run, CouplingStage, PipelineRun, Robustness, ShapeStage};
