//! An uncoupled policy's rollout, whose commands the core computes for the
//! whole movement before the plant's first step, is the rollout ticked step
//! by step with the plant (as a recorded rollout is), bit for bit: every
//! task and plant, explored or not, kernels replayed from a table or not.

use firmware_core::{default_constants, Exploration, HostParams, HostPolicy, PolicyShape};
use sim_harness::tasks::ball_in_cup::{BallInCup, Tracking};
use sim_harness::tasks::TaskId;
use sim_harness::{rollout, rollout_cached, PhaseCache, RolloutOptions, Task};

/// An uncoupled policy of `task`'s dofs with pseudo-random weights.
fn uncoupled_policy_for(task: &dyn Task, seed: u32) -> HostPolicy {
    let layout = task.layout();
    let shape = PolicyShape {
        dofs: layout.dofs as u8,
        kernels: 15,
        coupling_kernels: 0,
        ext_dims: 0,
    };
    let mut params = HostParams::zeroed(shape, default_constants(layout.duration as f32));
    let mut n = seed;
    params.visit_mut(|i, v| {
        n = n.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        if i.kind == firmware_core::ParamKind::Weight {
            *v = 2.0 * ((n >> 16) as f32 / 32_768.0 - 1.0);
        }
    });
    HostPolicy::new(params).expect("a valid policy")
}

#[test]
fn an_open_loop_rollout_is_the_rollout_ticked_with_the_plant() {
    let mut tasks: Vec<Box<dyn Task>> = TaskId::ALL.iter().map(|id| id.task()).collect();
    tasks.push(Box::new(
        BallInCup::cartesian().with_tracking(Tracking::Ideal),
    ));
    tasks.push(Box::new(BallInCup::joint().with_tracking(Tracking::Ideal)));
    let mut cache = PhaseCache::new();
    for (k, task) in tasks.iter().enumerate() {
        for explore in [false, true] {
            let mut policy = uncoupled_policy_for(task.as_ref(), 11 + k as u32);
            let options = RolloutOptions {
                seed: 5 + k as u64,
                perturbation_scale: 1.0,
                exploration: explore.then_some(Exploration {
                    seed: 9,
                    sigma: 0.5,
                }),
                ..RolloutOptions::default()
            };
            let recorded = RolloutOptions {
                record: true,
                ..options
            };
            let stepped = rollout(task.as_ref(), &mut policy, &recorded).expect("a rollout");
            assert!(stepped.trace.is_some());
            assert_eq!(stepped.rewards.len(), task.layout().ticks());
            let open = rollout(task.as_ref(), &mut policy, &options).expect("a rollout");
            let replayed = rollout_cached(task.as_ref(), &mut policy, &mut cache, &options)
                .expect("a rollout");
            let name = task.info().name();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            for other in [&open, &replayed] {
                assert_eq!(
                    bits(&other.rewards),
                    bits(&stepped.rewards),
                    "{name}, {explore}"
                );
                assert_eq!(other.outcome, stepped.outcome, "{name}, {explore}");
                assert_eq!(other.exploration_noise, stepped.exploration_noise, "{name}");
            }
            assert_eq!(stepped.exploration_noise.is_some(), explore, "{name}");
        }
    }
}
