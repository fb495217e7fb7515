//! A whole movement's ticks at once, for a loop whose commands do not depend
//! on what the plant does: an uncoupled policy, or any policy ticked
//! without observations.
//!
//! [`Policy::ticks_open_loop_into`] is [`Policy::tick_into`] with no
//! observation, tick after tick, bit for bit. What it saves is the tick's
//! bookkeeping: a replayed tick checks its table's key, walks the host
//! capacity's arrays for a number of dofs known only at run time and writes
//! the whole [`TickOutput`], every tick; the transformation systems' own
//! arithmetic is a chain of nine dependent operations a tick and a few
//! more for the forcing term. For an uncoupled policy without a moving goal
//! and with a table that fits, the key is checked once, the loop over the
//! dofs has a length fixed at compile time (one instance per dof count up
//! to eight, the host's capacity), and the systems' states stay in
//! registers over the movement where they fit. Everything else ticks one
//! tick at a time.

use super::{dot, Policy, TickOutput};
use crate::phase_table::{PhaseEntry, PhaseTable};
use crate::transform::{DesiredState, TransformState};

impl<const D: usize, const N: usize, const M: usize, const E: usize> Policy<D, N, M, E> {
    /// Ticks the policy without an observation into `commands`, one row of
    /// the policy's dofs a tick, as many ticks as it holds rows; while the
    /// policy explores, also the deviates each tick added into the same
    /// row of `deviates`, and then only as many ticks as that holds rows
    /// too. Returns the number of ticks.
    ///
    /// Each row holds the bits of [`Policy::tick_into`]'s desired states
    /// with `None` for the observation and the same `table`, and the policy
    /// ends where as many of those ticks leave it (its state, phase, tick
    /// count, noise and [`Policy::last_deviates`]).
    pub fn ticks_open_loop_into<V, I>(
        &mut self,
        table: Option<&PhaseTable<V, I>>,
        commands: &mut [DesiredState],
        deviates: &mut [f32],
    ) -> usize
    where
        V: AsRef<[f32]>,
        I: AsRef<[PhaseEntry]>,
    {
        let dofs = usize::from(self.params.shape.dofs).max(1);
        let mut ticks = commands.len() / dofs;
        let exploring = self.noise.is_some();
        if exploring {
            ticks = ticks.min(deviates.len() / dofs);
        }
        let plain = self.params.shape.ext_dims == 0 && !self.dof_goals.any();
        let fitting = table.filter(|t| plain && t.is_for(&self.phase_key()));
        let done = match (fitting, exploring) {
            (Some(t), false) => {
                self.replay_open_loop_of::<false, V, I>(t, commands, deviates, ticks)
            }
            (Some(t), true) => self.replay_open_loop_of::<true, V, I>(t, commands, deviates, ticks),
            (None, _) => 0,
        };
        // Whatever the fast loop did not do: past the table's built ticks,
        // without a table, or for a policy it does not cover.
        let mut out = TickOutput::default();
        let rows = commands.chunks_exact_mut(dofs).take(ticks).skip(done);
        let mut deviate_rows = deviates.chunks_exact_mut(dofs).skip(done);
        for row in rows {
            self.tick_into(None, table, &mut out);
            for (c, d) in row.iter_mut().zip(&out.desired) {
                *c = *d;
            }
            if exploring {
                if let Some(r) = deviate_rows.next() {
                    for (r, d) in r.iter_mut().zip(&self.deviates) {
                        *r = *d;
                    }
                }
            }
        }
        ticks
    }

