//! The phase and the kernels' activations of every tick of a movement,
//! computed once and replayed by [`Policy::tick_replaying`].
//!
//! [`Policy::tick_replaying`]: crate::Policy::tick_replaying
//! [`Policy::tick`]: crate::Policy::tick
//!
//! A policy's phase `z` depends only on the tick count and on `Δt·τ` and
//! `α_z` (the canonical system is not coupled to anything), and its bases
//! only on their kernel counts and `α_z`. So every rollout of the same
//! shape evaluates the same Gaussians at the same phases: a trainer that
//! runs thousands of candidates repeats that work in every tick, and it is
//! most of a tick's cost. A [`PhaseTable`] holds what
//! [`Basis::active_activations`](crate::basis::Basis::active_activations)
//! returns at each tick, the window of non-zero kernels and their values,
//! for the shape basis and, if the policy is coupled, the coupling basis.
//!
//! Replaying is the same computation, not an approximation: the table is
//! built only here, by the tick's own functions, and a replayed tick first
//! checks that the table was built for this policy's bases and constants and
//! that the entry's phase has the bits of the policy's own. Otherwise it
//! computes the tick as [`Policy::tick`] does. Either way the output has the
//! same bits (tested over random policies, and by the trainer's golden
//! learning curves).
//!
//! Storage is the caller's (`V` for the values, `I` for one [`PhaseEntry`]
//! per tick, each a type whose `AsRef` and `AsMut` show the same buffer, as
//! `Vec`s, arrays and slices do), so the table works without an allocator: a host passes
//! `Vec`s sized by [`Policy::phase_table_values`], a target fixed arrays;
//! [`Policy::phase_table`] builds it.
//!
//! [`Policy::phase_table_values`]: crate::Policy::phase_table_values
//! [`Policy::phase_table`]: crate::Policy::phase_table

use core::ops::Range;

use crate::basis::Basis;
use crate::canonical::CanonicalSystem;

/// What a table's activations depend on: both bases and the phase's
/// constants, as the bits of the policy that built it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PhaseKey {
    pub(crate) kernels: usize,
    /// Zero for a policy without external dimensions, whose tick does not
    /// evaluate its coupling basis.
    pub(crate) coupling_kernels: usize,
    pub(crate) alpha_z: u32,
    pub(crate) dt_tau: u32,
}

/// One tick's entry: its phase and where its two windows' values are.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PhaseEntry {
    z: f32,
    shape: Window,
    coupling: Window,
}

/// A run of non-zero activations: the first kernel, how many, and where the
/// values start in the table's value storage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Window {
    first: u32,
    len: u32,
    offset: u32,
}

impl Window {
    fn kernels(&self) -> Range<usize> {
        let first = self.first as usize;
        first..first + self.len as usize
    }

    fn values<'a>(&self, values: &'a [f32]) -> Option<&'a [f32]> {
        let offset = self.offset as usize;
        values.get(offset..offset + self.len as usize)
    }
}

/// Why a table could not be built in the storage given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PhaseTableError {
    /// The value storage holds fewer values than the ticks' windows need.
    ValuesTooShort {
        /// Values the windows need
        /// ([`Policy::phase_table_values`](crate::Policy::phase_table_values)).
        needed: usize,
        /// Values the storage holds.
        available: usize,
    },
}

impl core::fmt::Display for PhaseTableError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::ValuesTooShort { needed, available } => write!(
                f,
                "a phase table needs {needed} activation values, the storage holds {available}"
            ),
        }
    }
}

impl core::error::Error for PhaseTableError {}

/// No table: for [`Policy::tick_into`](crate::Policy::tick_into) where the
/// tick computes its kernels (its table type would otherwise be left open).
pub const NO_TABLE: Option<&PhaseTable<&[f32], &[PhaseEntry]>> = None;

