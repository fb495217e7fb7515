//! One tick of the core: (a) 1 DOF × 10 kernels, (b) 7 DOF × 31 kernels,
//! (c) 7 DOF × 31 kernels + 13 coupling kernels over a 3-D external variable.
//!
//! Each iteration is one tick; the policy restarts its movement every 750 ticks
//! (1.5 s) so the measurement averages over the whole phase range. The
//! `replayed` variants are the same ticks with the kernels' activations
//! taken from a phase table (`firmware_core::phase_table`), as a trainer
//! runs its rollouts: the same output bits, without the basis's work.
//! Run: `cargo bench -p firmware-core --bench core_tick` (add
//! `--features micromath` for the other backend).

use core_fixtures::Fixture;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use firmware_core::{PhaseEntry, PhaseTable};

type Table = PhaseTable<Vec<f32>, Vec<PhaseEntry>>;

fn table(policy: &Fixture) -> Table {
    let values = vec![0.0; policy.phase_table_values(750)];
    policy
        .phase_table(vec![PhaseEntry::default(); 750], values)
        .unwrap()
}

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("core_tick/{}", firmware_core::math::BACKEND));

    let mut small = core_fixtures::Fixture::new(core_fixtures::params(1, 10, 0, 0, 1.5)).unwrap();
    group.bench_function("a_1dof_10k", |b| {
        b.iter(|| {
            if small.ticks() == 750 {
                small.reset();
            }
            black_box(small.tick(None))
        })
    });

    let mut plain = core_fixtures::plain_7dof();
    group.bench_function("b_7dof_31k", |b| {
        b.iter(|| {
            if plain.ticks() == 750 {
                plain.reset();
            }
            black_box(plain.tick(None))
        })
    });

    let mut coupled = core_fixtures::coupled_7dof();
    let observations = core_fixtures::coupled_7dof_observations(750);
    group.bench_function("c_7dof_31k_13c_3d", |b| {
        b.iter(|| {
            if coupled.ticks() == 750 {
                coupled.reset();
            }
            let o = &observations[coupled.ticks() as usize];
            black_box(coupled.tick(Some(black_box(o))))
        })
    });

    let mut small = core_fixtures::Fixture::new(core_fixtures::params(1, 10, 0, 0, 1.5)).unwrap();
    let t = table(&small);
    group.bench_function("a_1dof_10k_replayed", |b| {
        b.iter(|| {
            if small.ticks() == 750 {
                small.reset();
            }
            black_box(small.tick_replaying(None, &t))
        })
    });
    let mut plain = core_fixtures::plain_7dof();
    let t = table(&plain);
    group.bench_function("b_7dof_31k_replayed", |b| {
        b.iter(|| {
            if plain.ticks() == 750 {
                plain.reset();
            }
            black_box(plain.tick_replaying(None, &t))
        })
    });
    let mut coupled = core_fixtures::coupled_7dof();
    let t = table(&coupled);
    group.bench_function("c_7dof_31k_13c_3d_replayed", |b| {
        b.iter(|| {
            if coupled.ticks() == 750 {
                coupled.reset();
            }
            let o = &observations[coupled.ticks() as usize];
            black_box(coupled.tick_replaying(Some(black_box(o)), &t))
        })
    });
    group.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
