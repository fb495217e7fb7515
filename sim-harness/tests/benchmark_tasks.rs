//! The benchmark tasks of §4.2 in the closed loop with the core.

use firmware_core::HostPolicy;
use sim_harness::optimum::{benchmark_optimum, benchmark_params};
use sim_harness::tasks::reach::Benchmark;
use sim_harness::{rollout, RolloutOptions};

#[test]
fn the_plant_follows_the_primitive_exactly() {
    let task = Benchmark::reach();
    let mut params = benchmark_params(&task);
    for (i, w) in params.dofs[0].weights.iter_mut().take(10).enumerate() {
        *w = 30.0 * ((i as f32) * 0.7).sin();
    }
    let mut policy = HostPolicy::new(params.clone()).unwrap();
    let options = RolloutOptions {
        record: true,
        ..RolloutOptions::default()
    };
    let result = rollout(&task, &mut policy, &options).unwrap();
    let trace = result.trace.unwrap();
    let (cmd, q) = (trace.column("q.cmd").unwrap(), trace.column("q").unwrap());
    let worst = cmd
        .iter()
        .zip(&q)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-5, "tracking error {worst}");
    assert_eq!(result.rewards.len(), 701);
}

#[test]
fn the_same_rollout_twice_gives_the_same_bits() {
    let task = Benchmark::via_point();
    let params = benchmark_params(&task);
    let run = || {
        let mut policy = HostPolicy::new(params.clone()).unwrap();
        rollout(&task, &mut policy, &RolloutOptions::default())
            .unwrap()
            .rewards
    };
    let (a, b) = (run(), run());
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn the_optimum_beats_the_unshaped_primitive_and_every_nearby_perturbation() {
    for task in [Benchmark::reach(), Benchmark::via_point()] {
        let zero = {
            let mut policy = HostPolicy::new(benchmark_params(&task)).unwrap();
            rollout(&task, &mut policy, &RolloutOptions::default())
                .unwrap()
                .raw_return()
        };
        let optimum = benchmark_optimum(&task);
        println!(
            "{}: unshaped {zero:.4}, optimum {:.4} after {} Newton steps",
            task.constants().c3,
            optimum.raw_return,
            optimum.iterations
        );
        assert!(optimum.raw_return > zero);
        for k in 0..10 {
            for delta in [-0.5f32, 0.5] {
                let mut p = optimum.params.clone();
                p.dofs[0].weights[k] += delta;
                let mut policy = HostPolicy::new(p).unwrap();
                let r = rollout(&task, &mut policy, &RolloutOptions::default())
                    .unwrap()
                    .raw_return();
                assert!(
                    r <= optimum.raw_return + 1e-6 * optimum.raw_return.abs(),
                    "kernel {k} {delta}: {r}"
                );
            }
        }
    }
}
