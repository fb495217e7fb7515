//! The expected external state `ȳ` from the learned motion (§4.5): "one set
//! of the found trajectories is then used to calculate the mean motion
//! `ȳ = (h − b)`", the ball relative to the cup, and its velocity.
//!
//! The learned, uncoupled policy runs once from the nominal initial state;
//! the true ball-relative-to-cup positions and velocities of that rollout are
//! fitted as the `ȳ` primitives by the same regression as imitation (same
//! phase, same kernels), and the result is the learned policy, shape
//! untouched, with those primitives and zero gains `κ = δ = 0`. With zero
//! gains it moves exactly as the uncoupled one; with gains it reacts to
//! deviations from the motion it was learned on.

use firmware_core::HostPolicy;
use sim_harness::{rollout, Channel, Demonstration, RolloutOptions, Task};

use super::error::PipelineError;
use crate::imitation::{imitate, BasisChoice, ImitationOptions};
use crate::policy::PolicyFile;

/// Names of the ball-relative-to-cup variables in policy files.
pub const EXTERNAL_NAMES: [&str; 3] = ["ext_ball_x", "ext_ball_y", "ext_ball_z"];

/// `policy` with `ȳ` fitted to its own nominal rollout on `task` and
/// `coupling_kernels` coupling kernels with zero gains.
pub fn couple_to_own_motion(
    task: &dyn Task,
    policy: &PolicyFile,
    coupling_kernels: u16,
) -> Result<PolicyFile, PipelineError> {
    let info = task.info();
    let dims = info.ext_dims.min(EXTERNAL_NAMES.len());
    if dims == 0 {
        return Err(PipelineError::NoExternalState(info.id));
    }
    // The motion it was learned on: uncoupled, nominal initial state.
    let mut uncoupled = policy.clone();
    uncoupled.coupling_kernels = 0;
    uncoupled.external.clear();
    uncoupled.kappa.clear();
    uncoupled.delta.clear();
    let mut core: HostPolicy = uncoupled.to_policy()?;
    let options = RolloutOptions {
        record: true,
        ..RolloutOptions::default()
    };
    let result = rollout(task, &mut core, &options)?;
    let trace = result.trace.ok_or(PipelineError::NoTrace)?;
    let column = |name: &str| {
        trace
            .column(name)
            .ok_or_else(|| PipelineError::MissingColumn(name.to_string()))
    };
    let time = column("t")?;
    let dofs = info
        .dofs
        .iter()
        .map(|name| Ok(Channel::new(name.clone(), column(&format!("{name}.cmd"))?)))
        .collect::<Result<Vec<_>, PipelineError>>()?;
    let ext = (0..dims)
        .map(|e| {
            Ok(Channel {
                name: EXTERNAL_NAMES[e].to_string(),
                position: column(&format!("ext{e}"))?,
                velocity: Some(column(&format!("ext{e}.vel"))?),
                acceleration: None,
            })
        })
        .collect::<Result<Vec<_>, PipelineError>>()?;
    let demo = Demonstration { time, dofs, ext };
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(policy.kernels),
        coupling_kernels,
        ..ImitationOptions::default()
    };
    let fitted = imitate(&demo, &options)?.policy;
    if fitted.constants != policy.constants {
        return Err(PipelineError::DurationMismatch);
    }
    let mut coupled = uncoupled;
    coupled.coupling_kernels = fitted.coupling_kernels;
    coupled.external = fitted.external;
    coupled.kappa = fitted.kappa;
    coupled.delta = fitted.delta;
    coupled.to_policy()?;
    Ok(coupled)
}
