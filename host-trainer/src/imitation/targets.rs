//! The regression targets of imitation, independent of the kernel count:
//! the demonstration sampled at the core's control ticks, the core's own
//! phase at each tick, and the forcing term the transformation system
//! (eq. 3.3) needs there.
//!
//! Positions are interpolated by cubic Hermite splines and derivatives
//! linearly; derivatives the file does not give come from [`super::derivatives`].
//! The target is `f_ref = (q̈/τ² − α_g (β_g (g − q) − q̇/τ)) / s` with
//! `s = (g − q⁰) + a`; see the module docs of [`crate::imitation`] for the
//! amplitude modifier `a`. With a moving goal ([`GoalMotion::Moving`],
//! Mülling et al. 2013) `g` is `g_m(t) = g − ġ (T − t)` and `q̇` is `q̇ − ġ`,
//! `ġ` the demonstration's velocity at its last sample: the system the core
//! runs for a policy with a `final_velocity` (`firmware_core::DofParams`).
//!
//! Several demonstrations of one skill are time-normalised to their mean
//! duration ([`super::pool`]) and their targets pooled: the ticks of every
//! demonstration one after the other, all in one frame (mean start, goal
//! and start velocity, the amplitude from the range over all of them), so one
//! regression fits them all.

use firmware_core::canonical::CanonicalSystem;
use firmware_core::{default_constants, DmpConstants};
use sim_harness::{Channel, Demonstration};

use super::derivatives::{self, Window};
use super::error::ImitationError;
use crate::policy::tick_period;

/// The smallest forcing scale `|s| = |(g − q⁰) + a|` imitation gives a dof,
/// in the dof's unit (10 cm or 0.1 rad): of the order of a robot's movements,
/// so learning's exploration moves a still dof about as much as a moving one.
pub const MIN_FORCING_SCALE: f64 = 0.1;

/// A start velocity that would move a dof by less than this fraction of its
/// range over the whole movement is taken as rest. The derivative filter's
/// one-sided window at the first sample leaves a residue on a movement that
/// does start at rest: 1.5 % on the bundled via-point demonstration, the
/// largest of the bundled ones, so 5 % keeps every bundled policy as it was
/// with a margin of three, while a recording that is under way when it
/// starts is far above (most moving LASA drawings at 40 % and more).
pub const AT_REST: f64 = 0.05;

/// Whether the fitted movement ends at rest on its goal or moving with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GoalMotion {
    /// A fixed goal, eq. 3.3: the movement comes to rest at its last sample.
    #[default]
    Fixed,
    /// The goal moves with the demonstration's final velocity (Mülling et
    /// al. 2013), so the reproduction passes the last sample moving as the
    /// demonstration does, for a hit or a throw; a system whose final
    /// velocity would move it by less than [`AT_REST`] of its range over the
    /// movement keeps a fixed goal.
    Moving,
}

/// One channel sampled at the control ticks, with its regression target.
#[derive(Debug, Clone)]
pub struct ChannelTargets {
    /// Start position `q⁰`, the first demonstrated sample.
    pub start: f64,
    /// Velocity at the first sample, 0 below [`AT_REST`].
    pub start_velocity: f64,
    /// Goal `g`, the last demonstrated sample.
    pub goal: f64,
    /// Velocity of the goal `ġ`: the velocity at the last sample with a
    /// moving goal and above [`AT_REST`], else 0.
    pub final_velocity: f64,
    /// Amplitude modifier `a`.
    pub amplitude: f64,
    /// `f_ref` at every tick.
    pub forcing: Vec<f64>,
}

/// Everything the regression needs, independent of the kernel count.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The constants of the fitted policy (`τ = 0.5/T`).
    pub constants: DmpConstants,
    /// Phase at every tick.
    pub phase: Vec<f32>,
    /// Targets of the degrees of freedom.
    pub dofs: Vec<ChannelTargets>,
    /// Targets of the external variables (for `ȳ`).
    pub ext: Vec<ChannelTargets>,
}

