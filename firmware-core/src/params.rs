//! Raw policy parameters, their canonical order, and the policy image.
//!
//! [`PolicyParams`] is plain storage sized by the capacity in its type. Nothing
//! here is validated: [`crate::Policy::new`] checks a `PolicyParams` against its
//! shape and limits. The canonical order of [`PolicyParams::visit`] is the
//! order of the wire image and of the trainer's parameter vectors:
//!
//! 1. per degree of freedom `k`: start, goal, amplitude `a_k`, shape weights `w_k,0..N`;
//! 2. per external dimension `e` (the expected-state primitive `ȳ`): start,
//!    goal, amplitude, weights `0..N`;
//! 3. `κ[k][j][e]` for every dof `k`, coupling kernel `j`, external dimension `e`;
//! 4. `δ[k][j][e]` in the same order.

use protocol::policy::{self as image, ImageError, PolicyHeader, POLICY_IMAGE_FORMAT};
pub use protocol::policy::{DmpConstants, PolicyShape};

/// One transformation system's parameters: where it starts, where it goes, how
/// large and what shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DofParams<const N: usize> {
    /// Start position `x⁰`.
    pub start: f32,
    /// Goal `g` (`t_k` in eq. 3.3).
    pub goal: f32,
    /// Amplitude modifier `a_k` of eq. 3.3.
    pub amplitude: f32,
    /// Shape weights `w` of eq. 3.5; only the first `shape.kernels` are used.
    pub weights: [f32; N],
    /// Velocity `q̇⁰` (unit per second) the system has at the start of the
    /// movement, for a demonstration that starts already moving; 0 starts at
    /// rest. A boundary condition, not a learned parameter: it is not in the
    /// canonical order ([`PolicyParams::visit`]); the policy image carries it
    /// after the parameters (format 2, see [`PolicyParams::encode_image`]).
    pub start_velocity: f32,
    /// Velocity `ġ` (unit per second) the goal moves with, for a movement
    /// that ends moving (Mülling et al. 2013, a hit or a throw): the system
    /// is pulled towards the moving goal `g_m(t) = g − ġ (T − t)` with
    /// velocity `ġ`, so it passes `g` at `T = 1/(2τ)` (the duration
    /// [`default_constants`] gives `τ` for) moving at `ġ`, and keeps moving
    /// with the goal after. 0 is the fixed goal of eq. 3.3. A boundary
    /// condition like [`start_velocity`](Self::start_velocity). A moving
    /// goal acts through the forcing scale `(g − q⁰) + a`, which must then
    /// not be 0 (`crate::moving_goal`).
    pub final_velocity: f32,
}

impl<const N: usize> DofParams<N> {
    /// All zero.
    pub const ZERO: Self = Self {
        start: 0.0,
        goal: 0.0,
        amplitude: 0.0,
        weights: [0.0; N],
        start_velocity: 0.0,
        final_velocity: 0.0,
    };

    /// Whether the system starts at rest and has a fixed goal, the movement
    /// of eq. 3.3; an image of such systems only is format 1.
    pub fn rest_to_rest(&self) -> bool {
        self.start_velocity == 0.0 && self.final_velocity == 0.0
    }
}

/// Which parameter of a policy a value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ParamKind {
    /// Start position of dof `dof`.
    Start,
    /// Goal of dof `dof`.
    Goal,
    /// Amplitude modifier of dof `dof`.
    Amplitude,
    /// Shape weight `kernel` of dof `dof`.
    Weight,
    /// Start of the expected external state, dimension `ext`.
    ExpectedStart,
    /// Goal of the expected external state, dimension `ext`.
    ExpectedGoal,
    /// Amplitude modifier of the expected external state, dimension `ext`.
    ExpectedAmplitude,
    /// Shape weight `kernel` of the expected external state, dimension `ext`.
    ExpectedWeight,
    /// Position coupling gain `κ` of dof `dof`, coupling kernel `kernel`, dimension `ext`.
    Kappa,
    /// Velocity coupling gain `δ` of dof `dof`, coupling kernel `kernel`, dimension `ext`.
    Delta,
}

/// Where a parameter sits: its kind and indices (unused indices are 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ParamIndex {
    /// What the parameter is.
    pub kind: ParamKind,
    /// Degree of freedom.
    pub dof: u8,
    /// Shape or coupling kernel.
    pub kernel: u16,
    /// External dimension.
    pub ext: u8,
}