    /// [`Self::replay_open_loop`] with `K` the policy's dofs; 0 for a
    /// policy of more dofs than it has instances for.
    fn replay_open_loop_of<const EXPLORE: bool, V, I>(
        &mut self,
        table: &PhaseTable<V, I>,
        commands: &mut [DesiredState],
        deviates: &mut [f32],
        ticks: usize,
    ) -> usize
    where
        V: AsRef<[f32]>,
        I: AsRef<[PhaseEntry]>,
    {
        let (c, d, t) = (commands, deviates, ticks);
        match self.params.shape.dofs {
            1 => self.replay_open_loop::<1, EXPLORE, V, I>(table, c, d, t),
            2 => self.replay_open_loop::<2, EXPLORE, V, I>(table, c, d, t),
            3 => self.replay_open_loop::<3, EXPLORE, V, I>(table, c, d, t),
            4 => self.replay_open_loop::<4, EXPLORE, V, I>(table, c, d, t),
            5 => self.replay_open_loop::<5, EXPLORE, V, I>(table, c, d, t),
            6 => self.replay_open_loop::<6, EXPLORE, V, I>(table, c, d, t),
            7 => self.replay_open_loop::<7, EXPLORE, V, I>(table, c, d, t),
            8 => self.replay_open_loop::<8, EXPLORE, V, I>(table, c, d, t),
            _ => 0,
        }
    }

    /// The ticks of an uncoupled policy of `K` dofs without a moving goal
    /// from `table`, whose key fits, into the first `ticks` rows of
    /// `commands` (and `deviates` if `EXPLORE`, which says whether the
    /// policy explores), until the table has no entry for the tick or its
    /// phase differs; returns how many.
    ///
    /// A tick draws its dofs' deviates before their forcing terms: they do
    /// not depend on each other, and the draws come in the same order, so
    /// the values are the same; but no call then sits between a forcing
    /// term's sum and its use, which would keep the sum in memory (every
    /// vector register is the caller's to save). Without exploration the
    /// loop has no call at all.
    fn replay_open_loop<const K: usize, const EXPLORE: bool, V, I>(
        &mut self,
        table: &PhaseTable<V, I>,
        commands: &mut [DesiredState],
        deviates: &mut [f32],
        ticks: usize,
    ) -> usize
    where
        V: AsRef<[f32]>,
        I: AsRef<[PhaseEntry]>,
    {
        let (Some((mut systems, constants)), Some(params)) =
            (self.dofs.first::<K>(), self.params.dofs.first_chunk::<K>())
        else {
            return 0;
        };
        let gains = self.gains;
        let rows = &self.dof_rows;
        let (dt_tau, alpha_z) = (gains.dt_tau, self.alpha_z);
        let mut phase = self.phase;
        let mut tick = self.ticks;
        let mut noise = self.noise.as_mut();
        let mut drawn = [0.0f32; K];
        let mut deviate_rows = deviates.chunks_exact_mut(K);
        let mut done = 0;
        for row in commands.chunks_exact_mut(K).take(ticks) {
            let z = phase.phase();
            let Some(replayed) = table.at_built(tick, z) else {
                break;
            };
            if EXPLORE {
                if let Some(n) = noise.as_deref_mut() {
                    for d in drawn.iter_mut() {
                        *d = n.next_deviate();
                    }
                }
            }
            let (active, psi) = (replayed.shape, replayed.shape_values);
            let step = |system: &mut TransformState, c, sum: f32, d: f32| {
                let mut f = z * sum;
                if EXPLORE {
                    f += d;
                }
                system.step(c, &gains, f)
            };
            let dofs = systems
                .iter_mut()
                .zip(&constants)
                .zip(row.iter_mut())
                .zip(&drawn);
            // As in the tick: the sums of two or more dofs all at once.
            let mut sums = [0.0f32; D];
            if K > 1 && rows.sums_into(active.clone(), psi, K, &mut sums) {
                for ((((system, c), out), &d), &sum) in dofs.zip(&sums) {
                    *out = step(system, c, sum, d);
                }
            } else {
                for ((((system, c), out), &d), p) in dofs.zip(params) {
                    let sum = dot(psi, p.weights.get(active.clone()).unwrap_or(&[]));
                    *out = step(system, c, sum, d);
                }
            }
            if EXPLORE {
                if let Some(r) = deviate_rows.next() {
                    for (r, d) in r.iter_mut().zip(&drawn) {
                        *r = *d;
                    }
                }
            }
            phase.step(dt_tau, alpha_z);
            tick = tick.saturating_add(1);
            done += 1;
        }
        self.dofs.set_first(&systems);
        self.phase = phase;
        self.ticks = tick;
        if done > 0 && EXPLORE {
            if let Some(last) = self.deviates.first_chunk_mut::<K>() {
                *last = drawn;
            }
        }
        done
    }
}
