//! The wire schema between the host trainer and the motor-primitive core.
//!
//! `protocol` is `#![no_std]` and never allocates: every encoder writes into a
//! caller's buffer and every decoder reads from a borrowed slice, so the same
//! code runs on the trainer and on a Cortex-M4F. It knows nothing about motor
//! primitives beyond the plain numbers it carries; the meaning of those numbers
//! belongs to `firmware-core`.
//!
//! What is here:
//! - [`crc`]: the CRC-32 that guards every message.
//! - [`message`]: the message set, its schema hash and size bounds.
//! - [`id`]: CAN identifiers, one per kind and direction, with a node number.
//! - [`alive`]: alive counters of cyclic messages (loss, repetition, reordering).
//! - [`can`]: a frame type for the `embedded_can` traits, classic and FD.
//! - [`framing`]: segmentation of messages into classic CAN and CAN FD frames, and reassembly.
//! - [`policy`]: the policy's shape and constants, and the *policy image*, the
//!   postcard encoding of a whole policy (header plus its parameters in the
//!   canonical order that `firmware-core` defines).
//!
//! - [`secoc`]: authenticated messages (AES-128-CMAC, freshness, sessions) after AUTOSAR SecOC.
//!   Its AES-128-CMAC (subkeys computed once per key) and the table AES of
//!   the Cortex-M4F (feature `aes-table`) are the `secoc-cmac` crate
//!   (`protocol/cmac`), re-exported as [`aes_table`] and [`cmac128`].
//!
//! No byte sequence can make a decoder panic; every failure is a typed error.
#![no_std]
#![warn(missing_docs)]
// The header's promise, enforced: no accessor indexes, unwraps or panics
// outside tests.
#![deny(
    clippy::indexing_slicing,
    clippy::panic,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::unreachable,
    clippy::todo
)]
#![cfg_attr(
    test,
    allow(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic
    )
)]

#[cfg(test)]
extern crate std;

pub mod alive;
pub mod can;
pub mod crc;
pub mod framing;
pub mod id;
pub mod message;
pub mod policy;
pub mod secoc;

pub use secoc_cmac::{aes_table, cmac128};

/// Version of the wire format described by this crate.
pub const PROTOCOL_VERSION: u16 = 1;
