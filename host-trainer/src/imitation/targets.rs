//! The regression targets of imitation, independent of the kernel count:
//! the demonstration sampled at the core's control ticks, the core's own
//! phase at each tick, and the forcing term the transformation system
//! (eq. 3.3) needs there.
//!
//! Positions are interpolated by cubic Hermite splines and derivatives
//! linearly; derivatives the file does not give come from [`super::derivatives`].
//! The target is `f_ref = (q̈/τ² − α_g (β_g (g − q) − q̇/τ)) / s` with
//! `s = (g − q⁰) + a`; see the module docs of [`crate::imitation`] for the
//! amplitude modifier `a`.

use firmware_core::canonical::CanonicalSystem;
use firmware_core::{default_constants, DmpConstants};
use sim_harness::{Channel, Demonstration};

use super::derivatives;
use super::error::ImitationError;
use crate::policy::tick_period;

/// The smallest forcing scale `|s| = |(g − q⁰) + a|` imitation gives a dof,
/// in the dof's unit (10 cm or 0.1 rad): of the order of a robot's movements,
/// so learning's exploration moves a still dof about as much as a moving one.
pub const MIN_FORCING_SCALE: f64 = 0.1;

/// One channel sampled at the control ticks, with its regression target.
#[derive(Debug, Clone)]
pub struct ChannelTargets {
    /// Start position `q⁰`, the first demonstrated sample.
    pub start: f64,
    /// Goal `g`, the last demonstrated sample.
    pub goal: f64,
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
    /// The targets of `demo`, derivatives estimated over `2 half_width + 1`
    /// samples where the file has none.
    pub fn new(demo: &Demonstration, half_width: usize) -> Result<Self, ImitationError> {
        let duration = demo.duration();
        let constants = default_constants(duration as f32);
        let dt = tick_period(constants.dt);
        if duration < 2.0 * dt {
            return Err(ImitationError::TooShort(duration));
        }
        let ticks = sim_harness::ticks_for(duration, dt);
        let t0 = demo.time[0];
        let times: Vec<f64> = (0..ticks).map(|i| (i as f64 * dt).min(duration)).collect();
        let relative: Vec<f64> = demo.time.iter().map(|t| t - t0).collect();
        let mut phase = Vec::with_capacity(ticks);
        let mut canonical = CanonicalSystem::new();
        let dt_tau = constants.dt * constants.tau;
        for _ in 0..ticks {
            phase.push(canonical.phase());
            canonical.step(dt_tau, constants.alpha_z);
        }
        let targets = |ch: &Channel| channel_targets(ch, &relative, &times, &constants, half_width);
        Ok(Self {
            constants,
            phase,
            dofs: demo.dofs.iter().map(targets).collect(),
            ext: demo.ext.iter().map(targets).collect(),
        })
    }
}

fn channel_targets(
    ch: &Channel,
    time: &[f64],
    ticks: &[f64],
    c: &DmpConstants,
    half_width: usize,
) -> ChannelTargets {
    let (est_v, est_a) = derivatives::estimate(time, &ch.position, half_width);
    let velocity = ch.velocity.clone().unwrap_or(est_v);
    let acceleration = ch.acceleration.clone().unwrap_or(est_a);
    let start = ch.position[0];
    let goal = ch.position[ch.position.len() - 1];
    let (lo, hi) = ch
        .position
        .iter()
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
    let forcing = ticks
        .iter()
        .map(|&t| {
            let (q, qd, qdd) = sample(time, &ch.position, &velocity, &acceleration, t);
            let f = (qdd / (tau * tau) - alpha * (beta * (goal - q) - qd / tau)) / scale;
            if f.is_finite() {
                f
            } else {
                0.0
            }
        })
        .collect();
    ChannelTargets {
        start,
        goal,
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
