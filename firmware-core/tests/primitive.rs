//! Behaviour of the primitive as §3.1 and §3.3 describe it.

use core_fixtures::{coupled_7dof, noise, params, perturbed_observation, plain_7dof, Fixture};
use firmware_core::{
    default_constants, Constant, Observation, ObservationStatus, ParamKind, Policy, PolicyError,
    PolicyParams, PolicyShape,
};

fn one_dof(start: f32, goal: f32, amplitude: f32, weight: f32, duration: f32) -> Fixture {
    let mut p = params(1, 10, 0, 0, duration);
    p.dofs[0].start = start;
    p.dofs[0].goal = goal;
    p.dofs[0].amplitude = amplitude;
    for (i, w) in p.dofs[0].weights.iter_mut().take(10).enumerate() {
        *w = weight * noise(i as u32);
    }
    Fixture::new(p).unwrap()
}

fn positions(policy: &mut Fixture, ticks: usize) -> Vec<[f32; 3]> {
    (0..ticks)
        .map(|_| {
            let d = policy.tick(None).desired[0];
            [d.position, d.velocity, d.acceleration]
        })
        .collect()
}

#[test]
fn without_forcing_the_primitive_is_a_critically_damped_spring() {
    let mut policy = one_dof(0.0, 1.0, 0.0, 0.0, 1.0);
    let trajectory = positions(&mut policy, 3000);
    for w in trajectory.windows(2) {
        assert!(w[1][0] >= w[0][0], "moves monotonically towards the goal");
    }
    assert!(trajectory.iter().all(|s| s[0] <= 1.0), "never overshoots");
    assert!(
        trajectory.iter().all(|s| s[1] >= 0.0),
        "velocity never reverses"
    );
    let end = trajectory.last().unwrap();
    assert!((end[0] - 1.0).abs() < 1e-5 && end[1].abs() < 1e-4);
    // Natural frequency ω = τ·√(α_g β_g) = 6.25 rad/s for T = 1 s, so at T the
    // remaining distance is (1 + ωT)·e^(−ωT) ≈ 1.4 %.
    let remaining = 1.0 - trajectory[500][0];
    assert!((0.010..0.018).contains(&remaining), "remaining {remaining}");
}

#[test]
fn halving_tau_and_doubling_dt_is_an_exact_temporal_scaling() {
    let base = params(3, 20, 0, 0, 1.0);
    let mut slow = base.clone();
    slow.constants.tau = base.constants.tau / 2.0;
    slow.constants.dt = base.constants.dt * 2.0;
    let mut a = Fixture::new(base).unwrap();
    let mut b = Fixture::new(slow).unwrap();
    for _ in 0..800 {
        let (x, y) = (a.tick(None), b.tick(None));
        for k in 0..3 {
            let (p, q) = (x.desired[k], y.desired[k]);
            assert_eq!(p.position.to_bits(), q.position.to_bits());
            assert_eq!((p.velocity / 2.0).to_bits(), q.velocity.to_bits());
            assert_eq!((p.acceleration / 4.0).to_bits(), q.acceleration.to_bits());
        }
    }
}

#[test]
fn a_slower_tau_traces_the_same_path_in_stretched_time() {
    // Same Δt, τ halved: the movement takes twice as long; positions agree up to
    // the discretisation error of the 2 ms step.
    let mut fast = one_dof(0.0, 1.0, 0.0, 30.0, 1.0);
    let mut p = fast.params().clone();
    p.constants.tau /= 2.0;
    let mut slow = Fixture::new(p).unwrap();
    let a = positions(&mut fast, 600);
    let b = positions(&mut slow, 1200);
    let worst = (0..600)
        .map(|i| (a[i][0] - b[2 * i][0]).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 2e-3, "deviation {worst}");
}

