//! The ball-in-a-cup pipeline of §4.4 and §4.5, end to end.
//!
//! 1. Imitation of the task's bundled demonstration (31 kernels per dof,
//!    uncoupled), which misses the cup.
//! 2. PoWER on the shape weights from the nominal initial state until the
//!    ball goes in (the learning curve scores the mean policy after every
//!    update).
//! 3. Perceptual coupling: `ȳ` fitted to the learned motion
//!    ([`expected`]), then PoWER on the gains `κ`, `δ` with the ball's
//!    initial state perturbed at 1× σ, every candidate's reward averaged over
//!    a small batch of freshly drawn perturbations; the learning curve scores
//!    the mean policy on a fixed test set of perturbations.
//! 4. The hand-tuned coupling ([`hand_tuned`]) as the baseline.
//! 5. Evaluation on perturbations never seen in training or tuning, at 1×
//!    and 2× σ: no coupling, hand-tuned, learned.
//!
//! Both tasks run every step: the Cartesian one learns the same-axis gains
//! (x→x, y→y, z→z), the joint-space one every gain from the ball's three
//! axes to the seven joints (perception in task space, action in joint
//! space, §4.5). Every stage is a function of the seed.
//!
//! - [`expected`]: `ȳ` from the learned motion.
//! - [`hand_tuned`]: the hand-tuned coupling.
//! - [`study`]: many runs of the pipeline and the table of the thesis's figures.
//! - [`swing_up`]: the swing-up end to end.
//! - [`artifacts`]: what `host-trainer demo` writes; [`animation`]: the HTML replay.

pub mod animation;
pub mod artifacts;
pub mod expected;
pub mod hand_tuned;
pub mod study;
pub mod swing_up;

use sim_harness::tasks::ball_in_cup::{BallInCup, ALPHA_COUPLING};
use sim_harness::{Task, VisionModel};

use crate::evaluation::{evaluate as evaluate_trials, Evaluation};
use crate::experiment::{
    derive_seed, evaluate, learn, CurvePoint, ExperimentError, LearnConfig, LearnOutcome,
    SimExecutor, TestSet,
};
use crate::learn::{Algorithm, ParamKindSet, ParamSpace};
use crate::PolicyFile;

