//! The multi-DOF policy: validated parameters, one shared phase, and the tick.
//!
//! [`Policy::new`] checks a [`PolicyParams`] against the capacity in the type
//! and against the numerical limits below. After that, [`Policy::tick`] cannot
//! fail and cannot panic, and it never returns a non-finite value for any
//! observation, because every observation is checked before it is used (see
//! [`crate::coupling`]).

use core::ops::Range;

use crate::basis::Basis;
use crate::canonical::CanonicalSystem;
use crate::coupling::{Deviation, Observation, ObservationStatus};
use crate::exploration::{Exploration, GaussianNoise};
use crate::moving_goal::{self, MovingGoals};
use crate::params::{DmpConstants, ParamIndex, ParamKind, PolicyParams, PolicyShape};
use crate::phase_table::{PhaseEntry, PhaseKey, PhaseTable, PhaseTableError, Source};
use crate::transform::{DesiredState, Gains, Stepped, SteppedLanes, TransformSystems};

mod forcing_rows;
mod open_loop;

use forcing_rows::ForcingRows;

/// Largest magnitude accepted for any parameter (positions, weights, gains).
pub const PARAMETER_LIMIT: f32 = 1.0e7;

/// Which constant of [`DmpConstants`] an error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Constant {
    /// `α_g`.
    AlphaG,
    /// `β_g`.
    BetaG,
    /// `α_z`.
    AlphaZ,
    /// `τ`.
    Tau,
    /// `Δt`.
    Dt,
}

/// Why parameters were refused.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum PolicyError {
    /// A policy needs at least one degree of freedom.
    NoDofs,
    /// The shape asks for more than the capacity of this build.
    ExceedsCapacity {
        /// The shape asked for.
        shape: PolicyShape,
        /// The capacity: dofs, kernels, coupling kernels, external dims.
        capacity: PolicyShape,
    },
    /// Shape kernels must number at least 2 (widths come from neighbours).
    TooFewKernels(u16),
    /// Coupling kernels must number 0 or at least 2.
    TooFewCouplingKernels(u16),
    /// Coupling kernels and external dimensions must be both zero or both non-zero.
    InconsistentCoupling {
        /// Coupling kernels.
        coupling_kernels: u16,
        /// External dimensions.
        ext_dims: u8,
    },
    /// A constant is not finite and positive.
    InvalidConstant(Constant, f32),
    /// `Δt·τ·α_g` must stay below 1 for the semi-implicit Euler step to be stable
    /// and free of overshoot; this is it.
    UnstableStep(f32),
    /// A parameter is not finite or exceeds [`PARAMETER_LIMIT`].
    InvalidParameter(ParamIndex, f32),
    /// A start velocity, or the same divided by `τ`, is not finite or exceeds [`PARAMETER_LIMIT`]; the
    /// index names the system by its start (`Start` of a dof or
    /// `ExpectedStart` of an external dimension).
    InvalidStartVelocity(ParamIndex, f32),
    /// A final (goal) velocity, or the same divided by `τ`, is not finite or exceeds [`PARAMETER_LIMIT`];
    /// the index names the system by its goal (`Goal` of a dof or
    /// `ExpectedGoal` of an external dimension).
    InvalidFinalVelocity(ParamIndex, f32),
    /// A system has a final velocity but no forcing scale
    /// (`(g − q⁰) + a = 0`), which a moving goal acts through
    /// (`firmware_core` docs of `DofParams::final_velocity`); the index
    /// names the system by its goal.
    MovingGoalWithoutScale(ParamIndex),
}

impl core::fmt::Display for PolicyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NoDofs => write!(f, "policy has no degrees of freedom"),
            Self::ExceedsCapacity { shape, capacity } => write!(
                f,
                "policy shape {}x{} kernels, {} coupling kernels, {} external dims exceeds capacity {}x{}, {}, {}",
                shape.dofs,
                shape.kernels,
                shape.coupling_kernels,
                shape.ext_dims,
                capacity.dofs,
                capacity.kernels,
                capacity.coupling_kernels,
                capacity.ext_dims
            ),
            Self::TooFewKernels(n) => write!(f, "{n} shape kernels: at least 2 are needed"),
            Self::TooFewCouplingKernels(n) => {
                write!(f, "{n} coupling kernels: use 0 or at least 2")
            }
            Self::InconsistentCoupling {
                coupling_kernels,
                ext_dims,
            } => write!(
                f,
                "{coupling_kernels} coupling kernels with {ext_dims} external dimensions: both must be zero or both non-zero"
            ),
            Self::InvalidConstant(c, v) => {
                write!(f, "constant {c:?} = {v} must be finite and positive")
            }
            Self::UnstableStep(x) => write!(
                f,
                "dt*tau*alpha_g = {x} must be below 1 for a stable integration step"
            ),
            Self::InvalidParameter(i, v) => write!(
                f,
                "parameter {:?} (dof {}, kernel {}, ext {}) = {v} is not finite or exceeds {PARAMETER_LIMIT:e}",
                i.kind, i.dof, i.kernel, i.ext
            ),
            Self::InvalidStartVelocity(i, v) => write!(
                f,
                "start velocity of {} {} = {v} is not finite or exceeds {PARAMETER_LIMIT:e}",
                if i.kind == ParamKind::Start { "dof" } else { "external dimension" },
                if i.kind == ParamKind::Start { i.dof } else { i.ext }
            ),
            Self::MovingGoalWithoutScale(i) => write!(
                f,
                "{} {} has a final velocity but goal - start + amplitude = 0: a moving goal needs a non-zero forcing scale",
                if i.kind == ParamKind::Goal { "dof" } else { "external dimension" },
                if i.kind == ParamKind::Goal { i.dof } else { i.ext }
            ),
            Self::InvalidFinalVelocity(i, v) => write!(
                f,
                "final velocity of {} {} = {v} is not finite or exceeds {PARAMETER_LIMIT:e}",
                if i.kind == ParamKind::Goal { "dof" } else { "external dimension" },
                if i.kind == ParamKind::Goal { i.dof } else { i.ext }
            ),
        }
    }
}

