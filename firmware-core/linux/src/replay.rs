//! The active policy's [`PhaseTable`], kept for the node's ticks to replay
//! ([`firmware_core::node::Node::tick_replaying`]) in storage allocated once.
//!
//! A Linux control computer has the memory for a whole movement's kernel
//! activations, which a microcontroller has not: replayed, the policy's
//! part of a 7-dof tick with 3-D coupling does about half the work (the
//! node's whole tick, with its frames, about 9 % less). A new table is
//! started only when a policy of other bases or phase constants becomes
//! active, in the storage of the last one, and built [`TICKS_PER_PERIOD`]
//! ticks a period, between ticks; a tick the table does not cover (past its
//! end, or not yet built) is computed, with the same bits.

use std::collections::TryReserveError;

use firmware_core::phase_table::{PhaseEntry, PhaseTable};
use firmware_core::{HostPolicy, HOST_COUPLING_KERNELS, HOST_KERNELS};

/// Ticks of the table built per control period: about a tenth of a
/// coupled 7-dof table's 2,500 ticks, so no period pays for all of it
/// (building a tick costs about what computing its activations does).
pub const TICKS_PER_PERIOD: usize = 250;

/// The table of the policy a node runs, and the storage it is built in.
#[derive(Debug)]
pub struct ReplayTable {
    ticks: usize,
    state: State,
}

/// The storage, before the first policy is armed, then its table.
#[derive(Debug)]
enum State {
    Storage(Vec<PhaseEntry>, Vec<f32>),
    Table(PhaseTable<Vec<f32>, Vec<PhaseEntry>>),
}

impl ReplayTable {
    /// Storage for `ticks` ticks of any host policy (each tick's windows
    /// hold at most every shape and coupling kernel: 640 bytes a tick),
    /// allocated now; an error if there is not that much memory.
    pub fn new(ticks: usize) -> Result<Self, TryReserveError> {
        let values = ticks.saturating_mul(HOST_KERNELS + HOST_COUPLING_KERNELS);
        let mut entries = Vec::new();
        entries.try_reserve_exact(ticks)?;
        entries.resize(ticks, PhaseEntry::default());
        let mut storage = Vec::new();
        storage.try_reserve_exact(values)?;
        storage.resize(values, 0.0);
        Ok(Self {
            ticks,
            state: State::Storage(entries, storage),
        })
    }

    /// Ticks a table covers.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// One period's work on the table of `policy`: starts a new one, in the
    /// last one's storage, unless the one held fits it already (the same
    /// bases and phase constants: then its values are the same), and builds
    /// up to [`TICKS_PER_PERIOD`] more of its ticks. Returns how many it
    /// built. Allocates nothing.
    pub fn refresh(&mut self, policy: Option<&HostPolicy>) -> usize {
        let Some(policy) = policy else {
            return 0;
        };
        if self.ticks == 0 {
            return 0;
        }
        let fits = matches!(&self.state, State::Table(t) if policy.fits_phase_table(t));
        if !fits {
            let empty = State::Storage(Vec::new(), Vec::new());
            let (entries, values) = match std::mem::replace(&mut self.state, empty) {
                State::Storage(entries, values) => (entries, values),
                State::Table(table) => table.into_storage(),
            };
            self.state = State::Table(policy.start_phase_table(entries, values));
        }
        match &mut self.state {
            State::Table(table) if table.built() < table.ticks() => {
                policy.extend_phase_table(table, TICKS_PER_PERIOD)
            }
            _ => 0,
        }
    }

    /// The table, as far as it is built (none before a policy is armed).
    pub fn table(&self) -> Option<&PhaseTable<Vec<f32>, Vec<PhaseEntry>>> {
        match &self.state {
            State::Table(table) => Some(table),
            State::Storage(..) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware_core::{default_constants, HostParams, PolicyShape};

    fn policy(kernels: u16, duration: f32) -> HostPolicy {
        let shape = PolicyShape {
            dofs: 2,
            kernels,
            coupling_kernels: 0,
            ext_dims: 0,
        };
        let mut params = HostParams::zeroed(shape, default_constants(duration));
        for (k, dof) in params.dofs.iter_mut().take(2).enumerate() {
            dof.goal = 1.0 + k as f32;
            for (i, w) in dof
                .weights
                .iter_mut()
                .take(usize::from(kernels))
                .enumerate()
            {
                *w = (i as f32 * 0.7).sin() * 50.0;
            }
        }
        HostPolicy::new(params).expect("a valid policy")
    }

    #[test]
    fn the_table_is_built_a_period_at_a_time_once_per_bases_and_replays_bit_for_bit() {
        let mut replay = ReplayTable::new(600).expect("600 ticks of storage");
        assert_eq!(replay.refresh(None), 0);
        assert!(replay.table().is_none());
        let mut computed = policy(12, 1.0);
        let mut replayed = policy(12, 1.0);
        // Ticks run while the table is built, a period's share after each.
        let mut ticks_replayed = 0;
        for _ in 0..700 {
            if let Some(table) = replay.table() {
                ticks_replayed += usize::from(replayed.replays_next_tick(table));
            }
            let a = computed.tick(None);
            let b = match replay.table() {
                Some(table) => replayed.tick_replaying(None, table),
                None => replayed.tick(None),
            };
            for (a, b) in a.desired.iter().zip(&b.desired) {
                assert_eq!(a.position.to_bits(), b.position.to_bits());
                assert_eq!(a.velocity.to_bits(), b.velocity.to_bits());
                assert_eq!(a.acceleration.to_bits(), b.acceleration.to_bits());
            }
            replay.refresh(Some(&computed));
        }
        let table = replay.table().expect("built");
        assert_eq!((table.built(), table.ticks()), (600, 600));
        // Built over three periods, far ahead of the movement: only the
        // first tick, before the table, and those past its end are computed.
        assert_eq!(ticks_replayed, 599);
        // Another policy of the same bases: the table fits already.
        assert_eq!(replay.refresh(Some(&policy(12, 1.0))), 0);
        // Other bases, other phase constants: started again, in the same storage.
        for other in [policy(20, 1.0), policy(20, 2.0)] {
            assert!(!other.fits_phase_table(replay.table().expect("built")));
            assert_eq!(replay.refresh(Some(&other)), TICKS_PER_PERIOD);
            assert!(other.fits_phase_table(replay.table().expect("started")));
            while replay.refresh(Some(&other)) > 0 {}
            assert_eq!(replay.table().map(|t| t.built()), Some(600));
        }
    }

    #[test]
    fn storage_the_machine_cannot_give_is_an_error_not_a_panic() {
        assert!(ReplayTable::new(usize::MAX / 2).is_err());
    }

    #[test]
    fn no_ticks_no_table() {
        let mut replay = ReplayTable::new(0).expect("no storage");
        assert_eq!(replay.refresh(Some(&policy(12, 1.0))), 0);
        assert!(replay.table().is_none());
    }
}
