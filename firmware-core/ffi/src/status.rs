//! The return codes of every call, and their messages: the C side of the
//! core's typed errors (`ImageError`, `ImageLoadError`, `PolicyError`).

use firmware_core::{ImageLoadError, PolicyError};
use protocol::policy::ImageError;

/// What a call did. `MP_STATUS_OK` is zero; every other value is an error,
/// and the call that returned it changed nothing.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MpStatus {
    /// Done.
    Ok = 0,
    /// A required pointer was null.
    NullArgument = 1,
    /// The `MpCore` storage is not aligned to 8 bytes.
    Misaligned = 2,
    /// No policy has been loaded into this `MpCore` yet.
    NotLoaded = 3,
    /// The output array is shorter than the policy's degrees of freedom.
    OutputTooShort = 4,
    /// The policy image ends inside its header.
    ImageTruncatedHeader = 10,
    /// The policy image's header is not a valid postcard header.
    ImageMalformedHeader = 11,
    /// The policy image has a layout version this build does not read.
    ImageUnsupportedFormat = 12,
    /// The policy image's parameter count is missing or malformed.
    ImageMalformedCount = 13,
    /// The policy image declares more or fewer parameters than it carries,
    /// or than its shape needs.
    ImageLengthMismatch = 14,
    /// The policy image is invalid in a way this build has no code for.
    ImageInvalid = 15,
    /// The policy's shape exceeds this library's capacity (`MP_MAX_*`).
    ExceedsCapacity = 20,
    /// The policy has no degrees of freedom.
    NoDofs = 21,
    /// The policy has fewer than 2 shape kernels.
    TooFewKernels = 22,
    /// The policy has 1 coupling kernel (0 or at least 2 are needed).
    TooFewCouplingKernels = 23,
    /// Coupling kernels and external dimensions are not both zero or both non-zero.
    InconsistentCoupling = 24,
    /// A constant (α_g, β_g, α_z, τ, Δt) is not finite and positive.
    InvalidConstant = 25,
    /// Δt·τ·α_g is not below 1: the integration step would be unstable.
    UnstableStep = 26,
    /// A parameter is not finite or exceeds the core's parameter limit.
    InvalidParameter = 27,
    /// The policy is invalid in a way this build has no code for.
    PolicyInvalid = 28,
    /// A start or final velocity is not finite, or it or the same divided
    /// by τ exceeds the core's parameter limit, or a system with a final
    /// velocity has no forcing scale (goal − start + amplitude = 0).
    InvalidBoundaryVelocity = 29,
    /// The library caught a panic. The core is written so that this cannot
    /// happen; if it does, it is a bug to report, and the `MpCore` must be
    /// loaded again before it ticks.
    Internal = 99,
}

impl From<ImageLoadError> for MpStatus {
    fn from(e: ImageLoadError) -> Self {
        match e {
            ImageLoadError::Image(e) => e.into(),
            ImageLoadError::ExceedsCapacity(_) => Self::ExceedsCapacity,
            ImageLoadError::WrongParamCount { .. } => Self::ImageLengthMismatch,
            _ => Self::ImageInvalid,
        }
    }
}

impl From<ImageError> for MpStatus {
    fn from(e: ImageError) -> Self {
        match e {
            ImageError::TruncatedHeader => Self::ImageTruncatedHeader,
            ImageError::MalformedHeader => Self::ImageMalformedHeader,
            ImageError::UnsupportedFormat(_) => Self::ImageUnsupportedFormat,
            ImageError::MalformedCount => Self::ImageMalformedCount,
            ImageError::LengthMismatch { .. } => Self::ImageLengthMismatch,
            _ => Self::ImageInvalid,
        }
    }
}

