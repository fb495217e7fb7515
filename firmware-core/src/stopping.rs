//! Bringing a joint to rest within its limits: the deceleration of hold,
//! stop, the heartbeat watchdog and fault.
//!
//! A stop never asks for zero velocity at once (the robot's controller would
//! turn that step into a torque spike). From the last command `(p₀, v₀)` each
//! tick brakes at the joint's `max_acceleration`, in the core's own
//! semi-implicit Euler at the policy's `Δt`, until the velocity is zero, and
//! then holds that position:
//!
//! ```text
//! a_k     = −sign(v_k) · min(a_max, |v_k| / Δt)
//! v_{k+1} = v_k + a_k Δt          (exactly 0 once |v_k| ≤ a_max Δt)
//! p_{k+1} = p_k + v_{k+1} Δt
//! ```
//!
//! The command of each tick is `(p_k, v_k, a_k)`: the acceleration it
//! carries is the one that takes it to the next, so the stream is consistent
//! with itself as a policy's is.
//!
//! # Minimal time
//! A command stream within the limits changes the velocity by at most
//! `a_max Δt` per tick, so no stop from `v₀` reaches rest in fewer than
//! `n* = ⌈|v₀| / (a_max Δt)⌉` ticks. This profile takes exactly `n*`: full
//! deceleration for `n* − 1` ticks, then the remainder, which lands on zero
//! on a tick boundary without overshooting to the other sign. Rounding of
//! the repeated `f32` subtraction can move the landing by one tick
//! (`tests/stopping.rs` checks `n* ± 1` over any state and limits).
//!
//! # Within the limits
//! `|v|` only shrinks, so it stays within `max_velocity`; `|a| ≤ a_max` by
//! construction. With `v₀ = (n* − 1 + f) a_max Δt`, `0 < f ≤ 1`, the distance
//! covered is `Δt Σ_{k=1}^{n*−1} (|v₀| − k a_max Δt)`
//! `= v₀²/(2 a_max) − (n* − 1 + f²) a_max Δt² / 2 ≤ v₀²/(2 a_max)`, and the
//! limits ([`JointLimits::admits`], [`JointLimits::clamp`]) let out only
//! commands whose `v₀²/(2 a_max)` fits before the bound they head for. So
//! the stop never crosses a position bound; the position is clamped into
//! range as well, against the last ulp of rounding.
//!
//! Limits without a positive acceleration bound cannot brake at all: such a
//! joint is stopped in one tick (the only stop there is).

use crate::limits::JointLimits;
use crate::transform::DesiredState;

/// Whether a joint can brake at all: a positive acceleration bound and tick
/// (false for NaN as well).
fn can_brake(a_max: f32, dt: f32) -> bool {
    a_max > 0.0 && dt > 0.0
}

/// The acceleration that brakes velocity `v` over the next tick of `dt`:
/// `a_max` against the motion, or what lands exactly at rest.
fn braking(v: f32, a_max: f32, dt: f32) -> f32 {
    if v == 0.0 || !can_brake(a_max, dt) {
        return 0.0;
    }
    if v.abs() <= a_max * dt {
        (-v / dt).max(-a_max).min(a_max)
    } else {
        -a_max.copysign(v)
    }
}

/// The velocity after one braking tick from `v`: zero exactly once the last
/// partial step is reached, so that the profile ends on a tick boundary.
fn braked(v: f32, a_max: f32, dt: f32) -> f32 {
    if !v.is_finite() || !can_brake(a_max, dt) || v.abs() <= a_max * dt {
        0.0
    } else {
        v - (a_max * dt).copysign(v)
    }
}

/// The command one tick after `last` on the way to rest within `limits`,
/// at the tick period `dt` (seconds). At rest it is `last`'s position at
/// rest, so calling it every tick first stops the joint, then holds it.
pub fn step(last: &DesiredState, limits: &JointLimits, dt: f32) -> DesiredState {
    let a_max = limits.max_acceleration;
    let velocity = braked(last.velocity, a_max, dt);
    let moved = last.position + velocity * dt;
    let position = if moved.is_finite() {
        moved.max(limits.min).min(limits.max)
    } else {
        last.position
    };
    DesiredState {
        position,
        velocity,
        acceleration: braking(velocity, a_max, dt),
    }
}

/// The first command of a stop from `last`: its acceleration replaced by the
/// braking one, since `last`'s was the policy's, not the stop's.
pub fn start(last: &DesiredState, limits: &JointLimits, dt: f32) -> DesiredState {
    let velocity = if last.velocity.is_finite() {
        last.velocity
    } else {
        0.0
    };
    DesiredState {
        position: last.position,
        velocity,
        acceleration: braking(velocity, limits.max_acceleration, dt),
    }
}

/// Whether `d` is at rest: what a stop ends in.
pub fn at_rest(d: &DesiredState) -> bool {
    d.velocity == 0.0 && d.acceleration == 0.0
}

/// The fewest ticks any stop within `a_max` takes from speed `v` at
/// period `dt`: `⌈|v| / (a_max Δt)⌉` (in `f64`, for the tests' comparison;
/// 0 at rest, 1 without a positive acceleration bound).
pub fn minimal_ticks(v: f32, a_max: f32, dt: f32) -> u64 {
    if v == 0.0 {
        return 0;
    }
    if !can_brake(a_max, dt) {
        return 1;
    }
    let ticks = f64::from(v.abs()) / (f64::from(a_max) * f64::from(dt));
    // `as` saturates; the stop of a finite speed is far below u64::MAX ticks.
    let whole = ticks as u64;
    if (whole as f64) < ticks {
        whole + 1
    } else {
        whole
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brakes_at_full_deceleration_then_lands_exactly_at_rest() {
        let l = JointLimits {
            min: -10.0,
            max: 10.0,
            max_velocity: 2.0,
            max_acceleration: 100.0,
        };
        // 1.05 rad/s at 0.2 rad/s per tick: 5 full ticks and one of 0.05.
        let mut c = start(
            &DesiredState {
                position: 0.0,
                velocity: 1.05,
                acceleration: 40.0,
            },
            &l,
            0.002,
        );
        assert_eq!(c.acceleration, -100.0);
        let mut ticks = 0;
        while !at_rest(&c) {
            let next = step(&c, &l, 0.002);
            assert!((next.velocity - (c.velocity + c.acceleration * 0.002)).abs() < 1e-6);
            assert!((next.position - (c.position + next.velocity * 0.002)).abs() < 1e-6);
            c = next;
            ticks += 1;
        }
        assert_eq!(ticks, 6);
        assert_eq!(minimal_ticks(1.05, 100.0, 0.002), 6);
        assert_eq!(step(&c, &l, 0.002), c);
        assert!(c.position > 0.0 && c.position < 1.05 * 1.05 / 200.0);
    }

    #[test]
    fn without_an_acceleration_bound_the_stop_takes_one_tick() {
        let l = JointLimits {
            max_acceleration: 0.0,
            ..JointLimits::UNLIMITED
        };
        let c = DesiredState {
            position: 1.0,
            velocity: -3.0,
            acceleration: 0.0,
        };
        let next = step(&start(&c, &l, 0.002), &l, 0.002);
        assert!(at_rest(&next));
        assert_eq!(minimal_ticks(-3.0, 0.0, 0.002), 1);
    }
}
