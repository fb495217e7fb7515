//! The control core as a C library, for control loops written in C or C++
//! (libbarrett, libfranka, ros2_control, SL): `libmpcore.a` / `libmpcore.so`
//! and the header `include/mpcore.h`, generated from this file by cbindgen.
//!
//! It is firmware-core itself, at the host tools' capacity
//! ([`firmware_core::HostPolicy`]), not a port: a C loop ticking a policy
//! gets the bits `host-trainer rollout` and the Cortex-M4F compute.
//!
//! The caller owns the storage: an [`MpCore`] is a plain block of memory
//! (static, on the stack or from the caller's allocator), zero-initialised
//! or passed through [`mp_core_init`] once. The library never allocates,
//! and every entry point catches panics, so none can cross into C (the core
//! is written not to panic; the guard is a second line).
#![warn(missing_docs)]
// The C boundary needs raw pointers; every unsafe block states what it relies on.
#![allow(unsafe_code)]
#![deny(
    clippy::indexing_slicing,
    clippy::panic,
    clippy::unwrap_used,
    clippy::expect_used
)]

mod status;

use core::panic::AssertUnwindSafe;
use std::panic::catch_unwind;

use firmware_core::phase_table::NO_TABLE;
use firmware_core::{
    DesiredState, HostParams, HostPolicy, Observation, ObservationStatus, TickOutput, HOST_DOFS,
    HOST_EXT_DIMS,
};
pub use status::{mp_status_message, MpStatus};

/// Degrees of freedom a policy may have in this library.
pub const MP_MAX_DOFS: usize = 8;
/// Shape kernels a policy may have in this library.
pub const MP_MAX_KERNELS: usize = 128;
/// Coupling kernels a policy may have in this library.
pub const MP_MAX_COUPLING_KERNELS: usize = 32;
/// Dimensions of the external (coupled) variable.
pub const MP_MAX_EXT_DIMS: usize = 6;
/// The size of [`MpCore`] in 8-byte words: 30 KiB, some 1,230 bytes more
/// than a policy at this capacity and its state need, so the layout can grow
/// a little without changing the ABI. (It was 22 KiB before the policy kept
/// its weights kernel-major too, for the forcing sums of all its dofs at
/// once.)
pub const MP_CORE_WORDS: usize = 3840;

// cbindgen needs literals; these keep them the core's.
const _: () = assert!(MP_MAX_DOFS == HOST_DOFS);
const _: () = assert!(MP_MAX_KERNELS == firmware_core::HOST_KERNELS);
const _: () = assert!(MP_MAX_COUPLING_KERNELS == firmware_core::HOST_COUPLING_KERNELS);
const _: () = assert!(MP_MAX_EXT_DIMS == HOST_EXT_DIMS);
const _: () = assert!(core::mem::size_of::<Loaded>() <= core::mem::size_of::<MpCore>());
const _: () = assert!(core::mem::align_of::<Loaded>() <= core::mem::align_of::<MpCore>());

/// Storage for one controller: a policy and its movement state. Opaque:
/// only this library reads or writes the words. Zero-initialise it (static
/// storage, `= {0}`, `calloc`) or call [`mp_core_init`] before any other call.
#[repr(C)]
#[derive(Debug)]
pub struct MpCore {
    /// The storage.
    pub words: [u64; MP_CORE_WORDS],
}

/// One degree of freedom's command for this tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MpDesired {
    /// Position (rad or m, as the policy was fitted).
    pub position: f32,
    /// Velocity.
    pub velocity: f32,
    /// Acceleration.
    pub acceleration: f32,
}

/// The external variable the coupling terms act on (eq. 3.13): its
/// position and velocity; entries past the policy's `ext_dims` are ignored.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MpObservation {
    /// Position `y`.
    pub position: [f32; MP_MAX_EXT_DIMS],
    /// Velocity `ẏ`.
    pub velocity: [f32; MP_MAX_EXT_DIMS],
}

/// What became of this tick's observation.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MpObservationStatus {
    /// The policy has no coupling; observations are ignored.
    Uncoupled = 0,
    /// The observation was accepted.
    Fresh = 1,
    /// None has been accepted yet in this movement; the deviation is zero.
    NotYetSeen = 2,
    /// None came this tick; the last accepted deviation is held.
    Held = 3,
    /// This tick's observation was refused (not finite, or beyond the
    /// core's limit); the last accepted deviation is held.
    Rejected = 4,
}

