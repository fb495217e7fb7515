//! The learning loop allocates nothing per rollout once it is warm: the
//! candidates are written into the policies of the last batch, the rollouts
//! into the buffers and the plant of the last, PoWER's remembered rollouts
//! into the storage of those the memory let go of, and every other
//! learner's batch and update into the storage of the last; with several
//! perturbed rollouts per candidate (§3.4) their average is written into
//! the last batch's feedback too. A counting global allocator compares a
//! long run with a short one.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use host_trainer::experiment::{learn, LearnConfig, SimExecutor, TestSet};
use host_trainer::learn::{tuning, Algorithm, ParamKindSet};
use sim_harness::{Task, TaskId, VisionModel};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

#[allow(unsafe_code)]
// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations of a PoWER run of `rollouts` rollouts on `id`, each
/// candidate scored on `perturbations` perturbed rollouts (the executor runs
/// serially, on this thread; the counter is the process's, and this file
/// holds one test).
fn allocations_of_a_run(id: TaskId, perturbations: usize, rollouts: usize) -> usize {
    allocations_of(Algorithm::Power, None, id, perturbations, rollouts)
}

/// Allocations of a run of `algorithm` (with `batch` rollouts per update,
/// if given) as [`allocations_of_a_run`].
fn allocations_of(
    algorithm: Algorithm,
    batch: Option<usize>,
    id: TaskId,
    perturbations: usize,
    rollouts: usize,
) -> usize {
    let task = id.task();
    let init = host_trainer::tasks::initial_policy(id).expect("the task's start");
    let scale = if perturbations > 1 { 1.0 } else { 0.0 };
    let mut settings = tuning::settings(id, algorithm, 10);
    if let Some(batch) = batch {
        settings.batch = batch;
    }
    let config = LearnConfig {
        task: id,
        algorithm,
        settings,
        kinds: ParamKindSet::WEIGHTS,
        rollouts,
        seed: 5,
        perturbation_scale: scale,
        perturbation_batch: perturbations,
        batch_mean: Default::default(),
        test: TestSet::NOMINAL,
        tracking: Default::default(),
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let executor = SimExecutor {
        task: task.as_ref() as &dyn Task,
        perturbation_scale: scale,
        vision: VisionModel::default(),
        seed: 5,
        parallel: false,
    };
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let outcome = learn(task.as_ref(), &init, &config, &executor, None, |_| {}).expect("a run");
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(outcome.rollouts, rollouts);
    after - before
}

#[test]
fn learning_allocates_nothing_per_rollout_once_warm() {
    power_allocates_nothing_per_rollout_once_warm();
    the_other_learners_allocate_nothing_per_update_once_warm();
}

/// Every other learner on `reach`: 20 updates more cost the same with
/// batches of 15 and of 30 rollouts (so nothing is allocated per rollout),
/// and no more than the curve's and the rollout log's growth (so nothing
/// per update either: the decompositions run in kept storage).
fn the_other_learners_allocate_nothing_per_update_once_warm() {
    use Algorithm::*;
    for algorithm in [Enac, Vpg, Fdg, Rwr, Cmaes, Pibb] {
        let mut extra = Vec::new();
        for batch in [15, 30] {
            let run = |updates: usize| {
                allocations_of(algorithm, Some(batch), TaskId::Reach, 1, batch * updates)
            };
            // Warms the candidates' policies and the update's storage.
            run(3);
            extra.push(run(40).saturating_sub(run(20)));
        }
        let (small, large) = (extra[0], extra[1]);
        // The curve and the rollout log grow by doubling: a few
        // reallocations more for the larger batch's longer log.
        assert!(
            large <= small + 8,
            "{algorithm:?}: 20 more updates cost {small} allocations with 15 rollouts each, {large} with 30"
        );
        assert!(
            large <= 20,
            "{algorithm:?}: {large} allocations for 20 more updates of 30 rollouts (at most 20, the logs' growth)"
        );
    }
}

fn power_allocates_nothing_per_rollout_once_warm() {
    // Warms this thread's policy, phase table and rollout buffers.
    allocations_of_a_run(TaskId::Reach, 1, 50);
    let short = allocations_of_a_run(TaskId::Reach, 1, 200);
    let long = allocations_of_a_run(TaskId::Reach, 1, 1200);
    // The curve and the rollout log grow by doubling: about ten more
    // reallocations each for the thousand rollouts, and nothing per rollout.
    let extra = long.saturating_sub(short);
    assert!(
        extra <= 40,
        "{extra} more allocations for 1,000 more rollouts ({short} for 200, {long} for 1,200)"
    );

    // Ball-in-a-cup, each candidate on three perturbations: the batch of
    // repeated candidates is one vector an update (100 updates more), and
    // nothing per rollout. Both runs outlast the memory's window of 50
    // candidates, which allocates its rollouts while it fills.
    let short = allocations_of_a_run(TaskId::BallInCup, 3, 210);
    let long = allocations_of_a_run(TaskId::BallInCup, 3, 510);
    let extra = long.saturating_sub(short);
    assert!(
        extra <= 100 + 40,
        "{extra} more allocations for 300 more perturbed rollouts ({short} for 210, {long} for 510)"
    );
}
