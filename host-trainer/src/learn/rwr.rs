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
    /// What an update rewrites, kept from one to the next.
    #[serde(skip)]
    scratch: Scratch,
}

/// The vectors of an update, rewritten each time.
#[derive(Debug, Clone)]
struct Scratch {
    weights: Vec<f64>,
    mean_eps: Vec<f64>,
    target: nalgebra::DVector<f64>,
    ut_b: nalgebra::DVector<f64>,
    step: nalgebra::DVector<f64>,
}

impl Default for Scratch {
    fn default() -> Self {
        let empty = || nalgebra::DVector::zeros(0);
        Self {
            weights: Vec::new(),
            mean_eps: Vec::new(),
            target: empty(),
            ut_b: empty(),
            step: empty(),
        }
    }
}

/// `nalgebra`'s `SVD::solve(b, eps)` for one right-hand side, into `out`
/// through `ut_b`: the same operations in the same order (`Uᵀb`, each entry
/// divided by its singular value or zeroed at or below `eps`, `V Σ⁺ Uᵀb`),
/// so the same bits, without allocating once the vectors have their
/// sizes. `false` if the decomposition has no `U` or `Vᵀ`.
fn solve_into(
    svd: &nalgebra::linalg::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
    b: &nalgebra::DVector<f64>,
    eps: f64,
    ut_b: &mut nalgebra::DVector<f64>,
    out: &mut nalgebra::DVector<f64>,
) -> bool {
    let (Some(u), Some(v_t)) = (&svd.u, &svd.v_t) else {
        return false;
    };
    if ut_b.len() != u.ncols() {
        *ut_b = nalgebra::DVector::zeros(u.ncols());
    }
    if out.len() != v_t.ncols() {
        *out = nalgebra::DVector::zeros(v_t.ncols());
    }
    u.ad_mul_to(b, ut_b);
    for (x, &value) in ut_b.iter_mut().zip(svd.singular_values.iter()) {
        *x = if value > eps { *x / value } else { 0.0 };
    }
    v_t.ad_mul_to(ut_b, out);
    true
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
            scratch: Scratch::default(),
        }
    }
}

/// Positive weights of a batch, written over `weights`: the returns, or
/// `exp(R − R_max)` for `exp` returns.
pub(crate) fn return_weights_into(
    learner: &'static str,
    feedback: &[Feedback],
    transform: RewardTransform,
    weights: &mut Vec<f64>,
) -> Result<(), LearnerError> {
    super::bookkeeping::positive_returns_into(
        learner,
        feedback,
        RewardTransform::None,
        false,
        weights,
    )?;
    match transform {
        RewardTransform::ExpOfReturn => {
            let best = weights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for w in weights.iter_mut() {
                *w = libm::exp(*w - best);
            }
            Ok(())
        }
        RewardTransform::None => {
            if let Some((i, &v)) = weights.iter().enumerate().find(|(_, v)| **v < 0.0) {
                return Err(LearnerError::NonPositiveReturn {
                    learner,
                    candidate: i,
                    value: v,
                });
            }
            Ok(())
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

    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        self.explorer.ask_into(batch)
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        let explorations = self.explorer.take_batch(feedback)?;
        let scratch = &mut self.scratch;
        return_weights_into("RWR", feedback, self.transform, &mut scratch.weights)?;
        let weights = &scratch.weights;
        let total: f64 = weights.iter().sum();
        if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            self.explorer.give_back_batch(explorations);
            return Ok(());
        }
        let space = &mut self.explorer.space;
        let noise = &mut self.explorer.noise;
        let dofs = space.dofs();
        let ticks = feedback.first().map_or(0, |f| f.rewards.len());
        // The return-weighted mean noise per tick and dof, dof innermost.
        let mean_eps = &mut scratch.mean_eps;
        mean_eps.clear();
        mean_eps.resize(ticks * dofs, 0.0);
        for ((e, w), f) in explorations.iter().zip(weights).zip(feedback) {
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
            self.explorer.give_back_batch(explorations);
            return Ok(());
        };
        if scratch.target.len() != ticks {
            scratch.target = nalgebra::DVector::zeros(ticks);
        }
        for (k, fit) in fits.per_dof.iter().enumerate() {
            let Some((mine, svd)) = fit else {
                continue;
            };
            for (t, target) in scratch.target.iter_mut().enumerate() {
                *target = mean_eps[t * dofs + k];
            }
            if solve_into(
                svd,
                &scratch.target,
                1e-12,
                &mut scratch.ut_b,
                &mut scratch.step,
            ) {
                for (&step, &i) in scratch.step.iter().zip(mine) {
                    if step.is_finite() {
                        self.explorer.theta[i] += step;
                    }
                }
            }
        }
        self.explorer.give_back_batch(explorations);
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.explorer.mean()
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.explorer.mean_into(params)
    }
}
