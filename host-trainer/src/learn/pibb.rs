//! PI^BB, black-box policy improvement (Stulp and Sigaud 2012): Gaussian
//! parameter perturbations, probability-weighted averaging with
//! `P_h = exp(−10 (S_h − min S)/(max S − min S))` on the costs `S = −R`, and a
//! per-update decay of the exploration.

use firmware_core::HostParams;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::positive_returns;
use super::learner::{Algorithm, Candidate, Feedback, Learner, LearnerError, Settings};
use super::sampling::{gaussian_around, CandidatePool};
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
        }
    }
}

impl Learner for PiBB {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Pibb
    }

    fn ask(&mut self) -> Vec<Candidate> {
        let sigma = self.sigma;
        let units = self.space.units();
        self.pending = (0..self.settings.batch)
            .map(|_| gaussian_around(&self.theta, |k| sigma * units[k], &mut self.rng))
            .collect();
        self.pending
            .iter()
            .enumerate()
            .map(|(k, theta)| self.candidates.candidate(k, &self.space, theta))
            .collect()
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        super::bookkeeping::check_batch(self.pending.len(), feedback.len())?;
        let returns = positive_returns("PI^BB", feedback, RewardTransform::None, false)?;
        let costs: Vec<f64> = returns.iter().map(|r| -r).collect();
        let lo = costs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = costs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let span = (hi - lo).max(1e-300);
        let weights: Vec<f64> = costs
            .iter()
            .map(|s| libm::exp(-ELITENESS * (s - lo) / span))
            .collect();
        let total: f64 = weights.iter().sum();
        let thetas = std::mem::take(&mut self.pending);
        for (i, t) in self.theta.iter_mut().enumerate() {
            *t = thetas
                .iter()
                .zip(&weights)
                .map(|(th, w)| w * th[i])
                .sum::<f64>()
                / total;
        }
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
