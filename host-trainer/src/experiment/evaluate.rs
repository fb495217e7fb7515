//! How well a policy does without exploration on a set of rollouts: the
//! learning curve's test set after every update, or perturbations it has
//! never seen (`host-trainer evaluate`, the pipeline's robustness table).
//!
//! [`evaluate`] runs the set's rollouts, each from its own initial state
//! drawn from the set's seed and purpose ([`Trials`]), and summarises: the
//! success rate with a 95 % Wilson score interval, the mean return, and the
//! distribution of the miss distance where the task has one.

use firmware_core::HostParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim_harness::{RolloutOptions, RolloutResult, Task, VisionModel};

use super::curve::CurvePoint;
use super::error::ExperimentError;
use super::policies::run_rollout;
use super::seeds::Trials;

/// A set of evaluation rollouts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TestSet {
    /// Rollouts (1 with scale 0: the nominal initial state).
    pub trials: usize,
    /// Their initial-state perturbation scale.
    pub perturbation_scale: f64,
    /// Seed of their perturbations: the same set every time it is scored.
    pub seed: u64,
}

impl TestSet {
    /// One rollout from the nominal initial state.
    pub const NOMINAL: Self = Self {
        trials: 1,
        perturbation_scale: 0.0,
        seed: 0,
    };
}

impl Default for TestSet {
    fn default() -> Self {
        Self::NOMINAL
    }
}

/// The summary of an evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Rollouts run.
    pub trials: usize,
    /// Rollouts that succeeded (for tasks with success).
    pub successes: Option<usize>,
    /// 95 % Wilson score interval of the success rate.
    pub success_interval: Option<(f64, f64)>,
    /// Mean of the task's return.
    pub mean_return: f64,
    /// The task's return of every rollout, in the set's order.
    pub returns: Vec<f64>,
    /// Miss distances at the rim plane, sorted (ball-in-cup; rollouts whose
    /// ball never came down through it are left out).
    pub misses: Vec<f64>,
    /// Rollouts whose ball never came down through the rim plane.
    pub never_crossed: usize,
}

impl Evaluation {
    /// The fraction of rollouts that succeeded, for tasks with success.
    pub fn success_rate(&self) -> Option<f64> {
        self.successes.map(|k| k as f64 / self.trials.max(1) as f64)
    }

    /// This evaluation as the learning curve's point after `rollout` rollouts.
    pub fn curve_point(&self, rollout: usize) -> CurvePoint {
        CurvePoint {
            rollout,
            value: self.mean_return,
            success: self.successes.map(|k| k == self.trials),
            success_rate: self.success_rate(),
        }
    }

    /// The miss distance at quantile `p` (0 to 1), nearest rank.
    pub fn miss_quantile(&self, p: f64) -> Option<f64> {
        let last = self.misses.len().checked_sub(1)?;
        let i = (last as f64 * p.clamp(0.0, 1.0)).round() as usize;
        self.misses.get(i).copied()
    }
}

/// The Wilson score interval of `k` successes in `n` trials at 95 %.
pub fn wilson_interval(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Runs `params` on `task` without exploration on every rollout of `set`,
/// their initial states drawn for `purpose`, with `vision`.
pub fn evaluate(
    task: &dyn Task,
    params: &HostParams,
    vision: VisionModel,
    set: &TestSet,
    purpose: Trials,
) -> Result<Evaluation, ExperimentError> {
    let run = |i: usize| {
        let number = i as u64;
        let options = RolloutOptions {
            seed: purpose.seed(set.seed, number, set.perturbation_scale),
            perturbation_scale: set.perturbation_scale,
            vision,
            ..RolloutOptions::default()
        };
        run_rollout(task, params, &options, number)
    };
    let trials = set.trials.max(1);
    let results: Vec<RolloutResult> = if trials > 1 {
        (0..trials)
            .into_par_iter()
            .map(run)
            .collect::<Result<_, _>>()?
    } else {
        vec![run(0)?]
    };
    let successes = results
        .iter()
        .map(|r| r.outcome.success)
        .collect::<Option<Vec<bool>>>()
        .map(|s| s.iter().filter(|x| **x).count());
    let mut misses: Vec<f64> = results
        .iter()
        .filter_map(|r| r.outcome.miss_distance)
        .collect();
    misses.sort_by(f64::total_cmp);
    let never_crossed = if task.layout().id.is_ball_in_cup() {
        results.len() - misses.len()
    } else {
        0
    };
    let returns: Vec<f64> = results.iter().map(RolloutResult::raw_return).collect();
    Ok(Evaluation {
        trials,
        successes,
        success_interval: successes.map(|k| wilson_interval(k, trials)),
        mean_return: returns.iter().sum::<f64>() / trials as f64,
        returns,
        misses,
        never_crossed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_matches_known_values() {
        let (lo, hi) = wilson_interval(8, 10);
        assert!(
            (lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(0, 20);
        assert!(lo == 0.0 && (hi - 0.1611).abs() < 1e-3);
    }
}
