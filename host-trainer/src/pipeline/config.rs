//! What one run of the pipeline is: which task, how many rollouts of each
//! stage, and the coupling stage's settings.

use sim_harness::tasks::ball_in_cup::{BallInCup, Tracking, ALPHA_COUPLING};
use sim_harness::{TaskId, VisionModel};

use crate::experiment::BatchMean;
use crate::learn::tuning::{self, PowerChoices, COUPLING_SIGMA};
use crate::learn::Algorithm;

/// Which variant of the task, and how much of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineConfig {
    /// `ball-in-cup` (Cartesian, §4.5) or `ball-in-cup-joint` (§4.4).
    pub task: TaskId,
    /// Seed of everything.
    pub seed: u64,
    /// Rollouts of the shape stage.
    pub shape_rollouts: usize,
    /// PoWER's exploration σ on the shape weights.
    pub shape_sigma: f64,
    /// PoWER's other settings on the shape weights.
    pub shape_power: PowerChoices,
    /// The coupling stage, if run.
    pub coupling: Option<CouplingConfig>,
    /// Rollouts of each held-out evaluation.
    pub evaluation_trials: usize,
    /// The plant every stage runs on.
    pub tracking: Tracking,
    /// Seconds from a 200 Hz vision sample to the core, in every stage's
    /// rollouts and evaluations ([`CAMERA_LATENCY`] by default).
    pub vision_latency: f64,
}

/// The pipeline's camera: each 200 Hz sample of the ball reaches the core
/// one sample (5 ms) late, the least a real camera's frame takes to be
/// exposed, read out and located (the "one or two samples"; two,
/// `--vision-latency 0.01`, is in the README's table too).
pub const CAMERA_LATENCY: f64 = 0.005;

/// The perceptual-coupling stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CouplingConfig {
    /// Coupling kernels per dof (13 in §4.5; 2 here, `tuning::COUPLING_KERNELS`).
    pub kernels: u16,
    /// Rollouts, counting every perturbation of every candidate.
    pub rollouts: usize,
    /// Perturbations each candidate is averaged over.
    pub perturbation_batch: usize,
    /// How they are averaged.
    pub batch_mean: BatchMean,
    /// PoWER's exploration σ on the gains, in units of cup acceleration per
    /// deviation (1/s² per m, see `ParamSpace::unit`).
    pub sigma: f64,
    /// PoWER's other settings on the gains.
    pub power: PowerChoices,
    /// Fixed perturbations the learning curve is scored on.
    pub test_trials: usize,
    /// Rollouts between the learning curve's scores (1: after every
    /// update; `LearnConfig::score_every`).
    pub score_every: usize,
    /// Learn only the gains from each external axis to the cup axis of the
    /// same name (x→x, y→y, z→z): 13 `κ` and 13 `δ` per dof instead of 39 each.
    pub diagonal: bool,
    /// Reward scaling `α` of eq. 4.18 while learning and evaluating the
    /// coupling (10⁴ in §4.5).
    pub alpha: f64,
    /// Start from the hand-tuned gains instead of zero gains (the default:
    /// κ = δ = 0 as imitation leaves them, §3.4).
    pub from_hand_tuned: bool,
    /// On the joint-space task, learn the gains as Cartesian same-axis ones
    /// (x→x, y→y, z→z per coupling kernel and kind, 12 with two kernels)
    /// carried to the seven joints through the WAM's Jacobian along the
    /// learned motion ([`crate::learn::GainMap`]), instead of every gain
    /// from the ball's three axes to the joints on its own (84). No effect
    /// on the Cartesian task, whose gains are Cartesian already.
    pub cartesian_gains: bool,
    /// With `cartesian_gains`, the learned Cartesian gains per axis and
    /// kind, each spanning a run of consecutive coupling kernels; `None`:
    /// one per coupling kernel ([`crate::learn::GainMap::learned`]).
    pub learned_kernels: Option<u16>,
    /// Scale of the ball's initial-condition perturbations the coupling
    /// learns on, in units of §4.5's σ: the thesis sets their variances
    /// "according to the desired stability region"
    /// ([`tuning::COUPLING_TRAINING_SCALE`]).
    pub training_scale: f64,
    /// Scale of the perturbations the hand-tuned baseline's gains are picked
    /// on (1: §4.5's σ, the "small perturbations" hand-tuned factors cope
    /// with).
    pub hand_tuning_scale: f64,
    /// The stage's result is the mean that scored best on its learning
    /// curve (`LearnConfig::keep_best_scored`) instead of the last mean.
    pub keep_best_scored: bool,
}

impl PipelineConfig {
    /// The full pipeline on the Cartesian task (§4.5).
    pub fn cartesian(seed: u64) -> Self {
        Self {
            task: TaskId::BallInCup,
            seed,
            shape_rollouts: 150,
            shape_sigma: tuning::settings(TaskId::BallInCup, Algorithm::Power, 1).sigma,
            shape_power: PowerChoices::tuned(TaskId::BallInCup),
            coupling: Some(CouplingConfig::default()),
            evaluation_trials: 200,
            tracking: Tracking::default(),
            vision_latency: CAMERA_LATENCY,
        }
    }

