//! The moving goal of a movement that ends moving (Mülling et al. 2013), as
//! a push on the forcing value, so the transformation system of eq. 3.3
//! ([`crate::transform`]) runs unchanged.
//!
//! A system with final velocity `ġ` is pulled towards the goal
//! `g_m(t) = g − ġ (T − t)`, `T = 1/(2τ)` the nominal duration, and damped
//! on `v − u` with `u = ġ/τ`, the goal's scaled velocity. Its step is the
//! fixed-goal one with one more term:
//!
//! ```text
//! α_g (β_g (g_m − q) − (v − u)) + s f  =  α_g (β_g (g − q) − v) + s (f + m(t)/s)
//! m(t) = α_g (u − β_g ġ (T − t))
//! ```
//!
//! `m/s` is affine in time, so it is `start + n · per_tick` at tick `n`,
//! computed afresh every tick (no sum that drifts over a long movement) and
//! added to the forcing value as the coupling term is. A fixed-goal policy
//! skips all of it: its tick runs the same instructions, bit for bit, as
//! before moving goals existed. A moving goal needs a forcing scale
//! `s = (g − q⁰) + a ≠ 0`; [`crate::Policy::new`] refuses one without.

use crate::params::{DmpConstants, DofParams};

/// The pushes `m/s` of `K` systems.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MovingGoals<const K: usize> {
    start: [f32; K],
    per_tick: [f32; K],
    any: bool,
}

/// `m/s` of one system at tick 0 and its change per tick; zeros for a
/// fixed goal (`ġ = 0`) and for `s = 0`, which validation refuses.
pub(crate) fn push_of<const N: usize>(p: &DofParams<N>, c: &DmpConstants) -> (f32, f32) {
    let scale = (p.goal - p.start) + p.amplitude;
    let velocity = p.final_velocity;
    if velocity == 0.0 || scale == 0.0 {
        return (0.0, 0.0);
    }
    // m(0) = α ġ (1/τ − β/(2τ)) and m grows by α β ġ Δt a tick.
    let start = c.alpha_g * velocity * (1.0 - 0.5 * c.beta_g) / c.tau / scale;
    let per_tick = c.alpha_g * c.beta_g * velocity * c.dt / scale;
    (start, per_tick)
}

impl<const K: usize> MovingGoals<K> {
    /// The pushes of `systems` (entries past the active ones are zero).
    pub(crate) fn of<const N: usize>(systems: &[DofParams<N>; K], c: &DmpConstants) -> Self {
        let mut goals = Self {
            start: [0.0; K],
            per_tick: [0.0; K],
            any: false,
        };
        for ((s, t), p) in goals
            .start
            .iter_mut()
            .zip(goals.per_tick.iter_mut())
            .zip(systems)
        {
            (*s, *t) = push_of(p, c);
            goals.any |= p.final_velocity != 0.0;
        }
        goals
    }

    /// Whether any system has a moving goal.
    #[inline]
    pub(crate) fn any(&self) -> bool {
        self.any
    }

    /// `m/s` of system `k` at tick `n`.
    #[inline]
    pub(crate) fn push(&self, k: usize, n: u32) -> f32 {
        match (self.start.get(k), self.per_tick.get(k)) {
            (Some(&s), Some(&t)) => s + n as f32 * t,
            _ => 0.0,
        }
    }

    /// Adds the pushes at tick `n` to `forcing`, system by system.
    #[inline]
    pub(crate) fn add_to(&self, n: u32, forcing: &mut [f32; K]) {
        let n = n as f32;
        for ((f, &s), &t) in forcing.iter_mut().zip(&self.start).zip(&self.per_tick) {
            *f += s + n * t;
        }
    }
}