#[test]
fn goal_and_amplitude_scale_the_movement_in_space() {
    let mut base = one_dof(0.0, 0.8, 0.3, 25.0, 1.0);
    let mut p = base.params().clone();
    p.dofs[0].goal *= 2.0;
    p.dofs[0].amplitude *= 2.0;
    let mut doubled = Fixture::new(p).unwrap();
    let mut p = base.params().clone();
    p.dofs[0].goal *= 3.0;
    p.dofs[0].amplitude *= 3.0;
    let mut tripled = Fixture::new(p).unwrap();
    let mut p = base.params().clone();
    p.dofs[0].start += 0.25;
    p.dofs[0].goal += 0.25;
    let mut shifted = Fixture::new(p).unwrap();
    for _ in 0..1000 {
        let x = base.tick(None).desired[0];
        let y = doubled.tick(None).desired[0];
        let z = tripled.tick(None).desired[0];
        let s = shifted.tick(None).desired[0];
        // A power of two scales every intermediate exactly.
        assert_eq!((2.0 * x.position).to_bits(), y.position.to_bits());
        assert_eq!((2.0 * x.acceleration).to_bits(), y.acceleration.to_bits());
        assert!((3.0 * x.position - z.position).abs() < 1e-5 * (1.0 + z.position.abs()));
        assert!((x.position + 0.25 - s.position).abs() < 1e-5);
        assert!((x.velocity - s.velocity).abs() < 1e-4);
    }
}

#[test]
fn coupled_policy_observing_its_expectation_is_bit_identical_to_plain() {
    let mut coupled = coupled_7dof();
    let mut plain = plain_7dof();
    for _ in 0..1500 {
        let expected = coupled.expected_external();
        let a = coupled.tick(Some(&expected));
        let b = plain.tick(None);
        assert_eq!(a.observation, ObservationStatus::Fresh);
        assert_eq!(b.observation, ObservationStatus::Uncoupled);
        for k in 0..7 {
            for (x, y) in [
                (a.desired[k].position, b.desired[k].position),
                (a.desired[k].velocity, b.desired[k].velocity),
                (a.desired[k].acceleration, b.desired[k].acceleration),
            ] {
                assert_eq!(x.to_bits(), y.to_bits());
            }
        }
    }
}

#[test]
fn coupling_reacts_to_a_deviation_of_the_external_variable() {
    let mut coupled = coupled_7dof();
    let mut plain = plain_7dof();
    let mut differs = false;
    for t in 0..300 {
        let o = perturbed_observation(&coupled, t);
        let a = coupled.tick(Some(&o));
        let b = plain.tick(None);
        differs |= a.desired[0].acceleration != b.desired[0].acceleration;
    }
    assert!(differs);
}

#[test]
fn zero_gains_ignore_any_deviation() {
    let mut p = params(7, 31, 13, 3, 1.5);
    p.kappa = [[[0.0; 8]; 6]; 32];
    p.delta = [[[0.0; 8]; 6]; 32];
    let mut coupled = Fixture::new(p).unwrap();
    let mut plain = plain_7dof();
    for t in 0..750 {
        let o = perturbed_observation(&coupled, t);
        let a = coupled.tick(Some(&o));
        let b = plain.tick(None);
        assert_eq!(a.desired, b.desired);
    }
}

#[test]
fn bad_observations_are_held_and_reported_and_never_reach_the_command() {
    let mut policy = coupled_7dof();
    let mut reference = coupled_7dof();
    let mut seen_fresh = 0;
    for t in 0..1500u32 {
        let good = perturbed_observation(&policy, t);
        let observation = match t % 5 {
            0 => None,
            1 => {
                let mut o = good;
                o.position[t as usize % 3] = f32::NAN;
                Some(o)
            }
            2 => {
                let mut o = good;
                o.velocity[1] = f32::INFINITY;
                Some(o)
            }
            _ => Some(good),
        };
        let out = policy.tick(observation.as_ref());
        let _ = reference.tick(Some(&good));
        match (t % 5, out.observation) {
            (0, ObservationStatus::NotYetSeen) => assert_eq!(t, 0),
            (0, ObservationStatus::Held { rejected, .. }) => assert!(!rejected),
            (1 | 2, ObservationStatus::Held { rejected, .. }) => assert!(rejected),
            (1 | 2, ObservationStatus::NotYetSeen) => assert!(t < 3),
            (_, ObservationStatus::Fresh) => seen_fresh += 1,
            other => panic!("unexpected status {other:?}"),
        }
        for d in &out.desired {
            assert!(d.position.is_finite() && d.velocity.is_finite() && d.acceleration.is_finite());
        }
    }
    assert_eq!(seen_fresh, 600);
}

