//! The key file every host-side program of the project reads: lines
//! `ROLE HEX32` ([`protocol::secoc::parse_key_file`]'s format), refused when
//! every user may read it (mode `& 0o004`, `protocol/SPEC.md` 9.9). The
//! trainer, the Linux runner and the simulated robot apply this one rule.
//! A crate of its own because it needs `std`; `protocol` stays `no_std`.

use std::fmt;
use std::path::Path;

use protocol::secoc::{self, Key, Role};

/// Why a key file is unusable.
#[derive(Debug)]
#[non_exhaustive]
pub enum KeyFileError {
    /// It cannot be read.
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Others may read it.
    WorldReadable {
        /// The file.
        path: String,
        /// Its permission bits.
        mode: u32,
    },
    /// A line is not `ROLE HEX32`.
    Syntax {
        /// The file.
        path: String,
        /// The line, from 1.
        line: usize,
    },
    /// A role the program needs has no key.
    Missing {
        /// The file.
        path: String,
        /// The role.
        role: &'static str,
    },
}

impl fmt::Display for KeyFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Read { path, source } => write!(f, "cannot read key file {path}: {source}"),
            Self::WorldReadable { path, mode } => write!(
                f,
                "key file {path} is readable by every user (mode {mode:o}); run `chmod 600 {path}`"
            ),
            Self::Syntax { path, line } => write!(
                f,
                "key file {path}, line {line}: expected `host|core|camera|robot` and 32 hex digits"
            ),
            Self::Missing { path, role } => write!(f, "key file {path} has no `{role}` key"),
        }
    }
}

impl std::error::Error for KeyFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Read { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// The keys of a key file, by role: lines `ROLE HEX` (`host`, `core`,
/// `camera`, `robot`, each with 32 hex digits); `#` starts a comment.
#[derive(Clone, PartialEq, Eq)]
pub struct KeyFile {
    path: String,
    keys: [Option<Key>; 4],
}

impl fmt::Debug for KeyFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("KeyFile").field("path", &self.path).finish()
    }
}

impl KeyFile {
    /// Reads `path`, refusing a file that every user may read.
    pub fn read(path: &Path) -> Result<Self, KeyFileError> {
        let shown = path.display().to_string();
        let read_error = |source| KeyFileError::Read {
            path: shown.clone(),
            source,
        };
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(path)
                .map_err(read_error)?
                .permissions()
                .mode();
            if mode & 0o004 != 0 {
                return Err(KeyFileError::WorldReadable {
                    path: shown,
                    mode: mode & 0o777,
                });
            }
        }
        let text = std::fs::read_to_string(path).map_err(read_error)?;
        Self::parse(&shown, &text)
    }

    /// Parses the text of a key file called `path`.
    pub fn parse(path: &str, text: &str) -> Result<Self, KeyFileError> {
        let keys = secoc::parse_key_file(text).map_err(|line| KeyFileError::Syntax {
            path: path.to_string(),
            line,
        })?;
        Ok(Self {
            path: path.to_string(),
            keys,
        })
    }

    /// The key of `role`.
    pub fn key(&self, role: Role) -> Result<Key, KeyFileError> {
        self.keys
            .get(role.index())
            .copied()
            .flatten()
            .ok_or(KeyFileError::Missing {
                path: self.path.clone(),
                role: role.name(),
            })
    }

    /// The text of a key file with `keys` in [`Role::ALL`] order.
    pub fn format(keys: &[Key; 4]) -> String {
        let mut out = String::from("# motor-primitives node keys: ROLE then 128 bits in hex\n");
        for (role, key) in Role::ALL.iter().zip(keys) {
            let hex: String = key.iter().map(|b| format!("{b:02x}")).collect();
            out.push_str(&format!("{} {hex}\n", role.name()));
        }
        out
    }
}
