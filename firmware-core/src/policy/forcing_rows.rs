//! The forcing sums `Σ_i ψ̂_i w_ki` of all of a policy's systems at once.
//!
//! A tick's dofs, and its expected systems, each take the dot product of the
//! same window of activations with their own weights. One system at a time
//! (as [`super::dot`] takes it), each sum is its own pass over the window,
//! and on a target with vectors each chunk of four products is then taken
//! apart again into the sequential sum. Stored kernel-major instead, one row
//! of every system's weight per kernel, a kernel's products for all the
//! systems are one vector multiplication and their sums one vector addition.
//! Each lane adds its system's products in kernel order, starting from
//! zero and never fused, so every lane has the bits of `dot` for its system.
//!
//! The rows are a copy that the policy keeps beside its parameters, written
//! whenever they are (`Policy::new` and `Policy::load`). On a target without
//! vectors, where the copy would be RAM spent for nothing (the Cortex-M4F
//! runs one instruction after another), there is no copy and the sums are
//! taken one system at a time.

use core::ops::Range;

use crate::params::DofParams;

// The rows exist exactly where the tick has vectors: the two spellings of
// that set of targets stay one.
const _: () =
    assert!(crate::basis::VECTOR == cfg!(any(target_arch = "x86_64", target_arch = "aarch64")));

/// The weights of `K` systems of `N` kernels, one row of the `K` systems'
/// weights per kernel, on a target with vectors (those of
/// [`crate::basis::VECTOR`]); nothing elsewhere.
#[derive(Debug, Clone)]
pub(crate) struct ForcingRows<const K: usize, const N: usize> {
    #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
    rows: [[f32; K]; N],
}

impl<const K: usize, const N: usize> ForcingRows<K, N> {
    /// Rows of zeros.
    pub(crate) const fn new() -> Self {
        Self {
            #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
            rows: [[0.0; K]; N],
        }
    }

    /// The rows of the first `kernels` kernels of `systems`, whose weights
    /// past their shape are zero (as a policy keeps its parameters): the
    /// tick's window never reaches past `kernels`.
    #[inline]
    pub(crate) fn assign(&mut self, systems: &[DofParams<N>; K], kernels: usize) {
        #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
        for (i, row) in self.rows.iter_mut().enumerate().take(kernels) {
            for (w, system) in row.iter_mut().zip(systems) {
                *w = system.weights.get(i).copied().unwrap_or(0.0);
            }
        }
        #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
        let _ = (systems, kernels);
    }

    /// `Σ_i psi[i] · w_k[active.start + i]` into `out[k]` for the first
    /// `systems` of the systems the rows were assigned from, each with the
    /// bits of [`super::dot`] over its weights in `active`, the entries past
    /// `systems` meaning nothing; `true` when so written. `false`, with `out`
    /// untouched, on a target without the rows and for a single system,
    /// whose sum `dot` takes with less work than a lane: the caller then
    /// takes each system's `dot`.
    #[inline(always)]
    pub(crate) fn sums_into(
        &self,
        active: Range<usize>,
        psi: &[f32],
        systems: usize,
        out: &mut [f32; K],
    ) -> bool {
        #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
        {
            if systems > 1 {
                let rows = self.rows.get(active).unwrap_or(&[]);
                if systems <= 4 {
                    if let Some(lanes) = out.first_chunk_mut::<4>() {
                        sums_on_lanes(rows, psi, lanes);
                        return true;
                    }
                }
                sums_on_lanes(rows, psi, out);
                return true;
            }
        }
        #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
        let _ = (active, psi, systems, out);
        false
    }
}

/// The sums of the first `L` lanes of `rows` weighted by `psi`, `L` a
/// compile-time lane count: a kernel's products are one vector
/// multiplication, added to the sums in kernel order.
#[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
#[inline(always)]
fn sums_on_lanes<const K: usize, const L: usize>(
    rows: &[[f32; K]],
    psi: &[f32],
    out: &mut [f32; L],
) {
    let mut sums = [0.0f32; L];
    for (&p, row) in psi.iter().zip(rows) {
        let Some(row) = row.first_chunk::<L>() else {
            break;
        };
        for (sum, &w) in sums.iter_mut().zip(row) {
            *sum += p * w;
        }
    }
    *out = sums;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Systems with weights of every sign and a wide range of magnitudes,
    /// so that the order of the additions shows in the bits.
    fn systems<const K: usize, const N: usize>(seed: u32) -> [DofParams<N>; K] {
        let mut next = crate::test_values::wide_range(seed, [1.0e-3, 1.0, 3.0e2, 7.0e4]);
        let mut systems = [DofParams::ZERO; K];
        for system in &mut systems {
            for w in &mut system.weights {
                *w = next();
            }
        }
        systems
    }

    #[test]
    fn every_lane_has_the_bits_of_its_systems_dot_product() {
        const K: usize = 8;
        const N: usize = 40;
        for seed in 0..40u32 {
            let params = systems::<K, N>(seed);
            let mut rows = ForcingRows::<K, N>::new();
            rows.assign(&params, N);
            let psi_all: [f32; N] = core::array::from_fn(|i| {
                let x = (i as f32 - seed as f32 % 13.0) * 0.37;
                1.0 / (1.0 + x * x)
            });
            for systems_used in 1..=K {
                for start in [0usize, 1, 3, 7, 20] {
                    for len in [0usize, 1, 2, 5, 8, 13, 19] {
                        let active = start..(start + len).min(N);
                        let psi = &psi_all[active.clone()];
                        let mut out = [f32::NAN; K];
                        if !rows.sums_into(active.clone(), psi, systems_used, &mut out) {
                            assert!(systems_used == 1 || !crate::basis::VECTOR);
                            continue;
                        }
                        for (k, (o, p)) in out.iter().zip(&params).enumerate().take(systems_used) {
                            let expected = super::super::dot(psi, &p.weights[active.clone()]);
                            assert_eq!(
                                o.to_bits(),
                                expected.to_bits(),
                                "seed {seed}, {systems_used} systems, system {k}, window {active:?}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_rows_follow_new_weights() {
        const K: usize = 4;
        const N: usize = 12;
        let mut rows = ForcingRows::<K, N>::new();
        let first = systems::<K, N>(1);
        rows.assign(&first, N);
        let second = systems::<K, N>(2);
        rows.assign(&second, N);
        let psi = [0.25f32; N];
        let mut out = [0.0; K];
        let written = rows.sums_into(0..N, &psi, K, &mut out);
        assert_eq!(written, crate::basis::VECTOR);
        if !written {
            return;
        }
        for (o, p) in out.iter().zip(&second) {
            assert_eq!(o.to_bits(), super::super::dot(&psi, &p.weights).to_bits());
        }
    }
}
