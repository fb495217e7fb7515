//! The runner's keys: a key file (`protocol::secoc::parse_key_file`'s
//! format) that others may not read, and the entropy of its session numbers.

use std::path::Path;

use anyhow::{bail, Context, Result};
use firmware_core::auth::KeySet;
use protocol::secoc::Role;

/// The four keys of the key file at `path`; refuses a file every user may
/// read (mode & 0o004) and one that lacks a role's key.
pub fn read_key_file(path: &Path) -> Result<KeySet> {
    use std::os::unix::fs::PermissionsExt;
    let shown = path.display();
    let mode = std::fs::metadata(path)
        .with_context(|| format!("cannot read key file {shown}"))?
        .permissions()
        .mode();
    if mode & 0o004 != 0 {
        bail!(
            "key file {shown} is readable by every user (mode {:o}); run `chmod 600 {shown}`",
            mode & 0o777
        );
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read key file {shown}"))?;
    let keys = protocol::secoc::parse_key_file(&text).map_err(|line| {
        anyhow::anyhow!(
            "key file {shown}, line {line}: expected `host|core|camera|robot` and 32 hex digits"
        )
    })?;
    let mut set = [[0u8; 16]; 4];
    for role in Role::ALL {
        set[role.index()] = keys[role.index()]
            .with_context(|| format!("key file {shown} has no `{}` key", role.name()))?;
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
