//! The host's end of authenticated control ([`protocol::secoc`]): its
//! commands secured with the host key, the core's verdicts checked with the
//! core key, one session per core, and the key file.
//!
//! The host opens a session with `Hello`, whose full 64-bit hello freshness
//! must exceed every one the core accepted since it started: it counts up
//! from a start the caller gives (the wall clock in microseconds for the
//! CLI, so a restarted trainer is ahead of its last run; a fixed value in
//! tests). The core's `HelloAck` names the session; from then on every
//! command carries the next counter of its identifier, and a verdict
//! (`HelloAck`, `PolicyResult`, `RolloutReport`) that fails its MAC or is
//! stale is dropped and counted, never acted on.

use std::collections::HashMap;

use protocol::id::{Kind, Node};
use protocol::secoc::{self, AuthError, Key, MacKey, Parts, Profile, Role, RxStreams, TxStreams};

/// The keys a host needs: its own, to secure its commands, and the core's,
/// to check the verdicts.
#[derive(Clone, PartialEq, Eq)]
pub struct HostKeys {
    /// Signs the host's commands.
    pub host: Key,
    /// Checks the core's verdicts.
    pub core: Key,
}

impl std::fmt::Debug for HostKeys {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("HostKeys(..)")
    }
}

pub use secoc_keyfile::{KeyFile, KeyFileError};

impl HostKeys {
    /// The host's pair from a key file.
    pub fn from_file(file: &KeyFile) -> Result<Self, KeyFileError> {
        Ok(Self {
            host: file.key(Role::Host)?,
            core: file.key(Role::Core)?,
        })
    }
}

#[derive(Debug, Default)]
struct Peer {
    tx: TxStreams,
    rx: RxStreams,
    hello: Option<u64>,
    image_tag: [u8; secoc::IMAGE_TAG_LEN],
}

/// The host's security state over one link.
#[derive(Debug)]
pub struct HostAuth {
    host: MacKey,
    core: MacKey,
    profile: Profile,
    next_hello: u64,
    peers: HashMap<Node, Peer>,
    /// Verdicts accepted.
    pub accepted: u64,
    /// Verdicts dropped: bad MAC, stale, or no session.
    pub rejected: u64,
}

impl HostAuth {
    /// Keys `keys` on frames of `mtu` bytes; the first `Hello` carries
    /// hello freshness `hello_start`.
    pub fn new(keys: &HostKeys, mtu: usize, hello_start: u64) -> Self {
        Self {
            host: MacKey::new(&keys.host),
            core: MacKey::new(&keys.core),
            profile: Profile::for_mtu(mtu),
            next_hello: hello_start,
            peers: HashMap::new(),
            accepted: 0,
            rejected: 0,
        }
    }

    /// The session with core `node`, once its `HelloAck` was accepted.
    pub fn session(&self, node: Node) -> Option<u32> {
        self.peers.get(&node).and_then(|p| p.tx.session())
    }

    /// The image tag the next `PolicyCommit` to `node` carries.
    pub fn set_image_tag(&mut self, node: Node, upload: u16, image: &[u8]) {
        let session = self.session(node).unwrap_or(0);
        let tag = secoc::image_tag(&self.host, session, upload, image);
        self.peers.entry(node).or_default().image_tag = tag;
    }

    /// The host's message `payload` of `kind` for `node` on `id`, secured.
    pub fn seal(
        &mut self,
        node: Node,
        kind: Kind,
        id: u16,
        payload: &[u8],
    ) -> Result<Vec<u8>, AuthError> {
        if secoc::sender(kind) != Some(Role::Host) {
            return Ok(payload.to_vec());
        }
        let peer = self.peers.entry(node).or_default();
        let first = payload.first().copied().unwrap_or(0);
        let (extra, fv): (&[u8], u64) = if kind == Kind::Hello {
            let fv = self.next_hello;
            self.next_hello = self.next_hello.checked_add(1).ok_or(AuthError::Exhausted)?;
            peer.hello = Some(fv);
            (&[], fv)
        } else if Profile::extra_of(kind, first) > 0 {
            (&peer.image_tag, peer.tx.next(kind)?)
        } else {
            (&[], peer.tx.next(kind)?)
        };
        let mut out = vec![0u8; payload.len() + secoc::MAX_TRAILER];
        let n = secoc::seal(
            &self.host,
            &self.profile,
            kind,
            id,
            payload,
            extra,
            fv,
            &mut out,
        )?
        .len();
        out.truncate(n);
        Ok(out)
    }

    /// The payload of the received message `bytes` of `kind` from `node`
    /// on `id`, if it is not secured or passes its checks; a `HelloAck`
    /// that passes opens the session.
    pub fn open<'a>(
        &mut self,
        node: Node,
        kind: Kind,
        id: u16,
        bytes: &'a [u8],
    ) -> Option<&'a [u8]> {
        if secoc::sender(kind) != Some(Role::Core) {
            return Some(bytes);
        }
        let peer = self.peers.entry(node).or_default();
        let result = if kind == Kind::HelloAck {
            Parts::split(bytes, kind, &self.profile).and_then(|parts| {
                let hello = peer.hello.ok_or(AuthError::NoSession)?;
                if !self.core.verify(id, &parts, hello) {
                    return Err(AuthError::BadMac);
                }
                let session = parts
                    .extra
                    .first_chunk::<4>()
                    .map(|s| u32::from_le_bytes(*s))
                    .ok_or(AuthError::Truncated)?;
                // One answer per Hello: a second (replayed) one is stale.
                peer.hello = None;
                peer.tx.start(session);
                peer.rx.start(session);
                Ok(parts)
            })
        } else {
            peer.rx.open(&self.core, &self.profile, kind, id, bytes)
        };
        match result {
            Ok(parts) => {
                self.accepted += 1;
                Some(parts.payload)
            }
            Err(_) => {
                self.rejected += 1;
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_files_parse_and_say_what_is_wrong() {
        let keys = [[1u8; 16], [2; 16], [3; 16], [4; 16]];
        let text = KeyFile::format(&keys);
        let file = KeyFile::parse("k", &text).unwrap();
        assert_eq!(HostKeys::from_file(&file).unwrap().core, [2; 16]);
        assert_eq!(file.key(Role::Robot).unwrap(), [4; 16]);
        let partial =
            KeyFile::parse("k", "host 00112233445566778899aabbccddeeff # ours\n").unwrap();
        assert!(matches!(
            partial.key(Role::Core),
            Err(KeyFileError::Missing { role: "core", .. })
        ));
        for bad in ["host 0011", "hots 00112233445566778899aabbccddeeff", "host"] {
            assert!(matches!(
                KeyFile::parse("k", bad),
                Err(KeyFileError::Syntax { line: 1, .. })
            ));
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_world_readable_key_file_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("keyfile-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("node.key");
        std::fs::write(&path, KeyFile::format(&[[7; 16]; 4])).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = KeyFile::read(&path).unwrap_err();
        assert!(matches!(e, KeyFileError::WorldReadable { mode: 0o644, .. }));
        assert!(e.to_string().contains("chmod 600"), "{e}");
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        assert_eq!(
            KeyFile::read(&path).unwrap().key(Role::Camera).unwrap(),
            [7; 16]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
