//! PoWER, Policy learning by Weighting Exploration with the Returns (Alg. 2.5).
//!
//! Parameter-space exploration `θ + ε` held for the whole rollout; the update
//!
//! `θᵢ ← θᵢ + Σ_m Σ_t aᵢ(t) εᵢ^m Q^m(t) / Σ_m Σ_t aᵢ(t) Q^m(t)`
//!
//! runs over the best rollouts seen so far (importance sampling by keeping
//! the `memory` best, default 10; low-importance rollouts are discarded),
//! with `ε^m = θ^m − θ` measured from the *current* mean, `Q` the reward-to-go
//! and `aᵢ(t)` the parameter's basis activation (see [`super::space`]). With
//! returns made positive as `exp(R)`, `Q^m = exp(R^m − R_best)`: the common
//! factor cancels in the ratio and keeps the weights from underflowing.
//! Optionally the exploration variance is re-estimated from the same
//! weighted rollouts, `σᵢ² = Σ aᵢ Q (εᵢ)² / Σ aᵢ Q`, floored at 5 % of its
//! initial value. Each parameter's σ is the setting times its unit
//! ([`ParamSpace::unit`]: 1 but for coupling gains explored in physical units).

use firmware_core::HostParams;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::{reward_to_go, BestRollouts, Remembered};
use super::learner::{Algorithm, Candidate, Feedback, Learner, LearnerError, Settings};
use super::sampling::{gaussian_around, parameter_candidate};
use super::space::ParamSpace;

/// The PoWER learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Power {
    space: ParamSpace,
    theta: Vec<f64>,
    sigma: Vec<f64>,
    initial_sigma: f64,
    settings: Settings,
    transform: RewardTransform,
    rng: ChaCha8Rng,
    memory: BestRollouts,
    pending: Vec<Vec<f64>>,
}

impl Power {
    /// PoWER from the base policy of `space`.
    pub fn new(
        space: ParamSpace,
        settings: Settings,
        transform: RewardTransform,
        seed: u64,
    ) -> Self {
        let theta = space.initial();
        Self {
            sigma: space.units().iter().map(|u| settings.sigma * u).collect(),
            initial_sigma: settings.sigma,
            theta,
            space,
            settings,
            transform,
            rng: ChaCha8Rng::seed_from_u64(seed),
            memory: BestRollouts::new(settings.memory),
            pending: Vec::new(),
        }
    }

    /// The current exploration standard deviations.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// The current mean `θ`.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    fn update(&mut self, ticks: usize) {
        let entries = self.memory.entries();
        let Some(best) = entries.first().map(|e| e.value) else {
            return;
        };
        // Q^m(t) of every kept rollout.
        let q: Vec<Vec<f64>> = entries
            .iter()
            .map(|e| match self.transform {
                RewardTransform::ExpOfReturn => vec![libm::exp(e.value - best); ticks],
                RewardTransform::None => e.reward_to_go.clone(),
            })
            .collect();
        let thetas: Vec<Vec<f64>> = entries.iter().map(|e| e.theta.clone()).collect();
        let theta = self.theta.clone();
        let activations = self.space.activations(ticks);
        let mut next = theta.clone();
        let mut variance = self.sigma.iter().map(|s| s * s).collect::<Vec<_>>();
        for (i, a) in activations.iter().enumerate() {
            let (mut num, mut den, mut var) = (0.0, 0.0, 0.0);
            for (qm, tm) in q.iter().zip(&thetas) {
                let eps = tm[i] - theta[i];
                let weight: f64 = a.iter().zip(qm).map(|(a, q)| a * q).sum();
                num += eps * weight;
                den += weight;
                var += eps * eps * weight;
            }
            if den > 0.0 && den.is_finite() {
                next[i] = theta[i] + num / den;
                variance[i] = var / den;
            }
        }
        self.theta = next;
        if self.settings.adapt_variance {
            for (i, (s, v)) in self.sigma.iter_mut().zip(&variance).enumerate() {
                let floor = 0.05 * self.initial_sigma * self.space.unit(i);
                *s = v.sqrt().max(floor);
            }
        }
    }
}

impl Learner for Power {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Power
    }

    fn ask(&mut self) -> Vec<Candidate> {
        let sigma = &self.sigma;
        let first = self.memory.entries().is_empty();
        self.pending = (0..self.settings.batch)
            .map(|_| gaussian_around(&self.theta, |k| sigma[k], &mut self.rng))
            .collect();
        if first && self.settings.remember_initial {
            self.pending.insert(0, self.theta.clone());
        }
        self.pending
            .iter()
            .map(|theta| parameter_candidate(&self.space, theta))
            .collect()
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        super::bookkeeping::check_batch(self.pending.len(), feedback.len())?;
        for (i, f) in feedback.iter().enumerate() {
            if f.rewards.iter().any(|r| !r.is_finite()) {
                return Err(LearnerError::NonFiniteReward(i));
            }
            if self.transform == RewardTransform::None {
                if let Some(&r) = f.rewards.iter().find(|r| **r < 0.0) {
                    return Err(LearnerError::NonPositiveReturn {
                        learner: "PoWER",
                        candidate: i,
                        value: r,
                    });
                }
            }
        }
        let mut ticks = 0;
        for (theta, f) in self.pending.drain(..).zip(feedback) {
            ticks = f.rewards.len();
            let value = match self.transform {
                RewardTransform::ExpOfReturn => f.rewards.iter().sum(),
                RewardTransform::None => f.rewards.iter().sum(),
            };
            self.memory.offer(Remembered {
                theta,
                reward_to_go: match self.transform {
                    RewardTransform::None => reward_to_go(&f.rewards, self.transform),
                    RewardTransform::ExpOfReturn => Vec::new(),
                },
                value,
            });
        }
        self.update(ticks);
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }
}
