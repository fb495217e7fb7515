//! One tick of the core: (a) 1 DOF × 10 kernels, (b) 7 DOF × 31 kernels,
//! (c) 7 DOF × 31 kernels + 13 coupling kernels over a 3-D external variable.
//!
//! Each iteration is one tick; the policy restarts its movement every 750 ticks
//! (1.5 s) so the measurement averages over the whole phase range.
//! Run: `cargo bench -p firmware-core --bench core_tick` (add
//! `--features micromath` for the other backend).

use criterion::{black_box, criterion_group, criterion_main, Criterion};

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
    group.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
