//! The hand-tuned perceptual coupling the learned one is compared with (§4.5:
//! "hand tuned coupling factors can cope with small perturbations").
//!
//! What a person tuning by hand would write: each horizontal cup axis follows
//! the ball's deviation on the same axis like a PD controller, the cup
//! accelerating by `K_p (y − ȳ) + K_d (ẏ − ȳ̇)` (if the ball is a bit to the
//! right of where it should be, move the cup a bit to the right, §4.5), with
//! the same gains over the whole movement and no vertical coupling. The term
//! reaches the cup's acceleration as `τ² s f` (eq. 3.3 with 3.13), so the gains
//! become `κ = K_p / (τ² s)` and `δ = K_d / (τ² s)` per coupling kernel.
//!
//! The person's trial and error is a small grid of gain pairs, each tried on
//! the same few perturbed initial states (drawn apart from the test and
//! evaluation ones); the pair with the most successes (then the best mean
//! return) is kept.

use super::PipelineError;
use crate::experiment::{evaluate, CurvePoint, TestSet};
use crate::PolicyFile;
use sim_harness::{Task, VisionModel};

/// Position gains tried, 1/s².
pub const POSITION_GAINS: [f64; 5] = [0.0, 10.0, 25.0, 50.0, 100.0];
/// Velocity gains tried, 1/s.
pub const VELOCITY_GAINS: [f64; 4] = [0.0, 2.0, 5.0, 10.0];
/// Perturbed initial states each pair is tried on.
pub const TUNING_TRIALS: usize = 20;

/// A hand-tuned coupling and how it did while being tuned.
#[derive(Debug, Clone)]
pub struct HandTuned {
    /// `K_p`, 1/s².
    pub position_gain: f64,
    /// `K_d`, 1/s.
    pub velocity_gain: f64,
    /// The policy with these gains.
    pub policy: PolicyFile,
    /// Its score on the tuning states.
    pub tuning: CurvePoint,
}

/// `coupled` (with `ȳ` set, e.g. by [`super::expected::couple_to_own_motion`])
/// with diagonal PD gains on the first two external dimensions.
pub fn with_gains(
    coupled: &PolicyFile,
    position_gain: f64,
    velocity_gain: f64,
) -> Result<PolicyFile, PipelineError> {
    let mut policy = coupled.clone();
    let tau = f64::from(policy.constants.tau);
    for (dof, entry) in policy.dofs.iter().enumerate() {
        let scale = f64::from(entry.goal - entry.start + entry.amplitude);
        if dof >= 2 || scale == 0.0 {
            continue;
        }
        let per = |gain: f64| (gain / (tau * tau * scale)) as f32;
        let (kappa, delta) = (per(position_gain), per(velocity_gain));
        let rows = policy
            .kappa
            .get_mut(dof)
            .zip(policy.delta.get_mut(dof))
            .ok_or(PipelineError::Uncoupled)?;
        for (k, d) in rows.0.iter_mut().zip(rows.1.iter_mut()) {
            if let (Some(k), Some(d)) = (k.get_mut(dof), d.get_mut(dof)) {
                *k = kappa;
                *d = delta;
            }
        }
    }
    policy.to_policy()?;
    Ok(policy)
}

/// Tries every gain pair on [`TUNING_TRIALS`] states at `scale` drawn from `seed`.
pub fn tune(
    task: &dyn Task,
    coupled: &PolicyFile,
    scale: f64,
    seed: u64,
) -> Result<HandTuned, PipelineError> {
    let states = TestSet {
        trials: TUNING_TRIALS,
        perturbation_scale: scale,
        seed: seed ^ 0x4A4D_0000_0000_0000,
    };
    let mut best: Option<HandTuned> = None;
    for &kp in &POSITION_GAINS {
        for &kd in &VELOCITY_GAINS {
            let policy = with_gains(coupled, kp, kd)?;
            let score = evaluate(task, &policy.to_params()?, VisionModel::default(), &states)?;
            let key = |p: &CurvePoint| (p.success_rate.unwrap_or(0.0), p.value);
            if best.as_ref().is_none_or(|b| key(&score) > key(&b.tuning)) {
                best = Some(HandTuned {
                    position_gain: kp,
                    velocity_gain: kd,
                    policy,
                    tuning: score,
                });
            }
        }
    }
    best.ok_or(PipelineError::Uncoupled)
}
