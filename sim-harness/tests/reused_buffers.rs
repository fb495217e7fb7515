//! A rollout into the buffers and the plant of the last one gives the fresh
//! rollout's results bit for bit, whatever ran in them before: tasks of every
//! kind in turn, with and without exploration, perturbed or not.

use firmware_core::{default_constants, Exploration, HostParams, HostPolicy, PolicyShape};
use sim_harness::tasks::TaskId;
use sim_harness::{
    rollout, rollout_cached_into, PhaseCache, RolloutBuffers, RolloutOptions, Task, VisionModel,
};

/// A policy of `task`'s shape with small pseudo-random weights, coupled
/// where the task perceives an external variable.
fn policy_for(task: &dyn Task) -> HostPolicy {
    let layout = task.layout();
    let coupled = layout.ext_dims > 0;
    let shape = PolicyShape {
        dofs: layout.dofs as u8,
        kernels: 12,
        coupling_kernels: if coupled { 5 } else { 0 },
        ext_dims: if coupled { 3 } else { 0 },
    };
    let mut params = HostParams::zeroed(shape, default_constants(layout.duration as f32));
    let mut n = 7u32;
    params.visit_mut(|i, v| {
        n = n.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        let r = (n >> 16) as f32 / 32_768.0 - 1.0;
        *v = match i.kind {
            firmware_core::ParamKind::Weight => 3.0 * r,
            firmware_core::ParamKind::Kappa | firmware_core::ParamKind::Delta => 0.2 * r,
            _ => 0.0,
        };
    });
    HostPolicy::new(params).expect("a valid policy")
}

#[test]
fn a_rollout_in_reused_buffers_is_the_fresh_rollout() {
    let order = [
        TaskId::Reach,
        TaskId::BallInCup,
        TaskId::SwingUp,
        TaskId::BallInCup,
        TaskId::ViaPoint,
        TaskId::BallInCupJoint,
        TaskId::Reach,
    ];
    let (mut buffers, mut cache) = (RolloutBuffers::default(), PhaseCache::new());
    for (k, id) in order.into_iter().enumerate() {
        let task = id.task();
        let mut policy = policy_for(task.as_ref());
        let options = RolloutOptions {
            seed: 3 + k as u64,
            perturbation_scale: if k % 2 == 0 { 1.0 } else { 0.0 },
            exploration: (k % 3 != 1).then_some(Exploration {
                seed: 40 + k as u64,
                sigma: 0.5,
            }),
            vision: VisionModel::late(0.005),
            record: false,
        };
        let fresh = rollout(task.as_ref(), &mut policy, &options).expect("a rollout");
        let summary = rollout_cached_into(
            task.as_ref(),
            &mut policy,
            &mut cache,
            &options,
            &mut buffers,
        )
        .expect("a rollout");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&buffers.rewards), bits(&fresh.rewards), "{id:?} ({k})");
        assert_eq!(summary.outcome, fresh.outcome, "{id:?} ({k})");
        assert_eq!(
            summary.explored,
            fresh.exploration_noise.is_some(),
            "{id:?} ({k})"
        );
        if let Some(noise) = &fresh.exploration_noise {
            assert_eq!(&buffers.exploration_noise, noise, "{id:?} ({k})");
        }
    }
}