#[test]
fn shapes_beyond_capacity_or_inconsistent_are_refused() {
    type Check = fn(&PolicyError) -> bool;
    let cases: [(PolicyShape, Check); 6] = [
        (
            PolicyShape {
                dofs: 0,
                kernels: 10,
                coupling_kernels: 0,
                ext_dims: 0,
            },
            |e| *e == PolicyError::NoDofs,
        ),
        (
            PolicyShape {
                dofs: 9,
                kernels: 10,
                coupling_kernels: 0,
                ext_dims: 0,
            },
            |e| matches!(e, PolicyError::ExceedsCapacity { .. }),
        ),
        (
            PolicyShape {
                dofs: 1,
                kernels: 129,
                coupling_kernels: 0,
                ext_dims: 0,
            },
            |e| matches!(e, PolicyError::ExceedsCapacity { .. }),
        ),
        (
            PolicyShape {
                dofs: 1,
                kernels: 1,
                coupling_kernels: 0,
                ext_dims: 0,
            },
            |e| *e == PolicyError::TooFewKernels(1),
        ),
        (
            PolicyShape {
                dofs: 1,
                kernels: 10,
                coupling_kernels: 4,
                ext_dims: 0,
            },
            |e| matches!(e, PolicyError::InconsistentCoupling { .. }),
        ),
        (
            PolicyShape {
                dofs: 1,
                kernels: 10,
                coupling_kernels: 1,
                ext_dims: 2,
            },
            |e| *e == PolicyError::TooFewCouplingKernels(1),
        ),
    ];
    for (shape, is_expected) in cases {
        let p = core_fixtures::FixtureParams::zeroed(shape, default_constants(1.0));
        let err = Fixture::new(p).unwrap_err();
        assert!(is_expected(&err), "{shape:?}: {err}");
    }
}

#[test]
fn bad_constants_and_parameters_are_refused_with_their_location() {
    let mut p = params(2, 10, 0, 0, 1.0);
    p.constants.tau = 0.0;
    assert_eq!(
        Fixture::new(p).unwrap_err(),
        PolicyError::InvalidConstant(Constant::Tau, 0.0)
    );
    let mut p = params(2, 10, 0, 0, 1.0);
    p.constants.dt = 1.0;
    assert!(matches!(
        Fixture::new(p).unwrap_err(),
        PolicyError::UnstableStep(_)
    ));
    let mut p = params(2, 10, 0, 0, 1.0);
    p.dofs[1].weights[4] = f32::NAN;
    match Fixture::new(p).unwrap_err() {
        PolicyError::InvalidParameter(i, _) => {
            assert_eq!((i.kind, i.dof, i.kernel), (ParamKind::Weight, 1, 4));
        }
        e => panic!("{e}"),
    }
    let mut p = params(2, 10, 3, 2, 1.0);
    p.delta[2][1][0] = 1e9;
    match Fixture::new(p).unwrap_err() {
        PolicyError::InvalidParameter(i, _) => {
            assert_eq!(
                (i.kind, i.dof, i.kernel, i.ext),
                (ParamKind::Delta, 0, 2, 1)
            );
        }
        e => panic!("{e}"),
    }
    // Garbage beyond the active shape is never read.
    let mut p = params(2, 10, 3, 2, 1.0);
    p.dofs[5].goal = f32::NAN;
    p.kappa[20][0][0] = f32::NAN;
    p.delta[1][1][5] = f32::INFINITY;
    let mut policy = Fixture::new(p).unwrap();
    let o = Observation::new([0.5; 6], [0.0; 6]);
    assert!(policy.tick(Some(&o)).desired[0].position.is_finite());
}

