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
//! A second policy and buffers serve rollouts run two at a time
//! ([`with_rollout_pair`]: on the realistic joint-space plant the two arms
//! share one vector unit), with the same results as one at a time.

use std::cell::RefCell;

use firmware_core::{HostParams, HostPolicy, PolicyError};
use sim_harness::{
    rollout_cached, rollout_cached_into, rollout_pair_cached_into, PhaseCache, RolloutBuffers,
    RolloutError, RolloutOptions, RolloutResult, RolloutSummary, Task,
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

/// [`with_rollout`] of two rollouts, `params[l]` with `options[l]` as
/// rollout `numbers[l]`, run together where the task's plant can
/// (`sim_harness::rollout_pair_cached_into`): `take(l, …)` reads rollout
/// `l`'s buffers. The same values as two calls of [`with_rollout`].
pub fn with_rollout_pair<T>(
    task: &dyn Task,
    params: [&HostParams; 2],
    options: [&RolloutOptions; 2],
    numbers: [u64; 2],
    mut take: impl FnMut(usize, RolloutSummary, &mut RolloutBuffers) -> T,
) -> [Result<T, ExperimentError>; 2] {
    let ran = with_slot(params[0], |first, phases, first_buffers| {
        SECOND.with(|cell| {
            let Ok(mut second) = cell.try_borrow_mut() else {
                return None;
            };
            let (policy, buffers) = match second.as_mut() {
                Some((p, b)) => {
                    if let Err(e) = p.load(params[1]) {
                        return Some(Err(e));
                    }
                    (p, b)
                }
                None => match HostPolicy::new(params[1].clone()) {
                    Ok(p) => {
                        let (p, b) = second.insert((Box::new(p), RolloutBuffers::default()));
                        (p, b)
                    }
                    Err(e) => return Some(Err(e)),
                },
            };
            let [a, b] = rollout_pair_cached_into(
                task,
                [first, policy],
                phases,
                options,
                [&mut *first_buffers, &mut *buffers],
            );
            Some(Ok([
                a.map(|s| take(0, s, first_buffers)),
                b.map(|s| take(1, s, buffers)),
            ]))
        })
    });
    match ran {
        Ok(Some(Ok([a, b]))) => [
            as_experiment_error(Ok(a), numbers[0]),
            as_experiment_error(Ok(b), numbers[1]),
        ],
        // The second policy refused its parameters: the first runs alone.
        Ok(Some(Err(e))) => [
            with_rollout(task, params[0], options[0], numbers[0], |s, b| {
                take(0, s, b)
            }),
            as_experiment_error::<T>(Err(e), numbers[1]),
        ],
        // Nested in another pair (or the first refused): one at a time.
        Ok(None) | Err(_) => [
            with_rollout(task, params[0], options[0], numbers[0], |s, b| {
                take(0, s, b)
            }),
            with_rollout(task, params[1], options[1], numbers[1], |s, b| {
                take(1, s, b)
            }),
        ],
    }
}

thread_local! {
    /// The second policy and buffers of this thread's pairs.
    static SECOND: RefCell<Option<(Box<HostPolicy>, RolloutBuffers)>> = const { RefCell::new(None) };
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

#[cfg(test)]
mod tests {
    use super::*;
    use firmware_core::{default_constants, PolicyShape};
    use sim_harness::tasks::ball_in_cup::{BallInCup, Tracking};

    /// A 7-dof policy that swings its joints a little about the rest
    /// posture (`k` varies the swing).
    fn params(task: &dyn Task, k: f32) -> HostParams {
        let shape = PolicyShape {
            dofs: 7,
            kernels: 10,
            coupling_kernels: 0,
            ext_dims: 0,
        };
        let mut p = HostParams::zeroed(shape, default_constants(task.layout().duration as f32));
        for (j, d) in p.dofs.iter_mut().enumerate() {
            d.amplitude = 1.0;
            for (i, w) in d.weights.iter_mut().take(10).enumerate() {
                *w = k * ((i + j) as f32 * 0.7).sin();
            }
        }
        p
    }

    #[test]
    fn a_pair_is_its_two_rollouts_alone_and_each_fails_on_its_own() {
        let task = BallInCup::joint().with_tracking(Tracking::Realistic);
        let options = |seed| RolloutOptions {
            seed,
            perturbation_scale: 1.0,
            ..RolloutOptions::default()
        };
        let (o1, o2) = (options(1), options(2));
        let take = |_: usize, s: RolloutSummary, b: &mut RolloutBuffers| {
            let rewards: Vec<u64> = b.rewards.iter().map(|r| r.to_bits()).collect();
            (format!("{:?}", s.outcome), rewards)
        };
        let alone = |p: &HostParams, o: &RolloutOptions, n: u64| {
            with_rollout(&task, p, o, n, |s, b| take(0, s, b)).expect("a rollout")
        };
        let (a, b) = (params(&task, 2.0), params(&task, -3.0));
        let mut bad = a.clone();
        bad.dofs[2].weights[3] = f32::NAN;

        let [x, y] = with_rollout_pair(&task, [&a, &b], [&o1, &o2], [3, 4], take);
        assert_eq!(x.expect("a rollout"), alone(&a, &o1, 3));
        assert_eq!(y.expect("a rollout"), alone(&b, &o2, 4));

        let [x, y] = with_rollout_pair(&task, [&a, &bad], [&o1, &o2], [5, 6], take);
        assert_eq!(x.expect("a rollout"), alone(&a, &o1, 5));
        assert!(
            matches!(y, Err(ExperimentError::InvalidCandidate { rollout: 6, .. })),
            "{y:?}"
        );

        let [x, y] = with_rollout_pair(&task, [&bad, &b], [&o1, &o2], [7, 8], take);
        assert!(
            matches!(x, Err(ExperimentError::InvalidCandidate { rollout: 7, .. })),
            "{x:?}"
        );
        assert_eq!(y.expect("a rollout"), alone(&b, &o2, 8));
    }
}
