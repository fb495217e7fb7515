//! The scalar the arm's dynamics run in: one rollout's `f64`, or two
//! rollouts side by side in the two lanes of an [`F64x2`].
//!
//! The realistic plant's recursions are chains from link to link of small
//! 3-vector operations, which one rollout's arithmetic cannot fill a vector
//! unit with; two independent rollouts can, one per lane, doing both in the
//! time of one. Every lane operation is the IEEE `f64` operation of the
//! scalar code (`+ − × ÷` and `√`, round to nearest, never fused, negation
//! as a sign flip), and the code is the same generic code for both, so each
//! lane holds the bits of its rollout run alone (tested, `arm_drive`).

use core::fmt::Debug;
use core::ops::{Add, Div, Mul, Neg, Sub};

/// A scalar of the dynamics: `f64`, or two rollouts' `f64`s in lanes.
pub(crate) trait Lane:
    Copy
    + Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Lanes.
    const LANES: usize;
    /// Zero in every lane.
    const ZERO: Self;
    /// One in every lane.
    const ONE: Self;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Each lane's sine and cosine, with the bits of `libm::sincos`.
    fn sincos(self) -> (Self, Self);
    /// Each lane's square root (correctly rounded, as `f64::sqrt`).
    fn sqrt(self) -> Self;
    /// Whether every lane is positive and finite.
    fn all_positive_finite(self) -> bool;
    /// Lane `l` (the last for `l` past it).
    fn lane(self, l: usize) -> f64;
    /// The value whose lane `l` is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
}

impl Lane for f64 {
    const LANES: usize = 1;
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }

    #[inline(always)]
    fn sincos(self) -> (Self, Self) {
        libm::sincos(self)
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }

    #[inline(always)]
    fn all_positive_finite(self) -> bool {
        self > 0.0 && self.is_finite()
    }

    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }

    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
}

/// Two rollouts' `f64`s, one per lane: a vector register where the target
/// has one (x86-64's SSE2, AArch64's NEON, through `wide`), two `f64`s
/// otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub(crate) struct F64x2(wide::f64x2);

impl F64x2 {
    /// The two lanes `[a, b]`.
    #[inline(always)]
    pub(crate) fn new(lanes: [f64; 2]) -> Self {
        Self(wide::f64x2::new(lanes))
    }

    /// The two lanes.
    #[inline(always)]
    pub(crate) fn lanes(self) -> [f64; 2] {
        self.0.to_array()
    }
}

impl Add for F64x2 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self(self.0 + o.0)
    }
}

impl Sub for F64x2 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self(self.0 - o.0)
    }
}

impl Mul for F64x2 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self(self.0 * o.0)
    }
}

impl Div for F64x2 {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        Self(self.0 / o.0)
    }
}

impl Neg for F64x2 {
    type Output = Self;
    /// The sign bit flipped, as `f64`'s negation (`wide`'s is `0 − x`,
    /// which turns `+0.0` into `+0.0`).
    #[inline(always)]
    fn neg(self) -> Self {
        Self(self.0 ^ wide::f64x2::splat(-0.0))
    }
}

impl Lane for F64x2 {
    const LANES: usize = 2;
    const ZERO: Self = Self(wide::f64x2::ZERO);
    const ONE: Self = Self(wide::f64x2::ONE);

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self(wide::f64x2::splat(x))
    }

    #[inline(always)]
    fn sincos(self) -> (Self, Self) {
        let (s, c) = super::lane_sincos::sincos(self.0);
        (Self(s), Self(c))
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        Self(self.0.sqrt())
    }

    #[inline(always)]
    fn all_positive_finite(self) -> bool {
        use wide::{CmpGt, CmpLt};
        // Both compares are ordered (false for NaN): `0 < x < ∞` in each
        // lane, without taking the lanes apart.
        let within =
            self.0.cmp_gt(wide::f64x2::ZERO) & self.0.cmp_lt(wide::f64x2::splat(f64::INFINITY));
        within.move_mask() == 0b11
    }

    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        let [a, b] = self.lanes();
        if l == 0 {
            a
        } else {
            b
        }
    }

    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        Self::new([f(0), f(1)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values whose operations reach every IEEE case the scalar code can:
    /// signed zeros, subnormals, infinities, NaN, rounding ties.
    fn values() -> Vec<f64> {
        let mut v = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            -5e-324,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1.0 + f64::EPSILON,
            0.1,
            3.0,
            1e300,
            -7.25e-310,
        ];
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..200 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            v.push(f64::from_bits(x));
            v.push((x >> 11) as f64 / (1u64 << 40) as f64 - 4096.0);
        }
        v
    }

    #[test]
    fn each_lane_has_the_bits_of_the_scalar_operation() {
        let same = |lane: F64x2, a: f64, b: f64| {
            let [x, y] = lane.lanes();
            assert!(x.to_bits() == a.to_bits() || (x.is_nan() && a.is_nan()));
            assert!(y.to_bits() == b.to_bits() || (y.is_nan() && b.is_nan()));
        };
        let v = values();
        for (i, &a) in v.iter().enumerate() {
            let b = v[(i * 7 + 3) % v.len()];
            for &c in v.iter().step_by(5) {
                let (x, y) = (F64x2::new([a, c]), F64x2::new([b, a]));
                same(x + y, a + b, c + a);
                same(x - y, a - b, c - a);
                same(x * y, a * b, c * a);
                same(x / y, a / b, c / a);
                same(-x, -a, -c);
                same(x.sqrt(), a.sqrt(), c.sqrt());
                let ((s, co), (sa, ca), (sc, cc)) = (x.sincos(), a.sincos(), c.sincos());
                same(s, sa, sc);
                same(co, ca, cc);
                assert_eq!(
                    x.all_positive_finite(),
                    a.all_positive_finite() && c.all_positive_finite()
                );
            }
        }
        same(F64x2::ZERO, 0.0, 0.0);
        same(F64x2::ONE, 1.0, 1.0);
        same(F64x2::splat(-0.0), -0.0, -0.0);
    }
}
