//! One learning run: a learner asks, an executor runs, the learner is told,
//! and the mean policy is scored on the test set after every update. The
//! run's whole state can be saved after every update and resumed from, bit
//! for bit.

use std::path::Path;

use firmware_core::HostParams;
use serde::{Deserialize, Serialize};
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{RewardTransform, Task, TaskId, VisionModel};

use super::curve::CurvePoint;
use super::error::{CheckpointError, ExperimentError};
use super::evaluate::{curve_point, TestSet};
use super::executor::{Averaging, BatchMean, Executor};
use super::rollouts::RolloutRecord;
use super::seeds::{Stream, Trials};
use crate::learn::{Algorithm, AnyLearner, GainMap, Learner, ParamKindSet, ParamSpace, Settings};
use crate::policy::PolicyFile;

/// What one learning run is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnConfig {
    /// The task.
    pub task: TaskId,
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
    /// How a candidate's rollouts on its perturbations combine.
    #[serde(default = "arithmetic")]
    pub batch_mean: BatchMean,
    /// How the learning curve scores the mean policy.
    #[serde(default)]
    pub test: TestSet,
    /// The plant the task runs on (the ball-in-cup tasks'; `ideal` for the
    /// others). Checkpoints before version 4 have none: they were ideal.
    #[serde(default = "ideal")]
    pub tracking: Tracking,
    /// Seconds from a 200 Hz vision sample to the core, in every rollout of
    /// the run: the executor's (which its caller builds with
    /// [`LearnConfig::vision`]) and the learning curve's. Checkpoints
    /// before it have none: they had no latency.
    #[serde(default)]
    pub vision_latency: f64,
    /// The coupling gains learned as Cartesian same-axis gains through
    /// this map ([`ParamSpace::through`]) instead of one by one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain_map: Option<GainMap>,
    /// Rollouts between the learning curve's scores: the mean is scored
    /// after the first update, after each update that passes a multiple of
    /// `score_every` rollouts, and after the last (1, the default: after
    /// every update). The learning does not depend on it; a stage whose
    /// updates come every few rollouts would otherwise spend most of its
    /// rollouts on the curve.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub score_every: usize,
    /// Keep the mean policy that scored best on the learning curve
    /// ([`LearnOutcome::best_scored`]); off, the run keeps none (it costs a
    /// policy file each time the curve improves).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub keep_best_scored: bool,
}

impl LearnConfig {
    /// The vision model of the run's rollouts.
    pub fn vision(&self) -> VisionModel {
        VisionModel::late(self.vision_latency)
    }
}

/// What a checkpoint without a plant ran on.
fn ideal() -> Tracking {
    Tracking::Ideal
}

fn one() -> usize {
    1
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

/// What checkpoints before version 5 averaged by.
fn arithmetic() -> BatchMean {
    BatchMean::Arithmetic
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
    /// Every exploratory rollout so far.
    pub rollout_log: Vec<RolloutRecord>,
    /// The mean policy that scored best on the learning curve so far
    /// ([`BestScored`]). Checkpoints before it have none: a run resumed from
    /// one takes the best of the points it scores itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_scored: Option<BestScored>,
}

/// The mean policy at the learning curve's best point: the most test
/// rollouts succeeded, then the highest return; the earliest of equals.
/// The curve's test set is the run's own (never the held-out evaluation's),
/// so choosing by it is choosing on validation data.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BestScored {
    /// The point it scored.
    pub point: CurvePoint,
    /// The policy.
    pub policy: PolicyFile,
}

impl BestScored {
    /// Whether `point` scores better than this one.
    fn beaten_by(&self, point: &CurvePoint) -> bool {
        let key = |p: &CurvePoint| (p.success_rate.unwrap_or(0.0), p.value);
        key(point) > key(&self.point)
    }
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
    /// Every exploratory rollout: its number, return and success.
    pub rollout_log: Vec<RolloutRecord>,
    /// The mean policy that scored best on the curve, and its point.
    pub best_scored: Option<BestScored>,
}

impl LearnOutcome {
    /// Makes the best-scored mean the run's policy, if the run kept one
    /// ([`LearnConfig::keep_best_scored`]), and returns the point it scored;
    /// otherwise the last mean stays the policy.
    pub fn keep_best_as_policy(&mut self) -> Option<CurvePoint> {
        let best = self.best_scored.take()?;
        self.policy = best.policy;
        Some(best.point)
    }
}

