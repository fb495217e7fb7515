//! `libm::sincos` of two joint angles at once, with its bits in each lane.
//!
//! The arm's posture takes a sine and a cosine per joint and step, and
//! `libm::sincos` spends most of its time choosing how to reduce the angle.
//! A joint angle of the WAM stays within ±9π/4, where libm reduces by a
//! small multiple `n` of π/2 in three operations and then runs the same two
//! polynomial kernels whatever `n` is. So here each lane only picks its `n`
//! (integer compares on the angle's high word, libm's own thresholds), and
//! the reduction and the kernels run in lanes, operation for operation as
//! libm writes them (libm 0.2, `rem_pio2`, `k_sin`, `k_cos`, `sincos`:
//! FreeBSD's msun). An angle libm reduces any other way (a tiny one, one
//! next to a multiple of π/2 where it guards against cancellation, one past
//! 9π/4, infinity, NaN) sends the pair to `libm::sincos` lane by lane.

use wide::f64x2;

/// π/2's first 33 bits, and the rest of π/2 (libm's `PIO2_1`, `PIO2_1T`;
/// libm's constants are given here by their bits, as libm's comments give them).
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const PIO2_1T: f64 = f64::from_bits(0x3DD0_B461_1A62_6331);

/// `k_sin`'s polynomial (libm's `S1`–`S6`).
const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6);
const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5);
const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D);
const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB);
const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C);

/// `k_cos`'s polynomial (libm's `C1`–`C6`).
const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C);
const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177);
const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590);
const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD);
const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4);
const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4);

/// How libm's `sincos` takes an angle that it reduces by `n · π/2` with
/// `|n| ≤ 4`, or takes as it is (`n = 0`, `|x| ≤ π/4`).
#[derive(Clone, Copy)]
struct Quadrant {
    n: i32,
}

impl Quadrant {
    /// The angle's quadrant, or `None` for an angle libm takes another way.
    #[inline(always)]
    fn of(x: f64) -> Option<Self> {
        let ix = ((x.to_bits() >> 32) as u32) & 0x7fff_ffff;
        let negative = x.is_sign_negative();
        let signed = |n: i32| {
            Some(Self {
                n: if negative { -n } else { n },
            })
        };
        if ix <= 0x3fe9_21fb {
            // |x| ≲ π/4: as it is, unless so small that sin x is x.
            return if ix < 0x3e46_a09e {
                None
            } else {
                Some(Self { n: 0 })
            };
        }
        if ix <= 0x400f_6a7a {
            // |x| ≲ 5π/4; next to π/2 or π libm uses its medium reduction.
            if ix & 0xf_ffff == 0x9_21fb {
                return None;
            }
            return signed(if ix <= 0x4002_d97c { 1 } else { 2 });
        }
        if ix <= 0x401c_463b {
            // |x| ≲ 9π/4, apart from next to 3π/2 and 2π.
            if ix <= 0x4015_fdbc {
                return if ix == 0x4012_d97c { None } else { signed(3) };
            }
            return if ix == 0x4019_21fb { None } else { signed(4) };
        }
        None
    }
}

/// Each lane's `libm::sincos`. On `wide`'s vector (the lanes' own type
/// wraps it), whose `+ − ×` are the IEEE operations; nothing here negates
/// a vector (`wide`'s negation is `0 − x`; a sign flip is `x ^ −0.0`).
#[inline(always)]
pub(crate) fn sincos(x: f64x2) -> (f64x2, f64x2) {
    let [a, b] = x.to_array();
    match (Quadrant::of(a), Quadrant::of(b)) {
        (Some(qa), Some(qb)) => in_lanes(x, [qa, qb]),
        _ => {
            let ((sa, ca), (sb, cb)) = (libm::sincos(a), libm::sincos(b));
            (f64x2::new([sa, sb]), f64x2::new([ca, cb]))
        }
    }
}

