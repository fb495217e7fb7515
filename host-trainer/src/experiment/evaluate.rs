//! How well a policy does without exploration on a set of rollouts: the
//! learning curve's test set after every update, or perturbations it has
//! never seen (`host-trainer evaluate`, the pipeline's robustness table).
//!
//! [`evaluate`] runs the set's rollouts, each from its own initial state
//! drawn from the set's seed and purpose ([`Trials`]), and summarises: the
//! success rate with a 95 % Wilson score interval, the mean return, and the
//! distribution of the miss distance where the task has one. [`curve_point`]
//! is its learning-curve point alone, which a learning run takes after every
//! update: the same figures without keeping every rollout.

use firmware_core::HostParams;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim_harness::{
    RolloutBuffers, RolloutOptions, RolloutResult, RolloutSummary, Task, VisionModel,
};

use super::curve::CurvePoint;
use super::error::ExperimentError;
use super::policies::{run_rollout, with_rollout, with_rollout_pair};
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

/// The options of rollout `number` of `set`, drawn for `purpose`.
fn trial_options(
    set: &TestSet,
    purpose: Trials,
    vision: VisionModel,
    number: u64,
) -> RolloutOptions {
    RolloutOptions {
        seed: purpose.seed(set.seed, number, set.perturbation_scale),
        perturbation_scale: set.perturbation_scale,
        vision,
        ..RolloutOptions::default()
    }
}

/// `evaluate(..).curve_point(0)`, bit for bit, without keeping the
/// rollouts: each one's return and success are read from its summary
/// (the rewards stay in the thread's rollout buffers), so a set of one
/// rollout allocates nothing.
pub fn curve_point(
    task: &dyn Task,
    params: &HostParams,
    vision: VisionModel,
    set: &TestSet,
    purpose: Trials,
) -> Result<CurvePoint, ExperimentError> {
    let score =
        |summary: RolloutSummary, _: &mut RolloutBuffers| (summary.total, summary.outcome.success);
    let run = |i: usize| {
        let number = i as u64;
        let options = trial_options(set, purpose, vision, number);
        with_rollout(task, params, &options, number, score)
    };
    let pair = |i: usize| trial_pair(task, params, set, (purpose, vision), i, score);
    let trials = set.trials.max(1);
    // The returns summed in rollout order, as `evaluate` sums them.
    let (sum, successes) = if trials > 1 {
        let each: Vec<(f64, Option<bool>)> = every_trial(task, trials, run, pair)?;
        let successes = each
            .iter()
            .try_fold(0, |k, (_, s)| s.map(|s| k + usize::from(s)));
        (each.iter().map(|(r, _)| r).sum::<f64>(), successes)
    } else {
        let (r, success) = run(0)?;
        ([r].iter().sum::<f64>(), success.map(usize::from))
    };
    Ok(CurvePoint {
        rollout: 0,
        value: sum / trials as f64,
        success: successes.map(|k| k == trials),
        success_rate: successes.map(|k| k as f64 / trials as f64),
    })
}

/// Trials `i` and `i + 1` of `set` for `purpose` together
/// ([`with_rollout_pair`]), `take` reading each one's buffers.
fn trial_pair<T>(
    task: &dyn Task,
    params: &HostParams,
    set: &TestSet,
    (purpose, vision): (Trials, VisionModel),
    i: usize,
    mut take: impl FnMut(RolloutSummary, &mut RolloutBuffers) -> T,
) -> [Result<T, ExperimentError>; 2] {
    let numbers = [i as u64, i as u64 + 1];
    let options = numbers.map(|n| trial_options(set, purpose, vision, n));
    with_rollout_pair(
        task,
        [params; 2],
        [&options[0], &options[1]],
        numbers,
        |_, s, b| take(s, b),
    )
}

/// Trials `0..trials` in order, in parallel: two at a time (`pair(i)` for
/// trials `i` and `i + 1`) where the task's plants step two together and
/// there are pairs enough for every core, one at a time (`one(i)`)
/// otherwise; the same values either way.
fn every_trial<T: Send>(
    task: &dyn Task,
    trials: usize,
    one: impl Fn(usize) -> Result<T, ExperimentError> + Sync + Send,
    pair: impl Fn(usize) -> [Result<T, ExperimentError>; 2] + Sync + Send,
) -> Result<Vec<T>, ExperimentError> {
    if !task.pairs_rollouts() || trials < 4 * rayon::current_num_threads() {
        return (0..trials).into_par_iter().map(&one).collect();
    }
    let pairs: Vec<[Result<T, ExperimentError>; 2]> = (0..trials / 2)
        .into_par_iter()
        .map(|k| pair(2 * k))
        .collect();
    let mut out = Vec::with_capacity(trials);
    for [a, b] in pairs {
        out.push(a?);
        out.push(b?);
    }
    if trials % 2 == 1 {
        out.push(one(trials - 1)?);
    }
    Ok(out)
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
        let options = trial_options(set, purpose, vision, number);
        run_rollout(task, params, &options, number)
    };
    let pair = |i: usize| {
        trial_pair(
            task,
            params,
            set,
            (purpose, vision),
            i,
            |summary, buffers| RolloutResult {
                rewards: buffers.rewards.clone(),
                outcome: summary.outcome,
                transform: summary.transform,
                trace: summary.trace,
                exploration_noise: summary.explored.then(|| buffers.exploration_noise.clone()),
            },
        )
    };
    let trials = set.trials.max(1);
    let results: Vec<RolloutResult> = if trials > 1 {
        every_trial(task, trials, run, pair)?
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
    fn the_curve_point_is_the_evaluations_bit_for_bit() {
        use sim_harness::TaskId;
        let sets = [
            TestSet::NOMINAL,
            TestSet {
                trials: 6,
                perturbation_scale: 1.0,
                seed: 11,
            },
        ];
        for id in [TaskId::Reach, TaskId::BallInCup] {
            let task = id.task();
            let params = crate::tasks::initial_policy(id)
                .unwrap()
                .to_params()
                .unwrap();
            for set in &sets {
                for purpose in [Trials::LearningCurve, Trials::HeldOut] {
                    let vision = VisionModel::late(0.005);
                    let full = evaluate(task.as_ref(), &params, vision, set, purpose).unwrap();
                    let point = curve_point(task.as_ref(), &params, vision, set, purpose).unwrap();
                    let expected = full.curve_point(0);
                    assert_eq!(
                        point.value.to_bits(),
                        expected.value.to_bits(),
                        "{id:?} {set:?}"
                    );
                    assert_eq!(point.success, expected.success, "{id:?} {set:?}");
                    assert_eq!(
                        point.success_rate.map(f64::to_bits),
                        expected.success_rate.map(f64::to_bits),
                        "{id:?} {set:?}"
                    );
                }
            }
        }
    }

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