/// The checkpoint layout this build writes (2: PoWER's memory keeps
/// per-parameter weights instead of reward-to-go; 3: every exploratory
/// rollout is recorded, not just each candidate's success; 4: the
/// configuration names the plant, [`LearnConfig::tracking`]; 5: it names
/// the batch mean, PoWER may forget by age and its memory records each
/// rollout's exploration as drawn; later version-5 checkpoints also name
/// the vision's latency, [`LearnConfig::vision_latency`], and one without
/// it had none).
const CHECKPOINT_VERSION: u32 = 5;

/// The oldest layout this build still reads: versions 3 and 4 are version
/// 5 without what it added, whose defaults are what those builds did (the
/// ideal plant, arithmetic batch means, a memory that never forgets), so
/// they resume as such and are rewritten as version 5. A run of theirs
/// that adapted PoWER's variance is refused: the rule has changed.
const OLDEST_READABLE_CHECKPOINT: u32 = 3;

/// Whether a checkpoint of layout `version` resumes `config`'s run.
/// A candidate of one rollout has no batch to average, so its batch mean,
/// which older checkpoints do not name, does not tell runs apart.
fn resumes(state: &RunState, config: &LearnConfig) -> bool {
    let changed_rule = state.version < 5 && state.config.settings.adapt_variance;
    let canonical = |c: &LearnConfig| {
        let mut c = c.clone();
        if c.perturbation_batch <= 1 {
            c.batch_mean = BatchMean::default();
        }
        c
    };
    canonical(&state.config) == canonical(config)
        && (OLDEST_READABLE_CHECKPOINT..=CHECKPOINT_VERSION).contains(&state.version)
        && !changed_rule
}

/// The plant of the run checkpointed in `dir`, if there is a checkpoint:
/// what a resumed run without an explicit plant keeps.
pub fn checkpoint_tracking(dir: &Path) -> Result<Option<Tracking>, ExperimentError> {
    Ok(read_checkpoint(&dir.join("checkpoint.json"))?.map(|s| s.config.tracking))
}

fn read_checkpoint(path: &Path) -> Result<Option<RunState>, ExperimentError> {
    let failed = |source: CheckpointError| ExperimentError::Checkpoint {
        path: path.to_path_buf(),
        source,
    };
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| failed(e.into())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(failed(e.into())),
    }
}

fn write_checkpoint(path: &Path, state: &RunState) -> Result<(), ExperimentError> {
    let failed = |source: CheckpointError| ExperimentError::Checkpoint {
        path: path.to_path_buf(),
        source,
    };
    let text = serde_json::to_string(state).map_err(|e| failed(e.into()))?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|e| failed(e.into()))?;
    std::fs::rename(&tmp, path).map_err(|e| failed(e.into()))
}

