//! One reusable core policy per thread, for running many candidates in turn.
//!
//! A host policy is some 25 KB; building one per rollout and moving it into
//! place costs more than a short rollout's ticks. Each thread keeps one and
//! [`with_policy`] loads the next parameters into it
//! (`firmware_core::Policy::load`, which validates them exactly as `new`
//! does and resets the movement), so a rollout's result does not depend on
//! which thread ran it or what ran there before.

use std::cell::RefCell;

use firmware_core::{HostParams, HostPolicy, PolicyError};
use sim_harness::{rollout, RolloutOptions, RolloutResult, Task};

use super::error::ExperimentError;

thread_local! {
    static POLICY: RefCell<Option<Box<HostPolicy>>> = const { RefCell::new(None) };
}

/// Runs `f` with this thread's policy loaded with `params`.
pub fn with_policy<T>(
    params: &HostParams,
    f: impl FnOnce(&mut HostPolicy) -> T,
) -> Result<T, PolicyError> {
    POLICY.with(|cell| {
        // A nested call (f running another rollout) gets a policy of its own.
        let Ok(mut slot) = cell.try_borrow_mut() else {
            let mut own = Box::new(HostPolicy::new(params.clone())?);
            return Ok(f(&mut own));
        };
        let policy = match slot.as_mut() {
            Some(p) => {
                p.load(params)?;
                p
            }
            None => slot.insert(Box::new(HostPolicy::new(params.clone())?)),
        };
        Ok(f(policy))
    })
}

/// Rollout `number` of `params` on `task` with `options`, on this thread's
/// policy, its failures as the experiment's errors.
pub fn run_rollout(
    task: &dyn Task,
    params: &HostParams,
    options: &RolloutOptions,
    number: u64,
) -> Result<RolloutResult, ExperimentError> {
    with_policy(params, |policy| rollout(task, policy, options))
        .map_err(|source| ExperimentError::InvalidCandidate {
            rollout: number,
            source,
        })?
        .map_err(|source| ExperimentError::Rollout {
            rollout: number,
            source,
        })
}
