//! The control core on a Linux control computer.
//!
//! No control math lives here: the node, the policy and the limits are
//! `firmware-core`'s. This crate adds what a Linux target needs around them:
//! - SocketCAN comes from the `can-ports` crate, which the trainer and the
//!   simulated robot share;
//! - [`period`]: control-period statistics without allocation in the loop;
//! - [`clock`]: the absolute-deadline 500 Hz release (`clock_nanosleep` on
//!   `CLOCK_MONOTONIC` with `TIMER_ABSTIME`), missed release points counted,
//!   not drifted; `SCHED_FIFO` and `mlockall` on request;
//! - [`keys`]: the key file of authenticated control and the entropy of the
//!   core's session numbers;
//! - [`replay`]: the active policy's phase table, so that the node's ticks
//!   replay the kernel activations a microcontroller has to compute.

pub mod clock;
#[cfg(unix)]
pub mod keys;
pub mod period;
pub mod replay;