/// The fresh learner a run with seed `seed` starts with: `algorithm` over
/// the `kinds` of `init`, its draws from the run's learner stream
/// ([`Stream::Learner`]); with a `gain_map`, the coupling gains learned
/// through it. Anything that drives a learner itself (the Python package's
/// ask/tell) starts from this one to get the run's bits.
pub fn new_learner(
    init: &PolicyFile,
    algorithm: Algorithm,
    kinds: ParamKindSet,
    gain_map: Option<&GainMap>,
    settings: Settings,
    transform: RewardTransform,
    seed: u64,
) -> Result<AnyLearner, ExperimentError> {
    let space = ParamSpace::of(init, kinds, gain_map)?;
    Ok(AnyLearner::new(
        algorithm,
        space,
        settings,
        transform,
        Stream::Learner.of(seed),
    )?)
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
    let layout = task.layout();
    let file = checkpoint.map(|dir| dir.join("checkpoint.json"));
    if let Some(dir) = checkpoint {
        std::fs::create_dir_all(dir).map_err(|e| ExperimentError::Checkpoint {
            path: dir.to_path_buf(),
            source: e.into(),
        })?;
    }
    let resumed = match &file {
        Some(f) => read_checkpoint(f)?,
        None => None,
    };
    let mut state = match resumed {
        Some(mut s) if resumes(&s, config) => {
            s.version = CHECKPOINT_VERSION;
            s.config = config.clone();
            s
        }
        Some(_) => {
            return Err(ExperimentError::CheckpointOfOtherRun {
                path: file.unwrap_or_default(),
            })
        }
        None => {
            let learner = new_learner(
                init,
                config.algorithm,
                config.kinds,
                config.gain_map.as_ref(),
                config.settings,
                layout.reward_transform,
                config.seed,
            )?;
            RunState {
                version: CHECKPOINT_VERSION,
                config: config.clone(),
                rollouts_done: 0,
                learner,
                curve: Vec::new(),
                rollout_log: Vec::new(),
                best_scored: None,
            }
        }
    };
    progress(state.rollouts_done);
    let names: Vec<String> = init.dofs.iter().map(|d| d.name.clone()).collect();
    let ext: Vec<String> = init.external.iter().map(|d| d.name.clone()).collect();
    let per_candidate = config.perturbation_batch.max(1);
    let averaging = Averaging {
        inner: executor,
        perturbations: per_candidate,
        mean: config.batch_mean,
        transform: layout.reward_transform,
    };
    // The curve's test set runs in process, without exploration, from
    // fixed initial states: its score is a function of the mean's bits. An
    // update that leaves the mean as it was (PoWER's, when the new rollout
    // does not enter its memory) keeps the last score instead of running
    // the same rollouts again.
    let mut scored: Option<(Box<HostParams>, CurvePoint)> = None;
    // The mean is written over the one before the last (`mean_into`), and
    // the two change places by pointer: no 20 KB policy built or moved.
    let mut mean = Box::new(state.learner.mean());
    // The batch and its feedback are kept from one update to the next, so
    // that the candidates and the rewards are written into the storage of
    // the last ones.
    let (mut batch, mut feedback, mut each) = (Vec::new(), Vec::new(), Vec::new());
    loop {
        state.learner.ask_into(&mut batch);
        let rollouts = batch.len() * per_candidate;
        if batch.is_empty() || state.rollouts_done + rollouts > config.rollouts {
            break;
        }
        let first = state.rollouts_done as u64;
        let averaged = averaging.execute_each_into(&batch, first, &mut feedback, &mut each)?;
        let each = if averaged { &each } else { &feedback };
        state.learner.tell(&feedback)?;
        let done = state.rollouts_done;
        state.rollout_log.extend(
            each.iter()
                .enumerate()
                .map(|(i, f)| RolloutRecord::of(done + i + 1, f)),
        );
        let last_scored = state.curve.last().map(|p| p.rollout);
        state.rollouts_done += rollouts;
        if curve_due(last_scored, state.rollouts_done, rollouts, config) {
            state.learner.mean_into(&mut mean);
            let point = match &scored {
                Some((last, point)) if last.same_active_bits(&mean) => *point,
                _ => curve_point(
                    task,
                    &mean,
                    config.vision(),
                    &config.test,
                    Trials::LearningCurve,
                )?,
            };
            let at = CurvePoint {
                rollout: state.rollouts_done,
                ..point
            };
            state.curve.push(at);
            let last = match scored.take() {
                Some((last, _)) => std::mem::replace(&mut mean, last),
                None => mean.clone(),
            };
            if config.keep_best_scored
                && state
                    .best_scored
                    .as_ref()
                    .is_none_or(|best| best.beaten_by(&at))
            {
                state.best_scored = Some(BestScored {
                    point: at,
                    policy: PolicyFile::from_params(&last, &names, &ext),
                });
            }
            scored = Some((last, point));
        }
        if let Some(f) = &file {
            write_checkpoint(f, &state)?;
        }
        progress(state.rollouts_done);
    }
    Ok(LearnOutcome {
        policy: PolicyFile::from_params(&state.learner.mean(), &names, &ext),
        curve: state.curve,
        rollouts: state.rollouts_done,
        rollout_log: state.rollout_log,
        best_scored: state.best_scored,
    })
}

/// Whether the update that brought the run to `done` rollouts (with a
/// batch of `batch`) is scored on the curve ([`LearnConfig::score_every`]):
/// the first, one that passes a multiple of `score_every` rollouts since
/// the last score (`last_scored`, the curve's last point: a resumed run
/// decides as the uninterrupted one did), and the last, after which a batch
/// of the same size would not fit.
fn curve_due(last_scored: Option<usize>, done: usize, batch: usize, config: &LearnConfig) -> bool {
    let every = config.score_every.max(1);
    match last_scored {
        None => true,
        Some(last) => done / every > last / every || done + batch > config.rollouts,
    }
}