#[test]
fn a_start_velocity_starts_the_movement_moving_and_reset_restores_it() {
    let mut at_rest = one_dof(0.0, 1.0, 0.0, 2.0, 1.0);
    let mut p = at_rest.params().clone();
    p.dofs[0].start_velocity = 0.8;
    let mut moving = Fixture::new(p).unwrap();
    let first = moving.tick(None).desired[0];
    assert_eq!(first.position, 0.0);
    assert!((first.velocity - 0.8).abs() < 1e-6, "{first:?}");
    assert_eq!(at_rest.tick(None).desired[0].velocity, 0.0);
    // The same spring from a moving start: ahead of the resting one, and the
    // lead fades as both converge on the goal.
    let ahead = positions(&mut moving, 100);
    let behind = positions(&mut at_rest, 100);
    assert!(ahead[20][0] > behind[20][0] + 0.01);
    moving.reset();
    let replay = moving.tick(None).desired[0];
    assert_eq!(replay, first);
    // A zero start velocity is the state at rest, bit for bit.
    let mut p = at_rest.params().clone();
    p.dofs[0].start_velocity = 0.0;
    let mut zero = Fixture::new(p).unwrap();
    at_rest.reset();
    assert_eq!(positions(&mut zero, 500), positions(&mut at_rest, 500));
}

#[test]
fn a_bad_start_velocity_is_refused_with_its_system() {
    let mut p = params(2, 10, 3, 2, 1.0);
    p.dofs[1].start_velocity = f32::NAN;
    match Fixture::new(p).unwrap_err() {
        PolicyError::InvalidStartVelocity(i, _) => {
            assert_eq!((i.kind, i.dof), (ParamKind::Start, 1));
        }
        e => panic!("{e}"),
    }
    let mut p = params(2, 10, 3, 2, 1.0);
    p.expected[1].start_velocity = 1e9;
    match Fixture::new(p).unwrap_err() {
        PolicyError::InvalidStartVelocity(i, _) => {
            assert_eq!((i.kind, i.ext), (ParamKind::ExpectedStart, 1));
        }
        e => panic!("{e}"),
    }
    // Outside the active shape it is never read.
    let mut p = params(2, 10, 0, 0, 1.0);
    p.dofs[4].start_velocity = f32::NAN;
    assert!(Fixture::new(p).is_ok());
}

#[test]
fn a_moving_goal_passes_its_goal_at_the_nominal_duration_with_its_velocity() {
    // No forcing: the spring alone follows the goal g_m(t) = g − ġ (T − t).
    let duration = 1.0;
    let mut fixed = one_dof(0.0, 1.0, 0.0, 0.0, duration);
    let mut p = fixed.params().clone();
    p.dofs[0].final_velocity = 0.6;
    let mut moving = Fixture::new(p).unwrap();
    let ticks = (duration / 0.002) as usize;
    let long = positions(&mut moving, 4 * ticks);
    // Long after T the system moves with the goal, on it: q = g + ġ (t − T).
    let last = long[long.len() - 1];
    let t_last = (long.len() - 1) as f32 * 0.002;
    assert!((last[1] - 0.6).abs() < 1e-3, "{last:?}");
    assert!(
        (last[0] - (1.0 + 0.6 * (t_last - duration))).abs() < 0.03,
        "{last:?}"
    );
    assert!(last[2].abs() < 1e-2, "{last:?}");
    // The fixed goal comes to rest on it instead.
    let rest = positions(&mut fixed, 4 * ticks)[4 * ticks - 1];
    assert!(
        (rest[0] - 1.0).abs() < 1e-3 && rest[1].abs() < 1e-3,
        "{rest:?}"
    );
    // Reset replays it; a zero final velocity is the fixed goal bit for bit.
    moving.reset();
    assert_eq!(positions(&mut moving, 4 * ticks), long);
    let mut p = fixed.params().clone();
    p.dofs[0].final_velocity = 0.0;
    let mut zero = Fixture::new(p).unwrap();
    fixed.reset();
    assert_eq!(positions(&mut zero, 800), positions(&mut fixed, 800));
}

