//! One tick of the core: (a) 1 DOF × 10 kernels, (b) 7 DOF × 31 kernels,
//! (c) 7 DOF × 31 kernels + 13 coupling kernels over a 3-D external variable.
//!
//! Each iteration is one tick; the policy restarts its movement every 750 ticks
//! (1.5 s) so the measurement averages over the whole phase range. The
//! `replayed` variants are the same ticks with the kernels' activations
//! taken from a phase table (`firmware_core::phase_table`), as a trainer
//! runs its rollouts: the same output bits, without the basis's work. The
//! `kept` variants write each tick into one output the loop keeps
//! (`Policy::tick_into`) instead of returning it.
//! `floor`: tick (a) against the same tick written for exactly its shape
//! (`core_fixtures::fixed_tick`, the same bits), and against that tick with
//! its sums split and its exponential by Estrin's scheme (other bits: what
//! giving up the core's bits would buy).
//! `phase_table_build`: building a coupled 7-dof policy's table, a Linux
//! core's per-period share (250 ticks) and all 2,500 ticks.
//! `open_loop`: a whole 750-tick movement per iteration, ticked at once
//! from a phase table (`Policy::ticks_open_loop_into`) as the trainer runs
//! an uncoupled policy's rollout; criterion's throughput is ticks per
//! second, the time per tick the median over 750.
//! `node_script`: the node's whole tick (frames in, policy, command encoding
//! and segmentation) over the Cortex-M4F's frame script, computed and replayed.
//! Run: `cargo bench -p firmware-core --bench core_tick` (add
//! `--features micromath` for the other backend).

use core_fixtures::{phase_table, Fixture, FixtureTable};
use criterion::measurement::WallTime;
use criterion::{black_box, criterion_group, criterion_main, BenchmarkGroup, Criterion};
use firmware_core::{DesiredState, Observation, TickOutput};

/// How a benchmark's loop takes each tick's output.
#[derive(Clone, Copy)]
enum Output {
    /// Written into one output the loop keeps (`Policy::tick_into`), as the
    /// trainer's rollouts, the node and `core-runner` tick.
    Kept,
    /// Returned by value (`Policy::tick`, `Policy::tick_replaying`) and
    /// moved whole into `black_box`: the 100-byte output is written by
    /// narrow stores and copied by wide loads, which wait for the stores
    /// to reach the cache (see `Policy::tick_into`).
    Returned,
}

/// One tick of `policy` per iteration, its movement restarted every 750
/// ticks; fed `observations` if given; from `table` if given.
fn bench_ticks(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    mut policy: Fixture,
    observations: Option<&[Observation<6>]>,
    table: Option<&FixtureTable>,
    output: Output,
) {
    let mut kept = TickOutput::default();
    group.bench_function(name, |b| {
        b.iter(|| {
            if policy.ticks() == 750 {
                policy.reset();
            }
            let o = observations.and_then(|o| o.get(policy.ticks() as usize));
            let o = black_box(o);
            match (output, table) {
                (Output::Kept, t) => {
                    policy.tick_into(o, t, &mut kept);
                    black_box(&kept);
                }
                (Output::Returned, Some(t)) => {
                    black_box(policy.tick_replaying(o, t));
                }
                (Output::Returned, None) => {
                    black_box(policy.tick(o));
                }
            }
        })
    });
}

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("core_tick/{}", firmware_core::math::BACKEND));
    let small = || Fixture::new(core_fixtures::params(1, 10, 0, 0, 1.5)).unwrap();
    let observations = core_fixtures::coupled_7dof_observations(750);
    let coupled = Some(observations.as_slice());

    let computed = [
        ("a_1dof_10k", small(), None),
        ("b_7dof_31k", core_fixtures::plain_7dof(), None),
        ("c_7dof_31k_13c_3d", core_fixtures::coupled_7dof(), coupled),
    ];
    for (name, policy, observations) in computed {
        bench_ticks(
            &mut group,
            name,
            policy,
            observations,
            None,
            Output::Returned,
        );
    }
    for (name, policy, observations) in [
        ("a_1dof_10k_replayed", small(), None),
        ("b_7dof_31k_replayed", core_fixtures::plain_7dof(), None),
        (
            "c_7dof_31k_13c_3d_replayed",
            core_fixtures::coupled_7dof(),
            coupled,
        ),
    ] {
        let t = phase_table(&policy, 750);
        bench_ticks(
            &mut group,
            name,
            policy,
            observations,
            Some(&t),
            Output::Returned,
        );
    }
    // The same ticks written into one kept output, as the loops of the
    // trainer, the node and `core-runner` tick: without the copy of the
    // returned output (see `Output::Returned`).
    for (name, policy, observations, replayed) in [
        ("a_1dof_10k_kept", small(), None, false),
        ("b_7dof_31k_kept", core_fixtures::plain_7dof(), None, false),
        (
            "c_7dof_31k_13c_3d_kept",
            core_fixtures::coupled_7dof(),
            coupled,
            false,
        ),
        ("a_1dof_10k_replayed_kept", small(), None, true),
        (
            "b_7dof_31k_replayed_kept",
            core_fixtures::plain_7dof(),
            None,
            true,
        ),
        (
            "c_7dof_31k_13c_3d_replayed_kept",
            core_fixtures::coupled_7dof(),
            coupled,
            true,
        ),
    ] {
        let t = replayed.then(|| phase_table(&policy, 750));
        bench_ticks(
            &mut group,
            name,
            policy,
            observations,
            t.as_ref(),
            Output::Kept,
        );
    }
    group.finish();
}

