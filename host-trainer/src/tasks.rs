//! Selecting a simulated task by name, with the options the CLI exposes.

use sim_harness::tasks::ball_in_cup::BallInCup;
use sim_harness::Task;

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
