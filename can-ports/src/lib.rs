//! CAN ports for everything on the host side of the bus: the trainer, the
//! Linux core runner, the simulated robot and the end-to-end tests.
//!
//! Both ports implement `embedded_can::nb::Can` with
//! [`protocol::can::CanFrame`] frames, so the code that talks to a core (the
//! trainer's link, the core's node loop, the robot) is written once and runs
//! over either unchanged, as it would over a microcontroller's CAN
//! peripheral:
//!
//! - [`bus`]: an in-memory bus that advances in control ticks, delivers by
//!   identifier priority, and loses, corrupts, duplicates, delays and
//!   reorders frames from one seed, so a faulty run replays exactly;
//! - [`socketcan`] (Linux): one raw CAN FD socket of an interface (`can0`,
//!   `vcan0`), classic and FD frames, non-blocking, allocation-free.
//!
//! Neither port knows any message: framing and decoding are the protocol
//! crate's.

pub mod bus;
#[cfg(target_os = "linux")]
pub mod socketcan;
