//! A joint-space policy's coupling gains learned as Cartesian same-axis
//! gains: what a [`GainMap`] is, and the learned parameters it gives a
//! [`super::ParamSpace`].
//!
//! The joint-space coupling has a gain from each of the ball's three axes
//! to each of the seven joints, per coupling kernel and kind (`κ`, `δ`):
//! 84 with two kernels. The Cartesian task learns three of its own (x→x,
//! y→y, z→z) per kernel and kind, 12 in all, and that is what cancels a
//! perturbation: the cup follows the ball along the same world axis. A gain
//! map carries that structure to the arm. `G[dof][kernel][axis]` is how
//! much the dof must accelerate per unit of cup acceleration along the
//! world axis, around the coupling kernel (for the WAM, the pseudo-inverse
//! of its Jacobian along the learned motion, weighted by the kernel's
//! activation: `pipeline::hand_tuned::structure`). A learned parameter is
//! then one Cartesian gain `g` of an axis, a kernel and a kind, in the
//! units of the cup acceleration it causes (1/s² per metre; a velocity
//! gain's exploration scaled by [`super::space::VELOCITY_GAIN_TIME`], as
//! with [`super::ParamKindSet::physical_units`]), and it moves the seven
//! joint gains of that axis, kernel and kind together:
//! `κ_k = κ⁰_k + g · G_k / (τ² s_k)` (the coupling term reaches dof `k`'s
//! acceleration as `τ² s_k f`, eq. 3.3 with 3.13). The start `κ⁰` is the
//! base policy's: zero gains, or the hand-tuned ones.
//!
//! The core still runs the joint-space coupling with all its gains; only
//! the learner's search is confined to the 12 directions the arm's
//! kinematics give, which is what lets it start from zero gains.
//!
//! The map can be finer than what is learned: with `learned` set, the core
//! runs more coupling kernels than the learner has gains, and one learned
//! gain of an axis and kind spans a run of consecutive kernels, each of
//! which carries it to the joints along its own `G_k`. The Jacobian then
//! follows the swing kernel by kernel while the learner still searches 12
//! directions.

use firmware_core::{ParamIndex, ParamKind};
use serde::{Deserialize, Serialize};

use crate::policy::{PolicyFile, PolicyFileError};

/// How the coupling gains are learned as Cartesian gains (see the module
/// docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GainMap {
    /// `G[dof][coupling kernel][axis]`: each dof's acceleration per unit of
    /// cup acceleration along the world axes x, y, z, per coupling kernel.
    pub gains: Vec<Vec<[f64; 3]>>,
    /// Learned gains per axis and kind, each spanning a run of consecutive
    /// coupling kernels (the `i`-th of `n` the kernels `k` with
    /// `⌊k n / kernels⌋ = i`); `None`: one per coupling kernel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learned: Option<u16>,
}

/// Why a gain map cannot shape a policy's parameters.
#[derive(Debug, thiserror::Error)]
pub enum SpaceError {
    /// The base policy is not valid.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    /// The map is not of the policy's shape.
    #[error("the gain map is for {map_dofs} dofs × {map_kernels} coupling kernels, the policy has {dofs} × {kernels}")]
    Shape {
        /// Dofs of the map.
        map_dofs: usize,
        /// Coupling kernels of the map (of its first dof).
        map_kernels: usize,
        /// Dofs of the policy.
        dofs: usize,
        /// Coupling kernels of the policy.
        kernels: usize,
    },
    /// More learned gains per axis and kind than coupling kernels, or none.
    #[error("{learned} learned gains per axis and kind cannot span {kernels} coupling kernels")]
    Learned {
        /// Learned gains asked for.
        learned: u16,
        /// Coupling kernels of the policy.
        kernels: usize,
    },
    /// An entry of the map is NaN or infinite.
    #[error("the gain map holds a value that is not finite (dof {dof}, kernel {kernel})")]
    NotFinite {
        /// Where.
        dof: usize,
        /// Where.
        kernel: usize,
    },
}

/// One learned parameter of a mapped space: the Cartesian gain of `axis`
/// around the `kernel`-th run of coupling kernels (`κ`, or `δ` if
/// `velocity`), and the joint-space gains it moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct MappedGain {
    pub(super) velocity: bool,
    pub(super) axis: u8,
    pub(super) kernel: u16,
    /// `(dof, coupling kernel, coefficient)`: that dof's gain from `axis`
    /// around that kernel is the base's plus `θ · coefficient`.
    pub(super) slots: Vec<(u8, u16, f64)>,
}

