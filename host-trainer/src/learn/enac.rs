//! The episodic Natural Actor-Critic (Alg. 2.3).
//!
//! Per-step Gaussian exploration on the forcing term, drawn by the core from
//! a seed and replayed here; eligibilities `ψ^{h,n} = Σ_t ε_t φ_n(t) / σ²`;
//! the natural gradient and the constant baseline from one regression,
//! `[g; R_ref] = (ΨᵀΨ)⁻¹ Ψᵀ R` with a column of ones; `θ ← θ + α g`.
//! Returns are the task's raw returns.

use firmware_core::{Exploration, HostParams};
use rand_chacha::ChaCha8Rng;
use rand_core::RngCore;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::{eligibilities, regression_with_offset};
use super::{
    positive_returns, Algorithm, Candidate, Feedback, Learner, LearnerError, ParamSpace, Settings,
};

/// The eNAC learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Enac {
    space: ParamSpace,
    theta: Vec<f64>,
    settings: Settings,
    rng: ChaCha8Rng,
    #[serde(with = "super::bookkeeping::exploration_list")]
    pending: Vec<Exploration>,
}

impl Enac {
    /// eNAC from the base policy of `space`.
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

/// The candidates of an action-space learner: the mean policy with a fresh
/// noise seed each.
pub(crate) fn action_candidates(
    space: &ParamSpace,
    theta: &[f64],
    sigma: f64,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> (Vec<Exploration>, Vec<Candidate>) {
    let explorations: Vec<Exploration> = (0..count)
        .map(|_| Exploration {
            seed: rng.next_u64(),
            sigma: sigma as f32,
        })
        .collect();
    let params = space.params(theta);
    let candidates = explorations
        .iter()
        .map(|&e| Candidate {
            params: params.clone(),
            exploration: Some(e),
        })
        .collect();
    (explorations, candidates)
}

/// Eligibilities of every rollout of an action-space batch.
pub(crate) fn batch_eligibilities(
    space: &mut ParamSpace,
    explorations: &[Exploration],
    feedback: &[Feedback],
) -> Vec<Vec<f64>> {
    let dofs = space.dofs();
    let dof_of: Vec<usize> = (0..space.len())
        .map(|i| usize::from(space.index(i).dof))
        .collect();
    explorations
        .iter()
        .zip(feedback)
        .map(|(&e, f)| {
            let ticks = f.rewards.len();
            let features = space.action_features(ticks);
            eligibilities(features, &dof_of, e, dofs, ticks)
        })
        .collect()
}

impl Learner for Enac {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Enac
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
        let returns = positive_returns("eNAC", feedback, RewardTransform::None, false)?;
        let psi = batch_eligibilities(&mut self.space, &self.pending, feedback);
        self.pending.clear();
        if let Some((g, _reference)) = regression_with_offset(&psi, &returns) {
            for (t, gi) in self.theta.iter_mut().zip(&g) {
                *t += self.settings.learning_rate * gi;
            }
        }
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }
}
