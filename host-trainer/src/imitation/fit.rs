//! Fitting a policy to demonstrations: start, goal, amplitude, start and
//! final velocity per system from their targets, the weights by the chosen
//! regression ([`super::method`]), the kernel count and the regression fixed
//! or by [`super::cross_validation`].

use firmware_core::basis::Basis;
use firmware_core::{PolicyShape, HOST_COUPLING_KERNELS, HOST_DOFS, HOST_EXT_DIMS, HOST_KERNELS};
use sim_harness::Demonstration;

use super::cross_validation::{self, Score};
use super::derivatives;
use super::error::ImitationError;
use super::lwr::{activations, KERNEL_COUNTS};
use super::method::{FitChoice, FitMethod};
use super::targets::{GoalMotion, Problem};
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
    /// The regression of the weights; the thesis's LWR by default, so the
    /// bundled tasks start from the policies the thesis's method gives.
    pub fit: FitChoice,
    /// Coupling kernels per dof; 0 fits an uncoupled policy even when the
    /// demonstration has external columns.
    pub coupling_kernels: u16,
    /// The derivative filter's window, for channels the file gives no
    /// derivatives of.
    pub derivative_window: derivatives::Window,
    /// A fixed goal (eq. 3.3, the default) or one that moves with the
    /// demonstration's final velocity.
    pub goal: GoalMotion,
}

impl Default for ImitationOptions {
    fn default() -> Self {
        Self {
            basis: BasisChoice::Fixed(DEFAULT_KERNELS),
            fit: FitChoice::Fixed(FitMethod::Lwr),
            coupling_kernels: DEFAULT_COUPLING_KERNELS,
            derivative_window: derivatives::Window::Fixed(derivatives::DEFAULT_HALF_WIDTH),
            goal: GoalMotion::Fixed,
        }
    }
}

/// The result of imitation.
#[derive(Debug, Clone)]
pub struct Imitation {
    /// The fitted policy.
    pub policy: PolicyFile,
    /// The regression that fitted its weights.
    pub method: FitMethod,
    /// Cross-validation scores when the kernel count or the regression was
    /// chosen automatically.
    pub cross_validation: Option<Vec<Score>>,
}

impl Imitation {
    /// The held-out error of the chosen kernel count and regression and the
    /// best over everything tried, when they were cross-validated.
    pub fn held_out_errors(&self) -> Option<(f64, f64)> {
        let scores = self.cross_validation.as_ref()?;
        let chosen = scores
            .iter()
            .find(|s| s.kernels == self.policy.kernels && s.method == self.method)
            .map(|s| s.error)?;
        let best = scores.iter().map(|s| s.error).fold(f64::INFINITY, f64::min);
        Some((chosen, best))
    }
}

/// Fits a policy to `demo`.
pub fn imitate(
    demo: &Demonstration,
    options: &ImitationOptions,
) -> Result<Imitation, ImitationError> {
    imitate_all(std::slice::from_ref(demo), options)
}

/// Fits one policy to every demonstration in `demos` (several of one skill),
/// their targets pooled after time normalisation to their mean duration.
pub fn imitate_all(
    demos: &[Demonstration],
    options: &ImitationOptions,
) -> Result<Imitation, ImitationError> {
    let Some(first) = demos.first() else {
        return Err(ImitationError::NoDemonstration);
    };
    for (i, d) in demos.iter().enumerate().skip(1) {
        let names = |c: &[sim_harness::Channel]| c.iter().map(|c| c.name.clone()).collect();
        let (a, b): (Vec<String>, Vec<String>) = (names(&first.dofs), names(&d.dofs));
        let (ea, eb): (Vec<String>, Vec<String>) = (names(&first.ext), names(&d.ext));
        if a != b || ea != eb {
            return Err(ImitationError::DifferentColumns {
                index: i,
                expected: a.into_iter().chain(ea).collect(),
                found: b.into_iter().chain(eb).collect(),
            });
        }
    }
    let demo = first;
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
    let problem = Problem::pooled(demos, options.derivative_window, options.goal)?;
    let methods = options.fit.candidates();
    let (kernels, method, scores) = match (options.basis, options.fit) {
        (BasisChoice::Fixed(n), _) if !KERNEL_COUNTS.contains(&n) => {
            return Err(ImitationError::KernelCount(n))
        }
        (BasisChoice::Fixed(n), FitChoice::Fixed(m)) => (n, m, None),
        (basis, _) => {
            let counts = match basis {
                BasisChoice::Fixed(n) => n..=n,
                BasisChoice::Auto => KERNEL_COUNTS,
            };
            let scores = cross_validation::scores(&problem, ext_used, counts, methods);
            let (n, m) = cross_validation::choose(&scores).unwrap_or((
                DEFAULT_KERNELS,
                methods.first().copied().unwrap_or(FitMethod::Lwr),
            ));
            (n, m, Some(scores))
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
    let targets: Vec<_> = problem
        .dofs
        .iter()
        .chain(problem.ext.iter().take(ext_used))
        .collect();
    let forcing: Vec<&[f64]> = targets.iter().map(|t| t.forcing.as_slice()).collect();
    let weights = method.weights(
        &acts,
        &problem.phase,
        &forcing,
        usize::from(kernels),
        |_| true,
    );
    let systems = params
        .dofs
        .iter_mut()
        .take(demo.dofs.len())
        .chain(params.expected.iter_mut().take(ext_used));
    for ((p, target), weights) in systems.zip(&targets).zip(&weights) {
        p.start = target.start as f32;
        p.goal = target.goal as f32;
        p.amplitude = target.amplitude as f32;
        p.start_velocity = target.start_velocity as f32;
        p.final_velocity = target.final_velocity as f32;
        for (w, &fit) in p.weights.iter_mut().zip(weights) {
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
        method,
        cross_validation: scores,
    })
}