#[test]
fn an_expected_state_with_a_moving_goal_moves_with_it() {
    // ȳ's moving goal goes through the same push as a dof's; with no
    // forcing weights the expected state ends moving at ġ on its goal line.
    let mut p = params(1, 10, 3, 1, 1.0);
    p.expected[0] = firmware_core::DofParams::ZERO;
    p.expected[0].goal = 0.5;
    p.expected[0].final_velocity = -0.4;
    let mut policy = Fixture::new(p).unwrap();
    let mut last = policy.expected_external();
    for _ in 0..2000 {
        policy.tick(None);
        last = policy.expected_external();
    }
    let t = 2000.0 * 0.002;
    assert!((last.velocity[0] + 0.4).abs() < 1e-3, "{last:?}");
    assert!(
        (last.position[0] - (0.5 - 0.4 * (t - 1.0))).abs() < 0.01,
        "{last:?}"
    );
}

#[test]
fn a_moving_goal_without_a_forcing_scale_is_refused() {
    let mut p = params(1, 10, 0, 0, 1.0);
    p.dofs[0].start = 0.3;
    p.dofs[0].goal = 0.3;
    p.dofs[0].amplitude = 0.0;
    p.dofs[0].final_velocity = 1.0;
    let e = Fixture::new(p.clone()).unwrap_err();
    assert!(
        matches!(e, PolicyError::MovingGoalWithoutScale(i) if i.kind == ParamKind::Goal),
        "{e}"
    );
    assert!(e.to_string().contains("forcing scale"), "{e}");
    // Without the final velocity the same system is a valid fixed goal.
    p.dofs[0].final_velocity = 0.0;
    assert!(Fixture::new(p).is_ok());
}

#[test]
fn a_bad_final_velocity_is_refused_with_its_system() {
    let mut p = params(2, 10, 3, 2, 1.0);
    p.dofs[1].final_velocity = f32::INFINITY;
    match Fixture::new(p).unwrap_err() {
        PolicyError::InvalidFinalVelocity(i, _) => {
            assert_eq!((i.kind, i.dof), (ParamKind::Goal, 1));
        }
        e => panic!("{e}"),
    }
    let mut p = params(2, 10, 3, 2, 1.0);
    p.expected[0].final_velocity = f32::NAN;
    match Fixture::new(p).unwrap_err() {
        PolicyError::InvalidFinalVelocity(i, _) => {
            assert_eq!((i.kind, i.ext), (ParamKind::ExpectedGoal, 0));
        }
        e => panic!("{e}"),
    }
    // In range itself but not once scaled by 1/τ (τ = 0.5/T, T = 100 s).
    let mut p = params(1, 10, 0, 0, 100.0);
    p.dofs[0].final_velocity = 9.0e6;
    let e = Fixture::new(p).unwrap_err();
    assert!(matches!(e, PolicyError::InvalidFinalVelocity(..)), "{e}");
    assert!(e.to_string().contains("final velocity of dof 0"), "{e}");
}

