//! Finite-difference gradients (Alg. 2.1).
//!
//! Perturbations `Δθ^h ~ U[−Δ, Δ]` (Δ is `sigma`) held for the rollout; the
//! gradient and the reference return from one regression of the returns on
//! `[ΔΘ, 1]`; `θ ← θ + α g`. Raw returns.

use firmware_core::HostParams;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::positive_returns_into;
use super::bookkeeping::Regression;
use super::learner::{Algorithm, Candidate, Feedback, Learner, LearnerError, Settings};
use super::sampling::{uniform_symmetric, CandidatePool, Scratch};
use super::space::ParamSpace;

/// The FDG learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Fdg {
    space: ParamSpace,
    theta: Vec<f64>,
    settings: Settings,
    rng: ChaCha8Rng,
    pending: Vec<Vec<f64>>,
    /// The candidates' parameters, reused from batch to batch.
    #[serde(skip)]
    candidates: CandidatePool,
    /// What a batch and its update rewrite, kept from one to the next.
    #[serde(skip)]
    scratch: Scratch,
    /// The regression's storage.
    #[serde(skip)]
    regression: Regression,
}

impl Fdg {
    /// FDG from the base policy of `space`.
    pub fn new(
        space: ParamSpace,
        settings: Settings,
        _transform: RewardTransform,
        seed: u64,
    ) -> Self {
        Self {
            theta: space.initial(),
            space,
            settings,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pending: Vec::new(),
            candidates: CandidatePool::default(),
            scratch: Scratch::default(),
            regression: Regression::default(),
        }
    }
}

impl Learner for Fdg {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Fdg
    }

    fn ask(&mut self) -> Vec<Candidate> {
        let mut batch = Vec::new();
        self.ask_into(&mut batch);
        batch
    }

    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        batch.clear();
        let scratch = &mut self.scratch;
        scratch.rows.give_back(&mut self.pending);
        scratch.units(&self.space);
        for _ in 0..self.settings.batch {
            let mut row = scratch.rows.take();
            row.extend(
                scratch
                    .units
                    .iter()
                    .map(|u| self.settings.sigma * u * uniform_symmetric(&mut self.rng)),
            );
            self.pending.push(row);
        }
        for (k, d) in self.pending.iter().enumerate() {
            scratch.trial.clear();
            scratch
                .trial
                .extend(self.theta.iter().zip(d).map(|(t, d)| t + d));
            batch.push(self.candidates.candidate(k, &self.space, &scratch.trial));
        }
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        super::bookkeeping::check_batch(self.pending.len(), feedback.len())?;
        let returns = &mut self.scratch.returns;
        positive_returns_into("FDG", feedback, RewardTransform::None, false, returns)?;
        if let Some((g, _reference)) = self.regression.with_offset(&self.pending, returns) {
            for (t, gi) in self.theta.iter_mut().zip(g) {
                *t += self.settings.learning_rate * gi;
            }
        }
        self.scratch.rows.give_back(&mut self.pending);
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.space.write_params(&self.theta, params)
    }
}
