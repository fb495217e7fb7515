//! Locally weighted regression of the forcing term (eq. 3.9 with a scalar
//! basis), shared by the fit and by cross-validation: each weight solves its
//! own weighted least-squares problem with the core's normalized kernels
//! ([`firmware_core::basis::Basis`]) as weights and the phase `z` as regressor,
//! `w_m = Σᵢ ψ_m(zᵢ) zᵢ f_ref,ᵢ / Σᵢ ψ_m(zᵢ) zᵢ²`.

use firmware_core::basis::Basis;
use firmware_core::HOST_KERNELS;

/// The kernel counts the host capacity allows: 2 to [`HOST_KERNELS`].
pub const KERNEL_COUNTS: core::ops::RangeInclusive<u16> = 2..=(HOST_KERNELS as u16);

/// The activations of every kernel at one tick.
pub type Activations = [f32; HOST_KERNELS];

/// Normalized activations of `basis` at every phase, as the core computes them.
pub fn activations(basis: &Basis<HOST_KERNELS>, phase: &[f32]) -> Vec<Activations> {
    phase
        .iter()
        .map(|&z| {
            let mut psi = [0.0f32; HOST_KERNELS];
            basis.activations(z, &mut psi);
            psi
        })
        .collect()
}

/// Locally weighted regression of `forcing` on the ticks `use_tick` selects.
pub fn lwr(
    acts: &[Activations],
    phase: &[f32],
    forcing: &[f64],
    kernels: usize,
    use_tick: impl Fn(usize) -> bool,
) -> Vec<f64> {
    let mut num = vec![0.0f64; kernels];
    let mut den = vec![0.0f64; kernels];
    for (i, ((psi, &z), &f)) in acts.iter().zip(phase).zip(forcing).enumerate() {
        if !use_tick(i) {
            continue;
        }
        let z = f64::from(z);
        for m in 0..kernels {
            let p = f64::from(psi[m]);
            num[m] += p * z * f;
            den[m] += p * z * z;
        }
    }
    num.iter()
        .zip(&den)
        .map(|(&n, &d)| if d > 1e-12 { n / d } else { 0.0 })
        .collect()
}

/// The forcing term `z Σ ψ_m w_m` the fitted weights give at one tick.
pub fn predict(psi: &Activations, z: f32, weights: &[f64]) -> f64 {
    let sum: f64 = weights
        .iter()
        .zip(psi.iter())
        .map(|(&w, &p)| w * f64::from(p))
        .sum();
    f64::from(z) * sum
}
