//! Two rollouts run together (`rollout_pair_cached_into`: on the realistic
//! ball-in-cup plants, the two arms in the lanes of a vector) are the two
//! rollouts run one after the other, bit for bit: every task and plant,
//! coupled or not, explored or not, perturbed differently, and a pair in
//! which one arm stops on its safety limit and the other goes on.

use firmware_core::{default_constants, Exploration, HostParams, HostPolicy, PolicyShape};
use sim_harness::tasks::ball_in_cup::{BallInCup, Tracking};
use sim_harness::tasks::TaskId;
use sim_harness::{
    rollout_cached_into, rollout_pair_cached_into, PhaseCache, RolloutBuffers, RolloutOptions,
    RolloutSummary, Task,
};

/// A policy of `task`'s dofs (coupled to its external state if it has
/// one and `coupled`) with pseudo-random weights of size `size` about the
/// task's own start (a bundled swing's, whose start the realistic arm can
/// reach).
fn policy_for(task: &dyn Task, seed: u32, coupled: bool, size: f32) -> HostPolicy {
    let layout = task.layout();
    let ext = if coupled { layout.ext_dims.min(3) } else { 0 };
    let shape = PolicyShape {
        dofs: layout.dofs as u8,
        kernels: 15,
        coupling_kernels: if ext > 0 { 4 } else { 0 },
        ext_dims: ext as u8,
    };
    let mut params = HostParams::zeroed(shape, default_constants(layout.duration as f32));
    let starts = sim_harness::bundled::teach_in(layout.id).ok().map(|d| {
        d.dofs
            .iter()
            .map(|c| c.position[0] as f32)
            .collect::<Vec<_>>()
    });
    let mut n = seed;
    params.visit_mut(|i, v| {
        n = n.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        let r = (n >> 16) as f32 / 32_768.0 - 1.0;
        match i.kind {
            firmware_core::ParamKind::Weight => *v = size * r,
            firmware_core::ParamKind::Kappa | firmware_core::ParamKind::Delta => *v = 0.5 * r,
            _ => {}
        }
    });
    if let Some(starts) = starts {
        for (d, s) in params.dofs.iter_mut().zip(starts) {
            d.start = s;
            d.goal = s;
            d.amplitude = 1.0;
        }
    }
    HostPolicy::new(params).expect("a valid policy")
}

/// A summary and its buffers as bits; the summary's return is the
/// rewards' sum, bit for bit.
fn bits(s: &RolloutSummary, b: &RolloutBuffers) -> (String, Vec<u64>, Vec<u32>) {
    assert_eq!(
        s.total.to_bits(),
        b.rewards.iter().sum::<f64>().to_bits(),
        "the return accumulated as the rollout ran"
    );
    (
        format!("{:?}", s.outcome),
        b.rewards.iter().map(|r| r.to_bits()).collect(),
        b.exploration_noise.iter().map(|x| x.to_bits()).collect(),
    )
}

fn tasks() -> Vec<Box<dyn Task>> {
    let mut tasks: Vec<Box<dyn Task>> = TaskId::ALL.iter().map(|id| id.task()).collect();
    for task in [BallInCup::joint(), BallInCup::cartesian()] {
        tasks.push(Box::new(task.with_tracking(Tracking::Realistic)));
    }
    tasks
}

fn check_pairs(size: f32, cases: &[(bool, bool)]) {
    for (k, task) in tasks().iter().enumerate() {
        for &(coupled, explore) in cases {
            let options = |l: u64| RolloutOptions {
                seed: 40 + 7 * k as u64 + l,
                perturbation_scale: 1.0,
                exploration: explore.then_some(Exploration {
                    seed: 3 + l,
                    sigma: 0.5,
                }),
                ..RolloutOptions::default()
            };
            let (oa, ob) = (options(0), options(1));
            let mk = |l: u32| policy_for(task.as_ref(), 17 + l + k as u32, coupled, size);
            // One after the other.
            let (mut pa, mut pb) = (mk(0), mk(1));
            let mut cache = PhaseCache::new();
            let (mut ba, mut bb) = (RolloutBuffers::default(), RolloutBuffers::default());
            let sa = rollout_cached_into(task.as_ref(), &mut pa, &mut cache, &oa, &mut ba)
                .expect("a rollout");
            let sb = rollout_cached_into(task.as_ref(), &mut pb, &mut cache, &ob, &mut bb)
                .expect("a rollout");
            // Together.
            let (mut qa, mut qb) = (mk(0), mk(1));
            let mut cache = PhaseCache::new();
            let (mut ca, mut cb) = (RolloutBuffers::default(), RolloutBuffers::default());
            let [ta, tb] = rollout_pair_cached_into(
                task.as_ref(),
                [&mut qa, &mut qb],
                &mut cache,
                [&oa, &ob],
                [&mut ca, &mut cb],
            );
            let (ta, tb) = (ta.expect("a rollout"), tb.expect("a rollout"));
            let id = task.layout().id;
            assert_eq!(
                bits(&sa, &ba),
                bits(&ta, &ca),
                "{id:?} coupled {coupled} explore {explore}: first"
            );
            assert_eq!(
                bits(&sb, &bb),
                bits(&tb, &cb),
                "{id:?} coupled {coupled} explore {explore}: second"
            );
            assert_eq!(pa.ticks(), qa.ticks());
            assert_eq!(pb.ticks(), qb.ticks());
        }
    }
}

#[test]
fn two_rollouts_together_are_the_two_alone() {
    check_pairs(
        2.0,
        &[(false, false), (false, true), (true, false), (true, true)],
    );
}

#[test]
fn a_pair_in_which_an_arm_stops_is_the_two_alone() {
    // Weights this large drive the realistic arms to their safety stop.
    check_pairs(3.0e5, &[(false, false), (true, true)]);
}
