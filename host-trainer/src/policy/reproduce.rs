//! The open-loop reproduction of a policy: the core run tick by tick with no
//! observation, written in the demonstration format.

use firmware_core::HostPolicy;
use sim_harness::{Channel, Demonstration};

use super::file::{tick_period, PolicyFile, PolicyFileError};

/// The smallest range errors are measured against, in the dof's unit (m or rad).
pub const MIN_RANGE: f64 = 0.01;

/// Runs `file`'s policy over its nominal duration (`0.5/τ`, one sample per
/// control tick, starting at t = 0) and returns positions, velocities and
/// accelerations per dof under the dof names of the file.
pub fn reproduce(file: &PolicyFile) -> Result<Demonstration, PolicyFileError> {
    let mut policy: HostPolicy = file.to_policy()?;
    let ticks = file.ticks();
    let dt = tick_period(file.constants.dt);
    let dofs = file.dofs.len();
    let mut position = vec![Vec::with_capacity(ticks); dofs];
    let mut velocity = vec![Vec::with_capacity(ticks); dofs];
    let mut acceleration = vec![Vec::with_capacity(ticks); dofs];
    for _ in 0..ticks {
        let out = policy.tick(None);
        for (k, d) in out.desired.iter().take(dofs).enumerate() {
            position[k].push(f64::from(d.position));
            velocity[k].push(f64::from(d.velocity));
            acceleration[k].push(f64::from(d.acceleration));
        }
    }
    let channels = file
        .dofs
        .iter()
        .zip(position.into_iter().zip(velocity).zip(acceleration))
        .map(|(entry, ((p, v), a))| Channel {
            name: entry.name.clone(),
            position: p,
            velocity: Some(v),
            acceleration: Some(a),
        })
        .collect();
    Ok(Demonstration {
        time: (0..ticks).map(|i| i as f64 * dt).collect(),
        dofs: channels,
        ext: Vec::new(),
    })
}

/// RMS distance between the policy's reproduction and the demonstration, per
/// dof, relative to the dof's demonstrated range, or to [`MIN_RANGE`] for a
/// dof that barely moves (where a relative error would be meaningless).
///
/// The demonstration is interpolated linearly at the control ticks, so it
/// may have any sample times.
pub fn relative_rms_error(
    file: &PolicyFile,
    demo: &Demonstration,
) -> Result<Vec<f64>, PolicyFileError> {
    let reproduction = reproduce(file)?;
    let t0 = demo.time.first().copied().unwrap_or(0.0);
    let time: Vec<f64> = demo.time.iter().map(|t| t - t0).collect();
    let errors = demo
        .dofs
        .iter()
        .zip(&reproduction.dofs)
        .map(|(d, r)| {
            let (lo, hi) = d
                .position
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &q| {
                    (a.min(q), b.max(q))
                });
            let mut sum = 0.0;
            for (&t, &q) in reproduction.time.iter().zip(&r.position) {
                let e = interpolate(&time, &d.position, t) - q;
                sum += e * e;
            }
            let rms = (sum / r.position.len().max(1) as f64).sqrt();
            rms / (hi - lo).max(MIN_RANGE)
        })
        .collect();
    Ok(errors)
}

/// Linear interpolation of `values` at `t` (clamped to the ends).
pub(crate) fn interpolate(time: &[f64], values: &[f64], t: f64) -> f64 {
    let i = time
        .partition_point(|&x| x <= t)
        .clamp(1, time.len().max(2) - 1);
    match (
        time.get(i - 1),
        time.get(i),
        values.get(i - 1),
        values.get(i),
    ) {
        (Some(&t0), Some(&t1), Some(&a), Some(&b)) => {
            let s = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
            a + s * (b - a)
        }
        _ => values.first().copied().unwrap_or(0.0),
    }
}