impl core::error::Error for PolicyError {}

/// What one tick commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutput<const D: usize> {
    /// Desired state per degree of freedom; entries past the policy's dofs are zero.
    pub desired: [DesiredState; D],
    /// The phase `z` at this tick.
    pub phase: f32,
    /// How the coupling term was fed.
    pub observation: ObservationStatus,
}

impl<const D: usize> Default for TickOutput<D> {
    /// Every desired state zero, phase zero, uncoupled: storage for
    /// [`Policy::tick_into`].
    fn default() -> Self {
        Self {
            desired: [DesiredState::default(); D],
            phase: 0.0,
            observation: ObservationStatus::Uncoupled,
        }
    }
}

/// A validated motor-primitive policy of capacity `D` dofs, `N` shape kernels,
/// `M` coupling kernels and `E` external dimensions, with its movement state.
#[derive(Debug, Clone)]
pub struct Policy<const D: usize, const N: usize, const M: usize, const E: usize> {
    params: PolicyParams<D, N, M, E>,
    gains: Gains,
    alpha_z: f32,
    basis: Basis<N>,
    coupling_basis: Basis<M>,
    /// The dofs' and the expected systems' weights kernel-major, for their
    /// forcing sums all at once.
    dof_rows: ForcingRows<D, N>,
    expected_rows: ForcingRows<E, N>,
    dof_goals: MovingGoals<D>,
    expected_goals: MovingGoals<E>,
    phase: CanonicalSystem,
    /// The dofs' and the expected systems' states and constants.
    dofs: TransformSystems<D>,
    expected: TransformSystems<E>,
    deviation: Deviation<E>,
    ticks: u32,
    psi: [f32; N],
    psi_coupling: [f32; M],
    exploration: Option<Exploration>,
    noise: Option<GaussianNoise>,
    /// The exploration deviates the last tick added, per dof (while exploring).
    deviates: [f32; D],
}

/// Degrees of freedom of the host tools' capacity ([`HostPolicy`]).
pub const HOST_DOFS: usize = 8;
/// Shape kernels per system of the host tools' capacity.
pub const HOST_KERNELS: usize = 128;
/// Coupling kernels per dof of the host tools' capacity.
pub const HOST_COUPLING_KERNELS: usize = 32;
/// External dimensions of the host tools' capacity.
pub const HOST_EXT_DIMS: usize = 6;

/// The capacity used by the host tools (trainer, simulation, tests): every
/// policy they read, fit or learn fits it. The one place it is spelled out.
pub type HostPolicy = Policy<HOST_DOFS, HOST_KERNELS, HOST_COUPLING_KERNELS, HOST_EXT_DIMS>;

/// Parameters of a [`HostPolicy`].
pub type HostParams = PolicyParams<HOST_DOFS, HOST_KERNELS, HOST_COUPLING_KERNELS, HOST_EXT_DIMS>;

fn check_constant(c: Constant, v: f32) -> Result<(), PolicyError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(PolicyError::InvalidConstant(c, v))
    }
}

impl<const D: usize, const N: usize, const M: usize, const E: usize> Policy<D, N, M, E> {
    /// The capacity of this type as a shape.
    pub const CAPACITY: PolicyShape = PolicyShape {
        dofs: if D > u8::MAX as usize {
            u8::MAX
        } else {
            D as u8
        },
        kernels: if N > u16::MAX as usize {
            u16::MAX
        } else {
            N as u16
        },
        coupling_kernels: if M > u16::MAX as usize {
            u16::MAX
        } else {
            M as u16
        },
        ext_dims: if E > u8::MAX as usize {
            u8::MAX
        } else {
            E as u8
        },
    };

    /// Validates `params` and prepares a policy at the start of its movement.
    // Inlined into each caller (the node's commit and boot load), so a
    // firmware's `main` builds the policy in its own frame, in place,
    // rather than in a second, policy-sized frame below it.
    #[inline(always)]
    pub fn new(mut params: PolicyParams<D, N, M, E>) -> Result<Self, PolicyError> {
        Self::validate(&params)?;
        let (shape, c) = (params.shape, params.constants);
        let dt_tau = c.dt * c.tau;
        // Zero whatever lies outside the shape, so the tick may sum over the
        // whole capacity of a dimension without reading garbage.
        params.clear_inactive();
        let kernels = usize::from(shape.kernels);
        let mut dof_rows = ForcingRows::new();
        dof_rows.assign(&params.dofs, kernels);
        let mut expected_rows = ForcingRows::new();
        expected_rows.assign(&params.expected, kernels);
        // Built at the start directly (what `reset` would do), so the policy
        // is written once, into the caller's slot, not built and then copied.
        // The systems past the shape have zero constants and states, so
        // they stay at rest when all of them step at once.
        let dofs = TransformSystems::of(&params.dofs, c.tau);
        let expected = TransformSystems::of(&params.expected, c.tau);
        Ok(Self {
            gains: Gains {
                alpha_g: c.alpha_g,
                beta_g: c.beta_g,
                tau: c.tau,
                dt_tau,
            },
            alpha_z: c.alpha_z,
            basis: Basis::new(usize::from(shape.kernels), c.alpha_z),
            coupling_basis: Basis::new(usize::from(shape.coupling_kernels), c.alpha_z),
            dof_goals: MovingGoals::of(&params.dofs, &c),
            expected_goals: MovingGoals::of(&params.expected, &c),
            dof_rows,
            expected_rows,
            phase: CanonicalSystem::new(),
            dofs,
            expected,
            deviation: Deviation::new(),
            ticks: 0,
            psi: [0.0; N],
            psi_coupling: [0.0; M],
            exploration: None,
            noise: None,
            deviates: [0.0; D],
            params,
        })
    }