/// All parameters of a policy of capacity `D` dofs, `N` shape kernels, `M`
/// coupling kernels and `E` external dimensions.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyParams<const D: usize, const N: usize, const M: usize, const E: usize> {
    /// The runtime shape; at most the capacity.
    pub shape: PolicyShape,
    /// Constants of the dynamical systems.
    pub constants: DmpConstants,
    /// Transformation systems, first `shape.dofs` used.
    pub dofs: [DofParams<N>; D],
    /// Expected-external-state primitives `ȳ` (eq. 3.12), first `shape.ext_dims` used.
    pub expected: [DofParams<N>; E],
    /// Position coupling gains of eq. 3.13, stored as `kappa[kernel][ext][dof]`
    /// so that one tick sums all dofs at once (the wire order is still by dof,
    /// see the module docs).
    pub kappa: [[[f32; D]; E]; M],
    /// Velocity coupling gains of eq. 3.13, stored as `delta[kernel][ext][dof]`.
    pub delta: [[[f32; D]; E]; M],
}

/// Whether two sets of constants have the same bits.
fn same_constant_bits(a: &DmpConstants, b: &DmpConstants) -> bool {
    let DmpConstants {
        alpha_g,
        beta_g,
        alpha_z,
        tau,
        dt,
    } = *b;
    [
        (a.alpha_g, alpha_g),
        (a.beta_g, beta_g),
        (a.alpha_z, alpha_z),
        (a.tau, tau),
        (a.dt, dt),
    ]
    .iter()
    .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Defaults of the reference motor-primitive code the thesis used, for a movement of
/// duration `duration` seconds at the 2 ms step.
pub fn default_constants(duration: f32) -> DmpConstants {
    let alpha_g = 25.0;
    DmpConstants {
        alpha_g,
        beta_g: alpha_g / 4.0,
        alpha_z: alpha_g / 3.0,
        tau: 0.5 / duration,
        dt: 0.002,
    }
}

/// Why a policy image could not become parameters of this capacity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ImageLoadError {
    /// The bytes are not a valid image.
    Image(ImageError),
    /// The image's shape needs more room than this build has.
    ExceedsCapacity(PolicyShape),
    /// The parameter count does not match the shape.
    WrongParamCount {
        /// What the shape needs.
        expected: u32,
        /// What the image carries.
        found: u32,
    },
}

impl core::fmt::Display for ImageLoadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Image(e) => write!(f, "{e}"),
            Self::ExceedsCapacity(s) => write!(
                f,
                "policy shape ({} dofs, {} kernels, {} coupling kernels, {} external dims) exceeds this build's capacity",
                s.dofs, s.kernels, s.coupling_kernels, s.ext_dims
            ),
            Self::WrongParamCount { expected, found } => write!(
                f,
                "policy image carries {found} parameters, its shape needs {expected}"
            ),
        }
    }
}

impl core::error::Error for ImageLoadError {}

impl From<ImageError> for ImageLoadError {
    fn from(e: ImageError) -> Self {
        Self::Image(e)
    }
}

impl<const D: usize, const N: usize, const M: usize, const E: usize> PolicyParams<D, N, M, E> {
    /// All-zero parameters of the given shape and constants.
    pub const fn zeroed(shape: PolicyShape, constants: DmpConstants) -> Self {
        Self {
            shape,
            constants,
            dofs: [DofParams::ZERO; D],
            expected: [DofParams::ZERO; E],
            kappa: [[[0.0; D]; E]; M],
            delta: [[[0.0; D]; E]; M],
        }
    }

    /// Whether `shape` fits this capacity.
    pub const fn fits(shape: &PolicyShape) -> bool {
        (shape.dofs as usize) <= D
            && (shape.kernels as usize) <= N
            && (shape.coupling_kernels as usize) <= M
            && (shape.ext_dims as usize) <= E
    }

    /// Number of parameters of a policy of this `shape`, in canonical order.
    pub const fn param_count(shape: &PolicyShape) -> usize {
        let dofs = shape.dofs as usize;
        let kernels = shape.kernels as usize;
        let ext = shape.ext_dims as usize;
        let coupling = shape.coupling_kernels as usize;
        (dofs + ext) * (3 + kernels) + 2 * dofs * coupling * ext
    }

