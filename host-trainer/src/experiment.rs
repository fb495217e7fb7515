//! Running learners against tasks: the executor that runs candidates, one
//! learning run (resumable from a checkpoint), and comparisons of learners.
//!
//! Everything is a function of the seed: each run's learner seed and each
//! rollout's environment seed (the ball's initial perturbation) are derived
//! from the experiment seed, the learner, the run and the rollout's number,
//! so results do not depend on how many threads run them.

use std::path::{Path, PathBuf};

use firmware_core::HostPolicy;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim_harness::{rollout, RolloutOptions, Task, VisionModel};

use crate::learn::{
    Algorithm, AnyLearner, Candidate, Feedback, Learner, LearnerError, ParamKindSet, ParamSpace,
    Settings,
};
use crate::policy_file::{PolicyFile, PolicyFileError};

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
    #[error("rollout {rollout}: {source}")]
    Rollout {
        /// Number of the rollout.
        rollout: u64,
        /// Why.
        source: sim_harness::RolloutError,
    },
    /// The learner refused its feedback.
    #[error(transparent)]
    Learner(#[from] LearnerError),
    /// The transport to the core failed.
    #[error("rollout {rollout}: {message}")]
    Transport {
        /// Number of the rollout.
        rollout: u64,
        /// What went wrong.
        message: String,
    },
    /// The initial policy is unusable.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    /// The checkpoint could not be read or written.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Runs candidates and reports their per-step rewards.
pub trait Executor {
    /// Runs `batch`, whose first rollout has number `first` in the run.
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError>;
}

/// SplitMix64: a seed for stream `index` of experiment `seed`.
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed
        ^ index
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0x6A09_E667_F3BC_C909);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs candidates in this process on a simulated task, several at once.
pub struct SimExecutor<'a> {
    /// The task.
    pub task: &'a dyn Task,
    /// Initial-state perturbation scale of training rollouts.
    pub perturbation_scale: f64,
    /// The vision model.
    pub vision: VisionModel,
    /// Seed of the environment (perturbations, vision noise).
    pub seed: u64,
    /// Run the batch's rollouts in parallel.
    pub parallel: bool,
}

impl std::fmt::Debug for SimExecutor<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimExecutor")
            .field("task", &self.task.info().name)
            .finish()
    }
}

impl<'a> SimExecutor<'a> {
    /// Runs one rollout at a time on `task` with the default vision model:
    /// for runs that are themselves run in parallel.
    pub fn serial(task: &'a dyn Task, perturbation_scale: f64, seed: u64) -> Self {
        Self {
            task,
            perturbation_scale,
            vision: VisionModel::default(),
            seed,
            parallel: false,
        }
    }

    fn run_one(&self, candidate: &Candidate, number: u64) -> Result<Feedback, ExperimentError> {
        let mut policy = HostPolicy::new(candidate.params.clone()).map_err(|source| {
            ExperimentError::InvalidCandidate {
                rollout: number,
                source,
            }
        })?;
        let options = RolloutOptions {
            seed: derive_seed(self.seed, number),
            perturbation_scale: self.perturbation_scale,
            exploration: candidate.exploration,
            vision: self.vision,
            record: false,
        };
        let result = rollout(self.task, &mut policy, &options).map_err(|source| {
            ExperimentError::Rollout {
                rollout: number,
                source,
            }
        })?;
        Ok(Feedback {
            rewards: result.rewards,
            success: result.outcome.success,
        })
    }
}

impl Executor for SimExecutor<'_> {
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        if self.parallel && batch.len() > 1 {
            batch
                .par_iter()
                .enumerate()
                .map(|(i, c)| self.run_one(c, first + i as u64))
                .collect()
        } else {
            batch
                .iter()
                .enumerate()
                .map(|(i, c)| self.run_one(c, first + i as u64))
                .collect()
        }
    }
}

/// Runs every candidate on `perturbations` initial states and reports the
/// per-step mean of their rewards (§3.4: "we average over the rewards of a
/// small batch of rollouts in order not to optimize for one specific kind of
/// perturbation"). Each rollout gets its own number, so its own freshly drawn
/// perturbation: no fixed set of initial states is reused (no PEGASUS trick,
/// §4.5). Wraps any executor, in process or over CAN.
pub struct Averaging<'a> {
    /// Runs the rollouts.
    pub inner: &'a dyn Executor,
    /// Rollouts per candidate (1: no averaging).
    pub perturbations: usize,
}

impl std::fmt::Debug for Averaging<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Averaging")
            .field("perturbations", &self.perturbations)
            .finish()
    }
}