impl Problem {
    /// The targets of `demo`, derivatives estimated with `window` where the
    /// file has none.
    pub fn new(
        demo: &Demonstration,
        window: Window,
        goal: GoalMotion,
    ) -> Result<Self, ImitationError> {
        Self::pooled(std::slice::from_ref(demo), window, goal)
    }

    /// The pooled targets of `demos`, each time-normalised to their mean
    /// duration; for one demonstration the same as [`Problem::new`].
    pub fn pooled(
        demos: &[Demonstration],
        window: Window,
        goal: GoalMotion,
    ) -> Result<Self, ImitationError> {
        let duration = super::pool::common_duration(demos);
        let constants = default_constants(duration as f32);
        let dt = tick_period(constants.dt);
        if duration.is_nan() || duration < 2.0 * dt {
            return Err(ImitationError::TooShort(duration));
        }
        let ticks = sim_harness::ticks_for(duration, dt);
        let times: Vec<f64> = (0..ticks).map(|i| (i as f64 * dt).min(duration)).collect();
        let mut one_phase = Vec::with_capacity(ticks);
        let mut canonical = CanonicalSystem::new();
        let dt_tau = constants.dt * constants.tau;
        for _ in 0..ticks {
            one_phase.push(canonical.phase());
            canonical.step(dt_tau, constants.alpha_z);
        }
        let normal: Vec<Demonstration> = demos
            .iter()
            .map(|d| super::pool::normalised(d, duration))
            .collect();
        let relative: Vec<Vec<f64>> = normal
            .iter()
            .map(|d| {
                let t0 = d.time.first().copied().unwrap_or(0.0);
                d.time.iter().map(|t| t - t0).collect()
            })
            .collect();
        let pooled = |pick: fn(&Demonstration) -> &[Channel]| -> Vec<ChannelTargets> {
            let count = normal.iter().map(|d| pick(d).len()).min().unwrap_or(0);
            (0..count)
                .map(|c| {
                    let channels: Vec<(&Channel, &[f64])> = normal
                        .iter()
                        .zip(&relative)
                        .filter_map(|(d, t)| pick(d).get(c).map(|ch| (ch, t.as_slice())))
                        .collect();
                    channel_targets(&channels, &times, &constants, window, goal)
                })
                .collect()
        };
        Ok(Self {
            constants,
            phase: one_phase.repeat(demos.len()),
            dofs: pooled(|d| &d.dofs),
            ext: pooled(|d| &d.ext),
        })
    }
}

/// The mean of `values` (the value itself for one, bit for bit).
fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let values: Vec<f64> = values.collect();
    match values.as_slice() {
        [] => 0.0,
        [one] => *one,
        many => many.iter().sum::<f64>() / many.len() as f64,
    }
}

