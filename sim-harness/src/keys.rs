//! The simulated sensors' keys: the `camera` and `robot` lines of a key
//! file, read by [`secoc_keyfile`] under the rule every program of the
//! project applies: one that every user may read is refused.

use std::path::Path;

use protocol::secoc::{Key, Role};
pub use secoc_keyfile::{KeyFile, KeyFileError};

/// The camera's and the joint sensors' keys in the key file at `path`.
pub fn read_sensor_keys(path: &Path) -> Result<(Key, Key), KeyFileError> {
    sensors(&KeyFile::read(path)?)
}

/// The sensors' keys in the text of a key file called `path`.
pub fn sensor_keys(path: &str, text: &str) -> Result<(Key, Key), KeyFileError> {
    sensors(&KeyFile::parse(path, text)?)
}

fn sensors(file: &KeyFile) -> Result<(Key, Key), KeyFileError> {
    Ok((file.key(Role::Camera)?, file.key(Role::Robot)?))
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
