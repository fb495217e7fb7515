//! The trainer's side of the CAN bus to a core.
//!
//! - [`link`]: messages out and in over any `embedded_can::nb::Can` port,
//!   and the policy upload with retries ([`link::UploadPolicy`]);
//! - [`deploy`](mod@deploy): the handshake and upload of `host-trainer deploy`;
//! - [`bus_executor`]: candidates run on a core node over a bus, with the
//!   simulated robot and camera on it, as a learning run's executor;
//! - [`candump`]: `candump -L` logs decoded;
//! - [`secure`]: authenticated control on the host's side (sessions, the
//!   key file).
//!
//! The ports themselves (SocketCAN, the in-memory bus with fault injection)
//! are the `can-ports` crate's; the wire format is the `protocol` crate's.

pub mod bus_executor;
pub mod candump;
pub mod deploy;
pub mod link;
pub mod secure;

pub use bus_executor::{BusError, BusExecutor, SimCore, CORE};
pub use deploy::{deploy, DeployError, DeployReport};
pub use link::{HelloAnswer, Link, LinkError, Received, UploadOutcome, UploadPolicy};
pub use secure::{HostAuth, HostKeys, KeyFile, KeyFileError};