/// The activations of a policy's movement, one entry per tick, replayed by
/// [`Policy::tick_replaying`](crate::Policy::tick_replaying); see the
/// module docs.
#[derive(Debug, Clone)]
pub struct PhaseTable<V, I> {
    key: PhaseKey,
    entries: I,
    values: V,
    /// Ticks built so far, from the first: a table may be built a few
    /// ticks at a time ([`crate::Policy::extend_phase_table`]).
    built: usize,
    /// The phase of tick `built`, where building goes on.
    next_z: f32,
    /// Values used so far.
    used: usize,
}

/// What a table is built from: a policy's bases and phase constants.
pub(crate) struct Source<'a, const N: usize, const M: usize> {
    pub(crate) key: PhaseKey,
    pub(crate) basis: &'a Basis<N>,
    pub(crate) coupling: &'a Basis<M>,
}

impl<const N: usize, const M: usize> Source<'_, N, M> {
    /// Calls `f` with every tick's phase and windows, as the tick computes them.
    fn walk(
        &self,
        ticks: usize,
        f: impl FnMut(usize, f32, Range<usize>, &[f32], Range<usize>, &[f32]) -> bool,
    ) -> f32 {
        self.walk_from(0, CanonicalSystem::new(), ticks, f)
    }

    /// [`Source::walk`] from tick `first`, whose phase is `phase`'s, for
    /// `ticks` ticks or until `f` says stop (returns `false`); the phase of
    /// the tick after the last one `f` took.
    fn walk_from(
        &self,
        first: usize,
        mut phase: CanonicalSystem,
        ticks: usize,
        mut f: impl FnMut(usize, f32, Range<usize>, &[f32], Range<usize>, &[f32]) -> bool,
    ) -> f32 {
        let key = self.key;
        let (alpha_z, dt_tau) = (f32::from_bits(key.alpha_z), f32::from_bits(key.dt_tau));
        let mut psi = [0.0f32; N];
        let mut psi_coupling = [0.0f32; M];
        for tick in first..first.saturating_add(ticks) {
            let z = phase.phase();
            let shape = self.basis.active_activations(z, &mut psi);
            let coupled = if key.coupling_kernels > 0 {
                self.coupling.active_activations(z, &mut psi_coupling)
            } else {
                0..0
            };
            let took = f(
                tick,
                z,
                shape.clone(),
                psi.get(shape).unwrap_or(&[]),
                coupled.clone(),
                psi_coupling.get(coupled).unwrap_or(&[]),
            );
            if !took {
                break;
            }
            phase.step(dt_tau, alpha_z);
        }
        phase.phase()
    }

    /// How many activation values a table of `ticks` ticks holds.
    pub(crate) fn values_needed(&self, ticks: usize) -> usize {
        let mut needed = 0;
        self.walk(ticks, |_, _, _, shape, _, coupling| {
            needed += shape.len() + coupling.len();
            true
        });
        needed
    }
}