impl Executor for Averaging<'_> {
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        let k = self.perturbations.max(1);
        if k == 1 {
            return self.inner.execute(batch, first);
        }
        let repeated: Vec<Candidate> = batch
            .iter()
            .flat_map(|c| std::iter::repeat_n(c.clone(), k))
            .collect();
        let all = self.inner.execute(&repeated, first)?;
        Ok(all
            .chunks(k)
            .map(|group| {
                let ticks = group.iter().map(|f| f.rewards.len()).max().unwrap_or(0);
                let mut rewards = vec![0.0; ticks];
                for f in group {
                    for (sum, r) in rewards.iter_mut().zip(&f.rewards) {
                        *sum += r / k as f64;
                    }
                }
                let success = group
                    .iter()
                    .map(|f| f.success)
                    .collect::<Option<Vec<bool>>>()
                    .map(|s| s.iter().all(|x| *x));
                Feedback { rewards, success }
            })
            .collect())
    }
}

/// How the mean policy is scored after every update, for the learning curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TestSet {
    /// Rollouts per evaluation (1 with scale 0: the nominal initial state).
    pub trials: usize,
    /// Their initial-state perturbation scale.
    pub perturbation_scale: f64,
    /// Seed of their perturbations: the same set after every update, drawn
    /// apart from training's.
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

fn one() -> usize {
    1
}

/// What one learning run is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnConfig {
    /// Task name.
    pub task: String,
    /// The learner.
    pub algorithm: Algorithm,
    /// Its open parameters.
    pub settings: Settings,
    /// Which parameters are adapted.
    pub kinds: ParamKindSet,
    /// Rollouts to run (whole batches only; a last partial batch is not run).
    pub rollouts: usize,
    /// Seed of the learner and of the environment.
    pub seed: u64,
    /// Initial-state perturbation scale of training rollouts.
    pub perturbation_scale: f64,
    /// Rollouts per candidate, on as many perturbations, whose rewards are
    /// averaged ([`Averaging`]); `rollouts` counts every one of them.
    #[serde(default = "one")]
    pub perturbation_batch: usize,
    /// How the learning curve scores the mean policy.
    #[serde(default)]
    pub test: TestSet,
}

/// The mean policy's performance after an update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Rollouts run so far.
    pub rollout: usize,
    /// The return of the task's equation of the mean policy without
    /// exploration, on the test set (nominal: no perturbation), averaged.
    pub value: f64,
    /// Whether it succeeded on every test rollout, for tasks that have success.
    pub success: Option<bool>,
    /// The fraction of test rollouts that succeeded.
    #[serde(default)]
    pub success_rate: Option<f64>,
}

/// A learning run's state: what a checkpoint holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunState {
    /// Checkpoint layout version.
    pub version: u32,
    /// The run's configuration.
    pub config: LearnConfig,
    /// Rollouts run so far.
    pub rollouts_done: usize,
    /// The learner.
    pub learner: AnyLearner,
    /// The learning curve so far.
    pub curve: Vec<CurvePoint>,
    /// Success of every candidate tried, in order (where known).
    #[serde(default)]
    pub tried: Vec<Option<bool>>,
}

/// The result of a learning run.
#[derive(Debug, Clone)]
pub struct LearnOutcome {
    /// The learned mean policy.
    pub policy: PolicyFile,
    /// Its learning curve.
    pub curve: Vec<CurvePoint>,
    /// Rollouts run.
    pub rollouts: usize,
    /// Success of every candidate tried (with a perturbation batch: on all
    /// of its rollouts), in order, where known.
    pub tried: Vec<Option<bool>>,
}

const CHECKPOINT_VERSION: u32 = 1;

/// Evaluates `policy` without exploration on the rollouts of `test`: its
/// mean return and success.
pub fn evaluate(
    task: &dyn Task,
    policy: &firmware_core::HostParams,
    vision: VisionModel,
    test: &TestSet,
) -> Result<CurvePoint, ExperimentError> {
    let run = |i: usize| {
        let mut core = HostPolicy::new(policy.clone())
            .map_err(|source| ExperimentError::InvalidCandidate { rollout: 0, source })?;
        let options = RolloutOptions {
            seed: if test.perturbation_scale > 0.0 {
                derive_seed(test.seed ^ TEST_STREAM, i as u64)
            } else {
                0
            },
            perturbation_scale: test.perturbation_scale,
            vision,
            ..RolloutOptions::default()
        };
        rollout(task, &mut core, &options)
            .map_err(|source| ExperimentError::Rollout { rollout: 0, source })
    };
    let trials = test.trials.max(1);
    let results: Vec<sim_harness::RolloutResult> = if trials > 1 {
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
        .collect::<Option<Vec<bool>>>();
    Ok(CurvePoint {
        rollout: 0,
        value: results.iter().map(|r| r.raw_return()).sum::<f64>() / trials as f64,
        success: successes.as_ref().map(|s| s.iter().all(|x| *x)),
        success_rate: successes.map(|s| s.iter().filter(|x| **x).count() as f64 / trials as f64),
    })
}

/// Mixed into a test set's seed so its perturbations differ from training's.
const TEST_STREAM: u64 = 0x7E57_0000_0000_0000;

fn read_checkpoint(path: &Path) -> Result<Option<RunState>, ExperimentError> {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| ExperimentError::Checkpoint {
                    path: path.to_path_buf(),
                    message: format!("unreadable: {e}"),
                })
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ExperimentError::Checkpoint {
            path: path.to_path_buf(),
            message: e.to_string(),
        }),
    }
}