/// What a tick reports besides the commands.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpTickInfo {
    /// The phase `z` this tick ran at (1 at the start, decaying to 0).
    pub phase: f32,
    /// What became of the observation.
    pub observation: MpObservationStatus,
    /// Ticks since the last accepted observation when it is held or
    /// rejected, else 0.
    pub held_ticks: u32,
}

/// A loaded controller's shape and progress.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MpCoreInfo {
    /// Degrees of freedom.
    pub dofs: u32,
    /// Shape kernels per dof.
    pub kernels: u32,
    /// Coupling kernels (0 without coupling).
    pub coupling_kernels: u32,
    /// External dimensions (0 without coupling).
    pub ext_dims: u32,
    /// Ticks run since the last reset.
    pub ticks: u32,
    /// The phase at the coming tick.
    pub phase: f32,
    /// Temporal scaling `τ` in 1/s.
    pub tau: f32,
    /// The tick period `Δt` in seconds.
    pub dt: f32,
}

/// Marks storage that holds a loaded policy ("mpcore" + layout 1).
const LOADED: u64 = 0x6d70_636f_7265_0001;

#[repr(C)]
struct Loaded {
    magic: u64,
    policy: HostPolicy,
    /// The last tick, written in place by every tick: returning it by
    /// value would copy the whole capacity's output each tick.
    last: TickOutput<HOST_DOFS>,
}

/// Runs `f`, turning a panic into [`MpStatus::Internal`].
fn guarded(f: impl FnOnce() -> MpStatus) -> MpStatus {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(MpStatus::Internal)
}

/// The loaded controller behind `core`, or why there is none.
///
/// # Safety
/// `core` is null or points to an initialised [`MpCore`] (see its docs) that
/// nothing else accesses during the call.
unsafe fn loaded<'a>(core: *mut MpCore) -> Result<&'a mut Loaded, MpStatus> {
    let words = storage(core)?;
    // SAFETY: `storage` checked non-null and alignment; the caller guarantees
    // the words are initialised, so reading the first one is defined, and
    // `LOADED` is only written together with a whole `Loaded` value.
    unsafe {
        if words.cast::<u64>().read() != LOADED {
            return Err(MpStatus::NotLoaded);
        }
        Ok(&mut *words.cast::<Loaded>())
    }
}

fn storage(core: *mut MpCore) -> Result<*mut MpCore, MpStatus> {
    if core.is_null() {
        return Err(MpStatus::NullArgument);
    }
    if (core as usize) % core::mem::align_of::<MpCore>() != 0 {
        return Err(MpStatus::Misaligned);
    }
    Ok(core)
}

/// Marks `core` as holding no policy. Call it once on storage that is not
/// zero-initialised; it is also how a loaded policy is dropped.
///
/// # Safety
/// `core` is null or points to `sizeof(MpCore)` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn mp_core_init(core: *mut MpCore) -> MpStatus {
    guarded(|| match storage(core) {
        // SAFETY: non-null, aligned, and the caller guarantees it is writable.
        Ok(words) => unsafe {
            words.cast::<u64>().write(0);
            MpStatus::Ok
        },
        Err(e) => e,
    })
}

