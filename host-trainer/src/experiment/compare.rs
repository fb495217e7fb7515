//! Comparisons of learners: independent runs of each from the same start,
//! in parallel, their curves summarised against the task's optimum.

use rayon::prelude::*;
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{Task, TaskId};

use super::curve::CurvePoint;
use super::error::ExperimentError;
use super::evaluate::TestSet;
use super::executor::{BatchMean, SimExecutor};
use super::run::{learn, LearnConfig};
use super::seeds::comparison_run_seed;
use crate::learn::{Algorithm, ParamKindSet, Settings};
use crate::policy::PolicyFile;

/// The learning curves of several learners over independent runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Per learner, in the order asked: its runs' curves.
    pub runs: Vec<(Algorithm, Vec<Vec<CurvePoint>>)>,
}

/// One learner's summary over its runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The learner.
    pub algorithm: Algorithm,
    /// Mean final return.
    pub final_mean: f64,
    /// Standard deviation of the final return.
    pub final_std: f64,
    /// Mean and standard deviation of the rollouts to 99 % of the optimum,
    /// over the runs that reached it; `None` without an optimum or when no run did.
    pub to_optimum: Option<(f64, f64)>,
    /// Runs that reached 99 % of the optimum.
    pub reached: usize,
    /// Rollouts after which this learner's mean curve first reaches the best
    /// final mean return of the *other* learners (`None` if it never does).
    pub to_best_other_final: Option<usize>,
    /// Runs.
    pub runs: usize,
}

/// Whether `value` is within 1 % of `optimum`: for a positive optimum at
/// least 99 % of it, for a negative one (a cost) at most 101 % of its cost.
pub fn near_optimum(value: f64, optimum: f64) -> bool {
    if optimum >= 0.0 {
        value >= 0.99 * optimum
    } else {
        value >= 1.01 * optimum
    }
}

fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

impl Comparison {
    /// The mean over runs of a learner's curve: `(rollouts, mean return)`.
    pub fn mean_curve(runs: &[Vec<CurvePoint>]) -> Vec<(usize, f64)> {
        let len = runs.iter().map(Vec::len).min().unwrap_or(0);
        (0..len)
            .map(|i| {
                let sum: f64 = runs.iter().map(|c| c[i].value).sum();
                (runs[0][i].rollout, sum / runs.len() as f64)
            })
            .collect()
    }

    /// Per-learner summaries against `optimum` (if the task has one).
    pub fn summaries(&self, optimum: Option<f64>) -> Vec<Summary> {
        let finals: Vec<f64> = self
            .runs
            .iter()
            .map(|(_, runs)| {
                Self::mean_curve(runs)
                    .last()
                    .map_or(f64::NEG_INFINITY, |p| p.1)
            })
            .collect();
        self.runs
            .iter()
            .enumerate()
            .map(|(index, (algorithm, runs))| {
                let best_other = finals
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != index)
                    .map(|(_, v)| *v)
                    .fold(f64::NEG_INFINITY, f64::max);
                let to_best_other_final = Self::mean_curve(runs)
                    .iter()
                    .find(|(_, v)| best_other.is_finite() && *v >= best_other)
                    .map(|p| p.0);
                let finals: Vec<f64> = runs
                    .iter()
                    .filter_map(|c| c.last().map(|p| p.value))
                    .collect();
                let (final_mean, final_std) = mean_std(&finals);
                let hits: Vec<f64> = match optimum {
                    Some(o) => runs
                        .iter()
                        .filter_map(|c| {
                            c.iter()
                                .find(|p| near_optimum(p.value, o))
                                .map(|p| p.rollout as f64)
                        })
                        .collect(),
                    None => Vec::new(),
                };
                Summary {
                    algorithm: *algorithm,
                    final_mean,
                    final_std,
                    to_optimum: (!hits.is_empty()).then(|| mean_std(&hits)),
                    reached: hits.len(),
                    to_best_other_final,
                    runs: runs.len(),
                }
            })
            .collect()
    }

    /// `algorithm,run,rollout,return`.
    pub fn returns_csv(&self) -> String {
        let mut out = String::from("algorithm,run,rollout,return\n");
        for (a, runs) in &self.runs {
            for (r, curve) in runs.iter().enumerate() {
                for p in curve {
                    out.push_str(&format!("{},{},{},{}\n", a.name(), r, p.rollout, p.value));
                }
            }
        }
        out
    }
}

/// The summary table as CSV.
pub fn summary_csv(summaries: &[Summary]) -> String {
    let mut out = String::from(
        "algorithm,final_return_mean,final_return_std,rollouts_to_99pct_mean,rollouts_to_99pct_std,runs_reaching_99pct,runs,rollouts_to_best_other_final\n",
    );
    for s in summaries {
        let (m, d) = s
            .to_optimum
            .map_or((String::new(), String::new()), |(m, d)| {
                (format!("{m}"), format!("{d}"))
            });
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            s.algorithm.name(),
            s.final_mean,
            s.final_std,
            m,
            d,
            s.reached,
            s.runs,
            s.to_best_other_final
                .map_or(String::new(), |r| r.to_string())
        ));
    }
    out
}

/// What a comparison is.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareConfig {
    /// The task.
    pub task: TaskId,
    /// Learners and their settings.
    pub learners: Vec<(Algorithm, Settings)>,
    /// Which parameters are adapted.
    pub kinds: ParamKindSet,
    /// Independent runs per learner.
    pub runs: usize,
    /// Rollouts per run.
    pub rollouts: usize,
    /// Experiment seed.
    pub seed: u64,
    /// Initial-state perturbation scale of training rollouts.
    pub perturbation_scale: f64,
    /// The plant `task` runs on (recorded in every run's configuration).
    pub tracking: Tracking,
}

/// Runs every learner `runs` times from `init`, all runs in parallel; the
/// result does not depend on the number of threads.
pub fn compare(
    task: &dyn Task,
    init: &PolicyFile,
    config: &CompareConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Comparison, ExperimentError> {
    let jobs: Vec<(usize, usize)> = (0..config.learners.len())
        .flat_map(|a| (0..config.runs).map(move |r| (a, r)))
        .collect();
    let curves: Vec<Vec<CurvePoint>> = jobs
        .par_iter()
        .map(|&(a, r)| {
            let (algorithm, settings) = config.learners[a];
            let seed = comparison_run_seed(config.seed, a, r);
            let run = LearnConfig {
                task: config.task,
                algorithm,
                settings,
                kinds: config.kinds,
                rollouts: config.rollouts,
                seed,
                perturbation_scale: config.perturbation_scale,
                perturbation_batch: 1,
                batch_mean: BatchMean::default(),
                test: TestSet::NOMINAL,
                tracking: config.tracking,
                vision_latency: 0.0,
                gain_map: None,
                score_every: 1,
                keep_best_scored: false,
            };
            let executor = SimExecutor::serial(task, config.perturbation_scale, seed);
            let outcome = learn(task, init, &run, &executor, None, |_| {}).map_err(|e| {
                ExperimentError::Run {
                    algorithm: algorithm.name(),
                    run: r,
                    source: Box::new(e),
                }
            })?;
            progress();
            Ok(outcome.curve)
        })
        .collect::<Result<_, ExperimentError>>()?;
    let mut runs = Vec::new();
    for (a, (algorithm, _)) in config.learners.iter().enumerate() {
        let mine: Vec<Vec<CurvePoint>> = jobs
            .iter()
            .zip(&curves)
            .filter(|((ja, _), _)| *ja == a)
            .map(|(_, c)| c.clone())
            .collect();
        runs.push((*algorithm, mine));
    }
    Ok(Comparison { runs })
}
