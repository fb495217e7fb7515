//! The deployed core inside the simulated tasks (issue 3's scenarios).

use firmware_core::HostPolicy;
use host_trainer::{imitate, reproduce, BasisChoice, ImitationOptions, PolicyFile};
use sim_harness::tasks::ball_in_cup::BallInCup;
use sim_harness::tasks::swing_up::{SwingUp, SWING_UP};
use sim_harness::{rollout, Demonstration, RolloutOptions, Task, VisionModel};

fn bundled(name: &str) -> Demonstration {
    let text = sim_harness::bundled::text(name).unwrap().to_string();
    Demonstration::parse_csv(&text).unwrap()
}

fn imitated(name: &str, kernels: u16, coupling_kernels: u16) -> PolicyFile {
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(kernels),
        coupling_kernels,
        ..ImitationOptions::default()
    };
    imitate(&bundled(name), &options).unwrap().policy
}

fn run(
    task: &dyn Task,
    policy: &PolicyFile,
    options: &RolloutOptions,
) -> sim_harness::RolloutResult {
    let mut core: HostPolicy = policy.to_policy().unwrap();
    rollout(task, &mut core, options).unwrap()
}

#[test]
fn with_perfect_tracking_the_cup_follows_the_open_loop_trajectory() {
    let policy = imitated("ball-in-cup.csv", 31, 0);
    let open_loop = reproduce(&policy).unwrap();
    let options = RolloutOptions {
        record: true,
        ..RolloutOptions::default()
    };
    let result = run(&BallInCup::cartesian(), &policy, &options);
    let trace = result.trace.unwrap();
    for (axis, dof) in ["cup_x", "cup_y", "cup_z"].iter().zip(&open_loop.dofs) {
        let closed = trace.column(axis).unwrap();
        assert_eq!(closed.len(), dof.position.len());
        // Row i holds the plant state at tick i, before the tick's command.
        for (i, (now, commanded)) in closed.iter().skip(1).zip(&dof.position).enumerate() {
            assert_eq!(now, commanded, "{axis} at tick {}", i + 1);
        }
    }
}

#[test]
fn the_same_seed_gives_bit_identical_rollouts_with_perturbation_and_noisy_vision() {
    let policy = imitated("ball-in-cup.csv", 31, 13);
    let mut file = policy.clone();
    for per_dof in file.kappa.iter_mut() {
        for (j, per_kernel) in per_dof.iter_mut().enumerate() {
            for (e, g) in per_kernel.iter_mut().enumerate() {
                *g = if e == 0 { 0.3 * j as f32 } else { -0.1 };
            }
        }
    }
    let options = RolloutOptions {
        seed: 17,
        perturbation_scale: 1.0,
        vision: VisionModel {
            latency: 0.005,
            position_noise: 0.002,
            velocity_noise: 0.02,
            ..VisionModel::default()
        },
        exploration: Some(firmware_core::Exploration {
            seed: 5,
            sigma: 2.0,
        }),
        record: true,
    };
    let a = run(&BallInCup::cartesian(), &file, &options);
    let b = run(&BallInCup::cartesian(), &file, &options);
    let bits = |r: &sim_harness::RolloutResult| -> Vec<u64> {
        r.trace
            .as_ref()
            .unwrap()
            .rows
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    let other = RolloutOptions {
        seed: 18,
        ..options
    };
    assert_ne!(bits(&a), bits(&run(&BallInCup::cartesian(), &file, &other)));
}

#[test]
fn a_perturbed_ball_with_zero_coupling_gains_behaves_as_the_uncoupled_primitive() {
    let coupled = imitated("ball-in-cup.csv", 31, 13);
    let plain = imitated("ball-in-cup.csv", 31, 0);
    assert!(coupled.kappa.iter().flatten().flatten().all(|&g| g == 0.0));
    for seed in 0..5 {
        let options = RolloutOptions {
            seed,
            perturbation_scale: 2.0,
            vision: VisionModel {
                position_noise: 0.003,
                ..VisionModel::default()
            },
            record: true,
            ..RolloutOptions::default()
        };
        let a = run(&BallInCup::cartesian(), &coupled, &options);
        let b = run(&BallInCup::cartesian(), &plain, &options);
        assert_eq!(a.trace, b.trace, "seed {seed}");
        assert_eq!(a.rewards, b.rewards);
    }
}

#[test]
fn the_bundled_ball_in_cup_demonstrations_imitated_miss_the_cup() {
    for (file, task) in [
        ("ball-in-cup.csv", BallInCup::cartesian()),
        ("ball-in-cup-joint.csv", BallInCup::joint()),
    ] {
        let policy = imitated(file, 31, 0);
        let result = run(&task, &policy, &RolloutOptions::default());
        let miss = result
            .outcome
            .miss_distance
            .expect("the ball comes down through the rim plane");
        println!(
            "{file}: imitated misses by {:.1} cm, return {:.3}",
            miss * 100.0,
            result.raw_return()
        );
        assert_eq!(result.outcome.success, Some(false), "{file}");
        assert!(
            miss > 0.03,
            "{file}: misses by several centimetres, not {miss}"
        );
        assert!(
            result.raw_return() > 0.0,
            "{file}: close enough for the reward to say so"
        );
    }
}

#[test]
fn the_swing_up_teach_in_works_without_the_torque_limit_and_fails_under_it() {
    let policy = imitated("swing-up.csv", 9, 0);
    let limited = run(&SwingUp::new(), &policy, &RolloutOptions::default());
    assert_eq!(limited.outcome.success, Some(false));
    let unlimited = SwingUp::with_constants(sim_harness::tasks::swing_up::SwingUpConstants {
        max_torque: 100.0,
        ..SWING_UP
    });
    let free = run(&unlimited, &policy, &RolloutOptions::default());
    println!(
        "swing-up return: limited {:.4}, unlimited {:.4}",
        limited.positive_return(),
        free.positive_return()
    );
    assert_eq!(free.outcome.success, Some(true));
    assert!(free.positive_return() > limited.positive_return());
}