/// Loads the policy in the postcard image `image` (`image_len` bytes, the
/// format `host-trainer` writes with `deploy --image` and uploads over CAN)
/// into `core`, at the start of the movement, at rest, exploration off.
/// On an error `core` keeps what it had, loaded or not.
///
/// # Safety
/// `core` is null or an initialised [`MpCore`]; `image` is null or points to
/// `image_len` readable bytes. Neither is accessed by anything else during the call.
#[no_mangle]
pub unsafe extern "C" fn mp_core_load(
    core: *mut MpCore,
    image: *const u8,
    image_len: usize,
) -> MpStatus {
    guarded(|| {
        let words = match storage(core) {
            Ok(w) => w,
            Err(e) => return e,
        };
        if image.is_null() {
            return MpStatus::NullArgument;
        }
        // SAFETY: non-null; the caller guarantees `image_len` readable bytes.
        let bytes = unsafe { core::slice::from_raw_parts(image, image_len) };
        let params = match HostParams::decode_image(bytes) {
            Ok(p) => p,
            Err(e) => return e.into(),
        };
        // SAFETY: the caller guarantees an initialised, exclusive MpCore.
        match unsafe { loaded(words) } {
            Ok(loaded) => match loaded.policy.load(&params) {
                Ok(()) => {
                    loaded.last = TickOutput::default();
                    MpStatus::Ok
                }
                Err(e) => e.into(),
            },
            Err(MpStatus::NotLoaded) => match HostPolicy::new(params) {
                Ok(policy) => {
                    let value = Loaded {
                        magic: LOADED,
                        policy,
                        last: TickOutput::default(),
                    };
                    // SAFETY: aligned (checked, and `Loaded` fits size and
                    // alignment: asserted at compile time) and exclusive.
                    unsafe { words.cast::<Loaded>().write(value) };
                    MpStatus::Ok
                }
                Err(e) => e.into(),
            },
            Err(e) => e,
        }
    })
}

/// Back to the start of the movement: every system at its start, at rest.
///
/// # Safety
/// `core` is null or an initialised [`MpCore`], not accessed by anything
/// else during the call.
#[no_mangle]
pub unsafe extern "C" fn mp_core_reset(core: *mut MpCore) -> MpStatus {
    guarded(|| {
        // SAFETY: forwarded from the caller.
        match unsafe { loaded(core) } {
            Ok(l) => {
                l.policy.reset();
                l.last = TickOutput::default();
                MpStatus::Ok
            }
            Err(e) => e,
        }
    })
}

/// One 2 ms tick: writes every dof's desired position, velocity and
/// acceleration to `out[0..dofs]` and advances the movement.
///
/// `observation` is the external variable at this tick, or null when there
/// is none (a coupled policy then holds the last accepted deviation; an
/// uncoupled one ignores it). Non-finite or out-of-range observations are
/// refused by the core and reported in `info`, never acted on. `info` may
/// be null. If `out_len` is below the policy's dofs, nothing is ticked.
///
/// # Safety
/// `core` is null or an initialised [`MpCore`]; `observation` and `info` are
/// null or valid; `out` is null or points to `out_len` writable
/// [`MpDesired`]. None is accessed by anything else during the call.
#[no_mangle]
pub unsafe extern "C" fn mp_core_tick(
    core: *mut MpCore,
    observation: *const MpObservation,
    out: *mut MpDesired,
    out_len: usize,
    info: *mut MpTickInfo,
) -> MpStatus {
    guarded(|| {
        // SAFETY: forwarded from the caller.
        let l = match unsafe { loaded(core) } {
            Ok(l) => l,
            Err(e) => return e,
        };
        // SAFETY: forwarded from the caller.
        let out = match unsafe { commands_out(l, out, out_len) } {
            Ok(out) => out,
            Err(e) => return e,
        };
        // SAFETY: null or valid, as the caller guarantees.
        let observation = unsafe { observation.as_ref() }
            .map(|o| Observation::<HOST_EXT_DIMS>::new(o.position, o.velocity));
        // No phase table: a C loop's policy computes its kernels.
        l.policy
            .tick_into(observation.as_ref(), NO_TABLE, &mut l.last);
        let tick = &l.last;
        for (o, d) in out.iter_mut().zip(&tick.desired) {
            *o = desired(d);
        }
        // SAFETY: null or valid, as the caller guarantees.
        if let Some(info) = unsafe { info.as_mut() } {
            let (observation, held_ticks) = match tick.observation {
                ObservationStatus::Uncoupled => (MpObservationStatus::Uncoupled, 0),
                ObservationStatus::Fresh => (MpObservationStatus::Fresh, 0),
                ObservationStatus::NotYetSeen => (MpObservationStatus::NotYetSeen, 0),
                ObservationStatus::Held { ticks, rejected } => (
                    if rejected {
                        MpObservationStatus::Rejected
                    } else {
                        MpObservationStatus::Held
                    },
                    ticks,
                ),
            };
            *info = MpTickInfo {
                phase: tick.phase,
                observation,
                held_ticks,
            };
        }
        MpStatus::Ok
    })
}

