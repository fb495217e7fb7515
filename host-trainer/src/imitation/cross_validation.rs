//! `--basis auto` and `--fit auto`: the number of shape kernels, and the
//! regression, chosen by cross-validation, as the thesis chose its kernel
//! counts for its demonstrations (it found 31 and 91).
//!
//! For every candidate count `n` (all of `2..=128` for `--basis auto`) and
//! every candidate regression ([`FitMethod`]) the control ticks are split
//! into [`FOLDS`] interleaved folds; the weights are fitted on all folds but
//! one and the forcing term predicted on the one left out. The score is the
//! held-out RMS error relative to the RMS of the forcing target, averaged
//! over the fitted channels. The choice is the *smallest* `n` with a score
//! within [`TOLERANCE`] of the best score: more kernels would improve the
//! held-out fit by less than 1 % of the signal, which does not pay for the
//! extra parameters a learner then has to explore. At that `n` the
//! regression with the lower score wins (the thesis's LWR on a tie).

use firmware_core::basis::Basis;
use firmware_core::HOST_KERNELS;

use super::lwr::{activations, predict};
use super::method::FitMethod;
use super::targets::Problem;

/// Interleaved folds.
pub const FOLDS: usize = 5;
/// How far above the best score the chosen count may be.
pub const TOLERANCE: f64 = 0.01;

/// The held-out error of one kernel count with one regression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// Shape kernels.
    pub kernels: u16,
    /// Regression.
    pub method: FitMethod,
    /// Held-out RMS error relative to the target's RMS, mean over channels.
    pub error: f64,
}

/// Scores of every count in `counts` with every method in `methods`.
pub fn scores(
    problem: &Problem,
    ext_used: usize,
    counts: impl IntoIterator<Item = u16>,
    methods: &[FitMethod],
) -> Vec<Score> {
    let channels: Vec<&[f64]> = problem
        .dofs
        .iter()
        .chain(problem.ext.iter().take(ext_used))
        .map(|c| c.forcing.as_slice())
        .filter(|f| rms(f) > 1e-12)
        .collect();
    let mut out = Vec::new();
    for n in counts {
        let basis = Basis::<HOST_KERNELS>::new(usize::from(n), problem.constants.alpha_z);
        let acts = activations(&basis, &problem.phase);
        for &method in methods {
            let mut residual = vec![0.0; channels.len()];
            for fold in 0..FOLDS {
                let weights =
                    method.weights(&acts, &problem.phase, &channels, usize::from(n), |i| {
                        i % FOLDS != fold
                    });
                for ((r, forcing), w) in residual.iter_mut().zip(&channels).zip(&weights) {
                    for i in (fold..forcing.len()).step_by(FOLDS) {
                        let e = predict(&acts[i], problem.phase[i], w) - forcing[i];
                        *r += e * e;
                    }
                }
            }
            let total: f64 = residual
                .iter()
                .zip(&channels)
                .map(|(r, f)| (r / f.len() as f64).sqrt() / rms(f))
                .sum();
            let error = if channels.is_empty() {
                0.0
            } else {
                total / channels.len() as f64
            };
            out.push(Score {
                kernels: n,
                method,
                error,
            });
        }
    }
    out
}

/// The smallest count with a score within [`TOLERANCE`] of the best, and at
/// that count the method with the lowest score, the first of
/// [`FitMethod::ALL`] on a tie (`None` for no scores).
pub fn choose(scores: &[Score]) -> Option<(u16, FitMethod)> {
    let best = scores.iter().map(|s| s.error).fold(f64::INFINITY, f64::min);
    let kernels = scores
        .iter()
        .filter(|s| s.error <= best + TOLERANCE)
        .map(|s| s.kernels)
        .min()?;
    let at = || scores.iter().filter(|s| s.kernels == kernels);
    let best_at = at().map(|s| s.error).fold(f64::INFINITY, f64::min);
    FitMethod::ALL
        .iter()
        .find(|&&m| at().any(|s| s.method == m && s.error <= best_at))
        .map(|&m| (kernels, m))
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(kernels: u16, method: FitMethod, error: f64) -> Score {
        Score {
            kernels,
            method,
            error,
        }
    }

    #[test]
    fn chooses_the_smallest_count_near_the_best() {
        let lwr = |n, e| score(n, FitMethod::Lwr, e);
        let scores = [
            lwr(2, 0.5),
            lwr(3, 0.2),
            lwr(4, 0.012),
            lwr(5, 0.004),
            lwr(6, 0.003),
            lwr(7, 0.0031),
        ];
        assert_eq!(choose(&scores), Some((4, FitMethod::Lwr)));
    }

    #[test]
    fn chooses_the_better_method_at_the_chosen_count_and_lwr_on_a_tie() {
        let scores = [
            score(3, FitMethod::Lwr, 0.30),
            score(3, FitMethod::Global, 0.013),
            score(4, FitMethod::Lwr, 0.05),
            score(4, FitMethod::Global, 0.004),
        ];
        assert_eq!(choose(&scores), Some((3, FitMethod::Global)));
        let tie = [
            score(9, FitMethod::Lwr, 0.004),
            score(9, FitMethod::Global, 0.004),
        ];
        assert_eq!(choose(&tie), Some((9, FitMethod::Lwr)));
        let only_global = [score(9, FitMethod::Global, 0.2)];
        assert_eq!(choose(&only_global), Some((9, FitMethod::Global)));
        assert_eq!(choose(&[]), None);
    }
}
