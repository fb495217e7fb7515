//! Why a demonstration could not be imitated.

use crate::policy::PolicyFileError;

/// Why a demonstration could not be imitated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImitationError {
    /// The kernel count is outside what the core supports.
    #[error("{0} shape kernels: choose between 2 and {max}", max = firmware_core::HOST_KERNELS)]
    KernelCount(u16),
    /// The coupling kernel count is outside what the core supports.
    #[error("{0} coupling kernels: choose 0 or between 2 and {max}", max = firmware_core::HOST_COUPLING_KERNELS)]
    CouplingKernelCount(u16),
    /// The demonstration has more degrees of freedom than the core holds.
    #[error("{0} degrees of freedom: the core holds at most {max}", max = firmware_core::HOST_DOFS)]
    TooManyDofs(usize),
    /// The demonstration has more external variables than the core holds.
    #[error("{0} external variables: the core holds at most {max}", max = firmware_core::HOST_EXT_DIMS)]
    TooManyExternal(usize),
    /// The demonstration is too short for one control tick.
    #[error("the demonstration lasts {0} s, shorter than two control ticks")]
    TooShort(f64),
    /// No demonstration was given.
    #[error("no demonstration to imitate")]
    NoDemonstration,
    /// A demonstration of a set has other columns than the first.
    #[error("demonstration {} has the columns [{}], the first has [{}]: all must have the same", index + 1, found.join(", "), expected.join(", "))]
    DifferentColumns {
        /// Which demonstration (0-based).
        index: usize,
        /// The first demonstration's dof and external columns.
        expected: Vec<String>,
        /// This one's.
        found: Vec<String>,
    },
    /// The fitted parameters are not a valid policy.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
}
