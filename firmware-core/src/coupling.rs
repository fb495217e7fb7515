//! Perceptual coupling (§3.3, eq. 3.13): the external observation, its
//! validation, and the deviation from the expected state that the gains act on.
//!
//! An observation is accepted only whole and only if every component is finite
//! and within [`OBSERVATION_LIMIT`]. When one is missing or rejected the coupling
//! term holds the *deviation* `(y − ȳ, ẏ − ȳ̇)` of the last accepted one, not its
//! raw value: the expected state keeps moving, so holding a raw position would
//! make the coupling grow for as long as vision is blind, while holding the
//! deviation keeps it at its last measured size. Before the first accepted
//! observation the deviation is zero, which is the uncoupled primitive.

/// Largest magnitude accepted in any observation component.
pub const OBSERVATION_LIMIT: f32 = 1.0e6;

/// What the core sees of the external variable `y` at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation<const E: usize> {
    /// Position `y`; only the policy's `ext_dims` first entries are read.
    pub position: [f32; E],
    /// Velocity `ẏ`; only the policy's `ext_dims` first entries are read.
    pub velocity: [f32; E],
}

impl<const E: usize> Observation<E> {
    /// An observation of `position` and `velocity`.
    pub const fn new(position: [f32; E], velocity: [f32; E]) -> Self {
        Self { position, velocity }
    }
}

/// How the coupling term was fed at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ObservationStatus {
    /// The policy has no coupling; observations are ignored.
    Uncoupled,
    /// The observation of this tick was accepted.
    Fresh,
    /// No observation has been accepted yet in this movement; the deviation is zero.
    NotYetSeen,
    /// This tick's observation was missing or rejected; the deviation of the
    /// last accepted one is held, `ticks` ticks old.
    Held {
        /// Ticks since the last accepted observation.
        ticks: u32,
        /// Whether this tick brought an observation that was rejected (as
        /// opposed to none at all).
        rejected: bool,
    },
}

/// The deviation the coupling gains act on, with the hold-last-valid rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Deviation<const E: usize> {
    pub(crate) position: [f32; E],
    pub(crate) velocity: [f32; E],
    seen: bool,
    age: u32,
}

impl<const E: usize> Deviation<E> {
    pub(crate) const fn new() -> Self {
        Self {
            position: [0.0; E],
            velocity: [0.0; E],
            seen: false,
            age: 0,
        }
    }

    /// Takes this tick's observation against the expected state `(ȳ, ȳ̇)` of
    /// the first `dims` dimensions.
    pub(crate) fn update(
        &mut self,
        observation: Option<&Observation<E>>,
        expected: &[f32; E],
        expected_velocity: &[f32; E],
        dims: usize,
    ) -> ObservationStatus {
        let accepted = observation
            .filter(|o| within_limit(&o.position, dims) & within_limit(&o.velocity, dims));
        match accepted {
            Some(o) => {
                let positions = self.position.iter_mut().zip(&o.position).zip(expected);
                let velocities = self.velocity.iter_mut().zip(&o.velocity);
                let dims = positions.zip(velocities.zip(expected_velocity)).take(dims);
                for (((d, &y), &ybar), ((dv, &yd), &ybard)) in dims {
                    *d = y - ybar;
                    *dv = yd - ybard;
                }
                self.seen = true;
                self.age = 0;
                ObservationStatus::Fresh
            }
            None if !self.seen => ObservationStatus::NotYetSeen,
            None => {
                self.age = self.age.saturating_add(1);
                ObservationStatus::Held {
                    ticks: self.age,
                    rejected: observation.is_some(),
                }
            }
        }
    }
}

/// Whether the first `dims` components are finite and within
/// [`OBSERVATION_LIMIT`]: one comparison each, since a NaN or an infinity
/// fails `|v| ≤ limit` too; all are compared, without an early exit.
#[inline(always)]
fn within_limit<const E: usize>(values: &[f32; E], dims: usize) -> bool {
    let mut ok = true;
    for v in values.iter().take(dims) {
        ok &= v.abs() <= OBSERVATION_LIMIT;
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_the_last_accepted_deviation() {
        let mut d = Deviation::<2>::new();
        let expected = [1.0, 2.0];
        let zero = [0.0, 0.0];
        assert_eq!(
            d.update(None, &expected, &zero, 2),
            ObservationStatus::NotYetSeen
        );
        assert_eq!(d.position, [0.0, 0.0]);
        let o = Observation::new([1.5, 2.0], [0.1, 0.0]);
        assert_eq!(
            d.update(Some(&o), &expected, &zero, 2),
            ObservationStatus::Fresh
        );
        assert_eq!(d.position, [0.5, 0.0]);
        let bad = Observation::new([f32::NAN, 2.0], [0.0, 0.0]);
        assert_eq!(
            d.update(Some(&bad), &[9.0, 9.0], &zero, 2),
            ObservationStatus::Held {
                ticks: 1,
                rejected: true
            }
        );
        assert_eq!(d.position, [0.5, 0.0]);
        assert_eq!(d.velocity, [0.1, 0.0]);
        assert_eq!(
            d.update(None, &expected, &zero, 2),
            ObservationStatus::Held {
                ticks: 2,
                rejected: false
            }
        );
    }

    #[test]
    fn rejects_huge_and_infinite_components_but_ignores_unused_ones() {
        let mut d = Deviation::<3>::new();
        let z = [0.0; 3];
        let huge = Observation::new([0.0, 2e6, 0.0], z);
        assert_eq!(
            d.update(Some(&huge), &z, &z, 3),
            ObservationStatus::NotYetSeen
        );
        let inf_vel = Observation::new(z, [f32::INFINITY, 0.0, 0.0]);
        assert_eq!(
            d.update(Some(&inf_vel), &z, &z, 3),
            ObservationStatus::NotYetSeen
        );
        let unused_nan = Observation::new([1.0, f32::NAN, f32::NAN], [1.0, f32::NAN, f32::NAN]);
        assert_eq!(
            d.update(Some(&unused_nan), &z, &z, 1),
            ObservationStatus::Fresh
        );
    }
}