    /// Number of values a policy image of this `shape` carries at most: the
    /// parameters and, in format 2, a start and a final velocity per system.
    /// What an image buffer is sized by (`protocol::policy::max_image_len`).
    pub const fn image_values(shape: &PolicyShape) -> usize {
        Self::param_count(shape) + 2 * (shape.dofs as usize + shape.ext_dims as usize)
    }

    /// Where the `n`-th active parameter of a policy of this `shape` sits, in
    /// canonical order; `None` past the last one.
    pub fn param_index(shape: &PolicyShape, n: usize) -> Option<ParamIndex> {
        let kernels = usize::from(shape.kernels);
        let dofs = usize::from(shape.dofs);
        let ext = usize::from(shape.ext_dims);
        let coupling = usize::from(shape.coupling_kernels);
        let per_system = 3 + kernels;
        let system = |n: usize, expected: bool| {
            let (s, i) = (n / per_system, n % per_system);
            let kind = match (expected, i) {
                (false, 0) => ParamKind::Start,
                (false, 1) => ParamKind::Goal,
                (false, 2) => ParamKind::Amplitude,
                (false, _) => ParamKind::Weight,
                (true, 0) => ParamKind::ExpectedStart,
                (true, 1) => ParamKind::ExpectedGoal,
                (true, 2) => ParamKind::ExpectedAmplitude,
                (true, _) => ParamKind::ExpectedWeight,
            };
            ParamIndex {
                kind,
                dof: if expected { 0 } else { s as u8 },
                kernel: i.saturating_sub(3) as u16,
                ext: if expected { s as u8 } else { 0 },
            }
        };
        let mut n = n;
        if n < dofs * per_system {
            return Some(system(n, false));
        }
        n -= dofs * per_system;
        if n < ext * per_system {
            return Some(system(n, true));
        }
        n -= ext * per_system;
        let per_gain = coupling * ext;
        let kind = if n < dofs * per_gain {
            ParamKind::Kappa
        } else {
            n -= dofs * per_gain;
            ParamKind::Delta
        };
        if n >= dofs * per_gain {
            return None;
        }
        let (k, rest) = (n / per_gain, n % per_gain);
        Some(ParamIndex {
            kind,
            dof: k as u8,
            kernel: (rest / ext) as u16,
            ext: (rest % ext) as u8,
        })
    }

    /// The parameter at `index`, if it exists in this capacity.
    pub fn get(&self, index: ParamIndex) -> Option<f32> {
        self.slot(index).copied()
    }

    /// The parameter at `index`, mutably, if it exists in this capacity.
    pub fn get_mut(&mut self, index: ParamIndex) -> Option<&mut f32> {
        let (dof, kernel, ext) = (
            usize::from(index.dof),
            usize::from(index.kernel),
            usize::from(index.ext),
        );
        match index.kind {
            ParamKind::Start => self.dofs.get_mut(dof).map(|p| &mut p.start),
            ParamKind::Goal => self.dofs.get_mut(dof).map(|p| &mut p.goal),
            ParamKind::Amplitude => self.dofs.get_mut(dof).map(|p| &mut p.amplitude),
            ParamKind::Weight => self.dofs.get_mut(dof)?.weights.get_mut(kernel),
            ParamKind::ExpectedStart => self.expected.get_mut(ext).map(|p| &mut p.start),
            ParamKind::ExpectedGoal => self.expected.get_mut(ext).map(|p| &mut p.goal),
            ParamKind::ExpectedAmplitude => self.expected.get_mut(ext).map(|p| &mut p.amplitude),
            ParamKind::ExpectedWeight => self.expected.get_mut(ext)?.weights.get_mut(kernel),
            ParamKind::Kappa => self.kappa.get_mut(kernel)?.get_mut(ext)?.get_mut(dof),
            ParamKind::Delta => self.delta.get_mut(kernel)?.get_mut(ext)?.get_mut(dof),
        }
    }

