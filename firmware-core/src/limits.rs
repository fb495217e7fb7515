//! Per-joint safety limits on what the core commands.
//!
//! Every command leaves the core through [`JointLimits::admits`] and
//! [`JointLimits::clamp`]: a position
//! outside `[min, max]`, a speed above `max_velocity` or an acceleration
//! above `max_acceleration` is either clamped (and counted) or turns the
//! controller to fault, as [`LimitAction`] says; a non-finite value can never
//! pass, it becomes the limit-clamped hold of the last safe position.

use crate::transform::DesiredState;

/// What to do when a command is out of its limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LimitAction {
    /// Clamp into the limits and count it.
    Clamp,
    /// Stop the rollout with a fault.
    Fault,
}

/// Limits of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointLimits {
    /// Lowest position.
    pub min: f32,
    /// Highest position.
    pub max: f32,
    /// Largest speed.
    pub max_velocity: f32,
    /// Largest acceleration magnitude.
    pub max_acceleration: f32,
}

impl JointLimits {
    /// Limits that allow anything finite.
    pub const UNLIMITED: Self = Self {
        min: f32::MIN,
        max: f32::MAX,
        max_velocity: f32::MAX,
        max_acceleration: f32::MAX,
    };

    /// Whether `d` is within the limits (and finite).
    pub fn admits(&self, d: &DesiredState) -> bool {
        d.position.is_finite()
            && d.velocity.is_finite()
            && d.acceleration.is_finite()
            && d.position >= self.min
            && d.position <= self.max
            && d.velocity.abs() <= self.max_velocity
            && d.acceleration.abs() <= self.max_acceleration
    }

    /// `d` clamped into the limits; a non-finite position becomes `fallback`
    /// (also clamped), non-finite velocities and accelerations zero.
    pub fn clamp(&self, d: &DesiredState, fallback: f32) -> DesiredState {
        let finite_or = |v: f32, f: f32| if v.is_finite() { v } else { f };
        let clamp = |v: f32, lo: f32, hi: f32| v.max(lo).min(hi);
        DesiredState {
            position: clamp(
                finite_or(d.position, finite_or(fallback, 0.0)),
                self.min,
                self.max,
            ),
            velocity: clamp(
                finite_or(d.velocity, 0.0),
                -self.max_velocity,
                self.max_velocity,
            ),
            acceleration: clamp(
                finite_or(d.acceleration, 0.0),
                -self.max_acceleration,
                self.max_acceleration,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_everything_into_range_and_never_lets_nan_through() {
        let l = JointLimits {
            min: -1.0,
            max: 1.0,
            max_velocity: 2.0,
            max_acceleration: 10.0,
        };
        let d = DesiredState {
            position: 3.0,
            velocity: -5.0,
            acceleration: f32::NAN,
        };
        assert!(!l.admits(&d));
        let c = l.clamp(&d, 0.2);
        assert_eq!(
            c,
            DesiredState {
                position: 1.0,
                velocity: -2.0,
                acceleration: 0.0
            }
        );
        let n = l.clamp(
            &DesiredState {
                position: f32::INFINITY,
                velocity: 0.0,
                acceleration: 0.0,
            },
            0.2,
        );
        assert_eq!(n.position, 0.2);
        assert!(l.admits(&c) && l.admits(&n));
        let ok = DesiredState {
            position: 0.5,
            velocity: 1.0,
            acceleration: -3.0,
        };
        assert!(l.admits(&ok));
        assert_eq!(l.clamp(&ok, 0.0), ok);
    }
}
