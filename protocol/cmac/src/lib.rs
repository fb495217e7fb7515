//! The MACs under the protocol's authenticated control (`protocol::secoc`):
//!
//! - [`cmac128`]: AES-128-CMAC (RFC 4493) whose subkeys are computed once
//!   per key, over any `cipher` block cipher;
//! - [`aes_table`]: a table AES-128, constant-time only on a core without a
//!   data cache (the Cortex-M4F), about four times cheaper there than the
//!   `aes` crate's bitsliced AES.
//!
//! A crate of its own so that a firmware can build it for speed while the
//! rest of the protocol is built for size. `#![no_std]`, no allocation; no
//! input panics.
#![no_std]
#![warn(missing_docs)]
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

pub mod aes_table;
pub mod cmac128;