    fn slot(&self, index: ParamIndex) -> Option<&f32> {
        let (dof, kernel, ext) = (
            usize::from(index.dof),
            usize::from(index.kernel),
            usize::from(index.ext),
        );
        match index.kind {
            ParamKind::Start => self.dofs.get(dof).map(|p| &p.start),
            ParamKind::Goal => self.dofs.get(dof).map(|p| &p.goal),
            ParamKind::Amplitude => self.dofs.get(dof).map(|p| &p.amplitude),
            ParamKind::Weight => self.dofs.get(dof)?.weights.get(kernel),
            ParamKind::ExpectedStart => self.expected.get(ext).map(|p| &p.start),
            ParamKind::ExpectedGoal => self.expected.get(ext).map(|p| &p.goal),
            ParamKind::ExpectedAmplitude => self.expected.get(ext).map(|p| &p.amplitude),
            ParamKind::ExpectedWeight => self.expected.get(ext)?.weights.get(kernel),
            ParamKind::Kappa => self.kappa.get(kernel)?.get(ext)?.get(dof),
            ParamKind::Delta => self.delta.get(kernel)?.get(ext)?.get(dof),
        }
    }

    /// A copy with every entry outside the active shape set to zero.
    pub fn active_only(&self) -> Self {
        let mut clean = self.clone();
        clean.clear_inactive();
        clean
    }

    /// Makes `self` what `source.clone()` followed by
    /// [`clear_inactive`](Self::clear_inactive) would make it, copying only
    /// the active entries when both have the same shape and `self` is
    /// already zero outside it (as after `clear_inactive`): a host that
    /// loads thousands of candidates of one small shape into a policy of
    /// the host capacity then copies a few hundred bytes each, not the
    /// whole capacity.
    pub(crate) fn assign_active(&mut self, source: &Self) {
        if self.shape != source.shape {
            self.clone_from(source);
            self.clear_inactive();
            return;
        }
        let Self {
            shape,
            constants,
            dofs: source_dofs,
            expected: source_expected,
            kappa,
            delta,
        } = source;
        let (dofs, kernels, coupling, ext) = (
            usize::from(shape.dofs),
            usize::from(shape.kernels),
            usize::from(shape.coupling_kernels),
            usize::from(shape.ext_dims),
        );
        self.constants = *constants;
        let copy_systems = |to: &mut [DofParams<N>], from: &[DofParams<N>], active: usize| {
            for (to, from) in to.iter_mut().zip(from).take(active) {
                // Destructured, so a new field cannot be forgotten here.
                let DofParams {
                    start,
                    goal,
                    amplitude,
                    weights,
                    start_velocity,
                    final_velocity,
                } = from;
                (to.start, to.goal, to.amplitude) = (*start, *goal, *amplitude);
                (to.start_velocity, to.final_velocity) = (*start_velocity, *final_velocity);
                for (to, &from) in to.weights.iter_mut().zip(weights).take(kernels) {
                    *to = from;
                }
            }
        };
        copy_systems(&mut self.dofs, source_dofs, dofs);
        copy_systems(&mut self.expected, source_expected, ext);
        for (to, from) in [(&mut self.kappa, kappa), (&mut self.delta, delta)] {
            for (to, from) in to.iter_mut().zip(from).take(coupling) {
                for (to, from) in to.iter_mut().zip(from).take(ext) {
                    for (to, &from) in to.iter_mut().zip(from).take(dofs) {
                        *to = from;
                    }
                }
            }
        }
    }

    /// Whether `self` and `other` have the same shape and the same bits in
    /// their constants and every active entry: then a policy loaded with
    /// either runs the same ticks, bit for bit (entries outside the shape
    /// are never read). Bits, not `==`: `0.0` and `−0.0` differ here.
    pub fn same_active_bits(&self, other: &Self) -> bool {
        let Self {
            shape,
            constants,
            dofs: other_dofs,
            expected: other_expected,
            kappa,
            delta,
        } = other;
        if self.shape != *shape || !same_constant_bits(&self.constants, constants) {
            return false;
        }
        let (dofs, kernels, coupling, ext) = (
            usize::from(shape.dofs),
            usize::from(shape.kernels),
            usize::from(shape.coupling_kernels),
            usize::from(shape.ext_dims),
        );
        let same = |a: &f32, b: &f32| a.to_bits() == b.to_bits();
        let same_systems = |ours: &[DofParams<N>], theirs: &[DofParams<N>], active: usize| {
            ours.iter().zip(theirs).take(active).all(|(a, b)| {
                let DofParams {
                    start,
                    goal,
                    amplitude,
                    weights,
                    start_velocity,
                    final_velocity,
                } = b;
                same(&a.start, start)
                    && same(&a.goal, goal)
                    && same(&a.amplitude, amplitude)
                    && same(&a.start_velocity, start_velocity)
                    && same(&a.final_velocity, final_velocity)
                    && a.weights
                        .iter()
                        .zip(weights)
                        .take(kernels)
                        .all(|(a, b)| same(a, b))
            })
        };
        let same_gains = |ours: &[[[f32; D]; E]; M], theirs: &[[[f32; D]; E]; M]| {
            ours.iter().zip(theirs).take(coupling).all(|(a, b)| {
                a.iter()
                    .zip(b)
                    .take(ext)
                    .all(|(a, b)| a.iter().zip(b).take(dofs).all(|(a, b)| same(a, b)))
            })
        };
        same_systems(&self.dofs, other_dofs, dofs)
            && same_systems(&self.expected, other_expected, ext)
            && same_gains(&self.kappa, kappa)
            && same_gains(&self.delta, delta)
    }