/// The computing tick (a) against the same tick written for its shape
/// (`core_fixtures::fixed_tick`, the same bits): what a tick of one dof
/// and ten kernels costs without the general tick's run-time lengths,
/// windows and checks.
fn floor(c: &mut Criterion) {
    use core_fixtures::fixed_tick::FixedTick;
    let mut group = c.benchmark_group("floor");
    let params = core_fixtures::params(1, 10, 0, 0, 1.5);
    let policy = Fixture::new(params.clone()).expect("valid fixture");
    bench_ticks(
        &mut group,
        "a_1dof_10k_core",
        policy,
        None,
        None,
        Output::Kept,
    );
    bench_fixed(
        &mut group,
        "a_1dof_10k_fixed_shape",
        &params,
        FixedTick::tick,
    );
    // The same shape with its sums split and its exponential by Estrin's
    // scheme: what the tick costs once the core's bits are given up.
    bench_fixed(
        &mut group,
        "a_1dof_10k_fixed_shape_other_bits",
        &params,
        FixedTick::tick_other_bits,
    );
    group.finish();
}

/// One of `FixedTick`'s ticks an iteration, the movement restarted every
/// 750 ticks as in [`bench_ticks`]; generic, so each tick is inlined into a
/// loop of its own.
fn bench_fixed(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    params: &firmware_core::HostParams,
    mut tick: impl FnMut(&mut core_fixtures::fixed_tick::FixedTick) -> (DesiredState, f32),
) {
    let mut fixed =
        core_fixtures::fixed_tick::FixedTick::new(params).expect("benchmark (a)'s shape");
    let mut ticks = 0;
    group.bench_function(name, |b| {
        b.iter(|| {
            if ticks == 750 {
                fixed.reset();
                ticks = 0;
            }
            ticks += 1;
            black_box(tick(&mut fixed))
        })
    });
}

/// A whole movement of 750 ticks per iteration, ticked at once from its
/// phase table, for the uncoupled configurations (a) and (b).
fn open_loop(c: &mut Criterion) {
    let mut group = c.benchmark_group("open_loop");
    group.throughput(criterion::Throughput::Elements(750));
    let small = Fixture::new(core_fixtures::params(1, 10, 0, 0, 1.5)).unwrap();
    for (name, mut policy) in [
        ("a_1dof_10k_750_ticks", small),
        ("b_7dof_31k_750_ticks", core_fixtures::plain_7dof()),
    ] {
        let t = phase_table(&policy, 750);
        let dofs = usize::from(policy.shape().dofs);
        let mut commands = vec![DesiredState::default(); 750 * dofs];
        group.bench_function(name, |b| {
            b.iter(|| {
                policy.reset();
                black_box(policy.ticks_open_loop_into(Some(&t), &mut commands, &mut []))
            })
        });
    }
    group.finish();
}

