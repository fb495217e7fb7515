//! Running learners against tasks.
//!
//! - [`executor`]: where candidates run (the trait, the in-process
//!   simulation, averaging over perturbations);
//! - [`run`](mod@run): one learning run, resumable from a checkpoint;
//! - [`compare`](mod@compare): many runs of several learners, summarised;
//! - [`evaluate`](mod@evaluate): a policy scored without exploration on a set of rollouts;
//! - [`curve`]: the learning curve;
//! - [`policies`]: one reusable core policy per thread;
//! - [`seeds`]: every seed, derived from the user's by name;
//! - [`error`].
//!
//! Everything is a function of the seed: each run's learner seed and each
//! rollout's environment seed (the ball's initial perturbation) are derived
//! from the experiment seed, the learner, the run and the rollout's number,
//! so results do not depend on how many threads run them.

pub mod compare;
pub mod curve;
pub mod error;
pub mod evaluate;
pub mod executor;
pub mod policies;
pub mod rollouts;
pub mod run;
pub mod seeds;

pub use compare::{compare, near_optimum, summary_csv, CompareConfig, Comparison, Summary};
pub use curve::{curve_csv, CurvePoint};
pub use error::{CheckpointError, ExperimentError};
pub use evaluate::{curve_point, evaluate, wilson_interval, Evaluation, TestSet};
pub use executor::{Averaging, BatchMean, Executor, SimExecutor, UnknownBatchMean};
pub use rollouts::{rollouts_csv, RolloutRecord};
pub use run::{
    checkpoint_tracking, learn, new_learner, BestScored, LearnConfig, LearnOutcome, RunState,
};
pub use seeds::{derive_seed, Stream, Trials};