    /// Sets every entry outside the active shape to zero, in place (no
    /// second copy of the parameters: on a microcontroller they are a
    /// large part of its RAM).
    pub fn clear_inactive(&mut self) {
        let shape = self.shape;
        let (dofs, kernels, coupling, ext) = (
            usize::from(shape.dofs),
            usize::from(shape.kernels),
            usize::from(shape.coupling_kernels),
            usize::from(shape.ext_dims),
        );
        let clear_systems = |systems: &mut [DofParams<N>], active: usize| {
            for (k, p) in systems.iter_mut().enumerate() {
                if k < active {
                    p.weights.iter_mut().skip(kernels).for_each(|w| *w = 0.0);
                } else {
                    *p = DofParams::ZERO;
                }
            }
        };
        clear_systems(&mut self.dofs, dofs);
        clear_systems(&mut self.expected, ext);
        for gains in [&mut self.kappa, &mut self.delta] {
            for (j, per_ext) in gains.iter_mut().enumerate() {
                for (e, per_dof) in per_ext.iter_mut().enumerate() {
                    for (k, v) in per_dof.iter_mut().enumerate() {
                        if j >= coupling || e >= ext || k >= dofs {
                            *v = 0.0;
                        }
                    }
                }
            }
        }
    }

    /// Calls `f` with every active parameter in canonical order.
    ///
    /// A shape beyond the capacity visits only what the capacity holds.
    pub fn visit(&self, mut f: impl FnMut(ParamIndex, f32)) {
        for n in 0..Self::param_count(&self.shape) {
            if let Some(i) = Self::param_index(&self.shape, n) {
                if let Some(v) = self.get(i) {
                    f(i, v);
                }
            }
        }
    }

    /// Calls `f` with a mutable reference to every active parameter in canonical order.
    pub fn visit_mut(&mut self, mut f: impl FnMut(ParamIndex, &mut f32)) {
        for n in 0..Self::param_count(&self.shape) {
            if let Some(i) = Self::param_index(&self.shape, n) {
                if let Some(v) = self.get_mut(i) {
                    f(i, v);
                }
            }
        }
    }

    /// The active systems (dofs, then external dimensions), in the order the
    /// image carries their boundary velocities.
    fn active_systems(&self) -> impl Iterator<Item = &DofParams<N>> {
        let shape = self.shape;
        self.dofs
            .iter()
            .take(usize::from(shape.dofs))
            .chain(self.expected.iter().take(usize::from(shape.ext_dims)))
    }

    /// Writes the policy image (postcard, see `protocol::policy`) into `out`.
    ///
    /// A policy whose systems all start at rest and have fixed goals is
    /// written in format 1, byte for byte as before boundary velocities
    /// existed; any other in format 2, which appends every active system's
    /// start and final velocity (dofs first) to the parameters.
    pub fn encode_image(&self, out: &mut [u8]) -> Result<usize, ImageError> {
        if !Self::fits(&self.shape) {
            return Err(ImageError::BufferTooSmall);
        }
        let moving = !self.active_systems().all(DofParams::rest_to_rest);
        let header = PolicyHeader {
            format: if moving {
                image::POLICY_IMAGE_FORMAT_BOUNDARY
            } else {
                POLICY_IMAGE_FORMAT
            },
            shape: self.shape,
            constants: self.constants,
        };
        let params = ActiveParams::new(self);
        if !moving {
            return image::encode_image(&header, params, out);
        }
        let systems = usize::from(self.shape.dofs) + usize::from(self.shape.ext_dims);
        let velocities = self
            .active_systems()
            .flat_map(|p| [p.start_velocity, p.final_velocity]);
        let values = Counted {
            inner: params.chain(velocities),
            left: Self::param_count(&self.shape) + 2 * systems,
        };
        image::encode_image(&header, values, out)
    }

