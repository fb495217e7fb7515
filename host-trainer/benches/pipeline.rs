//! One whole ball-in-a-cup pipeline run per iteration, as `host-trainer
//! demo` runs it (10 times per task by default; on the realistic plant
//! with the camera one sample late, the pipeline's defaults): (a) Cartesian
//! (150 shape rollouts, 1,000 coupling rollouts, 9 × 200 held-out
//! evaluations), (b) joint-space (150 shape rollouts, 2,000 coupling
//! rollouts, 9 × 200 evaluations), (c) the swing-up (300 rollouts).
//! Single-threaded per run; the demo runs its runs two at a time here.
//! Run: `cargo bench -p host-trainer --bench pipeline`.

use criterion::{criterion_group, criterion_main, Criterion};
use host_trainer::pipeline::{self, PipelineConfig};

fn pipelines(c: &mut Criterion) {
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(10);
    group.bench_function("a_cartesian_with_coupling", |b| {
        b.iter(|| pipeline::run(&PipelineConfig::cartesian(1), &()).unwrap())
    });
    group.bench_function("b_joint_space", |b| {
        b.iter(|| pipeline::run(&PipelineConfig::joint(1), &()).unwrap())
    });
    group.bench_function("c_swing_up", |b| {
        b.iter(|| pipeline::swing_up::run(1, 300, &()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, pipelines);
criterion_main!(benches);
