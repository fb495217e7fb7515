//! Selecting a simulated task by name, with the options the CLI exposes.

use sim_harness::tasks::ball_in_cup::BallInCup;
use sim_harness::Task;

use crate::{imitate, BasisChoice, ImitationOptions, PolicyFile};

/// Why a task could not be selected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// No task has this name.
    #[error("unknown task `{0}`; `host-trainer tasks` lists them")]
    Unknown(String),
    /// `alpha` was given for a task without it.
    #[error("--alpha applies to the ball-in-cup tasks only")]
    AlphaNotApplicable,
    /// `alpha` is not a positive number.
    #[error("--alpha must be a finite positive number, got {0}")]
    InvalidAlpha(f64),
}

/// The task called `name`, with the ball-in-cup reward scaling `alpha` if given.
pub fn select(name: &str, alpha: Option<f64>) -> Result<Box<dyn Task>, TaskError> {
    let task =
        sim_harness::tasks::by_name(name).ok_or_else(|| TaskError::Unknown(name.to_string()))?;
    let Some(alpha) = alpha else {
        return Ok(task);
    };
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(TaskError::InvalidAlpha(alpha));
    }
    match name {
        "ball-in-cup" => Ok(Box::new(BallInCup::cartesian().with_alpha(alpha))),
        "ball-in-cup-joint" => Ok(Box::new(BallInCup::joint().with_alpha(alpha))),
        _ => Err(TaskError::AlphaNotApplicable),
    }
}

/// The policy a learning run starts from when none is given: for `reach` and
/// `via-point` the unshaped primitive (start 0, goal 1, zero weights, as in
/// §4.2); for the other tasks the imitation of the task's bundled
/// demonstration with the task's kernel count (§4.3, §4.4, §4.5), uncoupled.
pub fn initial_policy(name: &str) -> Result<PolicyFile, InitialPolicyError> {
    use sim_harness::tasks::reach::Benchmark;
    let benchmark = match name {
        "reach" => Some(Benchmark::reach()),
        "via-point" => Some(Benchmark::via_point()),
        _ => None,
    };
    if let Some(b) = benchmark {
        let params = sim_harness::optimum::benchmark_params(&b);
        return Ok(PolicyFile::from_params(&params, &["q".to_string()], &[]));
    }
    let task =
        sim_harness::tasks::by_name(name).ok_or_else(|| TaskError::Unknown(name.to_string()))?;
    let path = sim_harness::synthetic::demos_dir().join(format!("{name}.csv"));
    let text = std::fs::read_to_string(&path)
        .map_err(|e| InitialPolicyError::Demo(path.display().to_string(), e.to_string()))?;
    let demo = sim_harness::Demonstration::parse_csv(&text)
        .map_err(|e| InitialPolicyError::Demo(path.display().to_string(), e.to_string()))?;
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(task.info().kernels),
        coupling_kernels: 0,
        ..ImitationOptions::default()
    };
    Ok(imitate(&demo, &options)?.policy)
}

/// Why a task's initial policy could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InitialPolicyError {
    /// The task is unknown.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// Its bundled demonstration is missing or broken.
    #[error("demonstration {0}: {1}")]
    Demo(String, String),
    /// Imitation failed.
    #[error(transparent)]
    Imitation(#[from] crate::ImitationError),
}

/// The best return the task's primitive can represent, where it is known:
/// computed for `reach` and `via-point` (see `sim_harness::optimum`), 1 for
/// the ball-in-cup tasks (the ball through the cup's center), unknown otherwise.
pub fn optimum(name: &str) -> Option<f64> {
    use sim_harness::tasks::reach::Benchmark;
    match name {
        "reach" => Some(sim_harness::optimum::benchmark_optimum(&Benchmark::reach()).raw_return),
        "via-point" => {
            Some(sim_harness::optimum::benchmark_optimum(&Benchmark::via_point()).raw_return)
        }
        "ball-in-cup" | "ball-in-cup-joint" => Some(1.0),
        _ => None,
    }
}
