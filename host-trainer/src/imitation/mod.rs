//! Imitation learning (§3.2, §3.4): shape weights fitted to a demonstration
//! (or several of one skill) by locally weighted regression (eq. 3.7–3.9,
//! the thesis's and the default) or by one global regularised least-squares
//! fit of all kernels ([`ridge`]), per degree of freedom. Why and when which:
//! `docs/imitation.md`.
//!
//! 1. Derivatives come from the file or from [`derivatives`].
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
//!    the core's normalized kernels ([`firmware_core::basis::Basis`]). Or,
//!    with [`FitMethod::Global`], all weights solve one ridge problem.
//!
//! Start and goal are the first and last demonstrated positions; `τ = 0.5/T`.
//! A demonstration that starts moving gives the policy its velocity at the
//! first sample as `start_velocity` (the core's state starts there), unless
//! it would move the dof by less than [`targets::AT_REST`] of its range over
//! the movement. With [`GoalMotion::Moving`] (`imitate --final-velocity`)
//! the goal moves with the velocity at the last sample (Mülling et al. 2013;
//! same rest threshold), for a movement that ends moving.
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

//!
//! Modules: [`targets`] (the regression targets), [`lwr`] (the thesis's
//! regression), [`ridge`] (the global one), [`method`] (which one),
//! [`cross_validation`] (the kernel count and the regression), [`derivatives`]
//! (velocities and accelerations from positions, and their window), [`pool`]
//! (several demonstrations), [`fit`] (the whole fit), [`error`].

pub mod cross_validation;
pub mod derivatives;
pub mod error;
pub mod fit;
pub mod lwr;
pub mod method;
pub mod pool;
pub mod ridge;
pub mod targets;

pub use error::ImitationError;
pub use fit::{
    imitate, imitate_all, BasisChoice, Imitation, ImitationOptions, DEFAULT_COUPLING_KERNELS,
    DEFAULT_KERNELS,
};
pub use lwr::KERNEL_COUNTS;
pub use method::{FitChoice, FitMethod};
pub use targets::{GoalMotion, MIN_FORCING_SCALE};
