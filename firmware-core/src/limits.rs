//! Per-joint safety limits on what the core commands.
//!
//! Every command leaves the core through [`JointLimits::admits`] and
//! [`JointLimits::clamp`]: a position
//! outside `[min, max]`, a speed above `max_velocity` or an acceleration
//! above `max_acceleration` is either clamped (and counted) or turns the
//! controller to fault, as [`LimitAction`] says; a non-finite value can never
//! pass, it becomes the limit-clamped hold of the last safe position.
//!
//! The limits also admit only commands the core can still stop within them:
//! a joint moving towards a position bound must be able to come to rest
//! before it at `max_acceleration`, i.e. `v² / 2 ≤ max_acceleration · room`
//! with `room` the distance to the bound it heads for (the braking
//! distance of [`crate::stopping`]'s profile is at most `v² / (2 a_max)`).
//! So from every command that leaves the core, hold, stop and fault can
//! brake to rest without crossing a limit.
//!
//! A clamped command stays consistent: a position clamped to a bound gets a
//! velocity and an acceleration that do not push further out (zero or
//! pointing back in), and a velocity is cut to what can still brake before
//! the bound.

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
            && self.can_brake(d.position, d.velocity)
    }

    /// Distance from `position` to the bound a motion at `velocity` heads for.
    fn room(&self, position: f32, velocity: f32) -> f32 {
        if velocity > 0.0 {
            self.max - position
        } else {
            position - self.min
        }
    }

    /// Whether a joint at `position` moving at `velocity` can come to rest
    /// before the bound it heads for at `max_acceleration`: `v²/2 ≤ a·room`,
    /// in that form so that the unlimited `f32::MAX` limits cannot overflow
    /// into a refusal (their right side is `inf`).
    fn can_brake(&self, position: f32, velocity: f32) -> bool {
        velocity == 0.0
            || 0.5 * (velocity * velocity) <= self.max_acceleration * self.room(position, velocity)
    }

    /// The largest speed from which a joint at `position` can still brake
    /// before the bound that `velocity`'s sign heads for, `√(2 a room)`,
    /// made to pass [`Self::can_brake`] despite the root's rounding.
    fn braking_speed(&self, position: f32, velocity: f32) -> f32 {
        let room = self.room(position, velocity).max(0.0);
        // Not `math::sqrt`: with micromath that is 6 % off, which here
        // would be an overshoot. Only clamped commands pay for the root.
        let mut speed = crate::math::sqrt_exact(2.0 * (self.max_acceleration * room));
        if !speed.is_finite() {
            return f32::MAX;
        }
        // The root and the products may round up by an ulp or two past
        // `v²/2 ≤ a·room`: step down; should that not do, stand still.
        for _ in 0..4 {
            if self.can_brake(position, speed.copysign(velocity)) {
                return speed;
            }
            speed = f32::from_bits(speed.to_bits().saturating_sub(1));
        }
        0.0
    }

    /// `d` clamped into the limits, consistently; a non-finite position
    /// becomes `fallback` (also clamped), non-finite velocities and
    /// accelerations zero.
    ///
    /// A position clamped to `max` keeps only a velocity and acceleration
    /// that are not positive (to `min`: not negative), so the command does
    /// not push further out; the velocity is then cut to `±max_velocity`
    /// and to the speed from which the joint can still brake before the
    /// bound it heads for, the acceleration to `±max_acceleration`.
    pub fn clamp(&self, d: &DesiredState, fallback: f32) -> DesiredState {
        let finite_or = |v: f32, f: f32| if v.is_finite() { v } else { f };
        let clamp = |v: f32, lo: f32, hi: f32| v.max(lo).min(hi);
        let wanted = finite_or(d.position, finite_or(fallback, 0.0));
        let position = clamp(wanted, self.min, self.max);
        let mut velocity = clamp(
            finite_or(d.velocity, 0.0),
            -self.max_velocity,
            self.max_velocity,
        );
        let mut acceleration = clamp(
            finite_or(d.acceleration, 0.0),
            -self.max_acceleration,
            self.max_acceleration,
        );
        if wanted >= self.max {
            velocity = velocity.min(0.0);
            acceleration = acceleration.min(0.0);
        }
        if wanted <= self.min {
            velocity = velocity.max(0.0);
            acceleration = acceleration.max(0.0);
        }
        if !self.can_brake(position, velocity) {
            velocity = self
                .braking_speed(position, velocity)
                .copysign(velocity)
                .min(self.max_velocity)
                .max(-self.max_velocity);
        }
        DesiredState {
            position,
            velocity,
            acceleration,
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

    #[test]
    fn a_clamped_position_does_not_push_further_out() {
        let l = JointLimits {
            min: -1.0,
            max: 1.0,
            max_velocity: 2.0,
            max_acceleration: 10.0,
        };
        let out = |position, velocity, acceleration| DesiredState {
            position,
            velocity,
            acceleration,
        };
        // Past the top, still moving out: at the bound, at rest, not accelerating out.
        assert_eq!(l.clamp(&out(1.5, 1.0, 3.0), 0.0), out(1.0, 0.0, 0.0));
        // Past the bottom, already coming back: that velocity stays.
        assert_eq!(l.clamp(&out(-1.5, 0.5, -3.0), 0.0), out(-1.0, 0.5, 0.0));
        // Inside, but too fast to brake before the top: cut to the braking speed.
        let c = l.clamp(&out(0.9, 2.0, 0.0), 0.0);
        let braking = crate::math::sqrt_exact(2.0 * 10.0 * (1.0 - 0.9));
        assert!(
            c.velocity <= braking && c.velocity > braking - 1e-6,
            "{c:?}"
        );
        assert!(l.admits(&c) && !l.admits(&out(0.9, 2.0, 0.0)));
        // The same speed heading away from the near bound is fine.
        assert!(l.admits(&out(0.9, -2.0, 0.0)));
    }

    #[test]
    fn the_unlimited_limits_admit_every_finite_command() {
        let l = JointLimits::UNLIMITED;
        for (p, v) in [(0.0, 1e6), (1e30, -1e15), (-1e30, 1e15), (3.0, -f32::MAX)] {
            let d = DesiredState {
                position: p,
                velocity: v,
                acceleration: -1e20,
            };
            assert!(l.admits(&d), "{d:?}");
        }
    }
}
