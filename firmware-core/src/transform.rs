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
//!
//! A policy keeps its systems in `TransformSystems`, one array per
//! quantity, so that on a target with vectors every system steps at once in
//! the lanes of a vector (`step_lanes`), each lane with the bits of one
//! system's `TransformState::step`.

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
    /// The system of `p` at its start, moving at its start velocity (`q̇ =
    /// τ v`, so `v = q̇⁰ / τ`; a zero start velocity gives `v = 0` exactly,
    /// the state at rest).
    pub(crate) fn at_start<const N: usize>(p: &DofParams<N>, tau: f32) -> Self {
        let v = if p.start_velocity == 0.0 {
            0.0
        } else {
            p.start_velocity / tau
        };
        Self { q: p.start, v }
    }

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

/// `K` transformation systems, their states and constants one array per
/// quantity (rather than one struct per system), so that a vector holds one
/// quantity of several systems and all of them step at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TransformSystems<const K: usize> {
    q: [f32; K],
    v: [f32; K],
    goal: [f32; K],
    scale: [f32; K],
}

/// The desired states of the systems that [`step_lanes`] stepped, one
/// array per quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SteppedLanes<const L: usize> {
    pub(crate) position: [f32; L],
    pub(crate) velocity: [f32; L],
    pub(crate) acceleration: [f32; L],
}

/// The systems that [`TransformSystems::step_used`] stepped: the first
/// four in four lanes, or all of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stepped<const K: usize> {
    Four(SteppedLanes<4>),
    All(SteppedLanes<K>),
}

impl<const K: usize> TransformSystems<K> {
    /// Every system of `params` with its constants, at its start
    /// ([`TransformState::at_start`]).
    pub(crate) fn of<const N: usize>(params: &[DofParams<N>; K], tau: f32) -> Self {
        let mut systems = Self {
            q: [0.0; K],
            v: [0.0; K],
            goal: [0.0; K],
            scale: [0.0; K],
        };
        systems.set_constants(params);
        systems.start(params, tau);
        systems
    }

    /// The constants of `params`' systems, the states left as they are.
    pub(crate) fn set_constants<const N: usize>(&mut self, params: &[DofParams<N>; K]) {
        let constants = self.goal.iter_mut().zip(self.scale.iter_mut());
        for ((goal, scale), p) in constants.zip(params) {
            let c = TransformConstants::of(p);
            (*goal, *scale) = (c.goal, c.scale);
        }
    }

    /// Every system at the start of `params`' movement
    /// ([`TransformState::at_start`]).
    pub(crate) fn start<const N: usize>(&mut self, params: &[DofParams<N>; K], tau: f32) {
        for ((q, v), p) in self.q.iter_mut().zip(self.v.iter_mut()).zip(params) {
            let s = TransformState::at_start(p, tau);
            (*q, *v) = (s.q, s.v);
        }
    }

    /// The state of system `i` (`None` past the capacity).
    pub(crate) fn state(&self, i: usize) -> Option<TransformState> {
        Some(TransformState {
            q: *self.q.get(i)?,
            v: *self.v.get(i)?,
        })
    }

    /// The first `L` systems' states and constants, one struct per system
    /// (`None` when the capacity holds fewer), for a loop that keeps them
    /// in registers and writes the states back with [`Self::set_first`].
    pub(crate) fn first<const L: usize>(
        &self,
    ) -> Option<([TransformState; L], [TransformConstants; L])> {
        if L > K {
            return None;
        }
        let mut states = [TransformState::default(); L];
        let mut constants = [TransformConstants::default(); L];
        for (s, (&q, &v)) in states.iter_mut().zip(self.q.iter().zip(&self.v)) {
            *s = TransformState { q, v };
        }
        let kept = self.goal.iter().zip(&self.scale);
        for (c, (&goal, &scale)) in constants.iter_mut().zip(kept) {
            *c = TransformConstants { goal, scale };
        }
        Some((states, constants))
    }

    /// The first `L` systems' states set to `states`.
    pub(crate) fn set_first<const L: usize>(&mut self, states: &[TransformState; L]) {
        let kept = self.q.iter_mut().zip(self.v.iter_mut());
        for ((q, v), s) in kept.zip(states) {
            (*q, *v) = (s.q, s.v);
        }
    }

