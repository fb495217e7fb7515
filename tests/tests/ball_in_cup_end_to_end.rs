//! The ball-in-a-cup pipeline end to end, reduced (fewer rollouts, fixed
//! seed): imitation misses, PoWER on the shape makes the ball go in, and the
//! learned perceptual coupling beats no coupling on perturbations never seen
//! in training. The same seed replays the same run bit for bit.

use host_trainer::pipeline::{self, PipelineConfig, PipelineRun};

fn reduced(seed: u64) -> PipelineConfig {
    let mut config = PipelineConfig::cartesian(seed);
    config.shape_rollouts = 100;
    config.evaluation_trials = 60;
    if let Some(c) = config.coupling.as_mut() {
        // From zero gains the coupling needs more than half the pipeline's
        // 1,000 rollouts to hold the ball.
        c.rollouts = 600;
        c.test_trials = 10;
    }
    config
}

/// [`reduced`] smaller still, for tests that compare whole runs.
fn small(seed: u64) -> PipelineConfig {
    let mut config = reduced(seed);
    config.shape_rollouts = 40;
    config.evaluation_trials = 10;
    if let Some(c) = config.coupling.as_mut() {
        c.rollouts = 50;
    }
    config
}

fn success_rate(run: &PipelineRun, coupling: &str, scale: f64) -> f64 {
    let e = run
        .robustness
        .iter()
        .find(|r| r.coupling == coupling && r.scale == scale)
        .map(|r| &r.evaluation)
        .expect("every coupling is evaluated at 1×, 2× and 3× σ");
    e.successes.expect("ball-in-cup has success") as f64 / e.trials as f64
}

#[test]
fn imitation_misses_power_catches_and_learned_coupling_beats_none() {
    let run = pipeline::run(&reduced(1), &()).unwrap();
    assert_eq!(
        run.shape.imitated_score.success,
        Some(false),
        "the imitated swing misses the cup"
    );
    let last = run.shape.learning.curve.last().unwrap();
    assert_eq!(last.success, Some(true), "PoWER's swing catches the ball");
    assert!(run.shape.first_success().is_some_and(|r| r <= 100));

    let coupling = run.coupling.as_ref().unwrap();
    // With zero gains the coupled policy is the learned swing exactly.
    assert_eq!(coupling.uncoupled.dofs, run.shape.learning.policy.dofs);
    assert_eq!(
        coupling.uncoupled.coupling_kernels,
        host_trainer::learn::tuning::COUPLING_KERNELS
    );
    // It learns from zero gains, the pipeline's default.
    assert!(coupling
        .uncoupled
        .kappa
        .iter()
        .flatten()
        .flatten()
        .all(|k| *k == 0.0));
    for scale in [1.0, 2.0] {
        let (none, learned) = (
            success_rate(&run, "none", scale),
            success_rate(&run, "learned", scale),
        );
        println!("{scale}× σ: learned {learned:.2}, none {none:.2}");
        assert!(
            learned > none + 0.3,
            "at {scale}× σ learned coupling succeeds in {learned:.2}, none in {none:.2}"
        );
    }
}

#[test]
fn the_same_seed_replays_the_same_pipeline() {
    let config = small(3);
    let (a, b) = (
        pipeline::run(&config, &()).unwrap(),
        pipeline::run(&config, &()).unwrap(),
    );
    assert_eq!(a.final_policy(), b.final_policy());
    assert_eq!(a.shape.learning.curve, b.shape.learning.curve);
    let other = pipeline::run(&PipelineConfig { seed: 4, ..config }, &()).unwrap();
    assert_ne!(a.final_policy(), other.final_policy());
}

#[test]
fn the_vision_latency_reaches_every_coupled_rollout_and_nothing_else() {
    let config = small(5);
    let late = PipelineConfig {
        vision_latency: 0.01,
        ..config
    };
    let (a, b) = (
        pipeline::run(&config, &()).unwrap(),
        pipeline::run(&late, &()).unwrap(),
    );
    // The shape stage's policies read no observation: the same run.
    assert_eq!(a.shape.learning.curve, b.shape.learning.curve);
    let (ca, cb) = (a.coupling.as_ref().unwrap(), b.coupling.as_ref().unwrap());
    assert_eq!(ca.uncoupled, cb.uncoupled);
    assert_eq!(
        ca.uncoupled_test, cb.uncoupled_test,
        "zero gains ignore the vision"
    );
    // The hand tuning, the coupling's learning and its evaluations see the
    // late observations.
    assert_ne!(ca.hand_tuned.tuning, cb.hand_tuned.tuning);
    assert_ne!(ca.learning.curve, cb.learning.curve);
    let returns = |run: &PipelineRun| -> Vec<f64> {
        run.robustness
            .iter()
            .filter(|r| r.coupling == "hand-tuned")
            .map(|r| r.evaluation.mean_return)
            .collect()
    };
    assert_ne!(returns(&a), returns(&b));
}
