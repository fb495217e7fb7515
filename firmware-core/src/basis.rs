//! Normalized Gaussian kernels in phase (eq. 3.6), for shape and coupling alike.
//!
//! Centers sit at equal time steps of the canonical system over the nominal
//! movement (`τ·t` from 0 to 0.5, as in the reference motor-primitive code the
//! thesis used): `c_i = exp(−α_z · 0.5 · i/(n−1))`. Widths come from the
//! neighbouring centers, `h_i = 1 / (0.55 (c_{i+1} − c_i))²`, the last kernel
//! taking its neighbour's width.
//!
//! Activations are evaluated shifted by the smallest exponent, which leaves the
//! normalized values unchanged but keeps the nearest kernel at `exp(0) = 1`:
//! the sum never underflows, even far past the last center where every raw
//! Gaussian is below `f32`'s range. Kernels whose shifted exponent exceeds
//! [`CUTOFF`] contribute less than `e^−40 ≈ 4·10⁻¹⁸` of the nearest one and are
//! skipped; the result is the same on every platform because the comparison is
//! exact. The kernels' exponential is [`crate::kernel_exp::exp_neg`], written
//! for exactly this range from basic arithmetic (relative error below 10⁻⁷).

use core::ops::Range;

use crate::{kernel_exp, math};

/// Shifted exponents above this are treated as zero activation.
pub const CUTOFF: f32 = 40.0;

/// A set of `len ≤ N` normalized Gaussian kernels over the phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis<const N: usize> {
    centers: [f32; N],
    widths: [f32; N],
    len: usize,
}

impl<const N: usize> Basis<N> {
    /// A basis with no kernels.
    pub const EMPTY: Self = Self {
        centers: [0.0; N],
        widths: [0.0; N],
        len: 0,
    };

    /// `len` kernels placed for a canonical system with decay `alpha_z`.
    ///
    /// `len` must be 0 or in `2..=N`; [`crate::Policy`] checks that before it
    /// builds one. Other values give an empty basis.
    pub fn new(len: usize, alpha_z: f32) -> Self {
        let mut basis = Self::EMPTY;
        if len < 2 || len > N {
            return basis;
        }
        let last = (len - 1) as f32;
        for (i, c) in basis.centers.iter_mut().take(len).enumerate() {
            *c = math::exp(-alpha_z * 0.5 * (i as f32 / last));
        }
        let mut previous = 0.0;
        for i in 0..len {
            let width = match (basis.centers.get(i), basis.centers.get(i + 1)) {
                (Some(&c), Some(&next)) if i + 1 < len => {
                    let d = 0.55 * (next - c);
                    1.0 / (d * d)
                }
                _ => previous,
            };
            if let Some(h) = basis.widths.get_mut(i) {
                *h = width;
            }
            previous = width;
        }
        basis.len = len;
        basis
    }

    /// Number of kernels.
    pub const fn len(&self) -> usize {
        self.len
    }

    /// Whether the basis has no kernels.
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Kernel centers in phase.
    pub fn centers(&self) -> &[f32] {
        self.centers.get(..self.len).unwrap_or(&[])
    }

    /// Kernel widths `h_i`.
    pub fn widths(&self) -> &[f32] {
        self.widths.get(..self.len).unwrap_or(&[])
    }

    /// Writes the normalized activations `ψ_i(z)` into `out[..len]`; they sum
    /// to one. Returns the range of kernels that can be non-zero: every activation
    /// outside it is exactly zero, so sums over the kernels may skip them.
    #[inline]
    pub fn activations(&self, z: f32, out: &mut [f32; N]) -> Range<usize> {
        let active = self.active_activations(z, out);
        let n = self.len.min(N);
        if let Some(all) = out.get_mut(..n) {
            let (before, rest) = all.split_at_mut(active.start.min(n));
            before.fill(0.0);
            if let Some(after) = rest.get_mut(active.len()..) {
                after.fill(0.0);
            }
        }
        active
    }

    /// [`Basis::activations`] for a caller that reads only the returned
    /// range (the core's tick): entries of `out` outside it are left as they
    /// were. Only the kernels from the first to the last whose shifted
    /// exponent is within [`CUTOFF`] are evaluated (about seven whatever the
    /// count, see the module docs); the exponents of all are one
    /// vectorisable pass.
    #[inline]
    pub fn active_activations(&self, z: f32, out: &mut [f32; N]) -> Range<usize> {
        let n = self.len;
        let (Some(centers), Some(widths), Some(out)) = (
            self.centers.get(..n),
            self.widths.get(..n),
            out.get_mut(..n),
        ) else {
            return 0..0;
        };
        for ((e, &c), &h) in out.iter_mut().zip(centers).zip(widths) {
            let d = z - c;
            *e = h * (d * d);
        }
        // `if <` rather than `f32::min`: one instruction, the same value for
        // the exponents, which are never NaN.
        let smallest = out
            .iter()
            .fold(f32::INFINITY, |m, &e| if e < m { e } else { m });
        let within = |e: &f32| *e - smallest <= CUTOFF;
        let first = out.iter().position(within).unwrap_or(0);
        let end = out.iter().rposition(within).map_or(0, |last| last + 1);
        let active = first.min(end)..end;
        let Some(window) = out.get_mut(active.clone()) else {
            return 0..0;
        };
        for e in window.iter_mut() {
            let x = *e - smallest;
            let v = kernel_exp::exp_neg(x);
            *e = if x > CUTOFF { 0.0 } else { v };
        }
        // The nearest kernel contributes exp(0) = 1, so `sum >= 1` whenever n > 0.
        let sum: f32 = window.iter().sum();
        let inv = 1.0 / sum;
        for e in window.iter_mut() {
            *e *= inv;
        }
        active
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centers_span_the_movement_and_decrease() {
        let b = Basis::<31>::new(31, 25.0 / 3.0);
        let c = b.centers();
        assert_eq!(c.len(), 31);
        assert_eq!(c[0], 1.0);
        assert!((c[30] - (-25.0f32 / 6.0).exp()).abs() < 1e-6);
        assert!(c.windows(2).all(|w| w[1] < w[0]));
        assert_eq!(b.widths()[30], b.widths()[29]);
    }

    #[test]
    fn activations_are_normalized_everywhere_even_past_the_last_center() {
        let b = Basis::<128>::new(128, 25.0 / 3.0);
        let mut psi = [0.0; 128];
        for z in [1.0, 0.5, 0.1, 0.0156, 1e-3, 1e-9, 0.0] {
            let active = b.activations(z, &mut psi);
            assert!(psi[..active.start]
                .iter()
                .chain(&psi[active.end..])
                .all(|&p| p == 0.0));
            let sum: f32 = psi.iter().sum();
            assert!((sum - 1.0).abs() < 1e-5, "z = {z}: sum {sum}");
            assert!(psi.iter().all(|p| p.is_finite() && *p >= 0.0));
        }
    }

    #[test]
    fn the_nearest_kernel_dominates_at_its_center() {
        let b = Basis::<10>::new(10, 25.0 / 3.0);
        let mut psi = [0.0; 10];
        for i in 0..10 {
            b.activations(b.centers()[i], &mut psi);
            let argmax = (0..10).max_by(|&a, &c| psi[a].total_cmp(&psi[c])).unwrap();
            assert_eq!(argmax, i);
        }
    }

    #[test]
    fn invalid_lengths_give_an_empty_basis() {
        assert!(Basis::<8>::new(1, 8.0).is_empty());
        assert!(Basis::<8>::new(9, 8.0).is_empty());
    }
}
