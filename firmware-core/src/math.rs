//! The one math backend of the core.
//!
//! Every transcendental function the core needs is called here and only here,
//! by explicit path, never by method syntax: on a host with `std` in scope
//! `x.exp()` silently resolves to the platform's libm, on the target to
//! micromath, and the two differ in the last bits or worse. The default is
//! `libm` (a pure-Rust port of musl's libm, the same bits on every platform);
//! the `micromath` feature swaps in micromath's approximations. The crate docs
//! give the measurements behind that default.

/// Name of the backend this build uses, for reports and logs.
#[cfg(not(feature = "micromath"))]
pub const BACKEND: &str = "libm";
/// Name of the backend this build uses, for reports and logs.
#[cfg(feature = "micromath")]
pub const BACKEND: &str = "micromath";

/// `e^x`.
#[inline]
#[allow(clippy::disallowed_methods)]
pub fn exp(x: f32) -> f32 {
    #[cfg(not(feature = "micromath"))]
    {
        libm::expf(x)
    }
    #[cfg(feature = "micromath")]
    {
        micromath::F32Ext::exp(x)
    }
}

/// The correctly rounded square root, with either backend. IEEE 754
/// rounds `sqrt` exactly, so libm's gives the same bits on every platform;
/// for the limits' braking speed ([`crate::limits`]), where micromath's 6 %
/// error would be an overshoot past a position bound rather than noise.
#[inline]
#[allow(clippy::disallowed_methods)]
pub fn sqrt_exact(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// Natural logarithm.
#[inline]
#[allow(clippy::disallowed_methods)]
pub fn ln(x: f32) -> f32 {
    #[cfg(not(feature = "micromath"))]
    {
        libm::logf(x)
    }
    #[cfg(feature = "micromath")]
    {
        micromath::F32Ext::ln(x)
    }
}

/// Square root.
#[inline]
#[allow(clippy::disallowed_methods)]
pub fn sqrt(x: f32) -> f32 {
    #[cfg(not(feature = "micromath"))]
    {
        libm::sqrtf(x)
    }
    #[cfg(feature = "micromath")]
    {
        micromath::F32Ext::sqrt(x)
    }
}

/// Cosine.
#[inline]
#[allow(clippy::disallowed_methods)]
pub fn cos(x: f32) -> f32 {
    #[cfg(not(feature = "micromath"))]
    {
        libm::cosf(x)
    }
    #[cfg(feature = "micromath")]
    {
        micromath::F32Ext::cos(x)
    }
}

/// The larger of `x` and `y`, as the Cortex-M4F's `fmaxf` gives it: `y`
/// when `x < y` or `x` is NaN, else `x` (so equal values, `±0` among them,
/// give `x`).
///
/// Written as comparisons rather than `f32::max`, which a target without a
/// `max` instruction (the Cortex-M4F) calls as a function: each kernel's
/// exponential clamps its argument with one of each. Inlined, with the same
/// result there and the same on every target. (The joint limits keep
/// `f32::max`/`min`: inlined there, the dozen clamps per dof cost more flash
/// than the secured firmware has for 20 fewer instructions a tick.)
#[inline]
pub fn max(x: f32, y: f32) -> f32 {
    if x < y || x.is_nan() {
        y
    } else {
        x
    }
}

/// The smaller of `x` and `y`, as the Cortex-M4F's `fminf` gives it: `x`
/// when `x < y` or `y` is NaN, else `y` (so equal values give `y`). See
/// [`max`].
#[inline]
pub fn min(x: f32, y: f32) -> f32 {
    if x < y || y.is_nan() {
        x
    } else {
        y
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn exp_is_close_to_reference() {
        for i in -40..=10 {
            let x = i as f32 * 0.5;
            let reference = (x as f64).exp();
            let rel = ((super::exp(x) as f64 - reference) / reference).abs();
            let bound = if cfg!(feature = "micromath") {
                5e-3
            } else {
                2e-7
            };
            assert!(rel < bound, "exp({x}) relative error {rel}");
        }
    }

    #[test]
    fn ln_sqrt_cos_are_close_to_reference() {
        // micromath's documented accuracy is far coarser than libm's.
        let (ln_bound, sqrt_bound, cos_bound) = if cfg!(feature = "micromath") {
            (0.15, 7e-2, 2e-2)
        } else {
            (1e-6, 1e-7, 1e-6)
        };
        let (mut ln_err, mut sqrt_err, mut cos_err) = (0.0f64, 0.0f64, 0.0f64);
        for i in 1..200 {
            let x = i as f32 * 0.05;
            let xf = x as f64;
            ln_err = ln_err.max((super::ln(x) as f64 - xf.ln()).abs());
            sqrt_err = sqrt_err.max(((super::sqrt(x) as f64 - xf.sqrt()) / xf.sqrt()).abs());
            cos_err = cos_err.max((super::cos(x) as f64 - xf.cos()).abs());
        }
        assert!(ln_err < ln_bound, "ln error {ln_err}");
        assert!(sqrt_err < sqrt_bound, "sqrt error {sqrt_err}");
        assert!(cos_err < cos_bound, "cos error {cos_err}");
    }

    #[test]
    fn max_and_min_are_the_comparisons_of_fmaxf_and_fminf() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1.0e-45,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            40.0,
        ];
        for &x in &specials {
            for &y in &specials {
                let (mx, mn) = (super::max(x, y), super::min(x, y));
                if x.is_nan() || y.is_nan() {
                    let other = if x.is_nan() { y } else { x };
                    assert_eq!(mx.to_bits(), other.to_bits(), "max({x}, {y})");
                    assert_eq!(mn.to_bits(), other.to_bits(), "min({x}, {y})");
                } else if x == y {
                    assert_eq!(mx.to_bits(), x.to_bits(), "max({x}, {y})");
                    assert_eq!(mn.to_bits(), y.to_bits(), "min({x}, {y})");
                } else {
                    assert_eq!(mx.to_bits(), x.max(y).to_bits(), "max({x}, {y})");
                    assert_eq!(mn.to_bits(), x.min(y).to_bits(), "min({x}, {y})");
                }
            }
        }
    }
}
