//! The open-loop reproduction of a policy: the core run tick by tick with no
//! observation, written in the demonstration format.

use firmware_core::HostPolicy;
use sim_harness::{Channel, Demonstration};

use crate::policy_file::{tick_period, PolicyFile, PolicyFileError};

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
