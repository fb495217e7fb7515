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
//! A system with a final velocity `ġ` (Mülling et al. 2013) is pulled
//! towards a moving goal instead: `g` becomes `g_m`, which starts at
//! `g − ġ T` (`T = 1/(2τ)`) and moves by `ġ Δt` a tick, and `v` becomes
//! `v − u` with `u = ġ/τ`, the goal's scaled velocity, so the spring and
//! damper act on the offset from the goal's motion. With `ġ = 0` both
//! corrections are exact zeros (`x − 0.0 = x` for every `x`, `−0.0` too),
//! so a fixed-goal system steps bit for bit as eq. 3.3 does.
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

/// Position, scaled velocity and (moving) goal of one transformation system.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct TransformState {
    pub(crate) q: f32,
    pub(crate) v: f32,
    /// `g_m`, the goal at this tick: `g` itself unless the goal moves.
    pub(crate) goal: f32,
}

/// The per-movement constants of one transformation system, derived once at load.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct TransformConstants {
    /// `g_m` at the start of the movement: `g − ġ T`, or `g` exactly.
    pub(crate) start_goal: f32,
    /// `s = (g − q⁰) + a`, the factor on the forcing term.
    pub(crate) scale: f32,
    /// `u = ġ/τ`, the goal's scaled velocity; `+0.0` for a fixed goal.
    pub(crate) goal_velocity: f32,
    /// `−ġ Δt`, what the goal loses a tick (it gains `ġ Δt`); `+0.0` for a
    /// fixed goal, so subtracting it changes nothing, not even a `−0.0`.
    pub(crate) goal_lag: f32,
}

impl TransformConstants {
    pub(crate) fn of<const N: usize>(p: &DofParams<N>, tau: f32, dt: f32) -> Self {
        let velocity = p.final_velocity;
        let moving = velocity != 0.0;
        Self {
            start_goal: if moving {
                p.goal - velocity * (0.5 / tau)
            } else {
                p.goal
            },
            scale: (p.goal - p.start) + p.amplitude,
            goal_velocity: if moving { velocity / tau } else { 0.0 },
            goal_lag: if moving { -(velocity * dt) } else { 0.0 },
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
        let inner = g.alpha_g * (g.beta_g * (self.goal - self.q) - (self.v - c.goal_velocity))
            + c.scale * forcing;
        let out = DesiredState {
            position: self.q,
            velocity: g.tau * self.v,
            acceleration: g.tau * (g.tau * inner),
        };
        self.v += g.dt_tau * inner;
        self.q += g.dt_tau * self.v;
        self.goal -= c.goal_lag;
        out
    }
}