fn write_checkpoint(path: &Path, state: &RunState) -> Result<(), ExperimentError> {
    let failed = |e: String| ExperimentError::Checkpoint {
        path: path.to_path_buf(),
        message: e,
    };
    let text = serde_json::to_string(state).map_err(|e| failed(e.to_string()))?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|e| failed(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| failed(e.to_string()))
}

/// One learning run of `config` from `init` on `task`.
///
/// With a `checkpoint` directory the run's state is saved there after every
/// update and, if a checkpoint of the same configuration is already there,
/// the run resumes from it: killed at any point and rerun, it ends with the
/// same policy, bit for bit, as an uninterrupted run. `progress` is called
/// with the rollouts done after each update.
pub fn learn(
    task: &dyn Task,
    init: &PolicyFile,
    config: &LearnConfig,
    executor: &dyn Executor,
    checkpoint: Option<&Path>,
    mut progress: impl FnMut(usize),
) -> Result<LearnOutcome, ExperimentError> {
    let info = task.info();
    let file = checkpoint.map(|dir| dir.join("checkpoint.json"));
    if let Some(dir) = checkpoint {
        std::fs::create_dir_all(dir).map_err(|e| ExperimentError::Checkpoint {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    let resumed = match &file {
        Some(f) => read_checkpoint(f)?,
        None => None,
    };
    let mut state = match resumed {
        Some(s) if s.config == *config && s.version == CHECKPOINT_VERSION => s,
        Some(_) => {
            return Err(ExperimentError::Checkpoint {
                path: file.unwrap_or_default(),
                message: "it belongs to a different run (task, learner, settings, rollouts or seed differ); use another directory".into(),
            })
        }
        None => {
            let space = ParamSpace::new(init, config.kinds)?;
            let learner = AnyLearner::new(
                config.algorithm,
                space,
                config.settings,
                info.reward_transform,
                derive_seed(config.seed, u64::MAX),
            )?;
            RunState {
                version: CHECKPOINT_VERSION,
                config: config.clone(),
                rollouts_done: 0,
                learner,
                curve: Vec::new(),
                tried: Vec::new(),
            }
        }
    };
    progress(state.rollouts_done);
    let per_candidate = config.perturbation_batch.max(1);
    let averaging = Averaging {
        inner: executor,
        perturbations: per_candidate,
    };
    loop {
        let batch = state.learner.ask();
        let rollouts = batch.len() * per_candidate;
        if batch.is_empty() || state.rollouts_done + rollouts > config.rollouts {
            break;
        }
        let feedback = averaging.execute(&batch, state.rollouts_done as u64)?;
        state.learner.tell(&feedback)?;
        state.tried.extend(feedback.iter().map(|f| f.success));
        state.rollouts_done += rollouts;
        let mut point = evaluate(
            task,
            &state.learner.mean(),
            VisionModel::default(),
            &config.test,
        )?;
        point.rollout = state.rollouts_done;
        state.curve.push(point);
        if let Some(f) = &file {
            write_checkpoint(f, &state)?;
        }
        progress(state.rollouts_done);
    }
    let names: Vec<String> = init.dofs.iter().map(|d| d.name.clone()).collect();
    let ext: Vec<String> = init.external.iter().map(|d| d.name.clone()).collect();
    Ok(LearnOutcome {
        policy: PolicyFile::from_params(&state.learner.mean(), &names, &ext),
        curve: state.curve,
        rollouts: state.rollouts_done,
        tried: state.tried,
    })
}

/// The learning curve as CSV: `rollout,return,success,success_rate`
/// (success empty for tasks without one; `success` is 1 when every test
/// rollout succeeded).
pub fn curve_csv(curve: &[CurvePoint]) -> String {
    let mut out = String::from("rollout,return,success,success_rate\n");
    for p in curve {
        let success = match p.success {
            Some(true) => "1",
            Some(false) => "0",
            None => "",
        };
        let rate = p.success_rate.map_or(String::new(), |r| format!("{r}"));
        out.push_str(&format!("{},{},{},{}\n", p.rollout, p.value, success, rate));
    }
    out
}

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
    /// Task name.
    pub task: String,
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
            let seed = derive_seed(derive_seed(config.seed, a as u64), r as u64);
            let run = LearnConfig {
                task: config.task.clone(),
                algorithm,
                settings,
                kinds: config.kinds,
                rollouts: config.rollouts,
                seed,
                perturbation_scale: config.perturbation_scale,
                perturbation_batch: 1,
                test: TestSet::NOMINAL,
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