#[test]
fn reset_replays_the_movement_bit_for_bit() {
    let mut policy = coupled_7dof();
    let first: Vec<_> = (0..400)
        .map(|t| {
            let o = perturbed_observation(&policy, t);
            policy.tick(Some(&o))
        })
        .collect();
    policy.reset();
    assert_eq!(policy.ticks(), 0);
    for (t, expected) in first.iter().enumerate() {
        let o = perturbed_observation(&policy, t as u32);
        assert_eq!(&policy.tick(Some(&o)), expected);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    #[test]
    fn no_observation_makes_a_non_finite_command(
        values in proptest::collection::vec(
            proptest::prop_oneof![
                proptest::num::f32::ANY,
                -10.0f32..10.0,
                proptest::strategy::Just(f32::NAN),
            ],
            12 * 50,
        )
    ) {
        let mut policy = coupled_7dof();
        for chunk in values.chunks(12) {
            let mut o = Observation::new([0.0; 6], [0.0; 6]);
            o.position[..6].copy_from_slice(&chunk[..6]);
            o.velocity[..6].copy_from_slice(&chunk[6..12]);
            let out = policy.tick(Some(&o));
            for d in &out.desired {
                proptest::prop_assert!(d.position.is_finite() && d.velocity.is_finite() && d.acceleration.is_finite());
            }
        }
    }

    #[test]
    fn coupled_equals_plain_when_observing_the_expectation(seed in 0u32..10_000, gain in -50.0f32..50.0) {
        let mut p = params(3, 15, 5, 2, 1.0);
        for k in 0..3 { for j in 0..5 { for e in 0..2 {
            p.kappa[j][e][k] = gain * noise(seed + (k * 10 + j * 2 + e) as u32);
            p.delta[j][e][k] = -gain * noise(seed + 77 + (k * 10 + j * 2 + e) as u32);
        }}}
        let mut plain_params = p.clone();
        plain_params.shape.coupling_kernels = 0;
        plain_params.shape.ext_dims = 0;
        let mut coupled = Fixture::new(p).unwrap();
        let mut plain = Fixture::new(plain_params).unwrap();
        for _ in 0..300 {
            let e = coupled.expected_external();
            proptest::prop_assert_eq!(coupled.tick(Some(&e)).desired, plain.tick(None).desired);
        }
    }
}

#[test]
fn exploration_noise_is_replayable_and_enters_the_forcing_term() {
    use firmware_core::{Exploration, GaussianNoise};
    let e = Exploration {
        seed: 9,
        sigma: 3.0,
    };
    let mut noisy = plain_7dof();
    assert!(noisy.set_exploration(Some(e)));
    let mut replay = plain_7dof();
    let mut noise = GaussianNoise::new(e);
    let first: Vec<_> = (0..300).map(|_| noisy.tick(None)).collect();
    // The trainer re-derives the same deviates and finds their effect on the
    // first tick's acceleration: τ² · s_k · ε (both start from the same state).
    let tau = replay.params().constants.tau;
    let clean = replay.tick(None);
    for k in 0..7 {
        let eps = noise.next_deviate();
        let p = &replay.params().dofs[k];
        let scale = (p.goal - p.start) + p.amplitude;
        let effect = first[0].desired[k].acceleration - clean.desired[k].acceleration;
        let predicted = tau * tau * scale * eps;
        assert!(
            (effect - predicted).abs() <= 1e-4 * (1.0 + predicted.abs()),
            "dof {k}"
        );
    }
    assert_ne!(first[5].desired[0], replay.tick(None).desired[0]);
    noisy.reset();
    for expected in &first {
        assert_eq!(&noisy.tick(None), expected, "reset replays the same noise");
    }
    assert!(noisy.set_exploration(None));
    noisy.reset();
    let mut plain = plain_7dof();
    for _ in 0..100 {
        assert_eq!(noisy.tick(None), plain.tick(None));
    }
    assert!(!noisy.set_exploration(Some(Exploration {
        seed: 1,
        sigma: f32::NAN
    })));
    assert_eq!(noisy.exploration(), None);
}

#[test]
fn loading_parameters_gives_the_policy_new_builds_and_a_refused_load_changes_nothing() {
    let first = core_fixtures::params(7, 31, 13, 3, 1.5);
    let second = core_fixtures::params(2, 12, 0, 0, 0.8);
    let run = |policy: &mut Fixture| -> Vec<u32> {
        (0..400u32)
            .flat_map(|t| {
                let o = core_fixtures::perturbed_observation(policy, t);
                let out = policy.tick(Some(&o));
                out.desired
                    .into_iter()
                    .flat_map(|d| [d.position, d.velocity, d.acceleration])
                    .map(f32::to_bits)
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let mut reused = Fixture::new(first.clone()).unwrap();
    reused.set_exploration(Some(firmware_core::Exploration {
        seed: 3,
        sigma: 2.0,
    }));
    run(&mut reused);
    reused.load(&second).unwrap();
    assert_eq!(reused.exploration(), None, "a load turns exploration off");
    let mut fresh = Fixture::new(second.clone()).unwrap();
    assert_eq!(run(&mut reused), run(&mut fresh));

    let mut bad = first.clone();
    bad.dofs[0].goal = f32::NAN;
    let before = reused.params().clone();
    assert!(reused.load(&bad).is_err());
    assert_eq!(reused.params(), &before);
    reused.load(&first).unwrap();
    assert_eq!(run(&mut reused), run(&mut Fixture::new(first).unwrap()));
}

#[test]
fn an_exploring_policy_reports_the_deviates_it_added_in_the_order_they_were_drawn() {
    let mut policy = Fixture::new(params(3, 12, 0, 0, 1.0)).unwrap();
    assert!(policy.last_deviates().is_none(), "not exploring");
    let exploration = firmware_core::Exploration {
        seed: 9,
        sigma: 2.5,
    };
    assert!(policy.set_exploration(Some(exploration)));
    policy.reset();
    assert_eq!(policy.last_deviates(), Some(&[0.0f32; 3][..]));
    let mut stream = firmware_core::GaussianNoise::new(exploration);
    for _ in 0..200 {
        policy.tick(None);
        let drawn = policy.last_deviates().unwrap();
        for d in drawn {
            assert_eq!(d.to_bits(), stream.next_deviate().to_bits());
        }
    }
    policy.reset();
    assert_eq!(
        policy.last_deviates(),
        Some(&[0.0f32; 3][..]),
        "a new movement"
    );
}

/// The commands of a coupled movement of `dofs` dofs over `ext` external
/// dimensions at capacity `D`, perturbed every tick, as bits per dof.
fn coupled_bits<const D: usize>(params: PolicyParams<D, 32, 16, 6>) -> Vec<Vec<u32>> {
    let dofs = usize::from(params.shape.dofs);
    let mut policy = Policy::<D, 32, 16, 6>::new(params).expect("valid shape");
    let mut bits = vec![Vec::new(); dofs];
    for t in 0..300 {
        let o = core_fixtures::perturbed(&policy, t);
        let out = policy.tick(Some(&o));
        for (b, d) in bits.iter_mut().zip(&out.desired) {
            b.extend([
                d.position.to_bits(),
                d.velocity.to_bits(),
                d.acceleration.to_bits(),
            ]);
        }
    }
    bits
}

fn coupled_at<const D: usize>(dofs: u8, ext: u8) -> Vec<Vec<u32>> {
    coupled_bits(core_fixtures::params_in::<D, 32, 16, 6>(
        dofs, 12, 7, ext, 0.6,
    ))
}

/// The coupling terms run over four vector lanes for shapes of up to four
/// dofs and over the whole capacity otherwise (on targets with vectors):
/// a dof's commands must not depend on which, nor on the capacity, nor on
/// the other dofs. Each dof of a shape is checked against a one-dof policy
/// with its parameters alone.
#[test]
fn a_coupled_dof_moves_the_same_whatever_the_capacity_and_the_other_dofs() {
    for ext in 1..=3u8 {
        for dofs in 1..=7u8 {
            let params = core_fixtures::params_in::<8, 32, 16, 6>(dofs, 12, 7, ext, 0.6);
            let host = coupled_bits(params.clone());
            let at = |k| format!("{dofs} dofs, {ext} ext, {k}");
            assert!(host == coupled_at::<7>(dofs, ext), "{}", at("capacity 7"));
            let exact = match dofs {
                1 => coupled_at::<1>(dofs, ext),
                2 => coupled_at::<2>(dofs, ext),
                3 => coupled_at::<3>(dofs, ext),
                4 => coupled_at::<4>(dofs, ext),
                5 => coupled_at::<5>(dofs, ext),
                6 => coupled_at::<6>(dofs, ext),
                _ => coupled_at::<7>(dofs, ext),
            };
            assert!(host == exact, "{}", at("capacity of the shape"));
            for (k, dof_bits) in host.iter().enumerate() {
                let mut alone = params.clone();
                alone.shape.dofs = 1;
                alone.dofs[0] = params.dofs[k];
                for gains in [&mut alone.kappa, &mut alone.delta] {
                    for lanes in gains.iter_mut().flatten() {
                        let own = lanes[k];
                        *lanes = [0.0; 8];
                        lanes[0] = own;
                    }
                }
                for (j, lanes) in params.kappa.iter().enumerate() {
                    assert_eq!(alone.kappa[j][0][0], lanes[0][k]);
                }
                let same = coupled_bits(alone)[0] == *dof_bits;
                assert!(same, "{}", at(&format!("dof {k} alone")));
            }
        }
    }
}