/// The loaded policy's shape and the movement's progress.
///
/// # Safety
/// `core` is null or an initialised [`MpCore`]; `info` is null or writable.
/// Neither is accessed by anything else during the call.
#[no_mangle]
pub unsafe extern "C" fn mp_core_info(core: *mut MpCore, info: *mut MpCoreInfo) -> MpStatus {
    guarded(|| {
        // SAFETY: forwarded from the caller.
        let l = match unsafe { loaded(core) } {
            Ok(l) => l,
            Err(e) => return e,
        };
        // SAFETY: null or writable, as the caller guarantees.
        let Some(info) = (unsafe { info.as_mut() }) else {
            return MpStatus::NullArgument;
        };
        let (shape, constants) = (l.policy.shape(), l.policy.params().constants);
        *info = MpCoreInfo {
            dofs: shape.dofs.into(),
            kernels: shape.kernels.into(),
            coupling_kernels: shape.coupling_kernels.into(),
            ext_dims: shape.ext_dims.into(),
            ticks: l.policy.ticks(),
            phase: l.policy.phase(),
            tau: constants.tau,
            dt: constants.dt,
        };
        MpStatus::Ok
    })
}

/// The expected external state `(ȳ, ȳ̇)` at the coming tick: what the
/// coupling compares the observation with (zeros without coupling).
///
/// # Safety
/// `core` is null or an initialised [`MpCore`]; `expected` is null or
/// writable. Neither is accessed by anything else during the call.
#[no_mangle]
pub unsafe extern "C" fn mp_core_expected_external(
    core: *mut MpCore,
    expected: *mut MpObservation,
) -> MpStatus {
    guarded(|| {
        // SAFETY: forwarded from the caller.
        let l = match unsafe { loaded(core) } {
            Ok(l) => l,
            Err(e) => return e,
        };
        // SAFETY: null or writable, as the caller guarantees.
        let Some(expected) = (unsafe { expected.as_mut() }) else {
            return MpStatus::NullArgument;
        };
        let o = l.policy.expected_external();
        *expected = MpObservation {
            position: o.position,
            velocity: o.velocity,
        };
        MpStatus::Ok
    })
}

/// The last tick's commands (zeros after a load or reset), into
/// `out[0..dofs]`.
///
/// # Safety
/// `core` is null or an initialised [`MpCore`]; `out` is null or points to
/// `out_len` writable [`MpDesired`]. Neither is accessed by anything else
/// during the call.
#[no_mangle]
pub unsafe extern "C" fn mp_core_last_command(
    core: *mut MpCore,
    out: *mut MpDesired,
    out_len: usize,
) -> MpStatus {
    guarded(|| {
        // SAFETY: forwarded from the caller.
        let l = match unsafe { loaded(core) } {
            Ok(l) => l,
            Err(e) => return e,
        };
        // SAFETY: forwarded from the caller.
        let out = match unsafe { commands_out(l, out, out_len) } {
            Ok(out) => out,
            Err(e) => return e,
        };
        for (o, d) in out.iter_mut().zip(&l.last.desired) {
            *o = desired(d);
        }
        MpStatus::Ok
    })
}

/// The caller's command array as one entry per dof of the loaded policy,
/// or why it cannot be.
///
/// # Safety
/// `out` is null or points to `out_len` writable [`MpDesired`], not
/// accessed by anything else while the slice lives.
unsafe fn commands_out<'a>(
    l: &Loaded,
    out: *mut MpDesired,
    out_len: usize,
) -> Result<&'a mut [MpDesired], MpStatus> {
    if out.is_null() {
        return Err(MpStatus::NullArgument);
    }
    let dofs = usize::from(l.policy.shape().dofs);
    if out_len < dofs {
        return Err(MpStatus::OutputTooShort);
    }
    // SAFETY: non-null with `out_len >= dofs` writable entries.
    Ok(unsafe { core::slice::from_raw_parts_mut(out, dofs) })
}

fn desired(d: &DesiredState) -> MpDesired {
    MpDesired {
        position: d.position,
        velocity: d.velocity,
        acceleration: d.acceleration,
    }
}
