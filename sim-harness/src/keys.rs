//! The simulated sensors' keys: the `camera` and `robot` lines of a key
//! file (`protocol::secoc::parse_key_file`'s format), read under the rule
//! every program of the project applies to a key file: one that every user
//! may read (mode `& 0o004`) is refused (`protocol/SPEC.md` 9.9).

use std::path::Path;

use protocol::secoc::{self, Key, Role};

/// Why a key file gave no sensor keys.
#[derive(Debug, thiserror::Error)]
pub enum KeyFileError {
    /// It cannot be read.
    #[error("cannot read key file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Others may read it.
    #[error("key file {path} is readable by every user (mode {mode:o}); run `chmod 600 {path}`")]
    WorldReadable {
        /// The file.
        path: String,
        /// Its permission bits.
        mode: u32,
    },
    /// A line is not `ROLE HEX32`.
    #[error("key file {path}, line {line}: expected `host|core|camera|robot` and 32 hex digits")]
    Syntax {
        /// The file.
        path: String,
        /// The line, from 1.
        line: usize,
    },
    /// A sensor has no key.
    #[error("key file {path} has no `{role}` key")]
    Missing {
        /// The file.
        path: String,
        /// The role.
        role: &'static str,
    },
}

/// The camera's and the joint sensors' keys in the key file at `path`.
pub fn read_sensor_keys(path: &Path) -> Result<(Key, Key), KeyFileError> {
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
    sensor_keys(&shown, &text)
}

/// The sensors' keys in the text of a key file called `path`.
pub fn sensor_keys(path: &str, text: &str) -> Result<(Key, Key), KeyFileError> {
    let keys = secoc::parse_key_file(text).map_err(|line| KeyFileError::Syntax {
        path: path.to_string(),
        line,
    })?;
    let key = |role: Role| {
        keys.get(role.index())
            .copied()
            .flatten()
            .ok_or(KeyFileError::Missing {
                path: path.to_string(),
                role: role.name(),
            })
    };
    Ok((key(Role::Camera)?, key(Role::Robot)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# test keys\ncamera 000102030405060708090a0b0c0d0e0f\nrobot ffeeddccbbaa99887766554433221100\n";

    #[test]
    fn reads_the_sensor_keys_and_refuses_what_is_missing_or_malformed() {
        let (camera, robot) = sensor_keys("k", TEXT).unwrap();
        assert_eq!(camera[15], 0x0f);
        assert_eq!(robot[0], 0xff);
        assert!(matches!(
            sensor_keys("k", "camera 000102030405060708090a0b0c0d0e0f\n"),
            Err(KeyFileError::Missing { role: "robot", .. })
        ));
        assert!(matches!(
            sensor_keys("k", "camera 0001\n"),
            Err(KeyFileError::Syntax { line: 1, .. })
        ));
    }

    #[cfg(unix)]
    #[test]
    fn a_key_file_every_user_may_read_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let path = std::env::temp_dir().join(format!("sim-robot-keys-{}", std::process::id()));
        std::fs::write(&path, TEXT).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        let open = read_sensor_keys(&path);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        let private = read_sensor_keys(&path);
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(
            open,
            Err(KeyFileError::WorldReadable { mode: 0o644, .. })
        ));
        assert!(private.is_ok());
    }
}
