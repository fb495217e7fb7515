//! Why an experiment stopped.

use std::path::PathBuf;

use crate::learn::LearnerError;
use crate::policy::PolicyFileError;

/// Why an experiment stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A candidate is not a valid policy (a learner diverged, say).
    #[error("rollout {rollout}: the candidate is not a valid policy, the learner has diverged")]
    InvalidCandidate {
        /// Number of the rollout.
        rollout: u64,
        /// Why the core refused it.
        #[source]
        source: firmware_core::PolicyError,
    },
    /// A run of a comparison failed.
    #[error("{algorithm}, run {run}")]
    Run {
        /// The learner.
        algorithm: &'static str,
        /// The run.
        run: usize,
        /// What went wrong.
        #[source]
        source: Box<ExperimentError>,
    },
    /// The rollout could not run.
    #[error("rollout {rollout}")]
    Rollout {
        /// Number of the rollout.
        rollout: u64,
        /// Why.
        #[source]
        source: sim_harness::RolloutError,
    },
    /// The learner refused its feedback.
    #[error(transparent)]
    Learner(#[from] LearnerError),
    /// The executor's transport to the core failed (its own error type,
    /// e.g. `can::BusError`, is the source).
    #[error("rollout {rollout}: the transport to the core failed")]
    Transport {
        /// Number of the rollout.
        rollout: u64,
        /// What went wrong.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// The initial policy is unusable.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    /// The learned parameters cannot be laid out (a gain map of another shape).
    #[error(transparent)]
    Space(#[from] crate::learn::SpaceError),
    /// The checkpoint directory holds the checkpoint of another run.
    #[error("checkpoint {path}: it belongs to a different run (task, learner, settings, rollouts or seed differ); use another directory")]
    CheckpointOfOtherRun {
        /// The file.
        path: PathBuf,
    },
    /// The checkpoint could not be read or written.
    #[error("checkpoint {path}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: CheckpointError,
    },
}

/// What went wrong with a checkpoint.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CheckpointError {
    /// It could not be read, written or renamed.
    #[error("cannot read or write it")]
    Io(#[from] std::io::Error),
    /// It is not a checkpoint of this version.
    #[error("unreadable")]
    Json(#[from] serde_json::Error),
}
