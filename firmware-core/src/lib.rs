//! The motor-primitive control core: dynamic motor primitives with perceptual
//! coupling (Kober 2008, §3.1 and §3.3), `no_std`, allocation-free, `f32`.
//!
//! # Contract
//! - One [`Policy::tick`] per control period (500 Hz on the robot, `Δt = 2 ms`
//!   by default). The core reads no clock: the caller decides when a tick happens
//!   and passes in the observation of the external variable.
//! - Capacity is fixed at compile time by const generics
//!   (`Policy<DOFS, KERNELS, COUPLING_KERNELS, EXT_DIMS>`); the runtime shape is
//!   validated against it in [`Policy::new`]. After validation a tick cannot
//!   fail, cannot panic and never produces a non-finite command.
//! - Nothing allocates: there is no allocator in the target build at all.
//!
//! # Numerical conventions
//! - Canonical system `ż = −τ α_z z` integrated by Euler ([`canonical`]).
//! - Normalized Gaussian kernels in phase, centers at equal time steps of the
//!   canonical system, widths from neighbouring centers ([`basis`]).
//! - Transformation system per dof (eq. 3.3, 3.4), position `q` and scaled
//!   velocity `v` with `q̇ = τ v`:
//!   `q̈ = τ·(τ α_g (β_g (g − q) − v) + τ ((g − q⁰) + a) f(z))`, with the
//!   forcing term `f(z) = z Σ ψ_i(z) w_i` (eq. 3.5) ([`transform`]).
//! - Perceptual coupling (eq. 3.12, 3.13): an expected-external-state primitive
//!   `ȳ` per external dimension, driven by the same phase and the same shape
//!   basis, and `f̂_k = f_k + Σ_j ψ̂_j (κ_jkᵀ (y − ȳ) + δ_jkᵀ (ẏ − ȳ̇))`, which
//!   replaces `f_k` in eq. 3.3 and so is scaled by `(g − q⁰) + a` like the shape
//!   term. With `y = ȳ` the output is bit-identical to the uncoupled policy
//!   ([`coupling`]).
//! - Integration by semi-implicit Euler (eq. 4.13). Time enters only as `Δt·τ`,
//!   so temporal scaling is exact.
//! - Defaults of the reference code the thesis used ([`default_constants`]):
//!   `α_g = 25`, `β_g = α_g / 4`, `α_z = α_g / 3`, `τ = 0.5 / T`, `Δt = 2 ms`.
//! - Tick semantics: [`Policy::tick`] returns the desired state *at* the
//!   current tick (for tick 0 the start at rest, with the acceleration that will
//!   be applied over the first step), then advances the internal state by `Δt`.
//! - No `mul_add`, no platform intrinsics: every operation is a plain IEEE-754
//!   `f32` operation in a fixed order, so a rollout is bit-identical on x86-64
//!   and on a Cortex-M4F.
//!
//! # The kernels' exponential
//! The kernels' Gaussians, evaluated once per active kernel per tick, are
//! most of a tick's work. They use [`kernel_exp::exp_neg`], an exponential
//! written for their argument range `[−40, 0]` from `f32` additions,
//! multiplications and bit operations only (Cody–Waite reduction and Cephes'
//! polynomial): relative error at most 8.1·10⁻⁸ over every `f32` of the
//! range (exhaustive test), the same bits on every target and with either
//! math backend below. It replaced libm's `expf` in the basis; on the 7-DOF,
//! 1.5 s benchmark trajectory (31 kernels, 13 coupling kernels over a 3-D
//! external variable, perturbed observations) the commanded positions and
//! velocities stayed bit-identical and the accelerations moved by at most
//! 4.8·10⁻⁷ (2.1·10⁻⁸ of their range); the golden hashes were re-pinned
//! (commands `efffed7f752414b3` → `2c17391d1716703e`, frames
//! `3ebf621cd632d8cb` → `ad99ee63f0e41622`). The frames' hash changed again
//! when the exploration noise moved to the ziggurat method (issue 16): the
//! protocol's schema hash names the noise's generator, so the `HelloAck`'s
//! four bytes of it changed (frames `c2e8c59f72726e51` → `051d2710244f5da7`,
//! secured `2742c7c5cd69e4ff` → `b7a4797aa7754dc2`; the commands' hash
//! stayed, the frame scripts differ in their `Hello` only). Where a tick's instructions go:
//! `cargo build --release -p firmware-core --example tick_profile`, then
//! `valgrind --tool=callgrind target/release/examples/tick_profile c`.
//!
//! # Math backend
//! Every other transcendental call goes through [`math`] (the basis's centers,
//! once per policy, and the exploration noise's `exp` and `ln` in the
//! ziggurat's wedges and tail). The default backend
//! is `libm`; the `micromath` feature swaps in micromath. Measured on this
//! project's 7-DOF, 1.5 s trajectory (31 kernels per dof, 13 coupling kernels
//! over a 3-D external variable) and on the tick benchmark:
//!
//! | backend | max position deviation | max velocity deviation | max acceleration deviation | tick (c), median |
//! |---|---|---|---|---|
//! | `libm` (default) | reference | reference | reference | 220 ns |
//! | `micromath` | 9.0·10⁻⁵ (7·10⁻⁵ of range) | 8.5·10⁻⁴ (4·10⁻⁴) | 3.5·10⁻² (1.6·10⁻³) | 224 ns |
//!
//! micromath buys no time on the host (x86-64, both within noise of each
//! other) and moves the commanded accelerations by up to 0.16 %; its `ln`
//! is up to 0.12 off on (0, 10] and its `sqrt` 6 % relative (when the
//! exploration noise was Box–Muller's, they inflated its σ by about 6 %; the
//! ziggurat's rare wedge and tail draws, [`exploration`], leave it within
//! 0.5 %). So `libm` is the default. Its `expf` is correctly rounded in practice (relative error
//! below 10⁻⁷) and, being plain Rust, gives the same bits on every target.
//! Reproduce with
//! `cargo run --release -p firmware-core --example backend_trajectory -- write /tmp/libm.bin`,
//! then the same with `--features micromath -- compare /tmp/libm.bin`, and
//! `cargo bench -p firmware-core --bench core_tick [--features micromath]`.
//!
//! # Modules
//! - [`math`]: the one math backend; [`kernel_exp`]: the kernels' exponential.
//! - [`canonical`], [`basis`], [`transform`]: the three parts of a primitive.
//! - [`coupling`]: observations, their validation and the hold-last-valid rule.
//! - [`exploration`]: replayable per-step Gaussian exploration noise, its
//!   normal deviates by the ziggurat method (`ziggurat`).
//! - [`params`]: raw parameters, their canonical order and the policy image.
//! - [`policy`]: validation and the tick.
//! - [`phase_table`]: every tick's activations, computed once and replayed
//!   by a host that runs many rollouts of one shape.
//! - [`limits`]: per-joint safety limits on every command.
//! - [`auth`]: the node's end of authenticated control (SecOC-style MACs,
//!   freshness and sessions; insecure, keyed and key-less modes).
//! - [`node`]: the controller state machine that turns frames into actions and
//!   frames, with its send queue (`outbox`, frames built in place and read by reference).
//! - [`storage`]: the last committed policy in two NorFlash slots, across power cycles.
//! - [`stopping`]: bringing every joint to rest within its limits (hold, stop, fault).
//! - [`transmit`]: the node's frames onto any `embedded_can::nb::Can` controller, in order.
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
    allow(clippy::indexing_slicing, clippy::unwrap_used, clippy::panic)
)]

#[cfg(test)]
extern crate std;

#[cfg(test)]
mod test_values;

pub mod auth;
pub mod basis;
pub mod boot_count;
pub mod canonical;
pub mod coupling;
pub mod exploration;
pub mod kernel_exp;
pub mod limits;
pub mod math;
mod moving_goal;
pub mod node;
mod outbox;
pub mod params;
pub mod phase_table;
pub mod policy;
pub mod stopping;
pub mod storage;
pub mod transform;
pub mod transmit;
mod ziggurat;

pub use coupling::{Observation, ObservationStatus, OBSERVATION_LIMIT};
pub use exploration::{Exploration, GaussianNoise};
pub use params::{
    default_constants, DmpConstants, DofParams, ImageLoadError, ParamIndex, ParamKind,
    PolicyParams, PolicyShape,
};
pub use phase_table::{PhaseEntry, PhaseTable, PhaseTableError};
pub use policy::{
    Constant, HostParams, HostPolicy, Policy, PolicyError, TickOutput, HOST_COUPLING_KERNELS,
    HOST_DOFS, HOST_EXT_DIMS, HOST_KERNELS, PARAMETER_LIMIT,
};
pub use transform::DesiredState;