impl<V, I> PhaseTable<V, I>
where
    V: AsRef<[f32]> + AsMut<[f32]>,
    I: AsRef<[PhaseEntry]> + AsMut<[PhaseEntry]>,
{
    /// The table of `source`, one tick per entry of `entries`, in the
    /// storage given (whose contents are overwritten).
    pub(crate) fn build<const N: usize, const M: usize>(
        source: &Source<'_, N, M>,
        entries: I,
        values: V,
    ) -> Result<Self, PhaseTableError> {
        let ticks = entries.as_ref().len();
        let needed = source.values_needed(ticks);
        let available = values.as_ref().len();
        if needed > available || u32::try_from(needed).is_err() {
            return Err(PhaseTableError::ValuesTooShort { needed, available });
        }
        let mut table = Self::start(source, entries, values);
        table.extend(source, ticks);
        Ok(table)
    }

    /// A table of `source` with no tick built yet, in the storage given.
    pub(crate) fn start<const N: usize, const M: usize>(
        source: &Source<'_, N, M>,
        entries: I,
        values: V,
    ) -> Self {
        Self {
            key: source.key,
            entries,
            values,
            built: 0,
            next_z: CanonicalSystem::new().phase(),
            used: 0,
        }
    }

    /// Builds up to `ticks` more ticks of `source` (which must be the one
    /// the table was started with), as many as its entries and values hold;
    /// returns how many.
    pub(crate) fn extend<const N: usize, const M: usize>(
        &mut self,
        source: &Source<'_, N, M>,
        ticks: usize,
    ) -> usize {
        if source.key != self.key {
            return 0;
        }
        let (slots, storage) = (self.entries.as_mut(), self.values.as_mut());
        let room = slots.len().saturating_sub(self.built).min(ticks);
        let (mut used, mut added) = (self.used, 0);
        let next = source.walk_from(
            self.built,
            CanonicalSystem::at(self.next_z),
            room,
            |tick, z, shape, psi, coupled, psi_coupling| {
                let end = used + psi.len() + psi_coupling.len();
                let (Some(slot), Some(to), Ok(_)) = (
                    slots.get_mut(tick),
                    storage.get_mut(used..end),
                    u32::try_from(end),
                ) else {
                    return false;
                };
                let (to_shape, to_coupling) = to.split_at_mut(psi.len());
                to_shape.copy_from_slice(psi);
                to_coupling.copy_from_slice(psi_coupling);
                let window = |kernels: Range<usize>, len: usize, offset: usize| Window {
                    first: kernels.start as u32,
                    len: len as u32,
                    offset: offset as u32,
                };
                *slot = PhaseEntry {
                    z,
                    shape: window(shape, psi.len(), used),
                    coupling: window(coupled, psi_coupling.len(), used + psi.len()),
                };
                used = end;
                added += 1;
                true
            },
        );
        // The walk ends at the phase of the first tick it did not take.
        self.next_z = next;
        self.built += added;
        self.used = used;
        added
    }
}

impl<V, I> PhaseTable<V, I> {
    /// The table's storage back, for the next table to be built in without
    /// a new allocation: the entries, then the values.
    pub fn into_storage(self) -> (I, V) {
        (self.entries, self.values)
    }
}

impl<V: AsRef<[f32]>, I: AsRef<[PhaseEntry]>> PhaseTable<V, I> {
    /// Ticks the table covers once built (its entries).
    pub fn ticks(&self) -> usize {
        self.entries.as_ref().len()
    }

    /// Ticks built so far, from the first: all of [`PhaseTable::ticks`]
    /// for a table [`crate::Policy::phase_table`] built, fewer while one
    /// is built a few ticks at a time.
    pub fn built(&self) -> usize {
        self.built
    }

    /// Whether the table was built for a policy of `key`.
    pub(crate) fn is_for(&self, key: &PhaseKey) -> bool {
        self.key == *key
    }

    /// The windows of tick `tick` if the table holds them for a policy of
    /// `key` whose phase is `z` now: the shape window's kernels and values,
    /// then the coupling window's.
    #[inline]
    pub(crate) fn at(&self, key: &PhaseKey, tick: u32, z: f32) -> Option<Replayed<'_>> {
        if *key != self.key {
            return None;
        }
        self.at_built(tick, z)
    }

    /// [`Self::at`] for a caller that has checked the key ([`Self::is_for`])
    /// once for many ticks.
    #[inline]
    pub(crate) fn at_built(&self, tick: u32, z: f32) -> Option<Replayed<'_>> {
        if tick as usize >= self.built {
            return None;
        }
        let entry = self.entries.as_ref().get(tick as usize)?;
        if entry.z.to_bits() != z.to_bits() {
            return None;
        }
        let values = self.values.as_ref();
        Some(Replayed {
            shape: entry.shape.kernels(),
            shape_values: entry.shape.values(values)?,
            coupling: entry.coupling.kernels(),
            coupling_values: entry.coupling.values(values)?,
        })
    }
}

/// One tick's windows as a table holds them.
pub(crate) struct Replayed<'a> {
    pub(crate) shape: Range<usize>,
    pub(crate) shape_values: &'a [f32],
    pub(crate) coupling: Range<usize>,
    pub(crate) coupling_values: &'a [f32],
}
