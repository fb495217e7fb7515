//! Episodic reward-weighted regression (Alg. 2.4).
//!
//! Per-step Gaussian exploration on the forcing term, as eNAC. The actions
//! `a_t = φ(t)ᵀθ_k + ε_t` of every rollout are regressed on the features with
//! the rollouts' returns as weights: since the features are the same in every
//! rollout, per dof `θ_k ← θ_k + (ΦᵀΦ)⁻¹ Φᵀ (Σ_h R^h ε^h / Σ_h R^h)`. The
//! returns must be positive; with `exp(R)` they are used as `exp(R − R_max)`,
//! the same weights up to a common factor.
//!
//! `Φ` depends only on the rollout's length, so its singular value
//! decomposition is computed once per length and every update solves with
//! it: the same bits as decomposing again, at a fraction of an update's cost.

use firmware_core::HostParams;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::action::ActionExplorer;
use super::bookkeeping::rollout_noise_into;
use super::learner::{Algorithm, Candidate, Feedback, Learner, LearnerError, Settings};
use super::space::ParamSpace;

/// The RWR learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Rwr {
    explorer: ActionExplorer,
    transform: RewardTransform,
    /// The decompositions of the features, for rollouts of one length.
    #[serde(skip)]
    fits: Option<FeatureFits>,
}

/// One dof's learned parameters and the SVD of their features `Φ`.
type DofFit = (
    Vec<usize>,
    nalgebra::linalg::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
);

/// Per dof, its [`DofFit`] over `ticks` ticks (`None` for a dof with no
/// learned parameter).
#[derive(Debug, Clone)]
struct FeatureFits {
    ticks: usize,
    per_dof: Vec<Option<DofFit>>,
}

impl FeatureFits {
    fn new(space: &mut ParamSpace, ticks: usize) -> Self {
        let dof_of: Vec<usize> = (0..space.len())
            .map(|i| usize::from(space.index(i).dof))
            .collect();
        let dofs = space.dofs();
        let features = space.action_features(ticks);
        let per_dof = (0..dofs)
            .map(|k| {
                let mine: Vec<usize> = (0..dof_of.len()).filter(|&i| dof_of[i] == k).collect();
                if mine.is_empty() {
                    return None;
                }
                let phi = nalgebra::DMatrix::<f64>::from_fn(ticks, mine.len(), |t, c| {
                    features[mine[c]][t]
                });
                Some((mine, phi.svd(true, true)))
            })
            .collect();
        Self { ticks, per_dof }
    }
}

impl Rwr {
    /// RWR from the base policy of `space`.
    pub fn new(
        space: ParamSpace,
        settings: Settings,
        transform: RewardTransform,
        seed: u64,
    ) -> Self {
        Self {
            explorer: ActionExplorer::new(space, settings, seed),
            transform,
            fits: None,
        }
    }
}

/// Positive weights of a batch: the returns, or `exp(R − R_max)` for `exp` returns.
pub(crate) fn return_weights(
    learner: &'static str,
    feedback: &[Feedback],
    transform: RewardTransform,
) -> Result<Vec<f64>, LearnerError> {
    let raw =
        super::bookkeeping::positive_returns(learner, feedback, RewardTransform::None, false)?;
    match transform {
        RewardTransform::ExpOfReturn => {
            let best = raw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Ok(raw.iter().map(|r| libm::exp(r - best)).collect())
        }
        RewardTransform::None => {
            if let Some((i, &v)) = raw.iter().enumerate().find(|(_, v)| **v < 0.0) {
                return Err(LearnerError::NonPositiveReturn {
                    learner,
                    candidate: i,
                    value: v,
                });
            }
            Ok(raw)
        }
    }
}

impl Learner for Rwr {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Rwr
    }

    fn ask(&mut self) -> Vec<Candidate> {
        self.explorer.ask()
    }

    #[allow(clippy::needless_range_loop)]
    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        let explorations = self.explorer.take_batch(feedback)?;
        let weights = return_weights("RWR", feedback, self.transform)?;
        let total: f64 = weights.iter().sum();
        if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Ok(());
        }
        let space = &mut self.explorer.space;
        let noise = &mut self.explorer.noise;
        let dofs = space.dofs();
        let ticks = feedback.first().map_or(0, |f| f.rewards.len());
        // The return-weighted mean noise per tick and dof, dof innermost.
        let mut mean_eps = vec![0.0; ticks * dofs];
        for ((e, w), f) in explorations.iter().zip(&weights).zip(feedback) {
            rollout_noise_into(*e, dofs, ticks, f.exploration_noise.as_deref(), noise);
            for (acc, eps) in mean_eps.chunks_exact_mut(dofs.max(1)).zip(noise.ticks()) {
                for (a, x) in acc.iter_mut().zip(eps) {
                    *a += w / total * x;
                }
            }
        }
        if self.fits.as_ref().map(|f| f.ticks) != Some(ticks) {
            self.fits = Some(FeatureFits::new(space, ticks));
        }
        let Some(fits) = &self.fits else {
            return Ok(());
        };
        for (k, fit) in fits.per_dof.iter().enumerate() {
            let Some((mine, svd)) = fit else {
                continue;
            };
            let target = nalgebra::DVector::<f64>::from_fn(ticks, |t, _| mean_eps[t * dofs + k]);
            if let Ok(step) = svd.solve(&target, 1e-12) {
                for (c, &i) in mine.iter().enumerate() {
                    if step[c].is_finite() {
                        self.explorer.theta[i] += step[c];
                    }
                }
            }
        }
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.explorer.mean()
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.explorer.mean_into(params)
    }
}