/// The reduction and kernels in lanes, each lane's result then placed by
/// its quadrant.
#[inline(always)]
fn in_lanes(x: f64x2, q: [Quadrant; 2]) -> (f64x2, f64x2) {
    let splat = f64x2::splat;
    // libm: `z = x ∓ n·PIO2_1; y0 = z ∓ n·PIO2_1T; y1 = (z − y0) ∓ n·PIO2_1T`,
    // the sign by the angle's; `x + c` is `x − (−c)` bit for bit, and
    // `n · c` is the constant libm folds (exact for PIO2_1's 33 bits). For
    // `n = 0` this gives `y0 = x`, `y1 = +0`, what libm passes unreduced.
    let n = f64x2::new([f64::from(q[0].n), f64::from(q[1].n)]);
    let high = n * splat(PIO2_1);
    let low = n * splat(PIO2_1T);
    let z = x - high;
    let y0 = z - low;
    let y = (z - y0) - low;
    let x = y0;

    // k_sin(x, y, iy) and k_cos(x, y), shared terms once.
    let z = x * x;
    let w = z * z;
    let r = splat(S2) + z * (splat(S3) + z * splat(S4)) + z * w * (splat(S5) + z * splat(S6));
    let v = z * x;
    // `iy = 0` (unreduced) and `iy = 1` (reduced) round differently.
    let sin_unreduced = x + v * (splat(S1) + z * r);
    let sin_reduced = x - ((z * (splat(0.5) * y - v * r) - y) - v * splat(S1));
    let rc = z * (splat(C1) + z * (splat(C2) + z * splat(C3)))
        + w * w * (splat(C4) + z * (splat(C5) + z * splat(C6)));
    let hz = splat(0.5) * z;
    let w = splat(1.0) - hz;
    let cos = w + (((splat(1.0) - w) - hz) + (z * rc - x * y));

    if q[0].n == q[1].n {
        // Both lanes in one quadrant, as two rollouts of one swing mostly
        // are: placed as vectors (a flip of the sign bit is `-x`).
        let n = q[0].n;
        let s = if n == 0 { sin_unreduced } else { sin_reduced };
        let flip = |v: f64x2| v ^ splat(-0.0);
        return match n & 3 {
            0 => (s, cos),
            1 => (cos, flip(s)),
            2 => (flip(s), flip(cos)),
            _ => (flip(cos), s),
        };
    }
    let (unreduced, reduced, cos) = (
        sin_unreduced.to_array(),
        sin_reduced.to_array(),
        cos.to_array(),
    );
    let mut out = [(0.0, 0.0); 2];
    for l in 0..2 {
        let n = q[l].n;
        let s = if n == 0 { unreduced[l] } else { reduced[l] };
        let c = cos[l];
        out[l] = match n & 3 {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        };
    }
    (
        f64x2::new([out[0].0, out[1].0]),
        f64x2::new([out[0].1, out[1].1]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same_as_libm(a: f64, b: f64) {
        let (s, c) = sincos(f64x2::new([a, b]));
        let (sa, ca) = libm::sincos(a);
        let (sb, cb) = libm::sincos(b);
        let bits = |v: [f64; 2]| v.map(f64::to_bits);
        let nan_or = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
        let [s0, s1] = s.to_array();
        let [c0, c1] = c.to_array();
        assert!(
            nan_or(s0, sa) && nan_or(s1, sb) && nan_or(c0, ca) && nan_or(c1, cb),
            "{a:e} {b:e}: {:x?} {:x?} against {:x?} {:x?}",
            bits(s.to_array()),
            bits(c.to_array()),
            [sa.to_bits(), sb.to_bits()],
            [ca.to_bits(), cb.to_bits()]
        );
    }

    /// Every threshold libm's `sincos` and `rem_pio2` branch on, as a high
    /// word, with the angles around it: its first and last values, ± an ulp.
    fn around_thresholds() -> Vec<f64> {
        let highs: [u32; 11] = [
            0x3e46_a09e,
            0x3fe9_21fb,
            0x3fe9_21fc,
            0x3ff9_21fb,
            0x4002_d97c,
            0x4009_21fb,
            0x400f_6a7a,
            0x4012_d97c,
            0x4015_fdbc,
            0x4019_21fb,
            0x401c_463b,
        ];
        let mut v = Vec::new();
        for high in highs {
            for h in [high - 1, high, high + 1] {
                for low in [0u64, 1, 0x5444_2d18, 0xffff_fffe, 0xffff_ffff] {
                    let x = f64::from_bits((u64::from(h) << 32) | low);
                    for y in [x, x.next_down(), x.next_up()] {
                        v.push(y);
                        v.push(-y);
                    }
                }
            }
        }
        v
    }

    #[test]
    fn every_lane_has_the_bits_of_libm_around_its_thresholds() {
        let v = around_thresholds();
        for (i, &a) in v.iter().enumerate() {
            for &b in v.iter().skip(i % 7).step_by(7) {
                same_as_libm(a, b);
            }
        }
    }

    #[test]
    fn every_lane_has_the_bits_of_libm_over_the_joint_range_and_beyond() {
        // A dense sweep of ±3π (every reduction case and its fallbacks),
        // the special values, and random bits.
        let mut v: Vec<f64> = (-600_000..=600_000)
            .map(|k| f64::from(k) * (3.0 * core::f64::consts::PI / 600_000.0))
            .collect();
        v.extend([
            0.0,
            -0.0,
            1e-9,
            -3e-300,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1e6,
            -1e22,
            f64::MAX,
        ]);
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            v.push(f64::from_bits(x));
        }
        for (i, &a) in v.iter().enumerate() {
            same_as_libm(a, v[(i * 7919 + 13) % v.len()]);
        }
    }
}