    /// Replaces the parameters with `params`, validated as [`Policy::new`]
    /// validates them, and goes back to the start of the movement with
    /// exploration off: the same policy `new` would build, in this one's
    /// storage, so a host that runs many policies in turn does not build and
    /// move a whole policy each time. On an error the policy is unchanged.
    pub fn load(&mut self, params: &PolicyParams<D, N, M, E>) -> Result<(), PolicyError> {
        Self::validate(params)?;
        let (shape, c) = (params.shape, params.constants);
        // `self.params` is zero outside its shape (`new` and `load` clear it).
        self.params.assign_active(params);
        let kernels = usize::from(shape.kernels);
        self.dof_rows.assign(&self.params.dofs, kernels);
        self.expected_rows.assign(&self.params.expected, kernels);
        self.dofs.set_constants(&self.params.dofs);
        self.expected.set_constants(&self.params.expected);
        self.gains = Gains {
            alpha_g: c.alpha_g,
            beta_g: c.beta_g,
            tau: c.tau,
            dt_tau: c.dt * c.tau,
        };
        self.alpha_z = c.alpha_z;
        self.dof_goals = MovingGoals::of(&self.params.dofs, &c);
        self.expected_goals = MovingGoals::of(&self.params.expected, &c);
        self.basis = Basis::new(usize::from(shape.kernels), c.alpha_z);
        self.coupling_basis = Basis::new(usize::from(shape.coupling_kernels), c.alpha_z);
        self.exploration = None;
        self.reset();
        Ok(())
    }

    /// Why `params` cannot be a policy of this capacity, if they cannot.
    fn validate(params: &PolicyParams<D, N, M, E>) -> Result<(), PolicyError> {
        let shape = params.shape;
        if shape.dofs == 0 {
            return Err(PolicyError::NoDofs);
        }
        if !PolicyParams::<D, N, M, E>::fits(&shape) {
            return Err(PolicyError::ExceedsCapacity {
                shape,
                capacity: Self::CAPACITY,
            });
        }
        if shape.kernels < 2 {
            return Err(PolicyError::TooFewKernels(shape.kernels));
        }
        if shape.coupling_kernels == 1 {
            return Err(PolicyError::TooFewCouplingKernels(1));
        }
        if (shape.coupling_kernels == 0) != (shape.ext_dims == 0) {
            return Err(PolicyError::InconsistentCoupling {
                coupling_kernels: shape.coupling_kernels,
                ext_dims: shape.ext_dims,
            });
        }
        let c: DmpConstants = params.constants;
        check_constant(Constant::AlphaG, c.alpha_g)?;
        check_constant(Constant::BetaG, c.beta_g)?;
        check_constant(Constant::AlphaZ, c.alpha_z)?;
        check_constant(Constant::Tau, c.tau)?;
        check_constant(Constant::Dt, c.dt)?;
        let dt_tau = c.dt * c.tau;
        let stiffness = dt_tau * c.alpha_g;
        let decay = dt_tau * c.alpha_z;
        if !(stiffness < 1.0 && decay < 1.0) {
            return Err(PolicyError::UnstableStep(stiffness.max(decay)));
        }
        let mut bad = None;
        params.visit(|i, v| {
            if bad.is_none() && !(v.is_finite() && v.abs() <= PARAMETER_LIMIT) {
                bad = Some(PolicyError::InvalidParameter(i, v));
            }
        });
        if let Some(e) = bad {
            return Err(e);
        }
        // The boundary velocities are outside the canonical order, so `visit`
        // does not see them.
        let systems = params
            .dofs
            .iter()
            .take(usize::from(shape.dofs))
            .enumerate()
            .map(|(k, p)| (false, k, p))
            .chain(
                params
                    .expected
                    .iter()
                    .take(usize::from(shape.ext_dims))
                    .enumerate()
                    .map(|(e, p)| (true, e, p)),
            );
        // In the state they are scaled by 1/τ (`v = q̇/τ`, `u = ġ/τ`, and the
        // goal starts `u/2` back), so the scaled values must stay in range too.
        let bad = |v: f32| {
            let scaled = v / c.tau;
            !(v.is_finite() && v.abs() <= PARAMETER_LIMIT && scaled.abs() <= PARAMETER_LIMIT)
        };
        for (expected, n, p) in systems {
            let (dof, ext) = if expected { (0, n as u8) } else { (n as u8, 0) };
            let index = |kind| ParamIndex {
                kind,
                dof,
                kernel: 0,
                ext,
            };
            if bad(p.start_velocity) {
                let kind = if expected {
                    ParamKind::ExpectedStart
                } else {
                    ParamKind::Start
                };
                return Err(PolicyError::InvalidStartVelocity(
                    index(kind),
                    p.start_velocity,
                ));
            }
            if bad(p.final_velocity) {
                let kind = if expected {
                    ParamKind::ExpectedGoal
                } else {
                    ParamKind::Goal
                };
                return Err(PolicyError::InvalidFinalVelocity(
                    index(kind),
                    p.final_velocity,
                ));
            }
            if p.final_velocity != 0.0 {
                let kind = if expected {
                    ParamKind::ExpectedGoal
                } else {
                    ParamKind::Goal
                };
                if (p.goal - p.start) + p.amplitude == 0.0 {
                    return Err(PolicyError::MovingGoalWithoutScale(index(kind)));
                }
                // The push m/s grows with a small scale; keep it in range.
                let (start, per_tick) = moving_goal::push_of(p, &c);
                if !(start.abs() <= PARAMETER_LIMIT && per_tick.abs() <= PARAMETER_LIMIT) {
                    return Err(PolicyError::InvalidFinalVelocity(
                        index(kind),
                        p.final_velocity,
                    ));
                }
            }
        }

        Ok(())
    }