    /// Reads a policy image into parameters of this capacity (not yet validated).
    // Inlined for the reason `Policy::new` is: no parameter-sized frame
    // below a firmware's `main` for the node's two callers.
    #[inline(always)]
    pub fn decode_image(bytes: &[u8]) -> Result<Self, ImageLoadError> {
        let (header, values) = image::decode_image(bytes)?;
        if !Self::fits(&header.shape) {
            return Err(ImageLoadError::ExceedsCapacity(header.shape));
        }
        let boundary = header.format == image::POLICY_IMAGE_FORMAT_BOUNDARY;
        let expected = if boundary {
            Self::image_values(&header.shape)
        } else {
            Self::param_count(&header.shape)
        };
        if values.len() != expected {
            return Err(ImageLoadError::WrongParamCount {
                expected: expected as u32,
                found: values.len() as u32,
            });
        }
        let mut params = Self::zeroed(header.shape, header.constants);
        let mut values = values;
        params.visit_mut(|_, v| *v = values.next().unwrap_or(0.0));
        if boundary {
            let (dofs, ext) = (
                usize::from(header.shape.dofs),
                usize::from(header.shape.ext_dims),
            );
            let systems = params
                .dofs
                .iter_mut()
                .take(dofs)
                .chain(params.expected.iter_mut().take(ext));
            for p in systems {
                p.start_velocity = values.next().unwrap_or(0.0);
                p.final_velocity = values.next().unwrap_or(0.0);
            }
        }
        Ok(params)
    }
}

/// An iterator of a known length (a chain of two exact-size iterators is
/// not `ExactSizeIterator` in `core`).
struct Counted<I> {
    inner: I,
    left: usize,
}

impl<I: Iterator<Item = f32>> Iterator for Counted<I> {
    type Item = f32;

    fn next(&mut self) -> Option<f32> {
        let v = self.inner.next()?;
        self.left = self.left.saturating_sub(1);
        Some(v)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

impl<I: Iterator<Item = f32>> ExactSizeIterator for Counted<I> {}

/// The active parameters in canonical order, without copying them out.
struct ActiveParams<'a, const D: usize, const N: usize, const M: usize, const E: usize> {
    params: &'a PolicyParams<D, N, M, E>,
    next: usize,
    len: usize,
}

impl<'a, const D: usize, const N: usize, const M: usize, const E: usize>
    ActiveParams<'a, D, N, M, E>
{
    fn new(params: &'a PolicyParams<D, N, M, E>) -> Self {
        Self {
            params,
            next: 0,
            len: PolicyParams::<D, N, M, E>::param_count(&params.shape),
        }
    }
}

impl<const D: usize, const N: usize, const M: usize, const E: usize> Iterator
    for ActiveParams<'_, D, N, M, E>
{
    type Item = f32;

    fn next(&mut self) -> Option<f32> {
        if self.next >= self.len {
            return None;
        }
        let wanted = self.next;
        self.next += 1;
        let shape = &self.params.shape;
        PolicyParams::<D, N, M, E>::param_index(shape, wanted).and_then(|i| self.params.get(i))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.len - self.next;
        (n, Some(n))
    }
}

impl<const D: usize, const N: usize, const M: usize, const E: usize> ExactSizeIterator
    for ActiveParams<'_, D, N, M, E>
{
}

#[cfg(test)]
mod tests {
    use super::*;

    type P = PolicyParams<3, 8, 4, 2>;

    fn numbered() -> P {
        let shape = PolicyShape {
            dofs: 2,
            kernels: 5,
            coupling_kernels: 3,
            ext_dims: 2,
        };
        let mut p = P::zeroed(shape, default_constants(1.0));
        let mut n = 0.0;
        p.visit_mut(|_, v| {
            n += 1.0;
            *v = n;
        });
        p
    }