    /// Every system in turn, with its constants, for one at a time.
    #[inline(always)]
    pub(crate) fn each_mut(&mut self) -> impl Iterator<Item = SystemMut<'_>> {
        let constants = self.goal.iter().zip(&self.scale);
        (self.q.iter_mut().zip(self.v.iter_mut()))
            .zip(constants)
            .map(|((q, v), (&goal, &scale))| SystemMut {
                q,
                v,
                constants: TransformConstants { goal, scale },
            })
    }

    /// The systems stepped at once with forcing values `forcing`, of which
    /// the caller uses the first `used`: in four lanes where those hold them
    /// (a vector of four costs less than the capacity's lanes), else all of
    /// the capacity's, also when it is below four.
    #[inline(always)]
    pub(crate) fn step_used(&mut self, g: &Gains, forcing: &[f32; K], used: usize) -> Stepped<K> {
        if used <= 4 {
            let four = forcing.first_chunk::<4>();
            if let Some(stepped) = four.and_then(|f| self.step_first(g, f)) {
                return Stepped::Four(stepped);
            }
        }
        Stepped::All(self.step_all(g, forcing))
    }

    /// The first `L` systems stepped at once with forcing values `forcing`
    /// (`L` at most `K`, else `None` and nothing stepped); see
    /// [`Self::step_all`].
    #[inline(always)]
    pub(crate) fn step_first<const L: usize>(
        &mut self,
        g: &Gains,
        forcing: &[f32; L],
    ) -> Option<SteppedLanes<L>> {
        let (q, v) = (self.q.first_chunk_mut()?, self.v.first_chunk_mut()?);
        let (goal, scale) = (self.goal.first_chunk()?, self.scale.first_chunk()?);
        Some(step_lanes(q, v, goal, scale, g, forcing))
    }

    /// Every system stepped at once with forcing values `forcing`: each lane
    /// is [`TransformState::step`] of its system, the same operations in
    /// the same order, so the same bits. Systems past those the caller uses
    /// step too, and mean nothing.
    #[inline(always)]
    pub(crate) fn step_all(&mut self, g: &Gains, forcing: &[f32; K]) -> SteppedLanes<K> {
        step_lanes(
            &mut self.q,
            &mut self.v,
            &self.goal,
            &self.scale,
            g,
            forcing,
        )
    }
}

/// [`TransformState::step`] of `L` systems, lane by lane, `L` known at
/// compile time so that the loop is one vector operation per step of the
/// arithmetic. The one-system step stays written out rather than being one
/// lane of this: as one lane, the Cortex-M4F's node tick (built for size)
/// took 144 instructions more (4,041 → 4,185 on average); the tests hold
/// the two to the same bits.
#[inline(always)]
fn step_lanes<const L: usize>(
    q: &mut [f32; L],
    v: &mut [f32; L],
    goal: &[f32; L],
    scale: &[f32; L],
    g: &Gains,
    forcing: &[f32; L],
) -> SteppedLanes<L> {
    let mut out = SteppedLanes {
        position: *q,
        velocity: [0.0; L],
        acceleration: [0.0; L],
    };
    let outputs = out.velocity.iter_mut().zip(out.acceleration.iter_mut());
    let constants = goal.iter().zip(scale).zip(forcing);
    let lanes = (q.iter_mut().zip(v.iter_mut())).zip(constants).zip(outputs);
    for (((q, v), ((&goal, &scale), &f)), (velocity, acceleration)) in lanes {
        let inner = g.alpha_g * (g.beta_g * (goal - *q) - *v) + scale * f;
        *velocity = g.tau * *v;
        *acceleration = g.tau * (g.tau * inner);
        *v += g.dt_tau * inner;
        *q += g.dt_tau * *v;
    }
    out
}

/// One system of a [`TransformSystems`]: its state where it is kept, and its
/// constants.
pub(crate) struct SystemMut<'a> {
    q: &'a mut f32,
    v: &'a mut f32,
    constants: TransformConstants,
}

