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
    /// were or, within the chunks of four that hold the range, overwritten
    /// with values that mean nothing. Only the kernels from the first to the
    /// last whose shifted exponent is within [`CUTOFF`] are evaluated (about seven whatever the
    /// count, see the module docs).
    ///
    /// Two implementations with the same bits (tested against each other):
    /// on a target with vectors (`VECTOR`) every pass runs over
    /// fixed-width chunks of four kernels with no dependency between their
    /// lanes, so it compiles to vector instructions without bounds checks:
    /// the exponents and their smallest (exact in any order), the window's
    /// bounds from one bit per kernel, and the window's exponentials. On a
    /// scalar FPU (the Cortex-M4F) the chunks only add copies, and plain
    /// loops with one scan each are cheaper. Either way the sum stays a
    /// sequential pass in index order.
    #[inline]
    pub fn active_activations(&self, z: f32, out: &mut [f32; N]) -> Range<usize> {
        if VECTOR {
            self.chunked(z, out)
        } else {
            self.plain(z, out)
        }
    }

    /// [`Basis::active_activations`] of this basis into `out` and of
    /// `other` into `other_out`, at one phase: the same ranges and bits as
    /// the two calls one after the other.
    ///
    /// On a target with vectors the two bases' passes alternate (both
    /// exponents, both windows, then each one's exponentials and sum), so
    /// that the processor runs the two independent chains side by side: one
    /// basis's passes are each waiting on the one before, and in sequence
    /// the second basis's would start only once the first's had nearly
    /// retired (a basis is a few hundred instructions, about as many as an
    /// out-of-order core keeps in flight). A coupled policy computes its
    /// shape and coupling bases this way. On a scalar FPU, which runs one
    /// instruction after the other, they are the two calls.
    #[inline]
    pub fn active_activations_with<const M: usize>(
        &self,
        other: &Basis<M>,
        z: f32,
        out: &mut [f32; N],
        other_out: &mut [f32; M],
    ) -> (Range<usize>, Range<usize>) {
        if !VECTOR {
            return (
                self.active_activations(z, out),
                other.active_activations(z, other_out),
            );
        }
        let Some((centers, widths, out)) = self.kernels(out) else {
            return (0..0, other.chunked(z, other_out));
        };
        let Some((other_centers, other_widths, other_out)) = other.kernels(other_out) else {
            return (chunked_in(z, centers, widths, out), 0..0);
        };
        let smallest = exponents(z, centers, widths, out);
        let other_smallest = exponents(z, other_centers, other_widths, other_out);
        let active = window(out, smallest);
        let other_active = window(other_out, other_smallest);
        normalized_block(out, &active, smallest);
        normalized_block(other_out, &other_active, other_smallest);
        (active, other_active)
    }

    /// The basis's centers and widths and the first `len` entries of `out`
    /// (`None` only if `len` exceeded the capacity, which `new` prevents).
    #[inline(always)]
    fn kernels<'a>(
        &'a self,
        out: &'a mut [f32; N],
    ) -> Option<(&'a [f32], &'a [f32], &'a mut [f32])> {
        let n = self.len;
        Some((
            self.centers.get(..n)?,
            self.widths.get(..n)?,
            out.get_mut(..n)?,
        ))
    }

    /// [`Basis::active_activations`] in chunks of four kernels.
    #[inline(always)]
    fn chunked(&self, z: f32, out: &mut [f32; N]) -> Range<usize> {
        let Some((centers, widths, out)) = self.kernels(out) else {
            return 0..0;
        };
        chunked_in(z, centers, widths, out)
    }

    /// [`Basis::active_activations`] in plain loops.
    #[inline(always)]
    fn plain(&self, z: f32, out: &mut [f32; N]) -> Range<usize> {
        let Some((centers, widths, out)) = self.kernels(out) else {
            return 0..0;
        };
        for ((e, &c), &h) in out.iter_mut().zip(centers).zip(widths) {
            let d = z - c;
            *e = h * (d * d);
        }
        let smallest = out.iter().fold(f32::INFINITY, |m, &e| smaller(e, m));
        let within = |e: &f32| *e - smallest <= CUTOFF;
        let first = out.iter().position(within).unwrap_or(0);
        let end = out.iter().rposition(within).map_or(0, |last| last + 1);
        let active = first.min(end)..end;
        let Some(window) = out.get_mut(active.clone()) else {
            return 0..0;
        };
        for e in window.iter_mut() {
            *e = activation(*e, smallest);
        }
        let sum: f32 = window.iter().sum();
        let inv = 1.0 / sum;
        for e in window.iter_mut() {
            *e *= inv;
        }
        active
    }
}

/// Whether this target has vector instructions for `f32` that the
/// compiler uses by default (x86-64's SSE2, AArch64's NEON): the basis and
/// the tick's forcing term then work four kernels at a time. Not on a
/// scalar FPU such as the Cortex-M4F's, where a chunk's copies and every
/// padding lane cost as much as real work.
pub(crate) const VECTOR: bool = cfg!(any(target_arch = "x86_64", target_arch = "aarch64"));

