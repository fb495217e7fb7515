//! Fitting a policy to a demonstration: start, goal and amplitude per
//! system from its targets, the weights by [`super::lwr`], the kernel count
//! fixed or by [`super::cross_validation`].

use firmware_core::basis::Basis;
use firmware_core::{PolicyShape, HOST_COUPLING_KERNELS, HOST_DOFS, HOST_EXT_DIMS, HOST_KERNELS};
use sim_harness::Demonstration;

use super::cross_validation;
use super::derivatives;
use super::error::ImitationError;
use super::lwr::{activations, lwr, KERNEL_COUNTS};
use super::targets::Problem;
use crate::policy::PolicyFile;
use firmware_core::HostParams;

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
    /// Chosen by cross-validation ([`super::cross_validation`]).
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

/// The result of imitation.
#[derive(Debug, Clone)]
pub struct Imitation {
    /// The fitted policy.
    pub policy: PolicyFile,
    /// Cross-validation scores `(kernels, relative error)` when the kernel
    /// count was chosen automatically.
    pub cross_validation: Option<Vec<(u16, f64)>>,
}

impl Imitation {
    /// The held-out error of the chosen kernel count and the best over all
    /// counts tried, when the count was cross-validated.
    pub fn held_out_errors(&self) -> Option<(f64, f64)> {
        let scores = self.cross_validation.as_ref()?;
        let chosen = scores
            .iter()
            .find(|(n, _)| *n == self.policy.kernels)
            .map(|s| s.1)?;
        let best = scores.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        Some((chosen, best))
    }
}

/// Fits a policy to `demo`.
pub fn imitate(
    demo: &Demonstration,
    options: &ImitationOptions,
) -> Result<Imitation, ImitationError> {
    if demo.dofs.len() > HOST_DOFS {
        return Err(ImitationError::TooManyDofs(demo.dofs.len()));
    }
    let coupling_kernels = if demo.ext.is_empty() {
        0
    } else {
        options.coupling_kernels
    };
    if coupling_kernels == 1 || usize::from(coupling_kernels) > HOST_COUPLING_KERNELS {
        return Err(ImitationError::CouplingKernelCount(coupling_kernels));
    }
    let ext_used = if coupling_kernels > 0 {
        demo.ext.len()
    } else {
        0
    };
    if ext_used > HOST_EXT_DIMS {
        return Err(ImitationError::TooManyExternal(ext_used));
    }
    let problem = Problem::new(demo, options.derivative_half_width)?;
    let (kernels, scores) = match options.basis {
        BasisChoice::Fixed(n) if KERNEL_COUNTS.contains(&n) => (n, None),
        BasisChoice::Fixed(n) => return Err(ImitationError::KernelCount(n)),
        BasisChoice::Auto => {
            let scores = cross_validation::scores(&problem, ext_used);
            let chosen = cross_validation::choose(&scores).unwrap_or(DEFAULT_KERNELS);
            (chosen, Some(scores))
        }
    };
    let basis = Basis::<HOST_KERNELS>::new(usize::from(kernels), problem.constants.alpha_z);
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
