//! One full closed-loop rollout per iteration: (a) `reach`, (b) `ball-in-cup`
//! with 3 × 31 shape kernels and 13 coupling kernels per dof, (c) the same
//! with 91 shape kernels, (d) `ball-in-cup-joint` with 7 × 31; (e), (f) the
//! two ball-in-cup tasks of (b) and (d) on the realistic plant (the WAM's
//! dynamics and controller at 1 kHz). The `replayed` variants of (a), (b)
//! and (d) take the kernels' activations from a phase table kept between
//! rollouts (`sim_harness::PhaseCache`), as the trainer runs its candidates.
//! The `realistic` group runs (e) and (f) replayed, one rollout at a time
//! and two at a time (`sim_harness::rollout_pair_cached_into`, the arms in
//! vector lanes), its throughput in rollouts per second.
//! Run: `cargo bench -p sim-harness --bench rollout`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use firmware_core::{default_constants, HostParams, HostPolicy, PolicyShape};
use sim_harness::optimum::benchmark_params;
use sim_harness::tasks::ball_in_cup::{demo, BallInCup, Tracking};
use sim_harness::tasks::reach::Benchmark;
use sim_harness::{
    rollout, rollout_cached, rollout_cached_into, rollout_pair_cached_into, PhaseCache,
    RolloutBuffers, RolloutOptions, Task,
};

/// A policy of `task`'s shape that starts where the bundled demonstration
/// starts and ends where it ends, with shape weights and coupling gains set.
fn policy_for(
    task: &dyn Task,
    demo: &sim_harness::Demonstration,
    kernels: u16,
    coupling: u16,
) -> HostPolicy {
    let info = task.info();
    let shape = PolicyShape {
        dofs: info.dofs.len() as u8,
        kernels,
        coupling_kernels: coupling,
        ext_dims: if coupling > 0 { 3 } else { 0 },
    };
    let mut p = HostParams::zeroed(shape, default_constants(info.duration as f32));
    let mut n = 0u32;
    p.visit_mut(|i, v| {
        n = n.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        let r = (n >> 16) as f32 / 32_768.0 - 1.0;
        let dof = usize::from(i.dof);
        *v = match i.kind {
            firmware_core::ParamKind::Start => demo.dofs[dof].position[0] as f32,
            firmware_core::ParamKind::Goal => *demo.dofs[dof].position.last().unwrap() as f32,
            firmware_core::ParamKind::Weight => 5.0 * r,
            firmware_core::ParamKind::Kappa | firmware_core::ParamKind::Delta => 0.5 * r,
            _ => 0.0,
        };
    });
    HostPolicy::new(p).unwrap()
}

fn rollouts(c: &mut Criterion) {
    let mut group = c.benchmark_group("rollout");
    let options = RolloutOptions {
        seed: 1,
        perturbation_scale: 1.0,
        ..RolloutOptions::default()
    };

    let reach = Benchmark::reach();
    let mut policy = HostPolicy::new(benchmark_params(&reach)).unwrap();
    group.bench_function("a_reach", |b| {
        b.iter(|| black_box(rollout(&reach, &mut policy, &options).unwrap()))
    });

    let cup = BallInCup::cartesian();
    let cartesian = demo::cartesian();
    let mut policy = policy_for(&cup, &cartesian, 31, 13);
    group.bench_function("b_ball_in_cup_3x31_13c", |b| {
        b.iter(|| black_box(rollout(&cup, &mut policy, &options).unwrap()))
    });
    let mut policy = policy_for(&cup, &cartesian, 91, 13);
    group.bench_function("c_ball_in_cup_3x91_13c", |b| {
        b.iter(|| black_box(rollout(&cup, &mut policy, &options).unwrap()))
    });

    let joint = BallInCup::joint();
    let joint_demo = demo::joint().unwrap();
    let mut policy = policy_for(&joint, &joint_demo, 31, 0);
    group.bench_function("d_ball_in_cup_joint_7x31", |b| {
        b.iter(|| black_box(rollout(&joint, &mut policy, &options).unwrap()))
    });

    let realistic = cup.with_tracking(Tracking::Realistic);
    let mut policy = policy_for(&realistic, &cartesian, 31, 13);
    group.bench_function("e_ball_in_cup_realistic_3x31_13c", |b| {
        b.iter(|| black_box(rollout(&realistic, &mut policy, &options).unwrap()))
    });
    let realistic = joint.with_tracking(Tracking::Realistic);
    let mut policy = policy_for(&realistic, &joint_demo, 31, 0);
    group.bench_function("f_ball_in_cup_joint_realistic_7x31", |b| {
        b.iter(|| black_box(rollout(&realistic, &mut policy, &options).unwrap()))
    });

    let mut policy = HostPolicy::new(benchmark_params(&reach)).unwrap();
    let mut cache = PhaseCache::new();
    group.bench_function("a_reach_replayed", |b| {
        b.iter(|| black_box(rollout_cached(&reach, &mut policy, &mut cache, &options).unwrap()))
    });
    let mut policy = policy_for(&cup, &cartesian, 31, 13);
    group.bench_function("b_ball_in_cup_3x31_13c_replayed", |b| {
        b.iter(|| black_box(rollout_cached(&cup, &mut policy, &mut cache, &options).unwrap()))
    });
    let joint = BallInCup::joint();
    let mut policy = policy_for(&joint, &joint_demo, 31, 0);
    group.bench_function("d_ball_in_cup_joint_7x31_replayed", |b| {
        b.iter(|| black_box(rollout_cached(&joint, &mut policy, &mut cache, &options).unwrap()))
    });
    group.finish();
}

/// The realistic plant's rollouts as the trainer runs them, kernels
/// replayed: one at a time, and two at a time
/// (`rollout_pair_cached_into`: the two arms, their joint controller or
/// operational-space law, in the lanes of one vector). Throughput is
/// rollouts per second.
fn realistic_pairs(c: &mut Criterion) {
    let mut group = c.benchmark_group("realistic");
    let options = |seed: u64| RolloutOptions {
        seed,
        perturbation_scale: 1.0,
        ..RolloutOptions::default()
    };
    let (o1, o2) = (options(1), options(2));
    let cases = [
        (
            "e_ball_in_cup_3x31_13c",
            BallInCup::cartesian().with_tracking(Tracking::Realistic),
            demo::cartesian(),
            13,
        ),
        (
            "f_ball_in_cup_joint_7x31",
            BallInCup::joint().with_tracking(Tracking::Realistic),
            demo::joint().unwrap(),
            0,
        ),
    ];
    for (name, task, demo, coupling) in cases {
        let mut cache = PhaseCache::new();
        let (mut pa, mut pb) = (
            policy_for(&task, &demo, 31, coupling),
            policy_for(&task, &demo, 31, coupling),
        );
        let (mut ba, mut bb) = (RolloutBuffers::default(), RolloutBuffers::default());
        group.throughput(criterion::Throughput::Elements(1));
        group.bench_function(format!("{name}_replayed"), |b| {
            b.iter(|| {
                black_box(rollout_cached_into(&task, &mut pa, &mut cache, &o1, &mut ba).unwrap())
            })
        });
        group.throughput(criterion::Throughput::Elements(2));
        group.bench_function(format!("{name}_replayed_pairs"), |b| {
            b.iter(|| {
                black_box(rollout_pair_cached_into(
                    &task,
                    [&mut pa, &mut pb],
                    &mut cache,
                    [&o1, &o2],
                    [&mut ba, &mut bb],
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, rollouts, realistic_pairs);
criterion_main!(benches);