/// The chunked passes over one basis's kernels (`centers`, `widths`, and
/// `out` of one length).
#[inline(always)]
fn chunked_in(z: f32, centers: &[f32], widths: &[f32], out: &mut [f32]) -> Range<usize> {
    let smallest = exponents(z, centers, widths, out);
    let active = window(out, smallest);
    normalized_block(out, &active, smallest);
    active
}

/// The window's activations from its exponents, normalised, in place.
///
/// Computed over the whole chunks that hold the window ([`block`]): the
/// exponents were stored a chunk at a time, and a load of four that
/// straddled two of those stores (a window starting inside a chunk) could
/// not take its value from them and would wait until they reached the
/// cache. The block's entries outside the window get values too, which
/// no caller reads (the window's are the same either way).
#[inline(always)]
fn normalized_block(out: &mut [f32], active: &Range<usize>, smallest: f32) {
    let block = block(active, out.len());
    let Some(values) = out.get_mut(block.clone()) else {
        return;
    };
    shifted_exponentials(values, smallest);
    // The nearest kernel contributes exp(0) = 1, so `sum >= 1` whenever n > 0.
    let sum: f32 = out.get(active.clone()).unwrap_or(&[]).iter().sum();
    if let Some(values) = out.get_mut(block) {
        scale(values, 1.0 / sum);
    }
}

/// The whole chunks of [`LANES`] kernels that hold `window`, the last cut
/// at `len` (`window` within `..len`).
#[inline(always)]
fn block(window: &Range<usize>, len: usize) -> Range<usize> {
    let start = window.start - window.start % LANES;
    let end = window.end.div_ceil(LANES).saturating_mul(LANES).min(len);
    start.min(end)..end
}

/// The activation of a kernel of exponent `e` before normalisation:
/// `e^{−(e − smallest)}`, zero beyond [`CUTOFF`].
#[inline(always)]
fn activation(e: f32, smallest: f32) -> f32 {
    let x = e - smallest;
    let v = kernel_exp::exp_neg(x);
    if x > CUTOFF {
        0.0
    } else {
        v
    }
}

/// Kernels per chunk of the basis's passes: one SSE vector (the x86-64
/// baseline); on a target without vectors the chunk's loops are unrolled.
/// Measured against 8: fewer instructions for every benchmark shape, the
/// windows being short and the chunks' lane-wise results folded at the end.
const LANES: usize = 4;

