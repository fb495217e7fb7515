//! Random draws every learner makes the same way: normal and uniform
//! deviates from a portable generator with `libm`, so a learner draws the
//! same numbers on every platform, and parameter-space candidates.

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;
use rand_core::RngCore;

use firmware_core::HostParams;

use super::learner::Candidate;
use super::space::ParamSpace;

/// A standard normal deviate from `rng` by Box–Muller with `libm`, so
/// learners draw the same numbers on every platform.
pub(crate) fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = ((rng.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let u2 = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
}

/// A parameter vector drawn around `theta` over `drawn`, in the storage
/// it has: component `k` with standard deviation `sigma(k)`, one deviate
/// per component in order (the draw order is part of a run's replayable
/// identity).
pub(crate) fn gaussian_around_into(
    theta: &[f64],
    sigma: impl Fn(usize) -> f64,
    rng: &mut ChaCha8Rng,
    drawn: &mut Vec<f64>,
) {
    drawn.clear();
    drawn.extend(
        theta
            .iter()
            .enumerate()
            .map(|(k, t)| t + sigma(k) * normal(rng)),
    );
}

/// The parameters of a learner's candidates, kept from one batch to the
/// next. A candidate's policy (20 KB at the host's capacity) is written in
/// place, `θ`'s entries over the space's base, in a slot the executor has
/// let go of, so a batch neither allocates nor copies it; a slot someone
/// still holds is left to them and replaced. Either way the candidate is
/// `space.params(θ)`, bit for bit.
#[derive(Debug, Clone, Default)]
pub(crate) struct CandidatePool {
    slots: Vec<Arc<HostParams>>,
}

impl CandidatePool {
    /// The policy `θ` of `space`, in slot `k`.
    pub(crate) fn params(
        &mut self,
        k: usize,
        space: &ParamSpace,
        theta: &[f64],
    ) -> Arc<HostParams> {
        if let Some(slot) = self.slots.get_mut(k) {
            match Arc::get_mut(slot) {
                Some(params) => space.write_params(theta, params),
                None => *slot = Arc::new(space.params(theta)),
            }
            return Arc::clone(slot);
        }
        let params = Arc::new(space.params(theta));
        // Slots are filled in order; one asked out of order is not kept.
        if k == self.slots.len() {
            self.slots.push(Arc::clone(&params));
        }
        params
    }

    /// The candidate `θ` of a learner that explores in parameter space only.
    pub(crate) fn candidate(&mut self, k: usize, space: &ParamSpace, theta: &[f64]) -> Candidate {
        Candidate {
            params: self.params(k, space, theta),
            exploration: None,
        }
    }
}

/// The storage of a batch's rows (each candidate's perturbation or draw),
/// kept from batch to batch: the update hands the rows back once it has
/// read them ([`SpareRows::give_back`]) and the next batch is written there
/// ([`SpareRows::take`]), so a batch allocates no row.
#[derive(Debug, Clone, Default)]
pub(crate) struct SpareRows(Vec<Vec<f64>>);

impl SpareRows {
    /// An empty row, in the storage of one handed back if there is one.
    pub(crate) fn take(&mut self) -> Vec<f64> {
        let mut row = self.0.pop().unwrap_or_default();
        row.clear();
        row
    }

    /// Every row of `rows` back, which leaves `rows` empty (its own
    /// storage kept too).
    pub(crate) fn give_back(&mut self, rows: &mut Vec<Vec<f64>>) {
        self.0.append(rows);
    }
}

/// The storage a parameter-space learner's batch and update rewrite (FDG's
/// and PI^BB's).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    /// The rows of the last batch, once read.
    pub(crate) rows: SpareRows,
    /// The space's units (computed once).
    pub(crate) units: Vec<f64>,
    /// A candidate's `θ`, written before its policy is.
    pub(crate) trial: Vec<f64>,
    /// The batch's returns.
    pub(crate) returns: Vec<f64>,
}

impl Scratch {
    /// The units of `space`, computed the first time.
    pub(crate) fn units(&mut self, space: &ParamSpace) -> &[f64] {
        if self.units.len() != space.len() {
            self.units = space.units();
        }
        &self.units
    }
}

/// A uniform deviate in `[-1, 1)`.
pub(crate) fn uniform_symmetric(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::ParamKindSet;

    #[test]
    fn pooled_candidates_are_the_space_params_and_never_overwrite_a_held_one() {
        let init = crate::tasks::initial_policy(sim_harness::TaskId::Reach).unwrap();
        let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
        let theta = |x: f64| -> Vec<f64> { (0..space.len()).map(|i| x * i as f64 - 3.0).collect() };
        let mut pool = CandidatePool::default();
        let first = pool.candidate(0, &space, &theta(1.0));
        assert!(first.params.same_active_bits(&space.params(&theta(1.0))));
        let address = Arc::as_ptr(&first.params);
        drop(first);
        // Let go of: written in place, and all of it is the space's policy.
        let again = pool.candidate(0, &space, &theta(2.5));
        assert_eq!(Arc::as_ptr(&again.params), address);
        assert_eq!(*again.params, space.params(&theta(2.5)));
        // Still held: the holder's policy stays, the slot gets a new one.
        let next = pool.candidate(0, &space, &theta(-4.0));
        assert_eq!(*again.params, space.params(&theta(2.5)));
        assert_eq!(*next.params, space.params(&theta(-4.0)));
        assert_ne!(Arc::as_ptr(&next.params), address);
        // The next slot grows the pool; one out of order is not kept.
        let second = pool.candidate(1, &space, &theta(0.5));
        assert_eq!(*second.params, space.params(&theta(0.5)));
        let address = Arc::as_ptr(&second.params);
        drop(second);
        let reused = pool.candidate(1, &space, &theta(0.7));
        assert_eq!(Arc::as_ptr(&reused.params), address);
        // A θ of the wrong length, as from a damaged checkpoint: in place
        // it is still what `params` makes of it.
        drop(reused);
        let short = pool.candidate(1, &space, &theta(9.0)[..3]);
        assert_eq!(Arc::as_ptr(&short.params), address);
        assert_eq!(*short.params, space.params(&theta(9.0)[..3]));
        assert_eq!(
            *short.params,
            space.params(&[&theta(9.0)[..3], &space.initial()[3..]].concat())
        );
        let long = [theta(9.0), vec![1e6; 4]].concat();
        assert_eq!(space.params(&long), space.params(&theta(9.0)));
        let far = pool.candidate(5, &space, &theta(0.5));
        assert_eq!(*far.params, space.params(&theta(0.5)));
        assert_eq!(pool.slots.len(), 2);
    }
}
