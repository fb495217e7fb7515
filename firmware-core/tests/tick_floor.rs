//! The floor experiment's tick (`core_fixtures::fixed_tick`) has the core's
//! bits: every desired state and phase of several whole movements of
//! benchmark (a)'s policy, and of policies of that shape with other weights,
//! goals and constants, against `Policy::tick_into`.

use core_fixtures::fixed_tick::{FixedTick, KERNELS};
use core_fixtures::{Fixture, FixtureTable};
use firmware_core::TickOutput;

fn same_bits(params: firmware_core::HostParams, ticks: usize) {
    let mut fixed = FixedTick::new(&params).expect("one dof of ten kernels");
    let mut policy = Fixture::new(params).expect("valid parameters");
    let mut out = TickOutput::default();
    for movement in 0..3 {
        for t in 0..ticks {
            policy.tick_into(None, None::<&FixtureTable>, &mut out);
            let (desired, phase) = fixed.tick();
            let expected = out.desired[0];
            let bits = |d: firmware_core::DesiredState| {
                [d.position, d.velocity, d.acceleration].map(f32::to_bits)
            };
            assert_eq!(
                bits(desired),
                bits(expected),
                "movement {movement}, tick {t}"
            );
            assert_eq!(phase.to_bits(), out.phase.to_bits(), "tick {t}");
        }
        policy.reset();
        fixed.reset();
    }
}

#[test]
fn the_fixed_tick_of_benchmark_a_has_the_cores_bits() {
    // Past the movement's end too (4,000 ticks, 8 s), where every kernel but
    // the last is cut off.
    same_bits(core_fixtures::params(1, KERNELS as u16, 0, 0, 1.5), 4000);
}

#[test]
fn the_fixed_tick_has_the_cores_bits_for_other_policies_of_its_shape() {
    for seed in 1..=20u32 {
        let mut p = core_fixtures::params(1, KERNELS as u16, 0, 0, 0.5 + 0.2 * seed as f32);
        let dof = &mut p.dofs[0];
        for (i, w) in dof.weights.iter_mut().take(KERNELS).enumerate() {
            *w = 500.0 * core_fixtures::noise(seed * 100 + i as u32);
        }
        dof.goal = 2.0 * core_fixtures::noise(seed);
        dof.start = core_fixtures::noise(seed + 7);
        dof.amplitude = 0.1 * core_fixtures::noise(seed + 13);
        p.constants.alpha_z *= 1.0 + 0.5 * core_fixtures::noise(seed + 21);
        same_bits(p, 1500);
    }
}

#[test]
fn other_shapes_are_refused() {
    assert!(FixedTick::new(&core_fixtures::params(2, 10, 0, 0, 1.5)).is_none());
    assert!(FixedTick::new(&core_fixtures::params(1, 11, 0, 0, 1.5)).is_none());
    assert!(FixedTick::new(&core_fixtures::params(1, 10, 5, 1, 1.5)).is_none());
}