/// Why the pipeline stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Learning or evaluation failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// A policy is unusable.
    #[error(transparent)]
    Policy(#[from] crate::PolicyFileError),
    /// Imitation failed.
    #[error(transparent)]
    Imitation(#[from] crate::ImitationError),
    /// The initial policy could not be made.
    #[error(transparent)]
    Initial(#[from] crate::tasks::InitialPolicyError),
    /// A rollout could not run.
    #[error(transparent)]
    Rollout(#[from] sim_harness::RolloutError),
    /// The task perceives nothing to couple to.
    #[error("task `{0}` has no external state to couple to")]
    NoExternalState(&'static str),
    /// The recorded rollout has no trace.
    #[error("the rollout recorded no trace")]
    NoTrace,
    /// The trace lacks a column.
    #[error("the rollout's trace has no column `{0}`")]
    MissingColumn(String),
    /// The fitted `ȳ` would run on another time scale than the policy.
    #[error("the learned motion's duration differs from the policy's")]
    DurationMismatch,
    /// Coupling gains were asked of an uncoupled policy.
    #[error("the policy has no coupling gains")]
    Uncoupled,
}

/// Which variant of the task, and how much of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineConfig {
    /// `ball-in-cup` (Cartesian, §4.5) or `ball-in-cup-joint` (§4.4).
    pub task: &'static str,
    /// Seed of everything.
    pub seed: u64,
    /// Rollouts of the shape stage.
    pub shape_rollouts: usize,
    /// PoWER's exploration σ on the shape weights.
    pub shape_sigma: f64,
    /// The coupling stage, if run.
    pub coupling: Option<CouplingConfig>,
    /// Rollouts of each held-out evaluation.
    pub evaluation_trials: usize,
}

/// The perceptual-coupling stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingConfig {
    /// Coupling kernels per dof (13 in §4.5).
    pub kernels: u16,
    /// Rollouts, counting every perturbation of every candidate.
    pub rollouts: usize,
    /// Perturbations each candidate is averaged over.
    pub perturbation_batch: usize,
    /// PoWER's exploration σ on the gains, in units of cup acceleration per
    /// deviation (1/s² per m, see `ParamSpace::unit`).
    pub sigma: f64,
    /// Fixed perturbations the learning curve is scored on.
    pub test_trials: usize,
    /// Learn only the gains from each external axis to the cup axis of the
    /// same name (x→x, y→y, z→z): 13 `κ` and 13 `δ` per dof instead of 39 each.
    pub diagonal: bool,
    /// Reward scaling `α` of eq. 4.18 while learning and evaluating the
    /// coupling (10⁴ in §4.5).
    pub alpha: f64,
    /// Start from the hand-tuned gains (the default) instead of zero gains.
    /// From zero, PoWER did not find a working coupling in our simulation
    /// (see the README): with zero gains 5 % of perturbed rollouts succeed, so
    /// nearly every exploratory rollout earns `exp(−α d²) ≈ 0` and the
    /// reward-weighted update has no direction to follow.
    pub from_hand_tuned: bool,
}

impl PipelineConfig {
    /// The full pipeline on the Cartesian task (§4.5).
    pub fn cartesian(seed: u64) -> Self {
        Self {
            task: "ball-in-cup",
            seed,
            shape_rollouts: 150,
            shape_sigma: crate::tuning::settings("ball-in-cup", Algorithm::Power, 1).sigma,
            coupling: Some(CouplingConfig::default()),
            evaluation_trials: 200,
        }
    }

    /// The full pipeline on the joint-space task (§4.4, and the joint-space
    /// coupling of §4.5): every gain from the three external dimensions to
    /// the seven joints is learned, and the learning curve is scored on 10
    /// test states to keep the 7-DOF rollouts' cost down.
    pub fn joint(seed: u64) -> Self {
        Self {
            task: "ball-in-cup-joint",
            seed,
            shape_rollouts: 150,
            shape_sigma: crate::tuning::settings("ball-in-cup-joint", Algorithm::Power, 1).sigma,
            coupling: Some(CouplingConfig {
                diagonal: false,
                test_trials: 10,
                ..CouplingConfig::default()
            }),
            evaluation_trials: 200,
        }
    }
}

impl Default for CouplingConfig {
    fn default() -> Self {
        Self {
            kernels: crate::imitation::DEFAULT_COUPLING_KERNELS,
            rollouts: 1000,
            perturbation_batch: 5,
            sigma: crate::tuning::COUPLING_SIGMA,
            test_trials: 20,
            diagonal: true,
            alpha: ALPHA_COUPLING,
            from_hand_tuned: true,
        }
    }
}

/// What the shape stage did.
#[derive(Debug, Clone)]
pub struct ShapeStage {
    /// The imitation of the demonstration.
    pub imitated: PolicyFile,
    /// The imitation's nominal rollout.
    pub imitated_score: CurvePoint,
    /// The learning run.
    pub learning: LearnOutcome,
}

impl ShapeStage {
    /// Rollouts after which the mean policy first succeeded.
    pub fn first_success(&self) -> Option<usize> {
        self.learning
            .curve
            .iter()
            .find(|p| p.success == Some(true))
            .map(|p| p.rollout)
    }

    /// Rollouts from which the mean policy succeeded at every later update
    /// (`None` if it failed at the last).
    pub fn constant_success(&self) -> Option<usize> {
        let curve = &self.learning.curve;
        let last_failure = curve.iter().rposition(|p| p.success != Some(true));
        match last_failure {
            None => curve.first().map(|p| p.rollout),
            Some(i) => curve.get(i + 1).map(|p| p.rollout),
        }
    }

    /// Failed exploratory rollouts after the first `after`, and how many
    /// there were.
    pub fn failures_after(&self, after: usize) -> (usize, usize) {
        let later = self.learning.tried.iter().skip(after);
        let failed = later.clone().filter(|s| **s == Some(false)).count();
        (failed, later.count())
    }
}

/// What the coupling stage did.
#[derive(Debug, Clone)]
pub struct CouplingStage {
    /// The learned motion with `ȳ` and zero gains.
    pub uncoupled: PolicyFile,
    /// The hand-tuned baseline.
    pub hand_tuned: hand_tuned::HandTuned,
    /// The hand-tuned policy scored on the learning curve's test set.
    pub hand_tuned_test: CurvePoint,
    /// The zero-gain policy scored on the test set.
    pub uncoupled_test: CurvePoint,
    /// The learning run on the gains.
    pub learning: LearnOutcome,
}

impl CouplingStage {
    /// Rollouts after which the learned coupling first scores above the
    /// hand-tuned one on the test set.
    pub fn beats_hand_tuned_after(&self) -> Option<usize> {
        self.learning
            .curve
            .iter()
            .find(|p| p.value > self.hand_tuned_test.value)
            .map(|p| p.rollout)
    }

    /// Rollouts after which the test return first comes within 5 % of its
    /// final level (the mean over the last fifth of the curve) and stays
    /// above 90 % of it from there on, or `None`.
    pub fn converged_after(&self) -> Option<usize> {
        converged_after(&self.learning.curve)
    }
}

/// See [`CouplingStage::converged_after`]; shared with the study's mean curve.
pub fn converged_after(curve: &[CurvePoint]) -> Option<usize> {
    let tail = curve.len().div_ceil(5).max(1);
    let last = curve.get(curve.len().saturating_sub(tail)..)?;
    let level = last.iter().map(|p| p.value).sum::<f64>() / last.len() as f64;
    if level <= 0.0 {
        return None;
    }
    curve
        .iter()
        .enumerate()
        .find(|(i, p)| {
            p.value >= 0.95 * level && curve[*i..].iter().all(|q| q.value >= 0.9 * level)
        })
        .map(|(_, p)| p.rollout)
}

/// The held-out evaluation of one policy at one perturbation scale.
#[derive(Debug, Clone)]
pub struct Robustness {
    /// `none`, `hand-tuned` or `learned`.
    pub coupling: &'static str,
    /// Multiple of the training perturbation's σ.
    pub scale: f64,
    /// The result.
    pub evaluation: Evaluation,
}

/// One run of the pipeline.
#[derive(Debug, Clone)]
pub struct PipelineRun {
    /// What was run.
    pub config: PipelineConfig,
    /// Imitation and shape learning.
    pub shape: ShapeStage,
    /// Perceptual coupling, when run.
    pub coupling: Option<CouplingStage>,
    /// Held-out evaluations.
    pub robustness: Vec<Robustness>,
}

impl PipelineRun {
    /// The final policy: the learned coupling where learned, else the shape.
    pub fn final_policy(&self) -> &PolicyFile {
        self.coupling
            .as_ref()
            .map_or(&self.shape.learning.policy, |c| &c.learning.policy)
    }
}

/// Progress of pipelines, possibly several running at once.
pub trait Progress: Sync {
    /// `stage` of one run has done `rollouts` more of its `total`.
    fn advance(&self, stage: &str, rollouts: usize, total: usize);
}

impl Progress for () {
    fn advance(&self, _: &str, _: usize, _: usize) {}
}

/// A `learn` progress callback that reports increments to `progress`.
fn reporter<'a>(progress: &'a dyn Progress, stage: String, total: usize) -> impl FnMut(usize) + 'a {
    let mut last = 0;
    move |done| {
        progress.advance(&stage, done.saturating_sub(last), total);
        last = done;
    }
}