    /// The parameters this policy runs.
    pub fn params(&self) -> &PolicyParams<D, N, M, E> {
        &self.params
    }

    /// The runtime shape.
    pub fn shape(&self) -> PolicyShape {
        self.params.shape
    }

    /// The shape basis.
    pub fn basis(&self) -> &Basis<N> {
        &self.basis
    }

    /// The coupling basis.
    pub fn coupling_basis(&self) -> &Basis<M> {
        &self.coupling_basis
    }

    /// Ticks run since the start of the movement.
    pub fn ticks(&self) -> u32 {
        self.ticks
    }

    /// The phase at the coming tick.
    pub fn phase(&self) -> f32 {
        self.phase.phase()
    }

    /// Back to the start of the movement: every system at its start, moving
    /// at its start velocity (at rest unless the parameters give one). Only
    /// the initial state changes: a tick costs the same either way.
    pub fn reset(&mut self) {
        self.phase.reset();
        self.dofs.start(&self.params.dofs, self.gains.tau);
        self.expected.start(&self.params.expected, self.gains.tau);
        self.deviation = Deviation::new();
        self.ticks = 0;
        self.noise = self.exploration.map(GaussianNoise::new);
        self.deviates = [0.0; D];
    }

    /// Per-step exploration noise on every dof's forcing term from the next
    /// [`reset`](Self::reset) on (and right away), or none.
    ///
    /// `σ` must be finite and non-negative; anything else turns exploration off
    /// and returns `false`.
    pub fn set_exploration(&mut self, exploration: Option<Exploration>) -> bool {
        let valid = exploration.filter(|e| e.sigma.is_finite() && e.sigma >= 0.0);
        self.exploration = valid;
        self.noise = valid.map(GaussianNoise::new);
        valid.is_some() == exploration.is_some()
    }

    /// The exploration in force.
    pub fn exploration(&self) -> Option<Exploration> {
        self.exploration
    }

    /// The exploration deviates the last tick added to each dof's forcing
    /// term (zeros before the movement's first tick), while the policy
    /// explores: what a learner would otherwise replay from the
    /// exploration's seed (the same values, drawn in the same order).
    pub fn last_deviates(&self) -> Option<&[f32]> {
        let dofs = usize::from(self.params.shape.dofs);
        self.noise
            .as_ref()
            .map(|_| self.deviates.get(..dofs).unwrap_or(&[]))
    }

    /// The expected external state `(ȳ, ȳ̇)` at the coming tick, for the first
    /// `ext_dims` dimensions (the rest zero).
    pub fn expected_external(&self) -> Observation<E> {
        let mut o = Observation::new([0.0; E], [0.0; E]);
        let dims = usize::from(self.params.shape.ext_dims);
        let outputs = o.position.iter_mut().zip(o.velocity.iter_mut());
        for (e, (p, v)) in outputs.enumerate().take(dims) {
            if let Some(s) = self.expected.state(e) {
                *p = s.q;
                *v = self.gains.tau * s.v;
            }
        }
        o
    }

    /// Runs one tick: the desired state of every dof now, then advances by `Δt`.
    ///
    /// `observation` is the external variable at this tick, or `None` when
    /// there is none; it is ignored by an uncoupled policy.
    pub fn tick(&mut self, observation: Option<&Observation<E>>) -> TickOutput<D> {
        let mut out = TickOutput::default();
        let z = self.phase.phase();
        self.compute_into(z, observation, &mut out);
        out
    }

    /// The tick at phase `z` with its kernels computed, written into `out`
    /// as [`Policy::tick_into`] does.
    fn compute_into(
        &mut self,
        z: f32,
        observation: Option<&Observation<E>>,
        out: &mut TickOutput<D>,
    ) {
        let (active, coupling_active) = self.compute_activations(z);
        self.advance_into(
            z,
            Activations::Scratch(active),
            Activations::Scratch(coupling_active),
            observation,
            out,
        );
    }

    /// The shape and coupling bases' active kernels at phase `z`, computed
    /// into the policy's scratch activations.
    #[inline(always)]
    fn compute_activations(&mut self, z: f32) -> (Range<usize>, Range<usize>) {
        if self.params.shape.ext_dims > 0 {
            self.basis.active_activations_with(
                &self.coupling_basis,
                z,
                &mut self.psi,
                &mut self.psi_coupling,
            )
        } else {
            (self.basis.active_activations(z, &mut self.psi), 0..0)
        }
    }

    /// [`Policy::tick`] with the kernels' activations taken from `table`
    /// when it holds this tick's for this policy (see
    /// [`crate::phase_table`]), computed otherwise: the same output, bit
    /// for bit, for any table.
    #[inline]
    pub fn tick_replaying<V, I>(
        &mut self,
        observation: Option<&Observation<E>>,
        table: &PhaseTable<V, I>,
    ) -> TickOutput<D>
    where
        V: AsRef<[f32]>,
        I: AsRef<[PhaseEntry]>,
    {
        let mut out = TickOutput::default();
        self.tick_into(observation, Some(table), &mut out);
        out
    }

