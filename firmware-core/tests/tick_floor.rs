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

/// The largest difference between the other bits' tick and the core's over
/// three movements of `ticks`, per quantity (position, velocity,
/// acceleration), relative to the largest magnitude the core's reaches.
fn other_bits_difference(params: firmware_core::HostParams, ticks: usize) -> [f64; 3] {
    let mut fixed = FixedTick::new(&params).expect("one dof of ten kernels");
    let mut policy = Fixture::new(params).expect("valid parameters");
    let mut out = TickOutput::default();
    let (mut difference, mut magnitude) = ([0.0f64; 3], [0.0f64; 3]);
    for _ in 0..3 {
        for t in 0..ticks {
            policy.tick_into(None, None::<&FixtureTable>, &mut out);
            let (desired, phase) = fixed.tick_other_bits();
            assert_eq!(phase.to_bits(), out.phase.to_bits(), "tick {t}");
            let expected = out.desired[0];
            let ours = [desired.position, desired.velocity, desired.acceleration];
            let core = [expected.position, expected.velocity, expected.acceleration];
            for i in 0..3 {
                difference[i] = difference[i].max(f64::from((ours[i] - core[i]).abs()));
                magnitude[i] = magnitude[i].max(f64::from(core[i].abs()));
            }
        }
        policy.reset();
        fixed.reset();
    }
    [0, 1, 2].map(|i| difference[i] / magnitude[i].max(f64::MIN_POSITIVE))
}

#[test]
fn the_other_bits_tick_stays_within_a_relative_1e_5_of_the_cores() {
    let mut worst = [0.0f64; 3];
    let mut check = |p: firmware_core::HostParams, ticks: usize| {
        let d = other_bits_difference(p, ticks);
        for (w, d) in worst.iter_mut().zip(d) {
            assert!(d <= 1e-5, "relative difference {d:e}");
            *w = w.max(d);
        }
    };
    check(core_fixtures::params(1, KERNELS as u16, 0, 0, 1.5), 4000);
    for seed in 1..=20u32 {
        let mut p = core_fixtures::params(1, KERNELS as u16, 0, 0, 0.5 + 0.2 * seed as f32);
        for (i, w) in p.dofs[0].weights.iter_mut().take(KERNELS).enumerate() {
            *w = 500.0 * core_fixtures::noise(seed * 100 + i as u32);
        }
        p.dofs[0].goal = 2.0 * core_fixtures::noise(seed);
        check(p, 1500);
    }
    println!("other bits against the core's, largest relative difference (q, qd, qdd): {worst:?}");
    // Other bits indeed: the experiment measures a different tick.
    assert!(worst.iter().any(|&w| w > 0.0), "{worst:?}");
}

#[test]
fn the_estrin_exponential_is_as_accurate_as_the_cores() {
    use core_fixtures::fixed_tick::exp_neg_estrin;
    use firmware_core::kernel_exp::{exp_neg, MAX_RELATIVE_ERROR};
    let (mut worst, mut differing) = (0.0f64, 0u32);
    // Every 97th f32 of [0, 40]: about 11 million arguments.
    let end = 40.0f32.to_bits();
    for bits in (0..=end).step_by(97) {
        let x = f32::from_bits(bits);
        let v = exp_neg_estrin(x);
        let exact = (-f64::from(x)).exp();
        worst = worst.max((f64::from(v) - exact).abs() / exact);
        differing += u32::from(v.to_bits() != exp_neg(x).to_bits());
    }
    println!("Estrin exponential: largest relative error {worst:e}, {differing} results differ from the core's");
    assert!(worst <= MAX_RELATIVE_ERROR, "{worst:e}");
    assert!(differing > 0);
}

#[test]
fn other_shapes_are_refused() {
    assert!(FixedTick::new(&core_fixtures::params(2, 10, 0, 0, 1.5)).is_none());
    assert!(FixedTick::new(&core_fixtures::params(1, 11, 0, 0, 1.5)).is_none());
    assert!(FixedTick::new(&core_fixtures::params(1, 10, 5, 1, 1.5)).is_none());
}