    #[test]
    fn visit_covers_exactly_the_active_parameters_in_order() {
        let p = numbered();
        let mut seen = std::vec::Vec::new();
        p.visit(|i, v| seen.push((i, v)));
        assert_eq!(seen.len(), P::param_count(&p.shape));
        assert_eq!(seen.len(), 2 * 8 + 2 * 8 + 2 * 2 * 3 * 2);
        assert!(seen
            .iter()
            .enumerate()
            .all(|(n, (_, v))| *v == (n + 1) as f32));
        assert_eq!(seen[3].0.kind, ParamKind::Weight);
        assert_eq!(
            seen[16].0,
            ParamIndex {
                kind: ParamKind::ExpectedStart,
                dof: 0,
                kernel: 0,
                ext: 0
            }
        );
        let last = seen.last().unwrap().0;
        assert_eq!(
            last,
            ParamIndex {
                kind: ParamKind::Delta,
                dof: 1,
                kernel: 2,
                ext: 1
            }
        );
        // Inactive entries stay untouched.
        assert_eq!(p.dofs[2].start, 0.0);
        assert_eq!(p.dofs[0].weights[5], 0.0);
    }

    #[test]
    fn same_active_bits_sees_every_active_entry_and_ignores_the_rest() {
        let p = numbered();
        assert!(p.same_active_bits(&p.clone()));
        // Outside the shape: never read by a policy, so not a difference.
        let mut outside = p.clone();
        outside.dofs[0].weights[6] = 9.0;
        outside.dofs[2].goal = 9.0;
        outside.kappa[3][0][0] = 9.0;
        assert!(p.same_active_bits(&outside));
        let mut changed: std::vec::Vec<P> = std::vec::Vec::new();
        for n in 0..P::param_count(&p.shape) {
            let mut q = p.clone();
            let i = P::param_index(&q.shape, n).unwrap();
            *q.get_mut(i).unwrap() += 0.5;
            changed.push(q);
        }
        let mut q = p.clone();
        q.dofs[1].start_velocity = 0.25;
        changed.push(q);
        let mut q = p.clone();
        q.expected[1].final_velocity = 0.25;
        changed.push(q);
        let mut q = p.clone();
        q.constants.tau = -q.constants.tau;
        changed.push(q);
        let mut q = p.clone();
        q.shape.kernels -= 1;
        changed.push(q);
        for q in &changed {
            assert!(!p.same_active_bits(q) && !q.same_active_bits(&p));
        }
        // Bits, not `==`.
        let (mut zero, mut negative) = (p.clone(), p.clone());
        zero.delta[0][0][0] = 0.0;
        negative.delta[0][0][0] = -0.0;
        assert!(zero == negative && !zero.same_active_bits(&negative));
    }

    #[test]
    fn param_index_ends_after_the_last_parameter() {
        let p = numbered();
        let count = P::param_count(&p.shape);
        assert!(P::param_index(&p.shape, count - 1).is_some());
        assert_eq!(P::param_index(&p.shape, count), None);
    }

    #[test]
    fn image_round_trip_is_exact() {
        let p = numbered();
        let mut buf = [0u8; 512];
        let len = p.encode_image(&mut buf).unwrap();
        assert_eq!(P::decode_image(&buf[..len]).unwrap(), p);
    }

    #[test]
    fn boundary_velocities_make_a_format_2_image_that_round_trips() {
        let mut p = numbered();
        let mut rest = [0; 512];
        let rest_len = p.encode_image(&mut rest).unwrap();
        assert_eq!(rest[0], POLICY_IMAGE_FORMAT);
        p.dofs[1].start_velocity = 0.5;
        p.expected[0].final_velocity = -2.0;
        let mut buf = [0; 512];
        let len = p.encode_image(&mut buf).unwrap();
        assert_eq!(buf[0], image::POLICY_IMAGE_FORMAT_BOUNDARY);
        // Four systems, two velocities each, after the same parameters.
        assert_eq!(len, rest_len + 4 * 2 * 4);
        assert!(len <= image::max_image_len(P::image_values(&p.shape)));
        assert_eq!(P::decode_image(&buf[..len]).unwrap(), p);
        // A format-2 image must carry the velocities: one without is refused.
        rest[0] = image::POLICY_IMAGE_FORMAT_BOUNDARY;
        assert!(matches!(
            P::decode_image(&rest[..rest_len]),
            Err(ImageLoadError::WrongParamCount { .. })
        ));
    }

    #[test]
    fn image_of_a_bigger_policy_is_rejected() {
        let p = numbered();
        let mut buf = [0u8; 512];
        let len = p.encode_image(&mut buf).unwrap();
        let err = PolicyParams::<1, 8, 4, 2>::decode_image(&buf[..len]).unwrap_err();
        assert_eq!(err, ImageLoadError::ExceedsCapacity(p.shape));
    }
}