    /// [`Policy::tick_replaying`] (with a table) or [`Policy::tick`]
    /// (without) written into `out`, for a loop that keeps one output: the
    /// same bits as theirs in the desired states of the policy's dofs, the
    /// phase and the observation status; the desired states past the
    /// policy's dofs are left as they are (zero in a
    /// [`TickOutput::default`]). Returning the output instead costs a copy
    /// of the capacity's whole array every tick, which a wide load then
    /// reads back from the narrow stores that just wrote it.
    #[inline]
    pub fn tick_into<V, I>(
        &mut self,
        observation: Option<&Observation<E>>,
        table: Option<&PhaseTable<V, I>>,
        out: &mut TickOutput<D>,
    ) where
        V: AsRef<[f32]>,
        I: AsRef<[PhaseEntry]>,
    {
        let z = self.phase.phase();
        let replayed = table.and_then(|t| t.at(&self.phase_key(), self.ticks, z));
        let Some(replayed) = replayed else {
            return self.compute_into(z, observation, out);
        };
        self.advance_into(
            z,
            Activations::Table(replayed.shape, replayed.shape_values),
            Activations::Table(replayed.coupling, replayed.coupling_values),
            observation,
            out,
        )
    }

    /// How many activation values a [`PhaseTable`] of `ticks` ticks of this
    /// policy's movement holds: the least size of its value storage.
    pub fn phase_table_values(&self, ticks: usize) -> usize {
        self.phase_source().values_needed(ticks)
    }

    /// The [`PhaseTable`] of this policy's movement, one tick per entry of
    /// `entries`, built in the storage given (its contents are overwritten);
    /// `values` must hold [`Policy::phase_table_values`] of them.
    pub fn phase_table<V, I>(
        &self,
        entries: I,
        values: V,
    ) -> Result<PhaseTable<V, I>, PhaseTableError>
    where
        V: AsRef<[f32]> + AsMut<[f32]>,
        I: AsRef<[PhaseEntry]> + AsMut<[PhaseEntry]>,
    {
        PhaseTable::build(&self.phase_source(), entries, values)
    }

    /// A [`PhaseTable`] of this policy's movement with no tick built yet,
    /// one entry per tick of `entries`, values in `values`: built a few
    /// ticks at a time with [`Policy::extend_phase_table`], so that no
    /// control period pays for a whole movement's. Its built ticks replay
    /// as a whole table's do; the others are computed.
    pub fn start_phase_table<V, I>(&self, entries: I, values: V) -> PhaseTable<V, I>
    where
        V: AsRef<[f32]> + AsMut<[f32]>,
        I: AsRef<[PhaseEntry]> + AsMut<[PhaseEntry]>,
    {
        PhaseTable::start(&self.phase_source(), entries, values)
    }

    /// Builds up to `ticks` more ticks of `table`, which this policy's
    /// bases and constants started ([`Policy::start_phase_table`]; another
    /// policy's table is left as it is), as many as its storage holds;
    /// returns how many.
    pub fn extend_phase_table<V, I>(&self, table: &mut PhaseTable<V, I>, ticks: usize) -> usize
    where
        V: AsRef<[f32]> + AsMut<[f32]>,
        I: AsRef<[PhaseEntry]> + AsMut<[PhaseEntry]>,
    {
        table.extend(&self.phase_source(), ticks)
    }

    /// Whether `table` holds the activations of this policy's bases and
    /// phase (the same kernel counts and constants), so that replaying it
    /// saves the work; a table that does not fit is still safe to pass.
    pub fn fits_phase_table<V: AsRef<[f32]>, I: AsRef<[PhaseEntry]>>(
        &self,
        table: &PhaseTable<V, I>,
    ) -> bool {
        table.is_for(&self.phase_key())
    }

    /// Whether the next tick would be replayed from `table` rather than
    /// computed.
    pub fn replays_next_tick<V: AsRef<[f32]>, I: AsRef<[PhaseEntry]>>(
        &self,
        table: &PhaseTable<V, I>,
    ) -> bool {
        table
            .at(&self.phase_key(), self.ticks, self.phase.phase())
            .is_some()
    }