impl From<PolicyError> for MpStatus {
    fn from(e: PolicyError) -> Self {
        match e {
            PolicyError::NoDofs => Self::NoDofs,
            PolicyError::ExceedsCapacity { .. } => Self::ExceedsCapacity,
            PolicyError::TooFewKernels(_) => Self::TooFewKernels,
            PolicyError::TooFewCouplingKernels(_) => Self::TooFewCouplingKernels,
            PolicyError::InconsistentCoupling { .. } => Self::InconsistentCoupling,
            PolicyError::InvalidConstant(..) => Self::InvalidConstant,
            PolicyError::UnstableStep(_) => Self::UnstableStep,
            PolicyError::InvalidParameter(..) => Self::InvalidParameter,
            PolicyError::InvalidStartVelocity(..)
            | PolicyError::InvalidFinalVelocity(..)
            | PolicyError::MovingGoalWithoutScale(..) => Self::InvalidBoundaryVelocity,
            _ => Self::PolicyInvalid,
        }
    }
}

impl MpStatus {
    /// The message, NUL-terminated for C.
    pub const fn message(self) -> &'static core::ffi::CStr {
        match self {
            Self::Ok => c"ok",
            Self::NullArgument => c"a required pointer is null",
            Self::Misaligned => c"the MpCore storage is not aligned to 8 bytes",
            Self::NotLoaded => c"no policy is loaded",
            Self::OutputTooShort => c"the output array is shorter than the policy's dofs",
            Self::ImageTruncatedHeader => c"policy image ends inside its header",
            Self::ImageMalformedHeader => c"policy image header is malformed",
            Self::ImageUnsupportedFormat => c"policy image format is not supported by this build",
            Self::ImageMalformedCount => c"policy image parameter count is malformed",
            Self::ImageLengthMismatch => {
                c"policy image parameter count does not match its bytes or its shape"
            }
            Self::ImageInvalid => c"policy image is invalid",
            Self::ExceedsCapacity => c"policy shape exceeds this library's capacity",
            Self::NoDofs => c"policy has no degrees of freedom",
            Self::TooFewKernels => c"policy has fewer than 2 shape kernels",
            Self::TooFewCouplingKernels => c"policy has 1 coupling kernel: use 0 or at least 2",
            Self::InconsistentCoupling => {
                c"coupling kernels and external dimensions must be both zero or both non-zero"
            }
            Self::InvalidConstant => c"a DMP constant is not finite and positive",
            Self::UnstableStep => c"dt*tau*alpha_g must be below 1 for a stable step",
            Self::InvalidParameter => c"a parameter is not finite or exceeds the parameter limit",
            Self::PolicyInvalid => c"policy is invalid",
            Self::InvalidBoundaryVelocity => {
                c"a start or final velocity is not finite or exceeds the parameter limit, or a moving goal has no forcing scale"
            }
            Self::Internal => c"internal error (a caught panic): please report it",
        }
    }
}

/// The message of `status`, a static NUL-terminated string; never null.
/// Unknown values (not produced by this library) get "unknown status".
#[no_mangle]
pub extern "C" fn mp_status_message(status: i32) -> *const core::ffi::c_char {
    MpStatus::ALL
        .iter()
        .find(|s| **s as i32 == status)
        .map_or(c"unknown status", |s| s.message())
        .as_ptr()
}

impl MpStatus {
    /// Every status, so a raw code from C is matched without transmuting it
    /// (Rust only; the header has the enum).
    ///
    /// cbindgen:ignore
    pub const ALL: [MpStatus; 22] = [
        MpStatus::Ok,
        MpStatus::NullArgument,
        MpStatus::Misaligned,
        MpStatus::NotLoaded,
        MpStatus::OutputTooShort,
        MpStatus::ImageTruncatedHeader,
        MpStatus::ImageMalformedHeader,
        MpStatus::ImageUnsupportedFormat,
        MpStatus::ImageMalformedCount,
        MpStatus::ImageLengthMismatch,
        MpStatus::ImageInvalid,
        MpStatus::ExceedsCapacity,
        MpStatus::NoDofs,
        MpStatus::TooFewKernels,
        MpStatus::TooFewCouplingKernels,
        MpStatus::InconsistentCoupling,
        MpStatus::InvalidConstant,
        MpStatus::UnstableStep,
        MpStatus::InvalidParameter,
        MpStatus::PolicyInvalid,
        MpStatus::InvalidBoundaryVelocity,
        MpStatus::Internal,
    ];
}