/// One channel of every demonstration (each with its time from 0): the
/// common start, goal and amplitude, and every demonstration's forcing
/// target in that one frame, one after the other.
///
/// One frame for all is what makes pooling sound: with `g` and `s` shared,
/// `f_ref` is linear in `(q, q̇, q̈)`, so the pooled regression fits the
/// forcing of the demonstrations' mean, which the primitive then runs from
/// their mean start and start velocity. (A frame per demonstration would
/// flip the sign of `s` between demonstrations that end near where they
/// start on different sides of it, and the pooled targets would cancel.)
fn channel_targets(
    channels: &[(&Channel, &[f64])],
    ticks: &[f64],
    c: &DmpConstants,
    window: Window,
    goal_motion: GoalMotion,
) -> ChannelTargets {
    let derivatives: Vec<(Vec<f64>, Vec<f64>)> = channels
        .iter()
        .map(|&(ch, time)| match (&ch.velocity, &ch.acceleration) {
            (Some(v), Some(a)) => (v.clone(), a.clone()),
            (v, a) => {
                let half_width = match window {
                    Window::Fixed(w) => w,
                    Window::Auto => derivatives::choose_half_width(time, &ch.position),
                };
                let (est_v, est_a) = derivatives::estimate(time, &ch.position, half_width);
                (v.clone().unwrap_or(est_v), a.clone().unwrap_or(est_a))
            }
        })
        .collect();
    let start = mean(
        channels
            .iter()
            .filter_map(|(ch, _)| ch.position.first().copied()),
    );
    let goal = mean(
        channels
            .iter()
            .filter_map(|(ch, _)| ch.position.last().copied()),
    );
    let (lo, hi) = channels
        .iter()
        .flat_map(|(ch, _)| ch.position.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &q| {
            (lo.min(q), hi.max(q))
        });
    // A dof that barely moves still gets a forcing scale of MIN_FORCING_SCALE,
    // or learning and perceptual coupling (whose terms are scaled by `s` too,
    // eq. 3.3 with 3.13) could never move it.
    let range = (hi - lo).max(MIN_FORCING_SCALE);
    let amplitude = if (goal - start).abs() < 0.1 * range {
        let sign = if goal >= start { 1.0 } else { -1.0 };
        sign * range - (goal - start)
    } else {
        0.0
    };
    let scale = (goal - start) + amplitude;
    let (tau, alpha, beta) = (f64::from(c.tau), f64::from(c.alpha_g), f64::from(c.beta_g));
    let duration = ticks.last().copied().unwrap_or(0.0);
    // Below AT_REST of the range over the movement a boundary velocity is
    // the derivative filter's residue at a movement that is at rest there.
    let moving = |v: f64| {
        if (v * duration).abs() < AT_REST * range {
            0.0
        } else {
            v
        }
    };
    let start_velocity = moving(mean(
        derivatives.iter().filter_map(|(v, _)| v.first().copied()),
    ));
    let final_velocity = match goal_motion {
        GoalMotion::Fixed => 0.0,
        GoalMotion::Moving => moving(mean(
            derivatives.iter().filter_map(|(v, _)| v.last().copied()),
        )),
    };
    // The core's moving goal reaches `g` at its nominal duration 1/(2τ), in
    // the core's f32 τ, so the targets are those of the system it runs.
    let arrival = 0.5 / tau;
    let mut forcing = Vec::with_capacity(ticks.len() * channels.len());
    for (&(ch, time), (velocity, acceleration)) in channels.iter().zip(&derivatives) {
        forcing.extend(ticks.iter().map(|&t| {
            let (q, qd, qdd) = sample(time, &ch.position, velocity, acceleration, t);
            let goal_now = if final_velocity == 0.0 {
                goal
            } else {
                goal - final_velocity * (arrival - t)
            };
            let f = (qdd / (tau * tau)
                - alpha * (beta * (goal_now - q) - (qd - final_velocity) / tau))
                / scale;
            if f.is_finite() {
                f
            } else {
                0.0
            }
        }));
    }
    ChannelTargets {
        start,
        start_velocity,
        goal,
        final_velocity,
        amplitude,
        forcing,
    }
}

/// Position (cubic Hermite), velocity and acceleration (linear) at `t`.
fn sample(time: &[f64], q: &[f64], v: &[f64], a: &[f64], t: f64) -> (f64, f64, f64) {
    let i = time.partition_point(|&x| x <= t).clamp(1, time.len() - 1);
    let (t0, t1) = (time[i - 1], time[i]);
    let h = t1 - t0;
    let s = ((t - t0) / h).clamp(0.0, 1.0);
    let (s2, s3) = (s * s, s * s * s);
    let position = (2.0 * s3 - 3.0 * s2 + 1.0) * q[i - 1]
        + (s3 - 2.0 * s2 + s) * h * v[i - 1]
        + (-2.0 * s3 + 3.0 * s2) * q[i]
        + (s3 - s2) * h * v[i];
    let lerp = |x: &[f64]| x[i - 1] + s * (x[i] - x[i - 1]);
    (position, lerp(v), lerp(a))
}
