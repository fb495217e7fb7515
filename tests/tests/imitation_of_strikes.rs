//! Imitation of a movement that ends moving (a hit, a throw), with the
//! moving goal of Mülling et al. 2013 (`imitate --final-velocity`), on the
//! bundled strike: the reproduction arrives at the last sample at the
//! demonstration's speed and without braking, and the goal and the speed
//! at impact are then separate knobs. Each reproduction is the core's own
//! open-loop run; the figures are those `docs/imitation.md` reports.

use host_trainer::imitation::GoalMotion;
use host_trainer::policy::relative_rms_error;
use host_trainer::{imitate, reproduce, BasisChoice, ImitationOptions, PolicyFile};
use sim_harness::Demonstration;

/// The strike's true velocities at impact: `k (g − q⁰) / T` per dof.
const IMPACT_VELOCITY: [f64; 2] = [1.6 * 0.8 / 0.6, 1.3 * -0.7 / 0.6];

fn strike() -> Demonstration {
    Demonstration::parse_csv(sim_harness::bundled::text("strike.csv").unwrap()).unwrap()
}

fn fitted(goal: GoalMotion) -> PolicyFile {
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(31),
        goal,
        ..ImitationOptions::default()
    };
    imitate(&strike(), &options).unwrap().policy
}

/// Velocity and acceleration of every dof at the reproduction's last tick.
fn at_impact(policy: &PolicyFile) -> Vec<(f64, f64)> {
    let rep = reproduce(policy).unwrap();
    rep.dofs
        .iter()
        .map(|c| {
            let v = c.velocity.as_ref().unwrap();
            let a = c.acceleration.as_ref().unwrap();
            (*v.last().unwrap(), *a.last().unwrap())
        })
        .collect()
}

#[test]
fn a_moving_goal_arrives_at_the_demonstrated_speed_without_braking() {
    let (fixed, moving) = (fitted(GoalMotion::Fixed), fitted(GoalMotion::Moving));
    assert!(fixed.dofs.iter().all(|d| d.final_velocity == 0.0));
    for (d, &v) in moving.dofs.iter().zip(&IMPACT_VELOCITY) {
        let fitted = f64::from(d.final_velocity);
        assert!(
            (fitted - v).abs() < 0.005 * v.abs(),
            "{}: ġ {fitted} vs {v}",
            d.name
        );
    }
    let demo = strike();
    let (e_fixed, e_moving) = (
        relative_rms_error(&fixed, &demo).unwrap(),
        relative_rms_error(&moving, &demo).unwrap(),
    );
    for ((f, m), v) in at_impact(&fixed)
        .iter()
        .zip(at_impact(&moving))
        .zip(IMPACT_VELOCITY)
    {
        let (fixed_miss, moving_miss) = ((f.0 - v).abs() / v.abs(), (m.0 - v).abs() / v.abs());
        assert!(moving_miss < 0.003, "moving goal: {} vs {v}", m.0);
        assert!(
            fixed_miss > 3.0 * moving_miss,
            "{fixed_miss} vs {moving_miss}"
        );
        // The fixed goal brakes into its goal; the moving one hardly at all
        // (the demonstration arrives with none).
        assert!(m.1.abs() < 0.5 && f.1.abs() > 2.0, "{m:?} {f:?}");
    }
    for (f, m) in e_fixed.iter().zip(&e_moving) {
        assert!(m < f && *m < 0.0015, "RMS {m} vs {f}");
    }
}

#[test]
fn goal_and_impact_speed_are_separate_knobs_with_a_moving_goal() {
    let (fixed, moving) = (fitted(GoalMotion::Fixed), fitted(GoalMotion::Moving));
    let v = IMPACT_VELOCITY[0];
    // A farther goal: the moving goal keeps the speed at impact, the fixed
    // goal's grows with the distance.
    let (mut far_fixed, mut far_moving) = (fixed.clone(), moving.clone());
    far_fixed.dofs[0].goal = 1.0;
    far_moving.dofs[0].goal = 1.0;
    let speed_moving = at_impact(&far_moving)[0].0;
    let speed_fixed = at_impact(&far_fixed)[0].0;
    assert!((speed_moving - v).abs() < 0.03 * v, "{speed_moving}");
    assert!(speed_fixed > 1.15 * v, "{speed_fixed}");
    let end = reproduce(&far_moving).unwrap().dofs[0].position.clone();
    assert!((end.last().unwrap() - 1.0).abs() < 0.01, "{:?}", end.last());
    // A faster hit at the same place.
    let mut faster = moving.clone();
    faster.dofs[0].final_velocity = 3.0;
    let speed = at_impact(&faster)[0].0;
    assert!((speed - 3.0).abs() < 0.1, "{speed}");
}

#[test]
fn the_policy_image_carries_the_moving_goal_to_the_core() {
    let moving = fitted(GoalMotion::Moving);
    let image = moving.to_image().unwrap();
    assert_eq!(image[0], protocol::policy::POLICY_IMAGE_FORMAT_BOUNDARY);
    let params = firmware_core::HostParams::decode_image(&image).unwrap();
    assert_eq!(params, moving.to_params().unwrap());
    let mut from_image = firmware_core::HostPolicy::new(params).unwrap();
    let mut from_file = moving.to_policy().unwrap();
    for _ in 0..moving.ticks() {
        assert_eq!(from_image.tick(None), from_file.tick(None));
    }
    // The fixed-goal fit of the same strike stays a format-1 image.
    assert_eq!(
        fitted(GoalMotion::Fixed).to_image().unwrap()[0],
        protocol::policy::POLICY_IMAGE_FORMAT
    );
}
