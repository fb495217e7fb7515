//! The hand-tuned perceptual coupling the learned one is compared with (§4.5:
//! "hand tuned coupling factors can cope with small perturbations").
//!
//! What a person tuning by hand would write: the cup follows the ball's
//! horizontal deviation like a PD controller, accelerating by
//! `K_p (y − ȳ) + K_d (ẏ − ȳ̇)` along each horizontal axis (if the ball is a
//! bit to the right of where it should be, move the cup a bit to the right,
//! §4.5), with the same gains over the whole movement and no vertical
//! coupling. The coupling term reaches dof `k`'s acceleration as `τ² s_k f`
//! (eq. 3.3 with 3.13), so `κ_jk,e = K_p G_jk,e / (τ² s_k)` and likewise `δ`
//! with `K_d`, where `G_jk,e` is how much dof `k` must accelerate per unit of
//! cup acceleration along axis `e` around coupling kernel `j` ([`GainMap`]):
//! 1 for the same Cartesian axis; for the WAM the pseudo-inverse of its
//! Jacobian along the learned motion, weighted by the kernel's activation
//! (the thesis could not hand-tune joint-space gains, §4.5; this is the
//! Cartesian rule carried through the arm's kinematics).
//!
//! The person's trial and error is a small grid of gain pairs, each tried on
//! the same few perturbed initial states (drawn apart from the test and
//! evaluation ones); the pair with the most successes (then the best mean
//! return) is kept.

use firmware_core::basis::Basis;
use firmware_core::canonical::CanonicalSystem;
use firmware_core::{HostPolicy, HOST_COUPLING_KERNELS};
use sim_harness::tasks::ball_in_cup::{wam, BallInCup, Variant};
use sim_harness::{rollout, RolloutOptions, VisionModel};

use super::error::PipelineError;
use crate::experiment::seeds::Trials;
use crate::experiment::{evaluate, CurvePoint, TestSet};
use crate::learn::GainMap;
use crate::policy::PolicyFile;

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

/// The world axes a person couples by hand: the horizontal ones, x and y.
const HORIZONTAL: usize = 2;

/// `G[dof][coupling kernel][axis]` of `task` for `coupled`'s learned motion:
/// the acceleration of each dof per unit of cup acceleration along the
/// world axes x, y, z, per coupling kernel ([`GainMap`]). The hand-tuned
/// coupling uses its horizontal axes; the joint-space coupling stage learns
/// through all three.
pub fn structure(task: &BallInCup, coupled: &PolicyFile) -> Result<GainMap, PipelineError> {
    let dofs = coupled.dofs.len();
    let kernels = usize::from(coupled.coupling_kernels);
    if kernels == 0 {
        return Err(PipelineError::Uncoupled);
    }
    match task.variant() {
        Variant::Cartesian => Ok(GainMap::per_kernel(
            (0..dofs)
                .map(|k| {
                    let mut row = [0.0; 3];
                    if let Some(v) = row.get_mut(k) {
                        *v = 1.0;
                    }
                    vec![row; kernels]
                })
                .collect(),
        )),
        Variant::Joint => {
            let mut core: HostPolicy = coupled.to_policy()?;
            let options = RolloutOptions {
                record: true,
                ..RolloutOptions::default()
            };
            let trace = rollout(task, &mut core, &options)?
                .trace
                .ok_or(PipelineError::NoTrace)?;
            let columns = (1..=dofs)
                .map(|j| {
                    trace
                        .column(&format!("j{j}.cmd"))
                        .ok_or_else(|| PipelineError::MissingColumn(format!("j{j}.cmd")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let c = coupled.constants;
            let basis = Basis::<HOST_COUPLING_KERNELS>::new(kernels, c.alpha_z);
            let mut canonical = CanonicalSystem::new();
            let mut psi = [0.0f32; HOST_COUPLING_KERNELS];
            let mut sum = vec![vec![[0.0; 3]; kernels]; dofs];
            let mut weight = vec![0.0; kernels];
            for t in 0..trace.rows.len() {
                basis.activations(canonical.phase(), &mut psi);
                canonical.step(c.dt * c.tau, c.alpha_z);
                let mut q = [0.0; 7];
                for (qj, col) in q.iter_mut().zip(&columns) {
                    *qj = col.get(t).copied().unwrap_or(0.0);
                }
                let m = wam::cartesian_to_joint(&q);
                for (j, &p) in psi.iter().take(kernels).enumerate() {
                    let p = f64::from(p);
                    weight[j] += p;
                    for (k, row) in sum.iter_mut().enumerate() {
                        for e in 0..3 {
                            row[j][e] += p * m.get(k).map_or(0.0, |r| r[e]);
                        }
                    }
                }
            }
            for row in &mut sum {
                for (cell, &w) in row.iter_mut().zip(&weight) {
                    if w > 0.0 {
                        for g in cell.iter_mut() {
                            *g /= w;
                        }
                    }
                }
            }
            Ok(GainMap::per_kernel(sum))
        }
    }
}

/// `coupled` (with `ȳ` set, e.g. by [`super::expected::couple_to_own_motion`])
/// with PD gains `position_gain` (1/s²) and `velocity_gain` (1/s) on the
/// ball's horizontal deviation, distributed over the dofs by `structure`.
pub fn with_gains(
    coupled: &PolicyFile,
    structure: &GainMap,
    position_gain: f64,
    velocity_gain: f64,
) -> Result<PolicyFile, PipelineError> {
    let mut policy = coupled.clone();
    let tau = f64::from(policy.constants.tau);
    let scales: Vec<f64> = policy
        .dofs
        .iter()
        .map(|d| f64::from(d.goal - d.start + d.amplitude))
        .collect();
    for (dof, ((kappa, delta), &scale)) in policy
        .kappa
        .iter_mut()
        .zip(policy.delta.iter_mut())
        .zip(&scales)
        .enumerate()
    {
        if scale == 0.0 {
            continue;
        }
        let rows = structure.gains.get(dof).ok_or(PipelineError::Uncoupled)?;
        for ((k, d), g) in kappa.iter_mut().zip(delta.iter_mut()).zip(rows) {
            for ((k, d), &g) in k.iter_mut().zip(d.iter_mut()).zip(&g[..HORIZONTAL]) {
                let per = |gain: f64| (gain * g / (tau * tau * scale)) as f32;
                *k = per(position_gain);
                *d = per(velocity_gain);
            }
        }
    }
    policy.to_policy()?;
    Ok(policy)
}

/// Tries every gain pair, distributed by `structure` (of `task` and
/// `coupled`, [`structure`]), on [`TUNING_TRIALS`] states at `scale`
/// drawn from `seed`.
pub fn tune(
    task: &BallInCup,
    coupled: &PolicyFile,
    structure: &GainMap,
    scale: f64,
    vision: VisionModel,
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
            let policy = with_gains(coupled, structure, kp, kd)?;
            let score = evaluate(
                task,
                &policy.to_params()?,
                vision,
                &states,
                Trials::LearningCurve,
            )?
            .curve_point(0);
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