    fn phase_source(&self) -> Source<'_, N, M> {
        Source {
            key: self.phase_key(),
            basis: &self.basis,
            coupling: &self.coupling_basis,
        }
    }

    /// What a [`PhaseTable`] of this policy depends on.
    pub(crate) fn phase_key(&self) -> PhaseKey {
        let ext = self.params.shape.ext_dims > 0;
        PhaseKey {
            kernels: self.basis.len(),
            coupling_kernels: if ext { self.coupling_basis.len() } else { 0 },
            alpha_z: self.alpha_z.to_bits(),
            dt_tau: self.gains.dt_tau.to_bits(),
        }
    }

    /// The tick after its activations (the shape basis's and the coupling
    /// basis's at phase `z`), written into `output`: the desired states of
    /// the policy's dofs, the phase and the observation status; the desired
    /// states past the dofs are left as they are.
    #[inline(always)]
    fn advance_into(
        &mut self,
        z: f32,
        shape_activations: Activations<'_>,
        coupling_activations: Activations<'_>,
        observation: Option<&Observation<E>>,
        output: &mut TickOutput<D>,
    ) {
        let shape = self.params.shape;
        let (dofs, ext) = (usize::from(shape.dofs), usize::from(shape.ext_dims));
        let (active, psi) = shape_activations.window(&self.psi);
        let (coupling_active, psi_coupling) = coupling_activations.window(&self.psi_coupling);

        let mut status = ObservationStatus::Uncoupled;
        if ext > 0 {
            let mut expected = [0.0; E];
            let mut expected_velocity = [0.0; E];
            let gains = &self.gains;
            // As the dofs' below: the sums, and with them the systems, all
            // at once where the rows give them, one at a time elsewhere.
            let mut sums = [0.0; E];
            let in_lanes = (self.expected_rows).sums_into(active.clone(), psi, ext, &mut sums);
            if in_lanes {
                let forcing = sums.map(|sum| z * sum);
                match self.expected.step_used(gains, &forcing, ext) {
                    Stepped::Four(s) => write_expected(&s, &mut expected, &mut expected_velocity),
                    Stepped::All(s) => write_expected(&s, &mut expected, &mut expected_velocity),
                }
            } else {
                let outputs = expected.iter_mut().zip(expected_velocity.iter_mut());
                let systems = self
                    .expected
                    .each_mut()
                    .zip(outputs)
                    .zip(&self.params.expected);
                for ((mut system, (y, yd)), p) in systems.take(ext) {
                    let sum = dot(psi, p.weights.get(active.clone()).unwrap_or(&[]));
                    let now = system.step(gains, z * sum);
                    (*y, *yd) = (now.position, now.velocity);
                }
            }
            // A moving goal's push on ȳ, applied to the stepped state: only
            // the state of an expected system is read, not its acceleration,
            // and outside the loop a fixed-goal policy's loop stays as it was.
            if self.expected_goals.any() {
                for (e, mut system) in self.expected.each_mut().enumerate().take(ext) {
                    let push = self.expected_goals.push(e, self.ticks);
                    system.push(&self.gains, push);
                }
            }
            status = self
                .deviation
                .update(observation, &expected, &expected_velocity, ext);
        }

        // The coupling term and a moving goal's push both add to the forcing
        // value; a policy with neither adds nothing (see below).
        let mut coupled = [0.0; D];
        if ext > 0 {
            self.coupling_terms(coupling_active, psi_coupling, &mut coupled);
        }
        if self.dof_goals.any() {
            self.dof_goals.add_to(self.ticks, &mut coupled);
        }
        let gains = &self.gains;
        // Two ways rather than a test in one loop: with the test, the loop
        // kept both and cost up to 60 instructions a tick. With the sums in
        // lanes, so are the forcing values and the systems' steps, over a
        // fixed count of lanes (four, or the capacity): the coupling term is
        // added where it is not exactly zero, as the loop below adds it, and
        // an exploring policy's deviates are drawn first, in dof order. A
        // single dof (whose sum is one `dot`) steps alone: it costs less
        // than a lane.
        let mut forcing = [0.0; D];
        if (self.dof_rows).sums_into(active.clone(), psi, dofs, &mut forcing) {
            for (f, &c) in forcing.iter_mut().zip(&coupled) {
                *f = if c != 0.0 { z * *f + c } else { z * *f };
            }
            if let Some(noise) = self.noise.as_mut() {
                let draws = forcing.iter_mut().zip(self.deviates.iter_mut());
                for (f, deviate) in draws.take(dofs) {
                    *deviate = noise.next_deviate();
                    *f += *deviate;
                }
            }
            match self.dofs.step_used(gains, &forcing, dofs) {
                Stepped::Four(s) => write_desired(&s, &mut output.desired, dofs),
                Stepped::All(s) => write_desired(&s, &mut output.desired, dofs),
            }
        } else {
            let noise = &mut self.noise;
            let systems = self
                .dofs
                .each_mut()
                .zip(&coupled)
                .zip(output.desired.iter_mut().zip(self.deviates.iter_mut()))
                .zip(&self.params.dofs)
                .take(dofs);
            for (((mut system, &c), (out, deviate)), p) in systems {
                let mut f = z * dot(psi, p.weights.get(active.clone()).unwrap_or(&[]));
                // Skipping an exact zero keeps a coupled policy bit-identical to the
                // plain one when y = ȳ (adding +0.0 would turn −0.0 into +0.0).
                if c != 0.0 {
                    f += c;
                }
                if let Some(noise) = noise.as_mut() {
                    *deviate = noise.next_deviate();
                    f += *deviate;
                }
                *out = system.step(gains, f);
            }
        }
        self.phase.step(self.gains.dt_tau, self.alpha_z);
        self.ticks = self.ticks.saturating_add(1);
        output.phase = z;
        output.observation = status;
    }
}

/// The expected systems' stepped positions and velocities into `y` and
/// `yd`, as many as the lanes hold.
#[inline(always)]
fn write_expected<const L: usize, const E: usize>(
    stepped: &SteppedLanes<L>,
    y: &mut [f32; E],
    yd: &mut [f32; E],
) {
    let lanes = y.iter_mut().zip(yd.iter_mut());
    for ((y, yd), (&q, &qd)) in lanes.zip(stepped.position.iter().zip(&stepped.velocity)) {
        (*y, *yd) = (q, qd);
    }
}

/// The first `dofs` stepped systems' desired states into `desired`, the
/// entries past them left as they are.
#[inline(always)]
fn write_desired<const L: usize>(
    stepped: &SteppedLanes<L>,
    desired: &mut [DesiredState],
    dofs: usize,
) {
    let states = stepped.position.iter().zip(&stepped.velocity);
    let lanes = states.zip(&stepped.acceleration);
    for (out, ((&position, &velocity), &acceleration)) in desired.iter_mut().zip(lanes).take(dofs) {
        *out = DesiredState {
            position,
            velocity,
            acceleration,
        };
    }
}

