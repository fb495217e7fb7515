//! The canonical system (§3.1): the phase `z` that drives every degree of freedom.
//!
//! `ż = −τ α_z z`, integrated by explicit Euler rather than evaluated in closed
//! form, so the phase can later be slowed or held by feedback without a jump.

/// The phase of a movement, from 1 at the start decaying towards 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CanonicalSystem {
    z: f32,
}

impl CanonicalSystem {
    /// A phase at the start of a movement.
    pub const fn new() -> Self {
        Self { z: 1.0 }
    }

    /// A phase of `z`, where a movement's phase already is (a table built
    /// in parts goes on from its last tick's).
    pub(crate) const fn at(z: f32) -> Self {
        Self { z }
    }

    /// The current phase.
    pub const fn phase(&self) -> f32 {
        self.z
    }

    /// Back to the start of a movement.
    pub fn reset(&mut self) {
        self.z = 1.0;
    }

    /// Advances by one step; `dt_tau` is `Δt·τ`, the only way time enters.
    #[inline]
    pub fn step(&mut self, dt_tau: f32, alpha_z: f32) {
        self.z -= dt_tau * (alpha_z * self.z);
    }
}

impl Default for CanonicalSystem {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decays_monotonically_towards_zero() {
        let mut c = CanonicalSystem::new();
        let mut last = c.phase();
        for _ in 0..5000 {
            c.step(0.002 * 0.5, 25.0 / 3.0);
            assert!(c.phase() < last && c.phase() > 0.0);
            last = c.phase();
        }
        assert!(last < 1e-8);
    }
}
