//! The exponential of the basis activations, `e^{−x}` for `0 ≤ x ≤ 40`.
//!
//! Every tick evaluates one Gaussian kernel per active basis function, so
//! this exponential is most of a tick's cost. The general-purpose `expf`
//! (libm) handles every `f32`, overflow, underflow and NaN, and divides; the
//! kernels need none of that: their shifted exponent `x` lies in
//! `[0, CUTOFF]` (see [`crate::basis`]), so the result lies in
//! `[e^{−40}, 1]`, always a normal `f32`.
//!
//! Method (Cody–Waite reduction, then a polynomial):
//!
//! 1. `n = round(x · log₂e)` (by adding and subtracting `1.5·2²³`, which
//!    rounds to nearest-even exactly), `r = (x − n·ln2_hi) − n·ln2_lo`, so
//!    `e^{−x} = 2^{−n} · e^{−r}` with `|r| ≤ ln2/2 (+ rounding)`. `ln2_hi`
//!    has its 9 lowest mantissa bits zero, so `n·ln2_hi` is exact for every
//!    `n ≤ 58`.
//! 2. `e^{−r}` by the degree-6 minimax polynomial of Cephes' `expf`
//!    (`1 + s + s² P(s)`, `s = −r`), evaluated by Horner's rule.
//! 3. `2^{−n}` built from its exponent bits.
//!
//! Only `f32` additions and multiplications (never fused: the crate forbids
//! `mul_add`), comparisons and integer bit operations, no branch: the same
//! bits on every IEEE-754 target, x86-64 and the Cortex-M4F alike, and the
//! same whichever math backend the crate is built with.
//!
//! Accuracy, measured over **every** `f32` in `[0, 40]` against `exp` in
//! `f64` (`tests/kernel_exp.rs`): the largest relative error is 8.1·10⁻⁸ (at
//! `x = 5.889397`), about 1.4 ulp; the test holds it below
//! [`MAX_RELATIVE_ERROR`]. Inputs outside `[0, 40]` are clamped into it (NaN to 0),
//! so the result is always a finite, positive, normal number.

/// The largest argument: the basis's [`crate::basis::CUTOFF`].
pub const MAX_ARGUMENT: f32 = 40.0;

/// The bound the exhaustive test holds [`exp_neg`]'s relative error to on
/// `[0, 40]` (measured: 8.1·10⁻⁸).
pub const MAX_RELATIVE_ERROR: f64 = 1.0e-7;

const LOG2_E: f32 = core::f32::consts::LOG2_E;
/// `ln 2` split: the high part (355/512, 9 zero low bits), the low part the rest.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;

// Cephes' `expf` coefficients, as the `f32`s they round to.
const P0: f32 = 1.987_569_1e-4;
const P1: f32 = 1.398_199_9e-3;
const P2: f32 = 8.333_452e-3;
const P3: f32 = 4.166_579_6e-2;
const P4: f32 = 1.666_666_6e-1;
const P5: f32 = 0.5;

/// `1.5 · 2²³`: added to a number of magnitude below `2²²`, it leaves that
/// number rounded to the nearest integer in the low mantissa bits.
const ROUNDER: f32 = 12_582_912.0;

/// `e^{−x}` for `x` in `[0, 40]` (clamped into it).
#[inline]
pub fn exp_neg(x: f32) -> f32 {
    // `max`/`min` with a NaN operand return the other one: NaN becomes 0
    // (`clamp` would keep it).
    let x = crate::math::min(crate::math::max(x, 0.0), MAX_ARGUMENT);
    // n = round(x log₂e) by the rounder (no float-to-integer conversion, so
    // the loops that call this vectorise): the sum's low bits are n.
    let shifted = x * LOG2_E + ROUNDER;
    let nf = shifted - ROUNDER;
    let n = shifted.to_bits().wrapping_sub(ROUNDER.to_bits());
    let s = -((x - nf * LN2_HI) - nf * LN2_LO);
    let p = ((((P0 * s + P1) * s + P2) * s + P3) * s + P4) * s + P5;
    let e = p * (s * s) + s + 1.0;
    // 0 ≤ n ≤ 58, so the biased exponent 127 − n is in [69, 127]: a normal number.
    let scale = f32::from_bits(127u32.wrapping_sub(n) << 23);
    e * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_exact_at_zero_and_monotone_on_a_grid() {
        assert_eq!(exp_neg(0.0), 1.0);
        let mut last = f32::INFINITY;
        for i in 0..=40_000 {
            let v = exp_neg(i as f32 * 1e-3);
            assert!(v <= last && v > 0.0, "at {i}");
            last = v;
        }
    }

    #[test]
    fn out_of_range_inputs_are_clamped() {
        assert_eq!(exp_neg(-3.0), 1.0);
        assert_eq!(exp_neg(f32::NAN), 1.0);
        assert_eq!(exp_neg(1e9), exp_neg(MAX_ARGUMENT));
        assert!(exp_neg(f32::INFINITY).is_normal());
    }
}
