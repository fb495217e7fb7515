//! `--basis auto`: the number of shape kernels chosen by cross-validation, as
//! the thesis did for its demonstrations (it found 31 and 91).
//!
//! For every candidate count `n` in `2..=128` the control ticks are split into
//! [`FOLDS`] interleaved folds; the weights are fitted on all folds but one
//! and the forcing term predicted on the one left out. The score of `n` is
//! the held-out RMS error relative to the RMS of the forcing target, averaged
//! over the fitted channels. The choice is the *smallest* `n` whose score is
//! within [`TOLERANCE`] of the best score: more kernels would improve the
//! held-out fit by less than 1 % of the signal, which does not pay for the
//! extra parameters a learner then has to explore.

use firmware_core::basis::Basis;
use firmware_core::HOST_KERNELS;

use super::lwr::{activations, lwr, predict, KERNEL_COUNTS};
use super::targets::Problem;

/// Interleaved folds.
pub const FOLDS: usize = 5;
/// How far above the best score the chosen count may be.
pub const TOLERANCE: f64 = 0.01;

/// Scores `(kernels, relative held-out error)` for every candidate count.
pub fn scores(problem: &Problem, ext_used: usize) -> Vec<(u16, f64)> {
    let channels: Vec<_> = problem
        .dofs
        .iter()
        .chain(problem.ext.iter().take(ext_used))
        .filter(|c| rms(&c.forcing) > 1e-12)
        .collect();
    KERNEL_COUNTS
        .map(|n| {
            let basis = Basis::<HOST_KERNELS>::new(usize::from(n), problem.constants.alpha_z);
            let acts = activations(&basis, &problem.phase);
            let mut total = 0.0;
            for ch in &channels {
                let mut residual = 0.0;
                for fold in 0..FOLDS {
                    let weights = lwr(&acts, &problem.phase, &ch.forcing, usize::from(n), |i| {
                        i % FOLDS != fold
                    });
                    for i in (fold..ch.forcing.len()).step_by(FOLDS) {
                        let e = predict(&acts[i], problem.phase[i], &weights) - ch.forcing[i];
                        residual += e * e;
                    }
                }
                total += (residual / ch.forcing.len() as f64).sqrt() / rms(&ch.forcing);
            }
            let score = if channels.is_empty() {
                0.0
            } else {
                total / channels.len() as f64
            };
            (n, score)
        })
        .collect()
}

/// The smallest count whose score is within [`TOLERANCE`] of the best
/// (`None` for no scores).
pub fn choose(scores: &[(u16, f64)]) -> Option<u16> {
    let best = scores.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    scores.iter().find(|s| s.1 <= best + TOLERANCE).map(|s| s.0)
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chooses_the_smallest_count_near_the_best() {
        let scores = [
            (2, 0.5),
            (3, 0.2),
            (4, 0.012),
            (5, 0.004),
            (6, 0.003),
            (7, 0.0031),
        ];
        assert_eq!(choose(&scores), Some(4));
    }
}
