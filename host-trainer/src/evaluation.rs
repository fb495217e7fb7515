//! How well a policy does on perturbed initial states it has not seen.
//!
//! [`evaluate`] runs `trials` rollouts, each with its own initial-state
//! perturbation drawn from the seed, and summarises: the success rate with a
//! 95 % Wilson score interval, the mean return, and the distribution of the
//! miss distance where the task has one.

use firmware_core::HostPolicy;
use rayon::prelude::*;
use sim_harness::{rollout, RolloutOptions, Task, VisionModel};

use crate::experiment::{derive_seed, ExperimentError};
use crate::policy_file::PolicyFile;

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
    /// Miss distances at the rim plane, sorted (ball-in-cup; rollouts whose
    /// ball never came down through it are left out).
    pub misses: Vec<f64>,
    /// Rollouts whose ball never came down through the rim plane.
    pub never_crossed: usize,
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

/// Runs `policy` on `task` `trials` times with initial states perturbed at
/// `scale`, the perturbations drawn from `seed` (distinct from training's).
pub fn evaluate(
    task: &dyn Task,
    policy: &PolicyFile,
    trials: usize,
    scale: f64,
    seed: u64,
) -> Result<Evaluation, ExperimentError> {
    let params = policy.to_params()?;
    let results: Vec<sim_harness::RolloutResult> = (0..trials)
        .into_par_iter()
        .map(|i| {
            let mut core = HostPolicy::new(params.clone()).map_err(|source| {
                ExperimentError::InvalidCandidate {
                    rollout: i as u64,
                    source,
                }
            })?;
            let options = RolloutOptions {
                seed: derive_seed(seed ^ 0xE7A1_0000_0000_0000, i as u64),
                perturbation_scale: scale,
                vision: VisionModel::default(),
                ..RolloutOptions::default()
            };
            rollout(task, &mut core, &options).map_err(|source| ExperimentError::Rollout {
                rollout: i as u64,
                source,
            })
        })
        .collect::<Result<_, _>>()?;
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
    let never_crossed = if task.info().name.starts_with("ball-in-cup") {
        results.len() - misses.len()
    } else {
        0
    };
    Ok(Evaluation {
        trials,
        successes,
        success_interval: successes.map(|k| wilson_interval(k, trials)),
        mean_return: results.iter().map(|r| r.raw_return()).sum::<f64>() / trials.max(1) as f64,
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
