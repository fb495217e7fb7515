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
//!
//! The sums over the ticks do not depend on the current mean: each
//! rollout's `Wᵢ^m = Σ_t aᵢ(t) Q^m(t)` (with `exp(R)`, `Σ_t aᵢ(t)` and the
//! factor `exp(R^m − R_best)` applied at the update) is computed once, when
//! the rollout is offered to the memory, so an update costs
//! `memory × parameters`, not `memory × parameters × ticks`.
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

    fn update(&mut self) {
        let entries = self.memory.entries();
        let Some(best) = entries.first().map(|e| e.value) else {
            return;
        };
        let transform = self.transform;
        let factor = |value: f64| match transform {
            RewardTransform::ExpOfReturn => libm::exp(value - best),
            RewardTransform::None => 1.0,
        };
        let factors: Vec<f64> = entries.iter().map(|e| factor(e.value)).collect();
        for (i, (theta, sigma)) in self.theta.iter_mut().zip(&mut self.sigma).enumerate() {
            let (mut num, mut den, mut var) = (0.0, 0.0, 0.0);
            for (e, &q) in entries.iter().zip(&factors) {
                let (Some(&t), Some(&w)) = (e.theta.get(i), e.weights.get(i)) else {
                    continue;
                };
                let eps = t - *theta;
                let weight = q * w;
                num += eps * weight;
                den += weight;
                var += eps * eps * weight;
            }
            if den > 0.0 && den.is_finite() {
                *theta += num / den;
                if self.settings.adapt_variance {
                    let floor = 0.05 * self.initial_sigma * self.space.unit(i);
                    *sigma = (var / den).sqrt().max(floor);
                }
            }
        }
    }

    /// `Wᵢ = Σ_t aᵢ(t) Q(t)` of a rollout with `rewards`, per parameter.
    fn weights(&mut self, rewards: &[f64]) -> Vec<f64> {
        let ticks = rewards.len();
        match self.transform {
            // Q(t) = exp(R) at every tick: the factor is applied at the
            // update, and `Σ_t aᵢ(t)` is the same for every rollout, summed
            // once with the features.
            RewardTransform::ExpOfReturn => self.space.activation_sums(ticks).to_vec(),
            RewardTransform::None => {
                let q = reward_to_go(rewards, RewardTransform::None);
                self.space
                    .activations(ticks)
                    .iter()
                    .map(|a| a.iter().zip(&q).map(|(a, q)| a * q).sum())
                    .collect()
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
        let pending = std::mem::take(&mut self.pending);
        for (theta, f) in pending.into_iter().zip(feedback) {
            let value = f.rewards.iter().sum();
            let weights = self.weights(&f.rewards);
            self.memory.offer(Remembered {
                theta,
                weights,
                value,
            });
        }
        self.update();
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }
}
