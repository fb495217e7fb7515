//! The underactuated swing-up (§4.3) end to end, the same way as the cup:
//! imitation of the bundled demonstration, PoWER on the shape weights, and
//! the final policy's rollout (pendulum angle and torque against the limit,
//! as Fig. 4.9/4.10).

use firmware_core::HostPolicy;
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{rollout, RolloutOptions, Trace, VisionModel};

use sim_harness::TaskId;

use super::error::PipelineError;
use super::progress::{reporter, Progress};
use crate::experiment::seeds::{Stream, Trials};
use crate::experiment::BatchMean;
use crate::experiment::{
    evaluate, learn, CurvePoint, LearnConfig, LearnOutcome, SimExecutor, TestSet,
};
use crate::learn::{tuning, Algorithm, ParamKindSet, ParamSpace};
use crate::policy::PolicyFile;

/// The task.
pub const TASK: TaskId = TaskId::SwingUp;

/// One run of the swing-up pipeline.
#[derive(Debug, Clone)]
pub struct SwingUpRun {
    /// The imitation of the demonstration.
    pub imitated: PolicyFile,
    /// Its nominal rollout's return.
    pub imitated_score: CurvePoint,
    /// PoWER on the shape weights.
    pub learning: LearnOutcome,
    /// The imitation's rollout.
    pub imitated_trace: Trace,
    /// The learned policy's rollout.
    pub learned_trace: Trace,
}

/// Imitation, then `rollouts` rollouts of PoWER, from `seed`.
pub fn run(
    seed: u64,
    rollouts: usize,
    progress: &dyn Progress,
) -> Result<SwingUpRun, PipelineError> {
    let task = TASK.task();
    let imitated = crate::tasks::initial_policy(TASK)?;
    let imitated_score = evaluate(
        task.as_ref(),
        &imitated.to_params()?,
        VisionModel::default(),
        &TestSet::NOMINAL,
        Trials::LearningCurve,
    )?
    .curve_point(0);
    let space = ParamSpace::new(&imitated, ParamKindSet::WEIGHTS)?;
    let config = LearnConfig {
        task: TASK,
        algorithm: Algorithm::Power,
        settings: tuning::settings(TASK, Algorithm::Power, space.len()),
        kinds: ParamKindSet::WEIGHTS,
        rollouts,
        seed: Stream::SwingUp.of(seed),
        perturbation_scale: 0.0,
        perturbation_batch: 1,
        batch_mean: BatchMean::default(),
        test: TestSet::NOMINAL,
        tracking: Tracking::Ideal,
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let executor = SimExecutor::serial(task.as_ref(), 0.0, config.seed);
    let report = reporter(progress, format!("{TASK}: shape"), rollouts);
    let learning = learn(task.as_ref(), &imitated, &config, &executor, None, report)?;
    let trace = |policy: &PolicyFile| -> Result<Trace, PipelineError> {
        let mut core: HostPolicy = policy.to_policy()?;
        let options = RolloutOptions {
            record: true,
            ..RolloutOptions::default()
        };
        rollout(task.as_ref(), &mut core, &options)?
            .trace
            .ok_or(PipelineError::NoTrace)
    };
    Ok(SwingUpRun {
        imitated_trace: trace(&imitated)?,
        learned_trace: trace(&learning.policy)?,
        imitated,
        imitated_score,
        learning,
    })
}