impl<const D: usize, const N: usize, const M: usize, const E: usize> Policy<D, N, M, E> {
    /// The coupling term `Σ_j ψ̂_j (κ_jkᵀ (y − ȳ) + δ_jkᵀ (ẏ − ȳ̇))` of eq. 3.13
    /// for every dof `k` at once, over the coupling kernels in `active`.
    ///
    /// The gains are stored dof-innermost, so on a target with vectors
    /// ([`crate::basis::VECTOR`]) the innermost loop runs over a fixed number
    /// of lanes with no dependency between them and compiles to vector
    /// instructions: four when the shape has at most four dofs (ball-in-a-cup's
    /// three Cartesian ones), else the whole capacity, whose entries outside
    /// the shape are zero. Elsewhere it runs over the shape's dofs. Each
    /// dof's sum takes its terms in the same order on every path, so the
    /// bits do not depend on the lanes.
    #[inline]
    fn coupling_terms(&self, active: Range<usize>, psi: &[f32], out: &mut [f32; D]) {
        let dofs = usize::from(self.params.shape.dofs);
        if crate::basis::VECTOR {
            if dofs <= 4 {
                if let Some(lanes) = out.first_chunk_mut::<4>() {
                    return self.coupling_terms_on_lanes(active, psi, lanes);
                }
            }
            return self.coupling_terms_on_lanes(active, psi, out);
        }
        let ext = usize::from(self.params.shape.ext_dims);
        let kappa = self.params.kappa.get(active.clone()).unwrap_or(&[]);
        let delta = self.params.delta.get(active).unwrap_or(&[]);
        if ext == 3 {
            if let (Some(y), Some(yd)) = (
                self.deviation.position.first_chunk::<3>(),
                self.deviation.velocity.first_chunk::<3>(),
            ) {
                return Self::coupling_terms_in_3d(psi, kappa, delta, (y, yd), dofs, out);
            }
        }
        for ((&p, kappa_j), delta_j) in psi.iter().zip(kappa).zip(delta) {
            let deviations = self.deviations(kappa_j, delta_j, ext);
            for ((&dy, &dyd), (kappa_je, delta_je)) in deviations {
                let (a, b) = (p * dy, p * dyd);
                let lanes = out.iter_mut().zip(kappa_je).zip(delta_je);
                for ((o, &k), &d) in lanes.take(dofs) {
                    *o += a * k + b * d;
                }
            }
        }
    }

    /// [`Self::coupling_terms`] without vectors for a three-dimensional
    /// external variable (ball-in-a-cup's): each dof's sum is kept in a
    /// register over a kernel's three dimensions, and each kernel's six
    /// products `ψ̂_j (y_e − ȳ_e)`, `ψ̂_j (ẏ_e − ȳ̇_e)` over its dofs, instead of
    /// every term loading and storing the sum. The terms are added in the
    /// same order (kernel, then dimension), so the bits are the general
    /// loop's.
    #[inline]
    fn coupling_terms_in_3d(
        psi: &[f32],
        kappa: &[[[f32; D]; E]],
        delta: &[[[f32; D]; E]],
        (y, yd): (&[f32; 3], &[f32; 3]),
        dofs: usize,
        out: &mut [f32; D],
    ) {
        for ((&p, kappa_j), delta_j) in psi.iter().zip(kappa).zip(delta) {
            let (Some([k0, k1, k2]), Some([d0, d1, d2])) =
                (kappa_j.first_chunk::<3>(), delta_j.first_chunk::<3>())
            else {
                return;
            };
            let ([y0, y1, y2], [v0, v1, v2]) = (*y, *yd);
            let (a0, a1, a2) = (p * y0, p * y1, p * y2);
            let (b0, b1, b2) = (p * v0, p * v1, p * v2);
            let lanes = out
                .iter_mut()
                .zip(k0.iter().zip(d0))
                .zip(k1.iter().zip(d1))
                .zip(k2.iter().zip(d2))
                .take(dofs);
            for (((o, (&k0, &d0)), (&k1, &d1)), (&k2, &d2)) in lanes {
                let mut sum = *o;
                sum += a0 * k0 + b0 * d0;
                sum += a1 * k1 + b1 * d1;
                sum += a2 * k2 + b2 * d2;
                *o = sum;
            }
        }
    }

    /// [`Self::coupling_terms`] for the first `L` dofs, `L` a compile-time
    /// lane count (at most `D`).
    #[inline(always)]
    fn coupling_terms_on_lanes<const L: usize>(
        &self,
        active: Range<usize>,
        psi: &[f32],
        out: &mut [f32; L],
    ) {
        let ext = usize::from(self.params.shape.ext_dims);
        let kappa = self.params.kappa.get(active.clone()).unwrap_or(&[]);
        let delta = self.params.delta.get(active).unwrap_or(&[]);
        if ext == 3 && self.coupling_terms_on_lanes_in::<L, 3>(psi, kappa, delta, out) {
            return;
        }
        for ((&p, kappa_j), delta_j) in psi.iter().zip(kappa).zip(delta) {
            let deviations = self.deviations(kappa_j, delta_j, ext);
            for ((&dy, &dyd), (kappa_je, delta_je)) in deviations {
                let (Some(kappa_je), Some(delta_je)) =
                    (kappa_je.first_chunk::<L>(), delta_je.first_chunk::<L>())
                else {
                    return;
                };
                let (a, b) = (p * dy, p * dyd);
                for ((o, &k), &d) in out.iter_mut().zip(kappa_je).zip(delta_je) {
                    *o += a * k + b * d;
                }
            }
        }
    }

    /// [`Self::coupling_terms_on_lanes`] for `X` external dimensions, `X`
    /// known at compile time (ball-in-a-cup's three): the sums stay in
    /// registers over every kernel and dimension, and the dimensions' loop
    /// is unrolled. The terms are added in the same order, so the bits are
    /// the general loop's. `false`, with `out` untouched, when the
    /// capacity holds fewer than `X` dimensions or `L` lanes.
    #[inline(always)]
    fn coupling_terms_on_lanes_in<const L: usize, const X: usize>(
        &self,
        psi: &[f32],
        kappa: &[[[f32; D]; E]],
        delta: &[[[f32; D]; E]],
        out: &mut [f32; L],
    ) -> bool {
        let (Some(y), Some(yd)) = (
            self.deviation.position.first_chunk::<X>(),
            self.deviation.velocity.first_chunk::<X>(),
        ) else {
            return false;
        };
        if X > E || L > D {
            return false;
        }
        let mut sums = *out;
        for ((&p, kappa_j), delta_j) in psi.iter().zip(kappa).zip(delta) {
            for ((kappa_je, delta_je), (&dy, &dyd)) in
                kappa_j.iter().zip(delta_j).zip(y.iter().zip(yd))
            {
                let (Some(kappa_je), Some(delta_je)) =
                    (kappa_je.first_chunk::<L>(), delta_je.first_chunk::<L>())
                else {
                    return false;
                };
                let (a, b) = (p * dy, p * dyd);
                for ((sum, &k), &d) in sums.iter_mut().zip(kappa_je).zip(delta_je) {
                    *sum += a * k + b * d;
                }
            }
        }
        *out = sums;
        true
    }

