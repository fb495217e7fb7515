//! The learning loop: (a) one run of PoWER on `reach`, 1,000 rollouts with
//! the mean scored after every update, on one thread, with the fixed σ of
//! Algorithm 2.5 (`host-trainer learn --task reach --algo power --rollouts
//! 1000 --covariance off`, what the numpy peer of `scripts/bench-peers.sh`
//! runs) and (a2) with the task's default quadratic covariance (the same
//! without `--covariance off`); (b) the five-learner
//! comparison on `reach`, 20 runs × 1,000 rollouts each, on every core
//! (`host-trainer compare --task reach --runs 20 --rollouts 1000`).
//! Run: `cargo bench -p host-trainer --bench learning`.

use criterion::{criterion_group, criterion_main, Criterion};
use host_trainer::experiment::{compare, learn, CompareConfig, LearnConfig, SimExecutor, TestSet};
use host_trainer::learn::{tuning, Algorithm, Covariance, ParamKindSet, Settings};
use sim_harness::TaskId;

fn learning(c: &mut Criterion) {
    let task = TaskId::Reach.task();
    let init = host_trainer::tasks::initial_policy(TaskId::Reach).unwrap();
    let mut group = c.benchmark_group("learning");
    group.sample_size(10);
    let power = |covariance: Covariance| LearnConfig {
        task: TaskId::Reach,
        algorithm: Algorithm::Power,
        settings: Settings {
            covariance,
            ..tuning::settings(TaskId::Reach, Algorithm::Power, 10)
        },
        kinds: ParamKindSet::WEIGHTS,
        rollouts: 1000,
        seed: 1,
        perturbation_scale: 0.0,
        perturbation_batch: 1,
        batch_mean: Default::default(),
        test: TestSet::NOMINAL,
        tracking: Default::default(),
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let executor = SimExecutor::serial(task.as_ref(), 0.0, 1);
    for (name, covariance) in [
        ("a_power_reach_1000", Covariance::Off),
        (
            "a2_power_reach_1000_quadratic",
            tuning::settings(TaskId::Reach, Algorithm::Power, 10).covariance,
        ),
    ] {
        let config = power(covariance);
        group.bench_function(name, |b| {
            b.iter(|| learn(task.as_ref(), &init, &config, &executor, None, |_| {}).unwrap())
        });
    }
    group.bench_function("b_compare_five_learners_reach_20x1000", |b| {
        let learners = [
            Algorithm::Power,
            Algorithm::Enac,
            Algorithm::Vpg,
            Algorithm::Fdg,
            Algorithm::Rwr,
        ]
        .map(|a| (a, tuning::settings(TaskId::Reach, a, 10)))
        .to_vec();
        let config = CompareConfig {
            task: TaskId::Reach,
            learners,
            kinds: ParamKindSet::WEIGHTS,
            runs: 20,
            rollouts: 1000,
            seed: 1,
            perturbation_scale: 0.0,
            tracking: Default::default(),
        };
        b.iter(|| compare(task.as_ref(), &init, &config, &|| {}).unwrap())
    });
    group.finish();
}

criterion_group!(benches, learning);
criterion_main!(benches);
