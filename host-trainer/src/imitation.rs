//! Imitation learning (§3.2, §3.4): shape weights fitted to one demonstration
//! by locally weighted regression (eq. 3.7–3.9), per degree of freedom.
//!
//! 1. Derivatives come from the file or from [`crate::derivatives`].
//! 2. The demonstration is sampled at the core's control ticks `tᵢ = i·Δt`
//!    over its duration `T` (cubic Hermite for positions, linear for the
//!    derivatives), and the phase `zᵢ` is the core's own canonical system
//!    stepped `i` times, so the targets line up with what the core will run.
//! 3. The regression target is the transformation system (eq. 3.3) solved for
//!    the forcing term: `f_ref = (q̈/τ² − α_g (β_g (g − q) − q̇/τ)) / s` with
//!    `s = (g − q⁰) + a`.
//! 4. Each weight solves its own weighted least-squares problem with the
//!    basis activations as weights and `z` as regressor (eq. 3.9 with a scalar
//!    basis): `w_m = Σᵢ ψ_m(zᵢ) zᵢ f_ref,ᵢ / Σᵢ ψ_m(zᵢ) zᵢ²`. The activations are
//!    the core's normalized kernels ([`firmware_core::basis::Basis`]).
//!
//! Start and goal are the first and last demonstrated positions; `τ = 0.5/T`.
//! The amplitude modifier is 0 unless the movement ends near where it
//! started (`|g − q⁰|` below 10 % of the movement's range), where `1/s` would
//! make the weights explode; there `a` is chosen so that `|s|` equals the range,
//! and at least [`MIN_FORCING_SCALE`]: a dof the demonstration does not move
//! (the cup's y in the bundled swing) would otherwise get `s = 0`, and with it
//! neither exploration nor the coupling term (also scaled by `s`) could move it.
//!
//! Coupled primitives follow the thesis's bootstrapping (§3.4): first the
//! expected-external-state primitives `ȳ` are fitted to the `ext_` columns
//! the same way, then the shape of the coupled primitive; with `κ = δ = 0`,
//! which imitation cannot learn, that regression is the plain one.

use firmware_core::basis::Basis;
use firmware_core::canonical::CanonicalSystem;
use firmware_core::{default_constants, DmpConstants, PolicyShape};
use sim_harness::{Channel, Demonstration};

use crate::cross_validation;
use crate::derivatives;
use crate::policy_file::{tick_period, HostParams, PolicyFile, PolicyFileError};

/// The smallest forcing scale `|s| = |(g − q⁰) + a|` imitation gives a dof,
/// in the dof's unit (10 cm or 0.1 rad): of the order of a robot's movements,
/// so learning's exploration moves a still dof about as much as a moving one.
pub const MIN_FORCING_SCALE: f64 = 0.1;

/// Shape kernels per system the thesis found by cross-validation for its
/// demonstrations (§4.4), used when nothing else is asked for.
pub const DEFAULT_KERNELS: u16 = 31;
/// Coupling kernels per dof in §4.5.
pub const DEFAULT_COUPLING_KERNELS: u16 = 13;

/// How many shape kernels to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BasisChoice {
    /// Exactly this many.
    Fixed(u16),
    /// Chosen by cross-validation ([`crate::cross_validation`]).
    Auto,
}

/// What to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImitationOptions {
    /// Shape kernels.
    pub basis: BasisChoice,
    /// Coupling kernels per dof; 0 fits an uncoupled policy even when the
    /// demonstration has external columns.
    pub coupling_kernels: u16,
    /// Half-width of the derivative filter window, in samples.
    pub derivative_half_width: usize,
}

impl Default for ImitationOptions {
    fn default() -> Self {
        Self {
            basis: BasisChoice::Fixed(DEFAULT_KERNELS),
            coupling_kernels: DEFAULT_COUPLING_KERNELS,
            derivative_half_width: derivatives::DEFAULT_HALF_WIDTH,
        }
    }
}

/// Why a demonstration could not be imitated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImitationError {
    /// The kernel count is outside what the core supports.
    #[error("{0} shape kernels: choose between 2 and 128")]
    KernelCount(u16),
    /// The coupling kernel count is outside what the core supports.
    #[error("{0} coupling kernels: choose 0 or between 2 and 32")]
    CouplingKernelCount(u16),
    /// The demonstration has more degrees of freedom than the core holds.
    #[error("{0} degrees of freedom: the core holds at most 8")]
    TooManyDofs(usize),
    /// The demonstration has more external variables than the core holds.
    #[error("{0} external variables: the core holds at most 6")]
    TooManyExternal(usize),
    /// The demonstration is too short for one control tick.
    #[error("the demonstration lasts {0} s, shorter than two control ticks")]
    TooShort(f64),
    /// The fitted parameters are not a valid policy.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
}

/// The result of imitation.
#[derive(Debug, Clone)]
pub struct Imitation {
    /// The fitted policy.
    pub policy: PolicyFile,
    /// Cross-validation scores `(kernels, relative error)` when the kernel
    /// count was chosen automatically.
    pub cross_validation: Option<Vec<(u16, f64)>>,
}

