//! One reusable core policy per thread, for running many candidates in turn.
//!
//! A host policy is some 25 KB; building one per rollout and moving it into
//! place costs more than a short rollout's ticks. Each thread keeps one and
//! [`with_policy`] loads the next parameters into it
//! (`firmware_core::Policy::load`, which validates them exactly as `new`
//! does and resets the movement), so a rollout's result does not depend on
//! which thread ran it or what ran there before. With the policy each
//! thread keeps the phase table of its movement (`sim_harness::PhaseCache`):
//! the candidates of a run share their bases, so the kernels' activations
//! are computed once per thread, not once per tick of every rollout, and
//! the buffers its rollouts fill (`sim_harness::RolloutBuffers`), which the
//! executor trades for those of the feedback it overwrites
//! ([`with_rollout`]), so the rollouts allocate nothing for their rewards.

use std::cell::RefCell;

use firmware_core::{HostParams, HostPolicy, PolicyError};
use sim_harness::{
    rollout_cached, rollout_cached_into, PhaseCache, RolloutBuffers, RolloutError, RolloutOptions,
    RolloutResult, RolloutSummary, Task,
};

use super::error::ExperimentError;

/// A thread's policy, the phase table its rollouts replay and the buffers
/// they fill.
struct Slot {
    policy: Box<HostPolicy>,
    phases: PhaseCache,
    buffers: RolloutBuffers,
}

thread_local! {
    static SLOT: RefCell<Option<Slot>> = const { RefCell::new(None) };
}

/// Runs `f` with this thread's policy loaded with `params`, and the phase
/// table kept with it.
fn with_slot<T>(
    params: &HostParams,
    f: impl FnOnce(&mut HostPolicy, &mut PhaseCache, &mut RolloutBuffers) -> T,
) -> Result<T, PolicyError> {
    SLOT.with(|cell| {
        // A nested call (f running another rollout) gets a policy of its own.
        let Ok(mut slot) = cell.try_borrow_mut() else {
            let mut own = Box::new(HostPolicy::new(params.clone())?);
            let mut buffers = RolloutBuffers::default();
            return Ok(f(&mut own, &mut PhaseCache::new(), &mut buffers));
        };
        let slot = match slot.as_mut() {
            Some(s) => {
                s.policy.load(params)?;
                s
            }
            None => slot.insert(Slot {
                policy: Box::new(HostPolicy::new(params.clone())?),
                phases: PhaseCache::new(),
                buffers: RolloutBuffers::default(),
            }),
        };
        Ok(f(&mut slot.policy, &mut slot.phases, &mut slot.buffers))
    })
}

/// Runs `f` with this thread's policy loaded with `params`.
pub fn with_policy<T>(
    params: &HostParams,
    f: impl FnOnce(&mut HostPolicy) -> T,
) -> Result<T, PolicyError> {
    with_slot(params, |policy, _, _| f(policy))
}

/// Rollout `number` of `params` on `task` with `options`, on this thread's
/// policy and its phase table, its failures as the experiment's errors.
pub fn run_rollout(
    task: &dyn Task,
    params: &HostParams,
    options: &RolloutOptions,
    number: u64,
) -> Result<RolloutResult, ExperimentError> {
    let ran = with_slot(params, |policy, phases, _| {
        rollout_cached(task, policy, phases, options)
    });
    as_experiment_error(ran, number)
}

/// [`run_rollout`] into this thread's buffers, which `take` reads (or
/// trades for its own) after the rollout: the same values, and no
/// allocation once the buffers have the rollouts' size.
pub fn with_rollout<T>(
    task: &dyn Task,
    params: &HostParams,
    options: &RolloutOptions,
    number: u64,
    take: impl FnOnce(RolloutSummary, &mut RolloutBuffers) -> T,
) -> Result<T, ExperimentError> {
    let ran = with_slot(params, |policy, phases, buffers| {
        rollout_cached_into(task, policy, phases, options, buffers).map(|s| take(s, buffers))
    });
    as_experiment_error(ran, number)
}

/// A rollout's two ways to fail, a policy the core refuses or a rollout
/// the task cannot run, as rollout `number`'s experiment error.
fn as_experiment_error<T>(
    ran: Result<Result<T, RolloutError>, PolicyError>,
    number: u64,
) -> Result<T, ExperimentError> {
    ran.map_err(|source| ExperimentError::InvalidCandidate {
        rollout: number,
        source,
    })?
    .map_err(|source| ExperimentError::Rollout {
        rollout: number,
        source,
    })
}