/// `min` as the comparison `if <`: one instruction, and exact for the
/// exponents, which are never NaN but for degenerate widths (then the NaN
/// is skipped, as the plain fold skipped it).
#[inline(always)]
fn smaller(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// A chunk of `LANES` kernels as an array (the chunk iterators give slices
/// of exactly that length, so this never fails and compiles to nothing).
#[inline(always)]
fn lanes(chunk: &[f32]) -> [f32; LANES] {
    let mut a = [0.0; LANES];
    a.copy_from_slice(chunk.get(..LANES).unwrap_or(&[0.0; LANES]));
    a
}

/// Writes `h_i (z − c_i)²` into `out` and returns the smallest.
#[inline(always)]
fn exponents(z: f32, centers: &[f32], widths: &[f32], out: &mut [f32]) -> f32 {
    let mut smallest = [f32::INFINITY; LANES];
    let mut o = out.chunks_exact_mut(LANES);
    let mut c = centers.chunks_exact(LANES);
    let mut h = widths.chunks_exact(LANES);
    for ((o, c), h) in (&mut o).zip(&mut c).zip(&mut h) {
        let (c, h) = (lanes(c), lanes(h));
        let mut e = [0.0; LANES];
        for (((e, &c), &h), m) in e.iter_mut().zip(&c).zip(&h).zip(&mut smallest) {
            let d = z - c;
            *e = h * (d * d);
            *m = smaller(*e, *m);
        }
        o.copy_from_slice(&e);
    }
    let tail = o
        .into_remainder()
        .iter_mut()
        .zip(c.remainder())
        .zip(h.remainder());
    for (((o, &c), &h), m) in tail.zip(smallest.iter_mut()) {
        let d = z - c;
        let e = h * (d * d);
        *o = e;
        *m = smaller(e, *m);
    }
    smallest.iter().fold(f32::INFINITY, |m, &e| smaller(e, m))
}

/// The kernels from the first to the last whose exponent is within
/// [`CUTOFF`] of `smallest` (the test of the plain scans, `e − smallest ≤
/// CUTOFF`), found from one bit per kernel rather than by scanning.
#[inline(always)]
fn window(exponents: &[f32], smallest: f32) -> Range<usize> {
    let (mut first, mut end) = (None, 0);
    let mut base = 0;
    let mut mark = |bits: u32, base: usize| {
        if bits != 0 {
            if first.is_none() {
                first = Some(base + bits.trailing_zeros() as usize);
            }
            end = base + (u32::BITS - bits.leading_zeros()) as usize;
        }
    };
    let mut chunks = exponents.chunks_exact(LANES);
    for chunk in &mut chunks {
        let mut bits = 0u32;
        for (i, &e) in lanes(chunk).iter().enumerate() {
            bits |= u32::from(e - smallest <= CUTOFF) << i;
        }
        mark(bits, base);
        base += LANES;
    }
    let mut bits = 0u32;
    for (i, &e) in chunks.remainder().iter().enumerate() {
        bits |= u32::from(e - smallest <= CUTOFF) << i;
    }
    mark(bits, base);
    let first = first.unwrap_or(0);
    first.min(end)..end
}

/// [`activation`] of every exponent in place, four at a time.
#[inline(always)]
fn shifted_exponentials(values: &mut [f32], smallest: f32) {
    let chunk = |e: &mut [f32; LANES]| {
        for e in e.iter_mut() {
            *e = activation(*e, smallest);
        }
    };
    let mut chunks = values.chunks_exact_mut(LANES);
    for c in &mut chunks {
        let mut e = lanes(c);
        chunk(&mut e);
        c.copy_from_slice(&e);
    }
    // The last, partial chunk as a whole one: a vector costs what one
    // scalar exponential does. Its padding (beyond CUTOFF) is dropped.
    let rest = chunks.into_remainder();
    // Lane by lane rather than `copy_from_slice`: a copy of a length
    // unknown at compile time is a call to `memcpy`.
    if !rest.is_empty() {
        let mut e = [f32::INFINITY; LANES];
        for (i, e) in e.iter_mut().enumerate() {
            if let Some(&r) = rest.get(i) {
                *e = r;
            }
        }
        chunk(&mut e);
        for (i, &e) in e.iter().enumerate() {
            if let Some(r) = rest.get_mut(i) {
                *r = e;
            }
        }
    }
}

/// Every entry times `factor`, a vector at a time.
#[inline(always)]
fn scale(values: &mut [f32], factor: f32) {
    let mut chunks = values.chunks_exact_mut(LANES);
    for c in &mut chunks {
        let mut v = lanes(c);
        for v in v.iter_mut() {
            *v *= factor;
        }
        c.copy_from_slice(&v);
    }
    for v in chunks.into_remainder() {
        *v *= factor;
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

    fn same_bits_as_plain<const N: usize>(len: usize, alpha_z: f32) {
        let b = Basis::<N>::new(len, alpha_z);
        let (mut fast, mut slow) = ([0.0; N], [0.0; N]);
        let mut z = 1.0f32;
        let phases = (0..4000).map(|_| {
            z -= 0.003 * z;
            z
        });
        for z in phases.chain([0.0, 1e-30, 1.5, -0.2, 0.5]) {
            let (a, s) = (b.chunked(z, &mut fast), b.plain(z, &mut slow));
            assert_eq!(a, s, "len {len}, z {z}");
            for (f, p) in fast[a].iter().zip(&slow[s]) {
                assert_eq!(f.to_bits(), p.to_bits(), "len {len}, z {z}");
            }
        }
    }

    #[test]
    fn the_chunked_passes_give_the_plain_loops_bits() {
        // Lengths below, at and between multiples of LANES, and the
        // benchmarks' 10, 13, 31.
        for len in [2, 3, 4, 5, 7, 8, 9, 10, 13, 16, 31, 32] {
            same_bits_as_plain::<32>(len, 25.0 / 3.0);
        }
        same_bits_as_plain::<10>(10, 25.0 / 3.0);
        same_bits_as_plain::<128>(128, 25.0 / 3.0);
        same_bits_as_plain::<128>(128, 1.0);
        // Degenerate widths (centers that round to one value): infinite and
        // NaN exponents take the plain loops' path too.
        same_bits_as_plain::<128>(128, 1e-9);
    }

    #[test]
    fn two_bases_at_once_give_the_two_calls_ranges_and_bits() {
        for (len, other_len) in [(31, 13), (10, 10), (2, 32), (128, 5), (7, 0), (0, 9)] {
            let b = Basis::<128>::new(len, 25.0 / 3.0);
            let o = Basis::<32>::new(other_len, 25.0 / 3.0);
            let (mut one, mut other) = ([0.0; 128], [0.0; 32]);
            let (mut both, mut both_other) = ([0.0; 128], [0.0; 32]);
            let mut z = 1.0f32;
            for _ in 0..3000 {
                z -= 0.002 * z;
                let a = b.active_activations(z, &mut one);
                let c = o.active_activations(z, &mut other);
                let (x, y) = b.active_activations_with(&o, z, &mut both, &mut both_other);
                assert_eq!((a.clone(), c.clone()), (x, y), "{len}, {other_len}, z {z}");
                let same = |p: &[f32], q: &[f32]| {
                    p.len() == q.len() && p.iter().zip(q).all(|(p, q)| p.to_bits() == q.to_bits())
                };
                assert!(same(&one[a.clone()], &both[a]), "z {z}");
                assert!(same(&other[c.clone()], &both_other[c]), "z {z}");
            }
        }
    }

    #[test]
    fn invalid_lengths_give_an_empty_basis() {
        assert!(Basis::<8>::new(1, 8.0).is_empty());
        assert!(Basis::<8>::new(9, 8.0).is_empty());
    }
}
