//! PI^BB, black-box policy improvement (Stulp and Sigaud 2012): Gaussian
//! parameter perturbations, probability-weighted averaging with
//! `P_h = exp(−10 (S_h − min S)/(max S − min S))` on the costs `S = −R`, and a
//! per-update decay of the exploration.

use firmware_core::HostParams;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::positive_returns_into;
use super::learner::{Algorithm, Candidate, Feedback, Learner, LearnerError, Settings};
use super::sampling::{gaussian_around_into, CandidatePool, Scratch};
use super::space::ParamSpace;

/// The eliteness parameter `h` of PI^BB.
pub const ELITENESS: f64 = 10.0;

/// The PI^BB learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PiBB {
    space: ParamSpace,
    theta: Vec<f64>,
    sigma: f64,
    settings: Settings,
    rng: ChaCha8Rng,
    pending: Vec<Vec<f64>>,
    /// The candidates' parameters, reused from batch to batch.
    #[serde(skip)]
    candidates: CandidatePool,
    /// What a batch and its update rewrite, kept from one to the next.
    #[serde(skip)]
    scratch: Scratch,
}

impl PiBB {
    /// PI^BB from the base policy of `space`.
    pub fn new(
        space: ParamSpace,
        settings: Settings,
        _transform: RewardTransform,
        seed: u64,
    ) -> Self {
        Self {
            theta: space.initial(),
            sigma: settings.sigma,
            space,
            settings,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pending: Vec::new(),
            candidates: CandidatePool::default(),
            scratch: Scratch::default(),
        }
    }
}

impl Learner for PiBB {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Pibb
    }

    fn ask(&mut self) -> Vec<Candidate> {
        let mut batch = Vec::new();
        self.ask_into(&mut batch);
        batch
    }

    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        batch.clear();
        let sigma = self.sigma;
        let scratch = &mut self.scratch;
        scratch.rows.give_back(&mut self.pending);
        scratch.units(&self.space);
        let units = &scratch.units;
        for _ in 0..self.settings.batch {
            let mut row = scratch.rows.take();
            gaussian_around_into(&self.theta, |k| sigma * units[k], &mut self.rng, &mut row);
            self.pending.push(row);
        }
        batch.extend(
            self.pending
                .iter()
                .enumerate()
                .map(|(k, theta)| self.candidates.candidate(k, &self.space, theta)),
        );
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        super::bookkeeping::check_batch(self.pending.len(), feedback.len())?;
        // The returns, made costs `S = −R` in place, then the weights.
        let costs = &mut self.scratch.returns;
        positive_returns_into("PI^BB", feedback, RewardTransform::None, false, costs)?;
        for c in costs.iter_mut() {
            *c = -*c;
        }
        let lo = costs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = costs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let span = (hi - lo).max(1e-300);
        let weights = &mut self.scratch.trial;
        weights.clear();
        weights.extend(
            costs
                .iter()
                .map(|s| libm::exp(-ELITENESS * (s - lo) / span)),
        );
        let total: f64 = weights.iter().sum();
        let thetas = &self.pending;
        for (i, t) in self.theta.iter_mut().enumerate() {
            *t = thetas
                .iter()
                .zip(weights.iter())
                .map(|(th, w)| w * th[i])
                .sum::<f64>()
                / total;
        }
        self.scratch.rows.give_back(&mut self.pending);
        self.sigma *= self.settings.decay;
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.space.write_params(&self.theta, params)
    }
}
