//! Which regression fits the shape weights: the thesis's locally weighted
//! regression (eq. 3.9, [`super::lwr`]) or one global regularised
//! least-squares fit of all kernels ([`super::ridge`]), and `auto`, where
//! cross-validation picks ([`super::cross_validation`]).

use super::lwr::{lwr, Activations};
use super::ridge::global;

/// A regression of the forcing term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FitMethod {
    /// Locally weighted regression, one weight per kernel (eq. 3.9).
    Lwr,
    /// Regularised least squares over all kernels at once.
    Global,
}

impl FitMethod {
    /// Every method, in the order cross-validation tries them (ties go to
    /// the first: the thesis's).
    pub const ALL: [FitMethod; 2] = [FitMethod::Lwr, FitMethod::Global];

    /// The name the CLI and reports use.
    pub fn name(self) -> &'static str {
        match self {
            FitMethod::Lwr => "lwr",
            FitMethod::Global => "global",
        }
    }

    /// The weights of every channel of `forcing`, fitted on the ticks
    /// `use_tick` selects.
    pub fn weights(
        self,
        acts: &[Activations],
        phase: &[f32],
        forcing: &[&[f64]],
        kernels: usize,
        use_tick: impl Fn(usize) -> bool,
    ) -> Vec<Vec<f64>> {
        match self {
            FitMethod::Lwr => forcing
                .iter()
                .map(|f| lwr(acts, phase, f, kernels, &use_tick))
                .collect(),
            FitMethod::Global => global(acts, phase, forcing, kernels, use_tick),
        }
    }
}

/// Which regression to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitChoice {
    /// Exactly this one.
    Fixed(FitMethod),
    /// The one with the smaller cross-validated error.
    Auto,
}

impl FitChoice {
    /// The methods this choice lets cross-validation try.
    pub fn candidates(self) -> &'static [FitMethod] {
        match self {
            FitChoice::Fixed(FitMethod::Lwr) => &[FitMethod::Lwr],
            FitChoice::Fixed(FitMethod::Global) => &[FitMethod::Global],
            FitChoice::Auto => &FitMethod::ALL,
        }
    }
}

impl core::str::FromStr for FitChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lwr" => Ok(FitChoice::Fixed(FitMethod::Lwr)),
            "global" => Ok(FitChoice::Fixed(FitMethod::Global)),
            "auto" => Ok(FitChoice::Auto),
            other => Err(format!("`{other}`: choose lwr, global or auto")),
        }
    }
}
