//! The transformation system of one degree of freedom (eq. 3.3, 3.4).
//!
//! State is the position `q` and the *scaled* velocity `v` (`x_{2k+1}` of the
//! thesis, `q̇ = τ v`). One step of semi-implicit Euler (eq. 4.13) with forcing
//! value `f`:
//!
//! ```text
//! v̇  = τ (α_g (β_g (g − q) − v) + s f)      with s = (g − q⁰) + a
//! v' = v + Δt v̇ = v + (Δt τ)(α_g (β_g (g − q) − v) + s f)
//! q' = q + (Δt τ) v'
//! q̈  = τ v̇
//! ```
//!
//! Time enters the state update only through the product `Δt·τ`, so halving
//! `τ` and doubling `Δt` gives the same positions bit for bit: temporal scaling
//! is exact, not approximate.

use crate::params::DofParams;

/// The desired state of one degree of freedom at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DesiredState {
    /// Position.
    pub position: f32,
    /// Velocity `q̇ = τ v`.
    pub velocity: f32,
    /// Acceleration `q̈ = τ v̇`.
    pub acceleration: f32,
}

/// Position and scaled velocity of one transformation system.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct TransformState {
    pub(crate) q: f32,
    pub(crate) v: f32,
}

/// The per-movement constants of one transformation system, derived once at load.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct TransformConstants {
    pub(crate) goal: f32,
    /// `s = (g − q⁰) + a`, the factor on the forcing term.
    pub(crate) scale: f32,
}

impl TransformConstants {
    pub(crate) fn of<const N: usize>(p: &DofParams<N>) -> Self {
        Self {
            goal: p.goal,
            scale: (p.goal - p.start) + p.amplitude,
        }
    }
}

/// The shared constants of every transformation system of a policy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Gains {
    pub(crate) alpha_g: f32,
    pub(crate) beta_g: f32,
    pub(crate) tau: f32,
    pub(crate) dt_tau: f32,
}

impl TransformState {
    /// Returns the desired state at this tick and advances by one step.
    #[inline]
    pub(crate) fn step(&mut self, c: &TransformConstants, g: &Gains, forcing: f32) -> DesiredState {
        let inner = g.alpha_g * (g.beta_g * (c.goal - self.q) - self.v) + c.scale * forcing;
        let out = DesiredState {
            position: self.q,
            velocity: g.tau * self.v,
            acceleration: g.tau * (g.tau * inner),
        };
        self.v += g.dt_tau * inner;
        self.q += g.dt_tau * self.v;
        out
    }

    /// Adds `forcing` to the forcing value of the step just taken: the state
    /// it would have reached had it been part of `step`'s, whose position and
    /// velocity outputs do not depend on it (its acceleration output does).
    #[inline]
    pub(crate) fn push(&mut self, c: &TransformConstants, g: &Gains, forcing: f32) {
        let dv = g.dt_tau * (c.scale * forcing);
        self.v += dv;
        self.q += g.dt_tau * dv;
    }
}
