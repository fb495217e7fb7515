//! 'Vanilla' policy gradients with the optimal baseline (Alg. 2.2).
//!
//! Same exploration and eligibilities as eNAC; per parameter the baseline
//! `b_n = Σ_h (ψ^{h,n})² R^h / Σ_h (ψ^{h,n})²` and the gradient
//! `g_n = (1/H) Σ_h ψ^{h,n} (R^h − b_n)`; `θ ← θ + α g`, or with
//! [`Settings::fisher_step`] `θ_n ← θ_n + α g_n / F_nn`, a learning rate per
//! parameter scaled by the parameter's Fisher information (see there why).
//! [`Baseline::Mean`] and [`Baseline::None`] replace `b_n` by the batch's
//! mean return or nothing, for the sweep that compares them (`docs/tuning.md`).

use firmware_core::HostParams;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::action::ActionExplorer;
use super::bookkeeping::{mean_return, positive_returns_into};
use super::learner::{Algorithm, Baseline, Candidate, Feedback, Learner, LearnerError, Settings};
use super::space::ParamSpace;

/// The VPG learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Vpg {
    explorer: ActionExplorer,
    /// An update's gradient and baselines, rewritten by each.
    #[serde(skip)]
    gradient: Vec<f64>,
    #[serde(skip)]
    baseline: Vec<f64>,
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
            explorer: ActionExplorer::new(space, settings, seed),
            gradient: Vec::new(),
            baseline: Vec::new(),
        }
    }
}

/// `g_n = (1/H) Σ_h ψ^{h,n} (R^h − b)` with one baseline `b` for every parameter.
pub fn gradient_with_baseline(psi: &[Vec<f64>], returns: &[f64], baseline: f64) -> Vec<f64> {
    let mut gradient = Vec::new();
    gradient_with_baseline_into(psi, returns, baseline, &mut gradient);
    gradient
}

/// [`gradient_with_baseline`] into `gradient`'s storage.
fn gradient_with_baseline_into(
    psi: &[Vec<f64>],
    returns: &[f64],
    baseline: f64,
    gradient: &mut Vec<f64>,
) {
    let n = psi.first().map_or(0, Vec::len);
    let h = psi.len().max(1) as f64;
    gradient.clear();
    gradient.extend((0..n).map(|i| {
        psi.iter()
            .zip(returns)
            .map(|(p, r)| p.get(i).copied().unwrap_or(0.0) * (r - baseline))
            .sum::<f64>()
            / h
    }));
}

/// The per-parameter optimal baselines and the resulting gradient.
pub fn gradient_with_optimal_baseline(psi: &[Vec<f64>], returns: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut gradient, mut baseline) = (Vec::new(), Vec::new());
    gradient_with_optimal_baseline_into(psi, returns, &mut gradient, &mut baseline);
    (gradient, baseline)
}

/// [`gradient_with_optimal_baseline`] into `gradient`'s and `baseline`'s storage.
fn gradient_with_optimal_baseline_into(
    psi: &[Vec<f64>],
    returns: &[f64],
    gradient: &mut Vec<f64>,
    baseline: &mut Vec<f64>,
) {
    let n = psi.first().map_or(0, Vec::len);
    let h = psi.len().max(1) as f64;
    baseline.clear();
    baseline.resize(n, 0.0);
    gradient.clear();
    gradient.resize(n, 0.0);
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
}

/// `g_n ← g_n / d_n`; a parameter without information (`d_n = 0`, its
/// kernel never active) gets no step rather than an infinite one.
fn scale_by_inverse(gradient: &mut [f64], diagonal: &[f64]) {
    for (g, &d) in gradient.iter_mut().zip(diagonal) {
        *g = if d > 0.0 { *g / d } else { 0.0 };
    }
}

impl Learner for Vpg {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Vpg
    }

    fn ask(&mut self) -> Vec<Candidate> {
        self.explorer.ask()
    }

    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        self.explorer.ask_into(batch)
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        let explorations = self.explorer.take_batch(feedback)?;
        let mut returns = std::mem::take(&mut self.explorer.returns);
        positive_returns_into("VPG", feedback, RewardTransform::None, false, &mut returns)?;
        let psi = self.explorer.eligibilities(&explorations, feedback);
        let g = &mut self.gradient;
        match self.explorer.settings.baseline {
            Baseline::Optimal => {
                gradient_with_optimal_baseline_into(&psi, &returns, g, &mut self.baseline)
            }
            Baseline::Mean => gradient_with_baseline_into(&psi, &returns, mean_return(&returns), g),
            Baseline::None => gradient_with_baseline_into(&psi, &returns, 0.0, g),
        }
        self.explorer.give_back(psi);
        self.explorer.give_back_batch(explorations);
        self.explorer.returns = returns;
        if self.explorer.settings.fisher_step {
            scale_by_inverse(g, self.explorer.batch_fisher_diagonal_in_place(feedback));
        }
        self.explorer.step(g);
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.explorer.mean()
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.explorer.mean_into(params)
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

    #[test]
    fn one_baseline_for_all_parameters_is_subtracted_from_every_return() {
        let psi = vec![vec![1.0, 0.0], vec![2.0, 1.0], vec![-1.0, 3.0]];
        let returns = [1.0, 2.0, 4.0];
        let g = gradient_with_baseline(&psi, &returns, 2.0);
        assert!((g[0] - (-1.0 + 0.0 - 2.0) / 3.0).abs() < 1e-12);
        assert!((g[1] - (0.0 + 0.0 + 6.0) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_parameter_without_information_gets_no_step() {
        let mut g = vec![2.0, -3.0, 5.0];
        scale_by_inverse(&mut g, &[4.0, 0.0, 0.5]);
        assert_eq!(g, vec![0.5, 0.0, 10.0]);
    }
}