    /// The first `ext` position and velocity deviations, each with its
    /// kernel's gains for that external dimension.
    #[inline(always)]
    fn deviations<'a>(
        &'a self,
        kappa_j: &'a [[f32; D]; E],
        delta_j: &'a [[f32; D]; E],
        ext: usize,
    ) -> impl Iterator<Item = DeviationGains<'a, D>> + 'a {
        self.deviation
            .position
            .iter()
            .zip(&self.deviation.velocity)
            .zip(kappa_j.iter().zip(delta_j))
            .take(ext)
    }
}

/// A deviation `(y_e − ȳ_e, ẏ_e − ȳ̇_e)` with one kernel's gains `(κ_je, δ_je)`
/// for it, dof-innermost.
type DeviationGains<'a, const D: usize> = ((&'a f32, &'a f32), (&'a [f32; D], &'a [f32; D]));

/// Where a tick's activations of one basis are: the window of kernels that
/// can be non-zero and their values, in the policy's scratch (computed this
/// tick) or in a phase table (computed once).
enum Activations<'t> {
    Scratch(Range<usize>),
    Table(Range<usize>, &'t [f32]),
}

impl<'t> Activations<'t> {
    #[inline(always)]
    fn window<'a>(self, scratch: &'a [f32]) -> (Range<usize>, &'a [f32])
    where
        't: 'a,
    {
        match self {
            Self::Scratch(active) => {
                let values = scratch.get(active.clone()).unwrap_or(&[]);
                (active, values)
            }
            Self::Table(active, values) => (active, values),
        }
    }
}

/// `Σ a_i b_i` over the shorter of the two, summed in index order.
///
/// On a target with vectors ([`crate::basis::VECTOR`]) the products of
/// four terms at a time are one vector multiplication and their sum stays
/// sequential, so the bits are those of the plain loop (`sum += a_i * b_i`,
/// never fused) with a quarter of its loop overhead; elsewhere the plain
/// loop.
#[inline]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    if !crate::basis::VECTOR {
        let mut sum = 0.0;
        for (x, y) in a.iter().zip(b) {
            sum += x * y;
        }
        return sum;
    }
    let n = a.len().min(b.len());
    let (Some(a), Some(b)) = (a.get(..n), b.get(..n)) else {
        return 0.0;
    };
    let mut sum = 0.0;
    let (mut ca, mut cb) = (a.chunks_exact(4), b.chunks_exact(4));
    for (x, y) in (&mut ca).zip(&mut cb) {
        let mut products = [0.0f32; 4];
        for ((p, x), y) in products.iter_mut().zip(x).zip(y) {
            *p = x * y;
        }
        for p in products {
            sum += p;
        }
    }
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        sum += x * y;
    }
    sum
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_dot_product_in_chunks_has_the_plain_loops_bits() {
        let values = |seed: u32, n: usize| -> [f32; 40] {
            let mut v = [0.0f32; 40];
            let mut x = seed;
            for v in v.iter_mut().take(n) {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                *v = (x >> 8) as f32 / (1u32 << 20) as f32 - 8.0;
            }
            v
        };
        for n in 0..40 {
            let (a, b) = (values(n as u32 + 1, n), values(n as u32 + 99, n));
            let mut plain = 0.0f32;
            for (x, y) in a[..n].iter().zip(&b[..n]) {
                plain += x * y;
            }
            assert_eq!(
                super::dot(&a[..n], &b[..n]).to_bits(),
                plain.to_bits(),
                "n {n}"
            );
        }
    }

    /// The scalar coupling term of a 3-D external variable, which only the
    /// Cortex-M4F runs, has the general loop's bits: the terms of each dof
    /// added kernel by kernel, dimension by dimension, onto its sum.
    #[test]
    fn the_3d_coupling_term_in_registers_has_the_general_loops_bits() {
        type P = super::Policy<7, 32, 16, 4>;
        let mut x = 0x9e37_79b9u32;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 8) as f32 / (1u32 << 20) as f32 - 8.0
        };
        for kernels in [0usize, 1, 5, 16] {
            for dofs in 0..=7usize {
                let psi: [f32; 16] = core::array::from_fn(|_| next());
                let kappa: [[[f32; 7]; 4]; 16] = core::array::from_fn(|_| {
                    core::array::from_fn(|_| core::array::from_fn(|_| next()))
                });
                let delta: [[[f32; 7]; 4]; 16] = core::array::from_fn(|_| {
                    core::array::from_fn(|_| core::array::from_fn(|_| next()))
                });
                let y = [next(), next(), next()];
                let yd = [next(), next(), next()];
                let start: [f32; 7] =
                    core::array::from_fn(|k| if k % 2 == 0 { 0.0 } else { next() });
                let mut general = start;
                for j in 0..kernels {
                    for e in 0..3 {
                        let (a, b) = (psi[j] * y[e], psi[j] * yd[e]);
                        for k in 0..dofs {
                            general[k] += a * kappa[j][e][k] + b * delta[j][e][k];
                        }
                    }
                }
                let mut in_registers = start;
                P::coupling_terms_in_3d(
                    &psi[..kernels],
                    &kappa[..kernels],
                    &delta[..kernels],
                    (&y, &yd),
                    dofs,
                    &mut in_registers,
                );
                assert_eq!(
                    in_registers.map(f32::to_bits),
                    general.map(f32::to_bits),
                    "{kernels} kernels, {dofs} dofs"
                );
            }
        }
    }
}
