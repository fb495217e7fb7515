//! Stopping within limits, as a property: from any state the limits let out
//! (admitted or clamped) and any limits and tick period, the stop profile
//! never exceeds a limit, is consistent with the core's semi-implicit Euler
//! (each command's acceleration takes it to the next one's velocity, each
//! velocity to the next position), and comes to rest in the minimal time
//! `⌈|v₀| / (a_max Δt)⌉` ± one tick, then holds. The figures are printed:
//! `cargo test -p firmware-core --test stopping -- --nocapture`.

use std::cell::RefCell;

use firmware_core::limits::JointLimits;
use firmware_core::stopping::{at_rest, minimal_ticks, start, step};
use firmware_core::DesiredState;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

const CASES: u32 = 20_000;

#[derive(Debug, Default)]
struct Figures {
    cases: u32,
    ticks: u64,
    on_time: u32,
    one_early: u32,
    one_late: u32,
    clamped_in: u32,
    worst_velocity_error: f64,
    worst_position_error: f64,
}

/// Limits, a tick period, and a raw command somewhere around them.
fn case() -> impl Strategy<Value = (JointLimits, f32, DesiredState)> {
    (
        -10.0f32..10.0,
        1e-3f32..20.0,
        1e-3f32..20.0,
        // Ticks a full-speed stop takes, so that a_max spans every regime
        // from one-tick stops to long ones.
        0.5f32..3000.0,
        5e-4f32..0.02,
        (-0.2f32..1.2, -1.3f32..1.3, -1.1f32..1.1),
    )
        .prop_map(
            |(min, span, max_velocity, full_stop_ticks, dt, (p, v, a))| {
                let max_acceleration = max_velocity / (full_stop_ticks * dt);
                let limits = JointLimits {
                    min,
                    max: min + span,
                    max_velocity,
                    max_acceleration,
                };
                let raw = DesiredState {
                    position: min + p * span,
                    velocity: v * max_velocity,
                    acceleration: a * max_acceleration,
                };
                (limits, dt, raw)
            },
        )
}

fn within(l: &JointLimits, d: &DesiredState) -> bool {
    d.position >= l.min
        && d.position <= l.max
        && d.velocity.abs() <= l.max_velocity
        && d.acceleration.abs() <= l.max_acceleration
}

#[test]
fn the_stop_profile_stays_within_the_limits_and_takes_the_minimal_time() {
    let figures = RefCell::new(Figures::default());
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        ..Config::default()
    });
    runner
        .run(&case(), |(limits, dt, raw)| {
            let reachable = if limits.admits(&raw) {
                raw
            } else {
                figures.borrow_mut().clamped_in += 1;
                limits.clamp(&raw, raw.position)
            };
            prop_assert!(limits.admits(&reachable), "{reachable:?} out of {limits:?}");
            let minimal = minimal_ticks(reachable.velocity, limits.max_acceleration, dt);
            let mut c = start(&reachable, &limits, dt);
            let mut ticks = 0u64;
            let (mut worst_v, mut worst_p) = (0.0f64, 0.0f64);
            while !at_rest(&c) {
                prop_assert!(
                    ticks <= minimal + 1,
                    "still moving after {ticks} ticks, minimal {minimal}"
                );
                let next = step(&c, &limits, dt);
                prop_assert!(within(&limits, &next), "{next:?} out of {limits:?}");
                prop_assert!(
                    next.velocity.abs() <= c.velocity.abs(),
                    "speeding up: {c:?} → {next:?}"
                );
                prop_assert!(
                    next.velocity * c.velocity >= 0.0,
                    "reversed: {c:?} → {next:?}"
                );
                // Inconsistency in units of f32 rounding (ε of the magnitudes involved).
                let eps = f64::from(f32::EPSILON);
                let cap = f64::from(limits.max_acceleration) * f64::from(dt);
                let dv = f64::from(next.velocity)
                    - (f64::from(c.velocity) + f64::from(c.acceleration) * f64::from(dt));
                worst_v = worst_v.max(dv.abs() / (eps * (f64::from(c.velocity.abs()) + cap)));
                let step_len = f64::from(next.velocity.abs()) * f64::from(dt);
                let dp = f64::from(next.position)
                    - (f64::from(c.position) + f64::from(next.velocity) * f64::from(dt));
                worst_p = worst_p.max(dp.abs() / (eps * (f64::from(c.position.abs()) + step_len)));
                c = next;
                ticks += 1;
            }
            prop_assert_eq!(step(&c, &limits, dt), c, "does not hold at rest");
            prop_assert!(
                ticks + 1 >= minimal && ticks <= minimal + 1,
                "{ticks} ticks, minimal {minimal}"
            );
            // Consistency to the rounding of one f32 operation or two (the
            // position clamp only ever takes back such rounding).
            prop_assert!(worst_v <= 2.0, "velocity off by {worst_v} ε");
            prop_assert!(worst_p <= 2.0, "position off by {worst_p} ε");
            let mut f = figures.borrow_mut();
            f.cases += 1;
            f.ticks += ticks;
            match ticks.cmp(&minimal) {
                std::cmp::Ordering::Equal => f.on_time += 1,
                std::cmp::Ordering::Less => f.one_early += 1,
                std::cmp::Ordering::Greater => f.one_late += 1,
            }
            f.worst_velocity_error = f.worst_velocity_error.max(worst_v);
            f.worst_position_error = f.worst_position_error.max(worst_p);
            Ok(())
        })
        .unwrap();
    let f = figures.into_inner();
    println!(
        "stop profile: {} cases ({} of them clamped into the limits first), {} ticks of braking; \
         rest at the minimal tick in {}, one tick early in {}, one late in {}; no limit exceeded; \
         worst inconsistency with semi-implicit Euler: velocity {:.2} ε, position {:.2} ε (ε = f32 rounding of the magnitudes)",
        f.cases,
        f.clamped_in,
        f.ticks,
        f.on_time,
        f.one_early,
        f.one_late,
        f.worst_velocity_error,
        f.worst_position_error
    );
    assert_eq!(f.cases, CASES);
}
