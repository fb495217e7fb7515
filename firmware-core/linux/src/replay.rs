//! The active policy's [`PhaseTable`], kept for the node's ticks to replay
//! ([`firmware_core::node::Node::tick_replaying`]) in storage allocated once.
//!
//! A Linux control computer has the memory for a whole movement's kernel
//! activations, which a microcontroller has not: replayed, a 7-dof tick with
//! 3-D coupling does less than half the work. The table is rebuilt only when
//! a policy of other bases or phase constants becomes active, between ticks,
//! in the storage of the last one; a tick the table does not cover (past its
//! end, or before it is built) is computed, with the same bits.

use firmware_core::phase_table::{PhaseEntry, PhaseTable};
use firmware_core::{HostPolicy, HOST_COUPLING_KERNELS, HOST_KERNELS};

/// The table of the policy a node runs, and the storage it is built in.
#[derive(Debug)]
pub struct ReplayTable {
    ticks: usize,
    table: Option<PhaseTable<Vec<f32>, Vec<PhaseEntry>>>,
    storage: Option<(Vec<PhaseEntry>, Vec<f32>)>,
}

impl ReplayTable {
    /// Storage for `ticks` ticks of any host policy: each tick's windows
    /// hold at most every shape and coupling kernel.
    pub fn new(ticks: usize) -> Self {
        let values = ticks.saturating_mul(HOST_KERNELS + HOST_COUPLING_KERNELS);
        Self {
            ticks,
            table: None,
            storage: Some((Vec::with_capacity(ticks), vec![0.0; values])),
        }
    }

    /// Ticks a table covers.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// Builds the table of `policy` unless the one held fits it already
    /// (the same bases and phase constants: then its values are the same).
    /// Returns whether it built one. Allocates nothing.
    pub fn refresh(&mut self, policy: Option<&HostPolicy>) -> bool {
        let Some(policy) = policy else {
            return false;
        };
        if self.ticks == 0
            || self
                .table
                .as_ref()
                .is_some_and(|t| policy.fits_phase_table(t))
        {
            return false;
        }
        let Some((mut entries, values)) = self
            .table
            .take()
            .map(PhaseTable::into_storage)
            .or_else(|| self.storage.take())
        else {
            return false;
        };
        entries.clear();
        entries.resize(self.ticks, PhaseEntry::default());
        match policy.phase_table(entries, values) {
            Ok(table) => {
                self.table = Some(table);
                true
            }
            // Not expected (the values hold every kernel of every tick);
            // without a table every tick is computed.
            Err(_) => {
                self.ticks = 0;
                false
            }
        }
    }

    /// The table, once one is built.
    pub fn table(&self) -> Option<&PhaseTable<Vec<f32>, Vec<PhaseEntry>>> {
        self.table.as_ref()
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
    fn the_table_is_built_once_per_bases_and_replays_the_ticks_bit_for_bit() {
        let mut replay = ReplayTable::new(600);
        assert!(!replay.refresh(None));
        assert!(replay.table().is_none());
        let mut computed = policy(12, 1.0);
        assert!(replay.refresh(Some(&computed)));
        // Another policy of the same bases: the table fits already.
        let mut replayed = policy(12, 1.0);
        assert!(!replay.refresh(Some(&replayed)));
        let table = replay.table().expect("built");
        assert_eq!(table.ticks(), 600);
        // Past the table's end the ticks are computed.
        let mut ticks_replayed = 0;
        for _ in 0..700 {
            ticks_replayed += usize::from(replayed.replays_next_tick(table));
            let (a, b) = (computed.tick(None), replayed.tick_replaying(None, table));
            for (a, b) in a.desired.iter().zip(&b.desired) {
                assert_eq!(a.position.to_bits(), b.position.to_bits());
                assert_eq!(a.velocity.to_bits(), b.velocity.to_bits());
                assert_eq!(a.acceleration.to_bits(), b.acceleration.to_bits());
            }
        }
        assert_eq!(ticks_replayed, 600);
        // Other bases, other phase constants: built again, in the same storage.
        let other = policy(20, 1.0);
        assert!(!other.fits_phase_table(replay.table().expect("built")));
        assert!(replay.refresh(Some(&other)));
        assert!(other.fits_phase_table(replay.table().expect("built")));
        let slower = policy(20, 2.0);
        assert!(replay.refresh(Some(&slower)));
        assert!(slower.fits_phase_table(replay.table().expect("built")));
    }

    #[test]
    fn no_ticks_no_table() {
        let mut replay = ReplayTable::new(0);
        assert!(!replay.refresh(Some(&policy(12, 1.0))));
        assert!(replay.table().is_none());
    }
}
