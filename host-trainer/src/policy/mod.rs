//! A policy as the host tools keep it: the versioned JSON file users read and
//! write ([`file`](mod@file)), its wire image for the core's upload ([`image`]), and its
//! open-loop reproduction by the core ([`reproduce`](mod@reproduce)).
//!
//! In memory a policy is `firmware_core::HostParams` at the host capacity
//! (`firmware_core::HostPolicy`: 8 dofs, 128 kernels, 32 coupling kernels, 6
//! external dimensions); [`PolicyFile`] adds the names of its systems.

pub mod file;
pub mod image;
pub mod reproduce;

pub use file::{tick_period, Constants, PolicyFile, PolicyFileError, SystemEntry, FORMAT, VERSION};
pub use image::image_of;
pub use reproduce::{relative_rms_error, reproduce, MIN_RANGE};
