//! One run of the pipeline: the stages in order, their results, and the
//! held-out evaluation.

use sim_harness::{Task, TaskId};

use super::config::{CouplingConfig, PipelineConfig};
use super::error::PipelineError;
use super::progress::{reporter, Progress};
use super::{expected, hand_tuned};
use crate::experiment::seeds::{Stream, Trials};
use crate::experiment::{
    evaluate, learn, CurvePoint, Evaluation, LearnConfig, LearnOutcome, SimExecutor, TestSet,
};
use crate::experiment::{BatchMean, ExperimentError};
use crate::learn::{tuning, Algorithm, GainMap, ParamKindSet, ParamSpace};
use crate::policy::PolicyFile;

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
        let later = self
            .learning
            .rollout_log
            .iter()
            .filter(|r| r.rollout > after);
        let failed = later.clone().filter(|r| r.success == Some(false)).count();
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

/// The perturbation scales the held-out evaluation runs at: 1× σ is
/// §4.5's training perturbations (the pipeline trains on them by
/// default), 2× σ §4.5's robustness test, and 3× σ where the learned
/// coupling must "push the limits of the canceled perturbations
/// significantly further" than the hand-tuned one (§4.5).
pub const HELD_OUT_SCALES: [f64; 3] = [1.0, 2.0, 3.0];

/// The held-out evaluation of one policy at one perturbation scale.
#[derive(Debug, Clone)]
pub struct Robustness {
    /// `none`, `hand-tuned` or `learned`.
    pub coupling: &'static str,
    /// Multiple of §4.5's σ of the perturbations.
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

    /// The held-out success rate, %, of the `coupling` (`none`,
    /// `hand-tuned` or `learned`) at `scale` × σ, where evaluated and the
    /// task tells success.
    pub fn success_percent(&self, coupling: &str, scale: f64) -> Option<f64> {
        let e = self
            .robustness
            .iter()
            .find(|e| e.coupling == coupling && e.scale == scale)?;
        let k = e.evaluation.successes?;
        Some(100.0 * k as f64 / e.evaluation.trials.max(1) as f64)
    }
}

/// Runs the pipeline of `config`.
pub fn run(config: &PipelineConfig, progress: &dyn Progress) -> Result<PipelineRun, PipelineError> {
    let task = crate::tasks::on_plant(config.task, config.tracking);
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
    let held_out = |scale| TestSet {
        trials: config.evaluation_trials,
        perturbation_scale: scale,
        seed: Stream::HeldOut.of(config.seed),
    };
    let evaluations = HELD_OUT_SCALES.len() * if coupling.is_some() { 3 } else { 1 };
    // With coupling, evaluated under the coupling stage's reward scaling.
    let eval_task: Box<dyn Task> = match config.coupling {
        Some(c) => Box::new(c.task(config.task, config.tracking)),
        None => task,
    };
    for scale in HELD_OUT_SCALES {
        let mut policies: Vec<(&'static str, &PolicyFile)> = vec![("none", &shape.learning.policy)];
        if let Some(c) = &coupling {
            policies.push(("hand-tuned", &c.hand_tuned.policy));
            policies.push(("learned", &c.learning.policy));
        }
        for (label, policy) in policies {
            let evaluation = evaluate(
                eval_task.as_ref(),
                &policy.to_params()?,
                config.vision(),
                &held_out(scale),
                Trials::HeldOut,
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
        config.vision(),
        &TestSet::NOMINAL,
        Trials::LearningCurve,
    )?
    .curve_point(0);
    let space = ParamSpace::new(&imitated, ParamKindSet::WEIGHTS)?;
    let mut settings =
        config
            .shape_power
            .apply(tuning::settings(config.task, Algorithm::Power, space.len()));
    settings.sigma = config.shape_sigma;
    let learn_config = LearnConfig {
        task: config.task,
        algorithm: Algorithm::Power,
        settings,
        kinds: ParamKindSet::WEIGHTS,
        rollouts: config.shape_rollouts,
        seed: Stream::ShapeStage.of(config.seed),
        perturbation_scale: 0.0,
        perturbation_batch: 1,
        batch_mean: BatchMean::default(),
        test: TestSet::NOMINAL,
        tracking: config.tracking,
        vision_latency: config.vision_latency,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let executor = SimExecutor {
        vision: learn_config.vision(),
        ..SimExecutor::serial(task, 0.0, learn_config.seed)
    };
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
    let task = coupling.task(config.task, config.tracking);
    let uncoupled = expected::couple_to_own_motion(&task, learned, coupling.kernels)?;
    let structure = hand_tuned::structure(&task, &uncoupled)?;
    let hand_tuned = hand_tuned::tune(
        &task,
        &uncoupled,
        &structure,
        coupling.hand_tuning_scale,
        config.vision(),
        Stream::HandTuning.of(config.seed),
    )?;
    let test = TestSet {
        trials: coupling.test_trials,
        perturbation_scale: 1.0,
        seed: Stream::CouplingTest.of(config.seed),
    };
    let score = |p: &PolicyFile| -> Result<CurvePoint, PipelineError> {
        Ok(evaluate(
            &task,
            &p.to_params()?,
            config.vision(),
            &test,
            Trials::LearningCurve,
        )?
        .curve_point(0))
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
    let gain_map =
        (coupling.cartesian_gains && config.task == TaskId::BallInCupJoint).then_some(GainMap {
            learned: coupling.learned_kernels,
            ..structure
        });
    let space = ParamSpace::of(start, kinds, gain_map.as_ref()).map_err(ExperimentError::from)?;
    let mut settings =
        coupling
            .power
            .apply(tuning::settings(config.task, Algorithm::Power, space.len()));
    settings.sigma = coupling.sigma;
    let learn_config = LearnConfig {
        task: config.task,
        algorithm: Algorithm::Power,
        settings,
        kinds,
        rollouts: coupling.rollouts,
        seed: Stream::CouplingStage.of(config.seed),
        perturbation_scale: coupling.training_scale,
        perturbation_batch: coupling.perturbation_batch,
        batch_mean: coupling.batch_mean,
        test,
        tracking: config.tracking,
        vision_latency: config.vision_latency,
        gain_map,
        score_every: coupling.score_every,
        keep_best_scored: coupling.keep_best_scored,
    };
    let executor = SimExecutor {
        vision: learn_config.vision(),
        ..SimExecutor::serial(&task, learn_config.perturbation_scale, learn_config.seed)
    };
    let total = coupling.rollouts;
    let report = reporter(progress, format!("{}: coupling", config.task), total);
    let mut learning = learn(&task, start, &learn_config, &executor, None, report)?;
    learning.keep_best_as_policy();
    Ok(CouplingStage {
        uncoupled,
        hand_tuned,
        hand_tuned_test,
        uncoupled_test,
        learning,
    })
}