/// The node on the frame script the Cortex-M4F replays (`tests/frame-script.bin`:
/// an upload, arming, and a 1,500-tick coupled 7-dof rollout over classic
/// CAN), one whole script per iteration: its ticks computed as a
/// microcontroller does, or replayed from the active policy's phase table
/// as the Linux `core-runner` does (the same frames, tested).
fn node(c: &mut Criterion) {
    use core_fixtures::frame_script::{bench_config, BenchNode, Replay, Script};
    use firmware_core::phase_table::{PhaseEntry, PhaseTable};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/frame-script.bin");
    let bytes = std::fs::read(path).expect("the frame script is committed");
    let script = Script::parse(&bytes).expect("the committed script is well formed");
    // The table is built once, between ticks, when the policy is armed: a
    // cost of the upload, not of the rollout's ticks, so it is built here,
    // from the script's policy, outside the measurement.
    let mut armed = Box::new(BenchNode::new(bench_config()));
    let mut replay = Replay::new(&script);
    let mut table: Option<PhaseTable<Vec<f32>, Vec<PhaseEntry>>> = None;
    for t in 0..script.ticks() {
        replay.step(&mut armed, t);
        if let (None, Some(p)) = (&table, armed.active_policy()) {
            let values = vec![0.0; p.phase_table_values(1600)];
            table = p
                .phase_table(vec![PhaseEntry::default(); 1600], values)
                .ok();
        }
    }
    let table = table.expect("the script arms a policy");
    // A Linux core's per-period share of building a table (250 ticks of
    // its 2,500) and the whole table at once, for the coupled 7-dof policy.
    let policy = core_fixtures::coupled_7dof();
    let values = policy.phase_table_values(2500);
    let mut build = c.benchmark_group("phase_table_build");
    for (name, ticks) in [
        ("a_250_ticks_7dof_31k_13c", 250),
        ("b_2500_ticks_7dof_31k_13c", 2500),
    ] {
        build.bench_function(name, |b| {
            let mut storage = Some((vec![PhaseEntry::default(); 2500], vec![0.0f32; values]));
            b.iter(|| {
                let (entries, values) = storage.take().unwrap_or_default();
                let mut t = policy.start_phase_table(entries, values);
                black_box(policy.extend_phase_table(&mut t, ticks));
                storage = Some(t.into_storage());
            })
        });
    }
    build.finish();
    let mut group = c.benchmark_group("node_script");
    group.throughput(criterion::Throughput::Elements(u64::from(script.ticks())));
    for replayed in [false, true] {
        let name = if replayed { "b_replayed" } else { "a_computed" };
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut node = Box::new(BenchNode::new(bench_config()));
                let mut replay = Replay::new(&script);
                for t in 0..script.ticks() {
                    replay.deliver(&mut node, t);
                    let tick = if replayed {
                        node.tick_replaying(t, &table)
                    } else {
                        node.tick(t)
                    };
                    replay.record(&node, &tick);
                    Replay::take_frames(&mut node);
                }
                black_box(replay.frame_hash)
            })
        });
    }
    group.finish();
}

/// The exploration noise: 1,000 deviates of one stream (a 7-dof rollout
/// of 1.5 s draws 5,250).
fn noise(c: &mut Criterion) {
    let mut group = c.benchmark_group("exploration");
    group.bench_function("gaussian_noise_1000_deviates", |b| {
        b.iter(|| {
            let mut noise = firmware_core::GaussianNoise::new(firmware_core::Exploration {
                seed: black_box(7),
                sigma: 1.0,
            });
            let mut sum = 0.0_f32;
            for _ in 0..1000 {
                sum += noise.next_deviate();
            }
            black_box(sum)
        })
    });
    group.finish();
}

criterion_group!(benches, tick, floor, open_loop, node, noise);
criterion_main!(benches);
