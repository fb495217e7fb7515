//! Why the pipeline stopped.

use crate::experiment::ExperimentError;
use crate::imitation::ImitationError;
use crate::policy::PolicyFileError;
use crate::tasks::InitialPolicyError;

/// Why the pipeline stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Learning or evaluation failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// A policy is unusable.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    /// Imitation failed.
    #[error(transparent)]
    Imitation(#[from] ImitationError),
    /// The initial policy could not be made.
    #[error(transparent)]
    Initial(#[from] InitialPolicyError),
    /// A rollout could not run.
    #[error(transparent)]
    Rollout(#[from] sim_harness::RolloutError),
    /// The task perceives nothing to couple to.
    #[error("task `{0}` has no external state to couple to")]
    NoExternalState(sim_harness::TaskId),
    /// The recorded rollout has no trace.
    #[error("the rollout recorded no trace")]
    NoTrace,
    /// The trace lacks a column.
    #[error("the rollout's trace has no column `{0}`")]
    MissingColumn(String),
    /// The fitted `ȳ` would run on another time scale than the policy.
    #[error("the learned motion's duration differs from the policy's")]
    DurationMismatch,
    /// Coupling gains were asked of an uncoupled policy.
    #[error("the policy has no coupling gains")]
    Uncoupled,
}
