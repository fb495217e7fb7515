//! The simulated tasks as the trainer uses them: with the options the CLI
//! exposes, the policy a learning run starts from, and the best return known.

use sim_harness::tasks::ball_in_cup::BallInCup;
use sim_harness::tasks::reach::Benchmark;
use sim_harness::{Task, TaskId};

use crate::imitation::{imitate, BasisChoice, ImitationError, ImitationOptions};
use crate::policy::PolicyFile;

/// Why a task could not be configured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// `alpha` was given for a task without it.
    #[error("--alpha applies to the ball-in-cup tasks only")]
    AlphaNotApplicable,
    /// `alpha` is not a positive number.
    #[error("--alpha must be a finite positive number, got {0}")]
    InvalidAlpha(f64),
}

/// `task`, with the ball-in-cup reward scaling `alpha` if given.
pub fn select(task: TaskId, alpha: Option<f64>) -> Result<Box<dyn Task>, TaskError> {
    let Some(alpha) = alpha else {
        return Ok(task.task());
    };
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(TaskError::InvalidAlpha(alpha));
    }
    match task {
        TaskId::BallInCup => Ok(Box::new(BallInCup::cartesian().with_alpha(alpha))),
        TaskId::BallInCupJoint => Ok(Box::new(BallInCup::joint().with_alpha(alpha))),
        _ => Err(TaskError::AlphaNotApplicable),
    }
}

/// The policy a learning run starts from when none is given: for `reach` and
/// `via-point` the unshaped primitive (start 0, goal 1, zero weights, as in
/// §4.2); for the other tasks the imitation of the task's bundled
/// demonstration (compiled in, see `sim_harness::bundled`) with the task's
/// kernel count (§4.3, §4.4, §4.5), uncoupled.
pub fn initial_policy(task: TaskId) -> Result<PolicyFile, InitialPolicyError> {
    let benchmark = match task {
        TaskId::Reach => Some(Benchmark::reach()),
        TaskId::ViaPoint => Some(Benchmark::via_point()),
        _ => None,
    };
    if let Some(b) = benchmark {
        let params = sim_harness::optimum::benchmark_params(&b);
        return Ok(PolicyFile::from_params(&params, &["q".to_string()], &[]));
    }
    let demo = sim_harness::bundled::teach_in(task)
        .map_err(|source| InitialPolicyError::Demo { task, source })?;
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(task.task().info().kernels),
        coupling_kernels: 0,
        ..ImitationOptions::default()
    };
    Ok(imitate(&demo, &options)?.policy)
}

/// Why a task's initial policy could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InitialPolicyError {
    /// Its bundled demonstration is broken.
    #[error("the bundled demonstration of {task}")]
    Demo {
        /// The task.
        task: TaskId,
        /// What is wrong with it.
        #[source]
        source: sim_harness::DemoError,
    },
    /// Imitation failed.
    #[error(transparent)]
    Imitation(#[from] ImitationError),
}

/// The best return the task's primitive can represent, where it is known:
/// computed for `reach` and `via-point` (see `sim_harness::optimum`), 1 for
/// the ball-in-cup tasks (the ball through the cup's center), unknown otherwise.
pub fn optimum(task: TaskId) -> Option<f64> {
    match task {
        TaskId::Reach => {
            Some(sim_harness::optimum::benchmark_optimum(&Benchmark::reach()).raw_return)
        }
        TaskId::ViaPoint => {
            Some(sim_harness::optimum::benchmark_optimum(&Benchmark::via_point()).raw_return)
        }
        TaskId::BallInCup | TaskId::BallInCupJoint => Some(1.0),
        TaskId::SwingUp => None,
    }
}
