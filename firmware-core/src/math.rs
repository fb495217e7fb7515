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
}