impl MappedGain {
    /// Where the learned parameter sits, for the learners' bookkeeping:
    /// its kind and kernel, with the axis as its dof (PoWER pools its
    /// variance per dof and kind, here per axis and kind).
    pub(super) fn index(&self) -> ParamIndex {
        ParamIndex {
            kind: if self.velocity {
                ParamKind::Delta
            } else {
                ParamKind::Kappa
            },
            dof: self.axis,
            kernel: self.kernel,
            ext: self.axis,
        }
    }

    /// The core's index of the gain of `dof` around coupling kernel
    /// `kernel` this parameter moves.
    pub(super) fn slot_index(&self, dof: u8, kernel: u16) -> ParamIndex {
        ParamIndex {
            dof,
            kernel,
            ..self.index()
        }
    }

    /// The coupling kernels this parameter spans, in order.
    pub(super) fn kernels(&self) -> impl Iterator<Item = u16> + '_ {
        let mut last = None;
        self.slots
            .iter()
            .map(|&(_, k, _)| k)
            .filter(move |&k| last.replace(k) != Some(k))
    }
}

impl GainMap {
    /// The map of one learned gain per axis, kind and coupling kernel.
    pub fn per_kernel(gains: Vec<Vec<[f64; 3]>>) -> Self {
        Self {
            gains,
            learned: None,
        }
    }

    /// The learned parameters this map gives `base`: for each kind asked
    /// for (`kappa`, then `delta`), each axis the policy's external
    /// variable has (at most three) and each run of coupling kernels.
    pub(super) fn gains(
        &self,
        base: &PolicyFile,
        kappa: bool,
        delta: bool,
    ) -> Result<Vec<MappedGain>, SpaceError> {
        base.to_params()?;
        let dofs = base.dofs.len();
        let kernels = usize::from(base.coupling_kernels);
        let map_kernels = self.gains.first().map_or(0, Vec::len);
        if self.gains.len() != dofs || self.gains.iter().any(|row| row.len() != kernels) {
            return Err(SpaceError::Shape {
                map_dofs: self.gains.len(),
                map_kernels,
                dofs,
                kernels,
            });
        }
        let runs = match self.learned {
            None => kernels,
            Some(n) if n >= 1 && usize::from(n) <= kernels => usize::from(n),
            Some(learned) => return Err(SpaceError::Learned { learned, kernels }),
        };
        for (dof, row) in self.gains.iter().enumerate() {
            if let Some(kernel) = row.iter().position(|g| !g.iter().all(|v| v.is_finite())) {
                return Err(SpaceError::NotFinite { dof, kernel });
            }
        }
        // A dof that does not move (s = 0) is not coupled.
        let per_unit: Vec<f64> = (0..dofs)
            .map(|k| unit_gain(base, k).unwrap_or(0.0))
            .collect();
        let axes = base.external.len().min(3);
        let kinds = [(kappa, false), (delta, true)];
        let mut gains = Vec::new();
        for velocity in kinds.iter().filter(|(on, _)| *on).map(|&(_, v)| v) {
            for axis in 0..axes {
                for run in 0..runs {
                    let slots = (0..kernels)
                        .filter(|k| k * runs / kernels == run)
                        .flat_map(|k| {
                            self.gains.iter().zip(&per_unit).enumerate().map(
                                move |(dof, (row, &unit))| {
                                    (dof as u8, k as u16, row[k][axis] * unit)
                                },
                            )
                        })
                        .collect();
                    gains.push(MappedGain {
                        velocity,
                        axis: axis as u8,
                        kernel: run as u16,
                        slots,
                    });
                }
            }
        }
        Ok(gains)
    }
}

/// The coupling gain `1/(τ² s_k)` that accelerates dof `k` of `base` by 1
/// per unit of deviation (its sign is that of `s_k = g_k − q⁰_k + a_k`),
/// or `None` for a dof that is missing or does not move (`s_k = 0`, or
/// `τ = 0`).
pub(super) fn unit_gain(base: &PolicyFile, k: usize) -> Option<f64> {
    let tau = f64::from(base.constants.tau);
    let dof = base.dofs.get(k)?;
    let scale = f64::from(dof.goal - dof.start + dof.amplitude);
    (scale != 0.0 && tau != 0.0).then(|| 1.0 / (tau * tau * scale))
}
