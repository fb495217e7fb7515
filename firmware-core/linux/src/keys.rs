//! The runner's keys: a key file (`protocol::secoc::parse_key_file`'s
//! format) that others may not read, and the entropy of its session numbers.

use std::path::Path;

use anyhow::{Context, Result};
use firmware_core::auth::KeySet;
use protocol::secoc::Role;

/// The four keys of the key file at `path` ([`secoc_keyfile`]:
/// refuses a file every user may read and one that lacks a role's key).
pub fn read_key_file(path: &Path) -> Result<KeySet> {
    let file = secoc_keyfile::KeyFile::read(path)?;
    let mut set = [[0u8; 16]; 4];
    for (slot, role) in set.iter_mut().zip(Role::ALL) {
        *slot = file.key(role)?;
    }
    Ok(KeySet(set))
}

/// 64 bits from the OS's random source: the seed of the core's session
/// numbers, new at every start so that a session recorded before a restart
/// cannot be replayed after it.
pub fn entropy() -> Result<u64> {
    use std::io::Read;
    let mut b = [0u8; 8];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut b))
        .context("cannot read /dev/urandom")?;
    Ok(u64::from_le_bytes(b))
}