/// The task the coupling stage trains and is evaluated on: the Cartesian
/// task with §4.5's `α = 10000`.
pub fn coupling_task() -> BallInCup {
    BallInCup::cartesian().with_alpha(ALPHA_COUPLING)
}

impl CouplingConfig {
    /// The task called `name` (`ball-in-cup-joint` or else the Cartesian
    /// one) with this stage's reward scaling.
    pub fn task(&self, name: &str) -> BallInCup {
        let task = if name == "ball-in-cup-joint" {
            BallInCup::joint()
        } else {
            BallInCup::cartesian()
        };
        task.with_alpha(self.alpha)
    }
}

/// Runs the pipeline of `config`.
pub fn run(config: &PipelineConfig, progress: &dyn Progress) -> Result<PipelineRun, PipelineError> {
    let task =
        crate::tasks::select(config.task, None).map_err(crate::tasks::InitialPolicyError::from)?;
    let shape = shape_stage(task.as_ref(), config, progress)?;
    let coupling = match config.coupling {
        Some(c) => Some(coupling_stage(
            &shape.learning.policy,
            config,
            &c,
            progress,
        )?),
        None => None,
    };
    let mut robustness = Vec::new();
    let eval_seed = derive_seed(config.seed, 0xE7A1);
    let evaluations = if coupling.is_some() { 6 } else { 2 };
    // With coupling, evaluated under the coupling stage's reward scaling.
    let eval_task: Box<dyn Task> = match config.coupling {
        Some(c) => Box::new(c.task(config.task)),
        None => task,
    };
    for scale in [1.0, 2.0] {
        let mut policies: Vec<(&'static str, &PolicyFile)> = vec![("none", &shape.learning.policy)];
        if let Some(c) = &coupling {
            policies.push(("hand-tuned", &c.hand_tuned.policy));
            policies.push(("learned", &c.learning.policy));
        }
        for (label, policy) in policies {
            let evaluation = evaluate_trials(
                eval_task.as_ref(),
                policy,
                config.evaluation_trials,
                scale,
                eval_seed,
            )?;
            progress.advance(
                &format!("{}: evaluation", config.task),
                config.evaluation_trials,
                evaluations * config.evaluation_trials,
            );
            robustness.push(Robustness {
                coupling: label,
                scale,
                evaluation,
            });
        }
    }
    Ok(PipelineRun {
        config: *config,
        shape,
        coupling,
        robustness,
    })
}

fn shape_stage(
    task: &dyn Task,
    config: &PipelineConfig,
    progress: &dyn Progress,
) -> Result<ShapeStage, PipelineError> {
    let imitated = crate::tasks::initial_policy(config.task)?;
    let imitated_score = evaluate(
        task,
        &imitated.to_params()?,
        VisionModel::default(),
        &TestSet::NOMINAL,
    )?;
    let space = ParamSpace::new(&imitated, ParamKindSet::WEIGHTS)?;
    let mut settings = crate::tuning::settings(config.task, Algorithm::Power, space.len());
    settings.sigma = config.shape_sigma;
    let learn_config = LearnConfig {
        task: config.task.to_string(),
        algorithm: Algorithm::Power,
        settings,
        kinds: ParamKindSet::WEIGHTS,
        rollouts: config.shape_rollouts,
        seed: derive_seed(config.seed, 1),
        perturbation_scale: 0.0,
        perturbation_batch: 1,
        test: TestSet::NOMINAL,
    };
    let executor = SimExecutor::serial(task, 0.0, learn_config.seed);
    let total = config.shape_rollouts;
    let report = reporter(progress, format!("{}: shape", config.task), total);
    let learning = learn(task, &imitated, &learn_config, &executor, None, report)?;
    Ok(ShapeStage {
        imitated,
        imitated_score,
        learning,
    })
}

fn coupling_stage(
    learned: &PolicyFile,
    config: &PipelineConfig,
    coupling: &CouplingConfig,
    progress: &dyn Progress,
) -> Result<CouplingStage, PipelineError> {
    let task = coupling.task(config.task);
    let uncoupled = expected::couple_to_own_motion(&task, learned, coupling.kernels)?;
    let hand_tuned = hand_tuned::tune(&task, &uncoupled, 1.0, derive_seed(config.seed, 2))?;
    let test = TestSet {
        trials: coupling.test_trials,
        perturbation_scale: 1.0,
        seed: derive_seed(config.seed, 3),
    };
    let score = |p: &PolicyFile| -> Result<CurvePoint, PipelineError> {
        Ok(evaluate(
            &task,
            &p.to_params()?,
            VisionModel::default(),
            &test,
        )?)
    };
    let hand_tuned_test = score(&hand_tuned.policy)?;
    let uncoupled_test = score(&uncoupled)?;
    let kinds = ParamKindSet {
        diagonal: coupling.diagonal,
        physical_units: true,
        ..ParamKindSet::parse("coupling").map_err(|_| PipelineError::Uncoupled)?
    };
    let start = if coupling.from_hand_tuned {
        &hand_tuned.policy
    } else {
        &uncoupled
    };
    let space = ParamSpace::new(start, kinds)?;
    let mut settings = crate::tuning::settings(config.task, Algorithm::Power, space.len());
    settings.sigma = coupling.sigma;
    settings.remember_initial = coupling.from_hand_tuned;
    let learn_config = LearnConfig {
        task: config.task.to_string(),
        algorithm: Algorithm::Power,
        settings,
        kinds,
        rollouts: coupling.rollouts,
        seed: derive_seed(config.seed, 4),
        perturbation_scale: 1.0,
        perturbation_batch: coupling.perturbation_batch,
        test,
    };
    let executor = SimExecutor::serial(&task, 1.0, learn_config.seed);
    let total = coupling.rollouts;
    let report = reporter(progress, format!("{}: coupling", config.task), total);
    let learning = learn(&task, start, &learn_config, &executor, None, report)?;
    Ok(CouplingStage {
        uncoupled,
        hand_tuned,
        hand_tuned_test,
        uncoupled_test,
        learning,
    })
}
