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
        let coarse = cfg!(feature = "micromath");
        for i in 1..200 {
            let x = i as f32 * 0.05;
            let xf = x as f64;
            assert!((super::ln(x) as f64 - xf.ln()).abs() < if coarse { 1e-2 } else { 1e-6 });
            assert!(
                ((super::sqrt(x) as f64 - xf.sqrt()) / xf.sqrt()).abs()
                    < if coarse { 6e-2 } else { 1e-7 }
            );
            assert!((super::cos(x) as f64 - xf.cos()).abs() < if coarse { 1e-2 } else { 1e-6 });
        }
    }
}
