//! 'Vanilla' policy gradients with the optimal baseline (Alg. 2.2).
//!
//! Same exploration and eligibilities as eNAC; per parameter the baseline
//! `b_n = Σ_h (ψ^{h,n})² R^h / Σ_h (ψ^{h,n})²` and the gradient
//! `g_n = (1/H) Σ_h ψ^{h,n} (R^h − b_n)`; `θ ← θ + α g`.

use firmware_core::{Exploration, HostParams};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::enac::{action_candidates, batch_eligibilities};
use super::{
    positive_returns, Algorithm, Candidate, Feedback, Learner, LearnerError, ParamSpace, Settings,
};

/// The VPG learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Vpg {
    space: ParamSpace,
    theta: Vec<f64>,
    settings: Settings,
    rng: ChaCha8Rng,
    #[serde(with = "super::bookkeeping::exploration_list")]
    pending: Vec<Exploration>,
}

impl Vpg {
    /// VPG from the base policy of `space`.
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
        }
    }
}

/// The per-parameter optimal baselines and the resulting gradient.
pub fn gradient_with_optimal_baseline(psi: &[Vec<f64>], returns: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = psi.first().map_or(0, Vec::len);
    let h = psi.len().max(1) as f64;
    let mut baseline = vec![0.0; n];
    let mut gradient = vec![0.0; n];
    for i in 0..n {
        let (mut num, mut den) = (0.0, 0.0);
        for (p, r) in psi.iter().zip(returns) {
            num += p[i] * p[i] * r;
            den += p[i] * p[i];
        }
        baseline[i] = if den > 0.0 { num / den } else { 0.0 };
        gradient[i] = psi
            .iter()
            .zip(returns)
            .map(|(p, r)| p[i] * (r - baseline[i]))
            .sum::<f64>()
            / h;
    }
    (gradient, baseline)
}

impl Learner for Vpg {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Vpg
    }

    fn ask(&mut self) -> Vec<Candidate> {
        let (e, c) = action_candidates(
            &self.space,
            &self.theta,
            self.settings.sigma,
            self.settings.batch,
            &mut self.rng,
        );
        self.pending = e;
        c
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        super::check_batch(self.pending.len(), feedback.len())?;
        let returns = positive_returns("VPG", feedback, RewardTransform::None, false)?;
        let psi = batch_eligibilities(&mut self.space, &self.pending, feedback);
        self.pending.clear();
        let (g, _) = gradient_with_optimal_baseline(&psi, &returns);
        for (t, gi) in self.theta.iter_mut().zip(&g) {
            *t += self.settings.learning_rate * gi;
        }
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_optimal_baseline_is_the_eligibility_weighted_mean_return() {
        let psi = vec![vec![1.0, 0.0], vec![2.0, 1.0], vec![-1.0, 3.0]];
        let returns = [1.0, 2.0, 4.0];
        let (g, b) = gradient_with_optimal_baseline(&psi, &returns);
        assert!((b[0] - (1.0 + 8.0 + 4.0) / 6.0).abs() < 1e-12);
        assert!((b[1] - (0.0 + 2.0 + 36.0) / 10.0).abs() < 1e-12);
        let g0 = (1.0 * (1.0 - b[0]) + 2.0 * (2.0 - b[0]) - (4.0 - b[0])) / 3.0;
        assert!((g[0] - g0).abs() < 1e-12);
    }
}
