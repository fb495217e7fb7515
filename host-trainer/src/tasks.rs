//! The simulated tasks as the trainer uses them: with the options the CLI
//! exposes, the policy a learning run starts from, and the best return known.

use sim_harness::tasks::ball_in_cup::{BallInCup, Tracking};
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
    /// `tracking` was given for a task without an arm.
    #[error("--tracking applies to the ball-in-cup tasks only")]
    TrackingNotApplicable,
}

/// The plant a run of `task` uses: `asked` if given, else the default
/// ([`Tracking::default`]). Only the ball-in-cup tasks have a choice; the
/// others run on [`Tracking::Ideal`], and asking them for a plant is an
/// error.
pub fn tracking(task: TaskId, asked: Option<Tracking>) -> Result<Tracking, TaskError> {
    match (ball_in_cup(task), asked) {
        (Some(_), asked) => Ok(asked.unwrap_or_default()),
        (None, None) => Ok(Tracking::Ideal),
        (None, Some(_)) => Err(TaskError::TrackingNotApplicable),
    }
}

/// `task` on the plant `tracking` (which only the ball-in-cup tasks have;
/// the others ignore it).
pub fn on_plant(task: TaskId, tracking: Tracking) -> Box<dyn Task> {
    match ball_in_cup(task) {
        Some(b) => Box::new(b.with_tracking(tracking)),
        None => task.task(),
    }
}

fn ball_in_cup(task: TaskId) -> Option<BallInCup> {
    match task {
        TaskId::BallInCup => Some(BallInCup::cartesian()),
        TaskId::BallInCupJoint => Some(BallInCup::joint()),
        _ => None,
    }
}

/// `task` on the default plant, with the ball-in-cup reward scaling
/// `alpha` if given.
pub fn select(task: TaskId, alpha: Option<f64>) -> Result<Box<dyn Task>, TaskError> {
    select_on(task, alpha, None)
}

/// `task` on the plant of [`tracking`], with the ball-in-cup reward
/// scaling `alpha` if given.
pub fn select_on(
    task: TaskId,
    alpha: Option<f64>,
    asked: Option<Tracking>,
) -> Result<Box<dyn Task>, TaskError> {
    let tracking = tracking(task, asked)?;
    let Some(alpha) = alpha else {
        return Ok(on_plant(task, tracking));
    };
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(TaskError::InvalidAlpha(alpha));
    }
    match ball_in_cup(task) {
        Some(b) => Ok(Box::new(b.with_alpha(alpha).with_tracking(tracking))),
        None => Err(TaskError::AlphaNotApplicable),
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
