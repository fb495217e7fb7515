//! Deploying a policy to a core: handshake, upload, and what the core said.

use embedded_can::nb::Can;
use protocol::can::CanFrame;
use protocol::id::Node;
use protocol::message::{StoredPolicy, SCHEMA_HASH};
use protocol::policy::PolicyShape;
use protocol::PROTOCOL_VERSION;

use super::link::{HelloAnswer, Link, LinkError, UploadPolicy};
use crate::policy::{PolicyFile, PolicyFileError};

/// What a deployment found out.
#[derive(Debug, Clone, PartialEq)]
pub struct DeployReport {
    /// The core's protocol version and schema hash.
    pub version: (u16, u32),
    /// The largest policy the core holds.
    pub capacity: PolicyShape,
    /// Attempts until the core accepted the upload.
    pub attempts: u32,
    /// Bytes of the policy image.
    pub image_bytes: usize,
    /// CRC-32 of the policy image, as a core reports a stored policy.
    pub image_crc: u32,
    /// The policy the core had in storage at the handshake (from its
    /// HelloAck); `None` for a core without storage or with nothing stored.
    pub stored_before: Option<StoredPolicy>,
    /// What the core had in storage after the upload (a second handshake);
    /// `None` if it keeps nothing or did not answer.
    pub stored_after: Option<StoredPolicy>,
}

impl DeployReport {
    /// Whether the core stored this policy, so that it survives a power cycle.
    pub fn persisted(&self) -> bool {
        self.stored_after
            .is_some_and(|s| s.image_crc == self.image_crc && Some(s) != self.stored_before)
    }
}

/// Why a deployment failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DeployError {
    /// The policy file is unusable.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    /// The link failed or the core refused.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The core did not answer the handshake.
    #[error("core {0} did not answer the handshake")]
    NoCore(Node),
    /// The core speaks another protocol.
    #[error("core {node} speaks protocol {protocol} with schema {schema:#010x}; this trainer speaks {PROTOCOL_VERSION} (2 with --key) with {SCHEMA_HASH:#010x}")]
    VersionMismatch {
        /// The core.
        node: Node,
        /// Its protocol version.
        protocol: u16,
        /// Its schema hash.
        schema: u32,
    },
    /// The policy is larger than the core holds.
    #[error("the policy ({policy:?}) exceeds core {node}'s capacity ({capacity:?})")]
    TooLarge {
        /// The core.
        node: Node,
        /// The policy's shape.
        policy: PolicyShape,
        /// The core's capacity.
        capacity: PolicyShape,
    },
}

/// Shakes hands with core `node` over `link`, then uploads `policy` (up to
/// 5 attempts), calling `pump` between steps (a 2 ms wait on a real bus) and
/// waiting up to `wait` pumps for each answer.
pub fn deploy<C: Can<Frame = CanFrame>>(
    link: &mut Link<C>,
    node: Node,
    policy: &PolicyFile,
    wait: u32,
    mut pump: impl FnMut(),
) -> Result<DeployReport, DeployError> {
    let image = policy.to_image()?;
    let shape = policy.shape()?;
    // The handshake is repeated, as a Hello can be lost or sent before the
    // core listens.
    let answer = link.handshake(node, wait, &mut pump)?;
    let HelloAnswer {
        protocol,
        schema,
        capacity,
        stored: stored_before,
    } = answer.ok_or(DeployError::NoCore(node))?;
    if protocol != link.version() || schema != SCHEMA_HASH {
        return Err(DeployError::VersionMismatch {
            node,
            protocol,
            schema,
        });
    }
    if shape.dofs > capacity.dofs
        || shape.kernels > capacity.kernels
        || shape.coupling_kernels > capacity.coupling_kernels
        || shape.ext_dims > capacity.ext_dims
    {
        return Err(DeployError::TooLarge {
            node,
            policy: shape,
            capacity,
        });
    }
    let mut upload = 0u16;
    let attempts = UploadPolicy::DEFAULT.attempts;
    let outcome = link.upload(
        node,
        &image,
        &mut upload,
        UploadPolicy { attempts, wait },
        &mut pump,
    )?;
    // Asked again: a core with storage now reports the upload as stored.
    let stored_after = link
        .handshake(node, wait, &mut pump)?
        .and_then(|a| a.stored);
    Ok(DeployReport {
        version: (protocol, schema),
        capacity,
        attempts: outcome.attempts,
        image_bytes: image.len(),
        image_crc: protocol::crc::crc32(&image),
        stored_before,
        stored_after,
    })
}