impl SystemMut<'_> {
    /// [`TransformState::step`] of this system.
    #[inline(always)]
    pub(crate) fn step(&mut self, g: &Gains, forcing: f32) -> DesiredState {
        let mut state = TransformState {
            q: *self.q,
            v: *self.v,
        };
        let out = state.step(&self.constants, g, forcing);
        (*self.q, *self.v) = (state.q, state.v);
        out
    }

    /// [`TransformState::push`] of this system.
    #[inline(always)]
    pub(crate) fn push(&mut self, g: &Gains, forcing: f32) {
        let mut state = TransformState {
            q: *self.q,
            v: *self.v,
        };
        state.push(&self.constants, g, forcing);
        (*self.q, *self.v) = (state.q, state.v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Systems with starts, goals, amplitudes and start velocities of
    /// every sign and a wide range of magnitudes.
    fn params<const K: usize>(seed: u32) -> [DofParams<4>; K] {
        let mut next = crate::test_values::wide_range(seed, [1.0e-3, 1.0, 3.0e1, 2.0e3]);
        let mut params = [DofParams::ZERO; K];
        for p in &mut params {
            (p.start, p.goal, p.amplitude) = (next(), next(), next());
            p.start_velocity = next();
        }
        params
    }

    const GAINS: Gains = Gains {
        alpha_g: 25.0,
        beta_g: 6.25,
        tau: 0.7,
        dt_tau: 0.002 * 0.7,
    };

    /// One system at a time, as the systems' own steps take it.
    fn stepped_alone<const K: usize>(
        params: &[DofParams<4>; K],
        forcing: impl Fn(usize, usize) -> f32,
        steps: usize,
    ) -> ([TransformState; K], [DesiredState; K]) {
        let mut states = [TransformState::default(); K];
        let mut last = [DesiredState::default(); K];
        for (k, (s, p)) in states.iter_mut().zip(params).enumerate() {
            *s = TransformState::at_start(p, GAINS.tau);
            let c = TransformConstants::of(p);
            for t in 0..steps {
                last[k] = s.step(&c, &GAINS, forcing(t, k));
            }
        }
        (states, last)
    }

    fn forcing(t: usize, k: usize) -> f32 {
        let x = (t * 7 + k * 13) as f32;
        1.0e2 * (0.37 * x).sin() - 3.0e1 * (0.11 * x).cos()
    }

    #[test]
    fn every_lane_steps_with_the_bits_of_its_system_alone() {
        for seed in 0..30 {
            let params = params::<8>(seed);
            let (alone, last) = stepped_alone(&params, forcing, 300);
            let mut all = TransformSystems::of(&params, GAINS.tau);
            let mut first = all;
            let (mut out_all, mut out_first) = (None, None);
            for t in 0..300 {
                let f: [f32; 8] = core::array::from_fn(|k| forcing(t, k));
                out_all = Some(all.step_all(&GAINS, &f));
                let f4 = f.first_chunk::<4>().unwrap();
                out_first = first.step_first(&GAINS, f4);
            }
            let (out_all, out_first) = (out_all.unwrap(), out_first.unwrap());
            for k in 0..8 {
                let s = all.state(k).unwrap();
                assert_eq!(
                    s.q.to_bits(),
                    alone[k].q.to_bits(),
                    "seed {seed}, system {k}"
                );
                assert_eq!(
                    s.v.to_bits(),
                    alone[k].v.to_bits(),
                    "seed {seed}, system {k}"
                );
                let outputs = [
                    out_all.position[k],
                    out_all.velocity[k],
                    out_all.acceleration[k],
                ];
                let expected = [last[k].position, last[k].velocity, last[k].acceleration];
                assert_eq!(outputs.map(f32::to_bits), expected.map(f32::to_bits));
            }
            for (k, last) in last.iter().enumerate().take(4) {
                assert_eq!(first.state(k), all.state(k));
                assert_eq!(
                    out_first.acceleration[k].to_bits(),
                    last.acceleration.to_bits()
                );
            }
            // The systems past the four lanes did not move.
            let at_start = TransformSystems::of(&params, GAINS.tau);
            for k in 4..8 {
                assert_eq!(first.state(k), at_start.state(k));
            }
        }
    }

    #[test]
    fn more_lanes_than_systems_step_nothing() {
        let params = params::<3>(7);
        let mut systems = TransformSystems::of(&params, GAINS.tau);
        let before = systems;
        assert!(systems.step_first::<4>(&GAINS, &[1.0; 4]).is_none());
        assert!(systems.first::<4>().is_none());
        assert_eq!(systems, before);
    }

    #[test]
    fn the_states_taken_out_go_back_where_they_were() {
        let params = params::<8>(11);
        let mut systems = TransformSystems::of(&params, GAINS.tau);
        let (mut states, constants) = systems.first::<5>().unwrap();
        for (s, c) in states.iter_mut().zip(&constants) {
            s.step(c, &GAINS, 3.0);
        }
        let mut expected = systems;
        expected.step_first::<5>(&GAINS, &[3.0; 5]).unwrap();
        systems.set_first(&states);
        assert_eq!(systems, expected);
    }
}
