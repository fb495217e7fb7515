//! The global fit: all of a system's shape weights at once, by one
//! regularised least-squares problem over every control tick,
//! `min_w Σᵢ (zᵢ Σ_m ψ_m(zᵢ) w_m − f_ref,ᵢ)² + λ ‖w‖²`, solved through its
//! normal equations `(ΦᵀΦ + λI) w = Φᵀ f_ref` (Cholesky, `nalgebra`).
//!
//! Unlike locally weighted regression ([`super::lwr`]), where each kernel
//! explains the whole target near its center on its own, the kernels here
//! share the target: where neighbouring kernels overlap, their weights are
//! fitted together, so the sum the core computes is what is fitted. That is
//! what reproduces a target that changes fast within one kernel's width,
//! such as a recording that starts already moving.
//!
//! `λ` is [`RIDGE`] times the mean of the diagonal of `ΦᵀΦ`: relative, so it
//! does not depend on the demonstration's duration or units, and small enough
//! to leave every kernel the phase passes through unbiased; it keeps the
//! system positive definite when a kernel gets (almost) no ticks, as in a
//! cross-validation fold, where that weight then goes to 0 instead of
//! exploding.

use nalgebra::{DMatrix, DVector};

use super::lwr::Activations;

/// The ridge `λ` relative to the mean diagonal of `ΦᵀΦ`.
pub const RIDGE: f64 = 1e-8;

/// The weights of every channel in `forcing` (one target per channel, all on
/// the same ticks), fitted on the ticks `use_tick` selects.
pub fn global(
    acts: &[Activations],
    phase: &[f32],
    forcing: &[&[f64]],
    kernels: usize,
    use_tick: impl Fn(usize) -> bool,
) -> Vec<Vec<f64>> {
    let mut gram = DMatrix::<f64>::zeros(kernels, kernels);
    let mut rhs = vec![DVector::<f64>::zeros(kernels); forcing.len()];
    let mut row = vec![0.0f64; kernels];
    for (i, (psi, &z)) in acts.iter().zip(phase).enumerate() {
        if !use_tick(i) {
            continue;
        }
        // Only a few kernels are active at a tick (the core cuts the rest to
        // exactly 0), so the products are taken over those only.
        let Some(active) = nonzero(&psi[..kernels.min(psi.len())]) else {
            continue;
        };
        let z = f64::from(z);
        for m in active.clone() {
            row[m] = z * f64::from(psi[m]);
        }
        for a in active.clone() {
            for b in active.clone() {
                gram[(a, b)] += row[a] * row[b];
            }
        }
        for (r, f) in rhs.iter_mut().zip(forcing) {
            if let Some(&f) = f.get(i) {
                for m in active.clone() {
                    r[m] += row[m] * f;
                }
            }
        }
    }
    let mean_diagonal = gram.diagonal().sum() / kernels.max(1) as f64;
    if !(mean_diagonal > 0.0 && mean_diagonal.is_finite()) {
        return vec![vec![0.0; kernels]; forcing.len()];
    }
    for m in 0..kernels {
        gram[(m, m)] += RIDGE * mean_diagonal;
    }
    match gram.cholesky() {
        Some(chol) => rhs
            .iter()
            .map(|r| {
                let w = chol.solve(r);
                w.iter()
                    .map(|&v| if v.is_finite() { v } else { 0.0 })
                    .collect()
            })
            .collect(),
        None => vec![vec![0.0; kernels]; forcing.len()],
    }
}

/// The range of `psi` between its first and last non-zero entry.
fn nonzero(psi: &[f32]) -> Option<core::ops::Range<usize>> {
    let first = psi.iter().position(|&p| p != 0.0)?;
    let last = psi.iter().rposition(|&p| p != 0.0)?;
    Some(first..last + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imitation::lwr::{activations, lwr, predict};
    use firmware_core::basis::Basis;
    use firmware_core::HOST_KERNELS;

    fn phase(ticks: usize) -> Vec<f32> {
        (0..ticks)
            .map(|i| (-25.0f32 / 6.0 * i as f32 / (ticks - 1) as f32).exp())
            .collect()
    }

    #[test]
    fn recovers_weights_the_basis_can_represent_exactly() {
        let (kernels, z) = (15, phase(1500));
        let basis = Basis::<HOST_KERNELS>::new(kernels, 25.0 / 3.0);
        let acts = activations(&basis, &z);
        let truth: Vec<f64> = (0..kernels)
            .map(|m| (m as f64 * 0.7).sin() * 40.0)
            .collect();
        let target: Vec<f64> = acts
            .iter()
            .zip(&z)
            .map(|(psi, &z)| predict(psi, z, &truth))
            .collect();
        let fitted = global(&acts, &z, &[&target], kernels, |_| true);
        for (w, t) in fitted[0].iter().zip(&truth) {
            assert!((w - t).abs() < 1e-3 * 40.0, "{w} vs {t}");
        }
        // Locally weighted regression smooths the same weights out.
        let local = lwr(&acts, &z, &target, kernels, |_| true);
        let worst = local
            .iter()
            .zip(&truth)
            .map(|(w, t)| (w - t).abs())
            .fold(0.0, f64::max);
        assert!(worst > 1.0, "lwr is exact too: {worst}");
    }

    #[test]
    fn is_the_least_squares_fit_of_the_target() {
        // The residual is orthogonal to every column of Φ (up to the ridge).
        let (kernels, z) = (9, phase(800));
        let basis = Basis::<HOST_KERNELS>::new(kernels, 25.0 / 3.0);
        let acts = activations(&basis, &z);
        let target: Vec<f64> = (0..800).map(|i| (i as f64 * 0.013).cos() * 5.0).collect();
        let w = &global(&acts, &z, &[&target], kernels, |_| true)[0];
        for m in 0..kernels {
            let dot: f64 = acts
                .iter()
                .zip(&z)
                .zip(&target)
                .map(|((psi, &z), f)| f64::from(z) * f64::from(psi[m]) * (predict(psi, z, w) - f))
                .sum();
            assert!(dot.abs() < 1e-4, "kernel {m}: {dot}");
        }
    }

    #[test]
    fn a_kernel_without_ticks_gets_a_zero_weight_not_a_blow_up() {
        let (kernels, z) = (20, phase(1000));
        let basis = Basis::<HOST_KERNELS>::new(kernels, 25.0 / 3.0);
        let acts = activations(&basis, &z);
        let target = vec![3.0; 1000];
        let w = &global(&acts, &z, &[&target], kernels, |i| i < 300)[0];
        assert!(w.iter().all(|v| v.is_finite() && v.abs() < 1e6), "{w:?}");
        let none = global(&acts, &z, &[&target], kernels, |_| false);
        assert_eq!(none, vec![vec![0.0; kernels]]);
    }
}
