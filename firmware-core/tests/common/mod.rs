//! Fixtures shared by the tests, the benchmark, the examples and the Cortex-M4F
//! firmware: the benchmark policies, their observations and command hash,
//! and the frame script ([`frame_script`]).
#![allow(dead_code)]

pub mod frame_script;

use firmware_core::{default_constants, Observation, Policy, PolicyParams, PolicyShape};

/// The capacity used in these fixtures.
pub type Fixture = Policy<8, 128, 32, 6>;
pub type FixtureParams = PolicyParams<8, 128, 32, 6>;

/// A portable pseudo-random value in [-1, 1) from a counter (xorshift), so
/// the fixtures are the same on every platform without a float library.
pub fn noise(seed: u32) -> f32 {
    let mut x = seed.wrapping_mul(0x9E37_79B9).wrapping_add(0x7F4A_7C15);
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    (x >> 8) as f32 / (1u32 << 23) as f32 - 1.0
}

/// Parameters of `dofs` dofs with `kernels` shape kernels and, when
/// `coupling_kernels > 0`, coupling over an `ext_dims`-dimensional variable,
/// for a movement of `duration` seconds.
pub fn params(
    dofs: u8,
    kernels: u16,
    coupling_kernels: u16,
    ext_dims: u8,
    duration: f32,
) -> FixtureParams {
    params_in(dofs, kernels, coupling_kernels, ext_dims, duration)
}

/// [`params`] at any capacity that holds the shape: the values depend only
/// on the shape, so every capacity gets the same policy (the firmware builds
/// it at its own, small one without the host-sized copy).
pub fn params_in<const D: usize, const N: usize, const M: usize, const E: usize>(
    dofs: u8,
    kernels: u16,
    coupling_kernels: u16,
    ext_dims: u8,
    duration: f32,
) -> PolicyParams<D, N, M, E> {
    let shape = PolicyShape {
        dofs,
        kernels,
        coupling_kernels,
        ext_dims,
    };
    let mut p = PolicyParams::<D, N, M, E>::zeroed(shape, default_constants(duration));
    let mut n = 0u32;
    p.visit_mut(|i, v| {
        n += 1;
        let r = noise(n);
        *v = match i.kind {
            firmware_core::ParamKind::Start => 0.3 * r,
            firmware_core::ParamKind::Goal => 1.0 + 0.5 * r,
            firmware_core::ParamKind::Amplitude => 0.0,
            firmware_core::ParamKind::Weight => 40.0 * r,
            firmware_core::ParamKind::ExpectedStart => 0.4 * r,
            firmware_core::ParamKind::ExpectedGoal => 0.1 * r,
            firmware_core::ParamKind::ExpectedAmplitude => 0.3,
            firmware_core::ParamKind::ExpectedWeight => 20.0 * r,
            firmware_core::ParamKind::Kappa => 5.0 * r,
            firmware_core::ParamKind::Delta => 0.5 * r,
        };
    });
    p
}

/// The 7-DOF, 31-kernel policy of the benchmarks, 1.5 s long, with 13 coupling
/// kernels over a 3-D external variable.
pub fn coupled_7dof() -> Fixture {
    Fixture::new(params(7, 31, 13, 3, 1.5)).expect("valid fixture")
}

/// The benchmark policy at the capacity the microcontroller build uses
/// (7 dofs, 32 kernels, 16 coupling kernels, 3 external dimensions).
pub fn coupled_7dof_mcu() -> Policy<7, 32, 16, 3> {
    Policy::new(params_in(7, 31, 13, 3, 1.5)).expect("valid fixture")
}

/// FNV-1a of every command of `ticks` ticks of `policy` with perturbed
/// observations: the golden hash the host and the Cortex-M4F must agree on.
pub fn command_hash<const D: usize, const N: usize, const M: usize, const E: usize>(
    policy: &mut Policy<D, N, M, E>,
    ticks: u32,
) -> u64 {
    let mut hash = FNV_OFFSET;
    let dofs = usize::from(policy.shape().dofs);
    for t in 0..ticks {
        let o = perturbed(policy, t);
        let out = policy.tick(Some(&o));
        hash = hash_commands(hash, &out.desired[..dofs.min(D)]);
    }
    hash
}

/// The FNV-1a offset basis: the hash of no commands.
pub const FNV_OFFSET: u64 = 0xCBF2_9CE4_8422_2325;

/// `hash` extended by `bytes` (FNV-1a).
pub fn fnv(mut hash: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01B3);
    }
    hash
}

/// `hash` extended by the bits of one tick's commands, little-endian.
pub fn hash_commands(mut hash: u64, desired: &[firmware_core::DesiredState]) -> u64 {
    for d in desired {
        for word in [
            d.position.to_bits(),
            d.velocity.to_bits(),
            d.acceleration.to_bits(),
        ] {
            hash = fnv(hash, &word.to_le_bytes());
        }
    }
    hash
}

/// The same without coupling.
pub fn plain_7dof() -> Fixture {
    let mut p = params(7, 31, 13, 3, 1.5);
    p.shape.coupling_kernels = 0;
    p.shape.ext_dims = 0;
    Fixture::new(p).expect("valid fixture")
}

/// An observation near the expected state of `policy`, off by a tick-dependent amount.
pub fn perturbed_observation(policy: &Fixture, tick: u32) -> Observation<6> {
    perturbed(policy, tick)
}

/// [`perturbed_observation`] for a policy of any capacity.
pub fn perturbed<const D: usize, const N: usize, const M: usize, const E: usize>(
    policy: &Policy<D, N, M, E>,
    tick: u32,
) -> Observation<E> {
    let mut o = policy.expected_external();
    for (i, (p, v)) in o.position.iter_mut().zip(o.velocity.iter_mut()).enumerate() {
        *p += 0.02 * noise(tick * 7 + i as u32);
        *v += 0.1 * noise(tick * 13 + i as u32 + 3);
    }
    o
}