    /// The full pipeline on the joint-space task (§4.4, and the joint-space
    /// coupling of §4.5): the coupling is learned from zero gains as
    /// Cartesian same-axis gains carried to the seven joints through the
    /// arm's Jacobian ([`CouplingConfig::joint`]), and the learning curve is
    /// scored on 10 test states to keep the 7-DOF rollouts' cost down.
    pub fn joint(seed: u64) -> Self {
        Self {
            task: TaskId::BallInCupJoint,
            seed,
            shape_rollouts: 150,
            shape_sigma: tuning::settings(TaskId::BallInCupJoint, Algorithm::Power, 1).sigma,
            shape_power: PowerChoices::tuned(TaskId::BallInCupJoint),
            coupling: Some(CouplingConfig::joint()),
            evaluation_trials: 200,
            tracking: Tracking::default(),
            vision_latency: CAMERA_LATENCY,
        }
    }

    /// The vision model of every rollout of the pipeline.
    pub fn vision(&self) -> VisionModel {
        VisionModel::late(self.vision_latency)
    }
}

impl Default for CouplingConfig {
    fn default() -> Self {
        Self {
            kernels: tuning::COUPLING_KERNELS,
            rollouts: 1000,
            perturbation_batch: 5,
            batch_mean: BatchMean::default(),
            sigma: COUPLING_SIGMA,
            power: tuning::COUPLING_POWER,
            test_trials: 20,
            score_every: 1,
            diagonal: true,
            alpha: ALPHA_COUPLING,
            from_hand_tuned: false,
            cartesian_gains: false,
            learned_kernels: None,
            training_scale: tuning::COUPLING_TRAINING_SCALE,
            hand_tuning_scale: 1.0,
            keep_best_scored: false,
        }
    }
}

impl CouplingConfig {
    /// The joint-space coupling stage: from zero gains, the Cartesian
    /// same-axis gains through the arm's Jacobian, with the Cartesian
    /// stage's σ (in the same units of cup acceleration) and memory, each
    /// candidate on 3 perturbations and 3,000 rollouts, the learning curve
    /// scored every 30 rollouts and its best-scored mean kept as the result
    /// ([`tuning::JOINT_COUPLING_BATCH`], [`tuning::JOINT_COUPLING_ROLLOUTS`],
    /// [`tuning::JOINT_COUPLING_SCORE_EVERY`], [`tuning::JOINT_COUPLING_KEEP_BEST`]).
    pub fn joint() -> Self {
        Self {
            diagonal: false,
            test_trials: 10,
            cartesian_gains: true,
            perturbation_batch: tuning::JOINT_COUPLING_BATCH,
            rollouts: tuning::JOINT_COUPLING_ROLLOUTS,
            score_every: tuning::JOINT_COUPLING_SCORE_EVERY,
            keep_best_scored: tuning::JOINT_COUPLING_KEEP_BEST,
            sigma: tuning::JOINT_COUPLING_SIGMA,
            power: tuning::JOINT_COUPLING_POWER,
            ..Self::default()
        }
    }

    /// The joint-space coupling stage with every gain from the ball's three
    /// axes to the seven joints learned on its own, from the hand-tuned
    /// gains (from zero they do not learn, `docs/tuning.md`).
    pub fn joint_every_gain() -> Self {
        Self {
            cartesian_gains: false,
            from_hand_tuned: true,
            sigma: tuning::JOINT_EVERY_GAIN_SIGMA,
            power: tuning::JOINT_EVERY_GAIN_POWER,
            perturbation_batch: Self::default().perturbation_batch,
            rollouts: Self::default().rollouts,
            score_every: Self::default().score_every,
            keep_best_scored: Self::default().keep_best_scored,
            ..Self::joint()
        }
    }
}

/// The task the coupling stage trains and is evaluated on: the Cartesian
/// task with §4.5's `α = 10000` on the default plant.
pub fn coupling_task() -> BallInCup {
    coupling_task_on(Tracking::default())
}

/// [`coupling_task`] on the plant `tracking`.
pub fn coupling_task_on(tracking: Tracking) -> BallInCup {
    BallInCup::cartesian()
        .with_alpha(ALPHA_COUPLING)
        .with_tracking(tracking)
}

impl CouplingConfig {
    /// `task` (`ball-in-cup-joint`, or else the Cartesian one) with this
    /// stage's reward scaling, on the plant `tracking`.
    pub fn task(&self, task: TaskId, tracking: Tracking) -> BallInCup {
        let task = if task == TaskId::BallInCupJoint {
            BallInCup::joint()
        } else {
            BallInCup::cartesian()
        };
        task.with_alpha(self.alpha).with_tracking(tracking)
    }
}