/// One channel sampled at the control ticks, with its regression target.
#[derive(Debug, Clone)]
pub(crate) struct ChannelTargets {
    pub(crate) start: f64,
    pub(crate) goal: f64,
    pub(crate) amplitude: f64,
    /// `f_ref` at every tick.
    pub(crate) forcing: Vec<f64>,
}

/// Everything the regression needs, independent of the kernel count.
#[derive(Debug, Clone)]
pub(crate) struct Problem {
    pub(crate) constants: DmpConstants,
    /// Phase at every tick.
    pub(crate) phase: Vec<f32>,
    pub(crate) dofs: Vec<ChannelTargets>,
    pub(crate) ext: Vec<ChannelTargets>,
}

impl Problem {
    pub(crate) fn new(demo: &Demonstration, half_width: usize) -> Result<Self, ImitationError> {
        let duration = demo.duration();
        let constants = default_constants(duration as f32);
        let dt = tick_period(constants.dt);
        if duration < 2.0 * dt {
            return Err(ImitationError::TooShort(duration));
        }
        let ticks = (duration / dt).round() as usize + 1;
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

/// Normalized activations of `basis` at every phase, as the core computes them.
pub(crate) fn activations(basis: &Basis<128>, phase: &[f32]) -> Vec<[f32; 128]> {
    phase
        .iter()
        .map(|&z| {
            let mut psi = [0.0f32; 128];
            basis.activations(z, &mut psi);
            psi
        })
        .collect()
}

/// Locally weighted regression of `forcing` on the ticks `use_tick` selects.
pub(crate) fn lwr(
    acts: &[[f32; 128]],
    phase: &[f32],
    forcing: &[f64],
    kernels: usize,
    use_tick: impl Fn(usize) -> bool,
) -> Vec<f64> {
    let mut num = vec![0.0f64; kernels];
    let mut den = vec![0.0f64; kernels];
    for (i, ((psi, &z), &f)) in acts.iter().zip(phase).zip(forcing).enumerate() {
        if !use_tick(i) {
            continue;
        }
        let z = f64::from(z);
        for m in 0..kernels {
            let p = f64::from(psi[m]);
            num[m] += p * z * f;
            den[m] += p * z * z;
        }
    }
    num.iter()
        .zip(&den)
        .map(|(&n, &d)| if d > 1e-12 { n / d } else { 0.0 })
        .collect()
}

/// The forcing term `z Σ ψ_m w_m` the fitted weights give at one tick.
pub(crate) fn predict(psi: &[f32; 128], z: f32, weights: &[f64]) -> f64 {
    let sum: f64 = weights
        .iter()
        .zip(psi.iter())
        .map(|(&w, &p)| w * f64::from(p))
        .sum();
    f64::from(z) * sum
}

/// Fits a policy to `demo`.
pub fn imitate(
    demo: &Demonstration,
    options: &ImitationOptions,
) -> Result<Imitation, ImitationError> {
    if demo.dofs.len() > 8 {
        return Err(ImitationError::TooManyDofs(demo.dofs.len()));
    }
    let coupling_kernels = if demo.ext.is_empty() {
        0
    } else {
        options.coupling_kernels
    };
    if coupling_kernels == 1 || coupling_kernels > 32 {
        return Err(ImitationError::CouplingKernelCount(coupling_kernels));
    }
    let ext_used = if coupling_kernels > 0 {
        demo.ext.len()
    } else {
        0
    };
    if ext_used > 6 {
        return Err(ImitationError::TooManyExternal(ext_used));
    }
    let problem = Problem::new(demo, options.derivative_half_width)?;
    let (kernels, scores) = match options.basis {
        BasisChoice::Fixed(n) if (2..=128).contains(&n) => (n, None),
        BasisChoice::Fixed(n) => return Err(ImitationError::KernelCount(n)),
        BasisChoice::Auto => {
            let scores = cross_validation::scores(&problem, ext_used);
            (cross_validation::choose(&scores), Some(scores))
        }
    };
    let basis = Basis::<128>::new(usize::from(kernels), problem.constants.alpha_z);
    let acts = activations(&basis, &problem.phase);
    let shape = PolicyShape {
        dofs: demo.dofs.len() as u8,
        kernels,
        coupling_kernels,
        ext_dims: ext_used as u8,
    };
    let mut params = HostParams::zeroed(shape, problem.constants);
    let systems = params.dofs.iter_mut().zip(&problem.dofs).chain(
        params
            .expected
            .iter_mut()
            .zip(problem.ext.iter().take(ext_used)),
    );
    for (p, target) in systems {
        let weights = lwr(
            &acts,
            &problem.phase,
            &target.forcing,
            usize::from(kernels),
            |_| true,
        );
        p.start = target.start as f32;
        p.goal = target.goal as f32;
        p.amplitude = target.amplitude as f32;
        for (w, &fit) in p.weights.iter_mut().zip(&weights) {
            *w = fit as f32;
        }
    }
    let dof_names: Vec<String> = demo.dofs.iter().map(|c| c.name.clone()).collect();
    let ext_names: Vec<String> = demo
        .ext
        .iter()
        .take(ext_used)
        .map(|c| c.name.clone())
        .collect();
    let policy = PolicyFile::from_params(&params, &dof_names, &ext_names);
    policy.to_policy().map_err(ImitationError::Policy)?;
    Ok(Imitation {
        policy,
        cross_validation: scores,
    })
}
