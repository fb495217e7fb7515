//! Learning over the loopback CAN bus ends with the same policy, bit for
//! bit, as learning in process: the trainer, the core node and the simulated
//! robot with its vision talk only through frames.

use can_ports::bus::FaultModel;
use host_trainer::can::BusExecutor;
use host_trainer::experiment::{learn, LearnConfig, SimExecutor};
use host_trainer::learn::{Algorithm, ParamKindSet};
use host_trainer::{imitate, BasisChoice, ImitationOptions, PolicyFile};
use sim_harness::tasks::ball_in_cup::BallInCup;
use sim_harness::tasks::reach::Benchmark;
use sim_harness::{Demonstration, Task, VisionModel};

fn both(task: &dyn Task, init: &PolicyFile, config: &LearnConfig) -> (String, String) {
    let in_process = SimExecutor {
        task,
        perturbation_scale: config.perturbation_scale,
        vision: VisionModel::default(),
        seed: config.seed,
        parallel: false,
    };
    let a = learn(task, init, config, &in_process, None, |_| {}).unwrap();
    let bus = BusExecutor::new(
        task,
        config.perturbation_scale,
        VisionModel::default(),
        config.seed,
        FaultModel::default(),
    );
    let b = learn(task, init, config, &bus, None, |_| {}).unwrap();
    assert_eq!(a.curve, b.curve);
    (a.policy.to_json(), b.policy.to_json())
}

#[test]
fn power_and_enac_on_reach_learn_the_same_over_the_bus() {
    let task = Benchmark::reach();
    let init = host_trainer::tasks::initial_policy(sim_harness::TaskId::Reach).unwrap();
    for (algorithm, rollouts) in [(Algorithm::Power, 12), (Algorithm::Enac, 30)] {
        let config = LearnConfig {
            task: sim_harness::TaskId::Reach,
            algorithm,
            settings: host_trainer::learn::tuning::settings(
                sim_harness::TaskId::Reach,
                algorithm,
                10,
            ),
            kinds: ParamKindSet::WEIGHTS,
            rollouts,
            seed: 5,
            perturbation_scale: 0.0,
            perturbation_batch: 1,
            batch_mean: Default::default(),
            test: host_trainer::experiment::TestSet::NOMINAL,
            tracking: Default::default(),
            vision_latency: 0.0,
            gain_map: None,
            score_every: 1,
            keep_best_scored: false,
        };
        let (a, b) = both(&task, &init, &config);
        assert_eq!(a, b, "{}", algorithm.name());
    }
}

#[test]
fn coupling_gains_learned_with_perturbed_balls_and_200_hz_vision_are_the_same_over_the_bus() {
    let text = sim_harness::bundled::text("ball-in-cup.csv")
        .unwrap()
        .to_string();
    let demo = Demonstration::parse_csv(&text).unwrap();
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(31),
        ..ImitationOptions::default()
    };
    let init = imitate(&demo, &options).unwrap().policy;
    assert_eq!(init.coupling_kernels, 13);
    let task = BallInCup::cartesian();
    let config = LearnConfig {
        task: sim_harness::TaskId::BallInCup,
        algorithm: Algorithm::Power,
        settings: host_trainer::learn::Settings {
            sigma: 2.0,
            batch: 1,
            memory: 10,
            ..Default::default()
        },
        kinds: ParamKindSet::parse("coupling").unwrap(),
        rollouts: 8,
        seed: 11,
        perturbation_scale: 1.0,
        perturbation_batch: 1,
        batch_mean: Default::default(),
        test: host_trainer::experiment::TestSet::NOMINAL,
        tracking: Default::default(),
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let (a, b) = both(&task, &init, &config);
    assert_eq!(a, b);
}

#[test]
fn a_policy_that_starts_and_ends_moving_learns_the_same_over_the_bus() {
    // Its candidates travel as format-2 images, boundary velocities included.
    let task = Benchmark::reach();
    let mut init = host_trainer::tasks::initial_policy(sim_harness::TaskId::Reach).unwrap();
    for d in &mut init.dofs {
        d.start_velocity = 0.3;
        d.final_velocity = -0.2;
    }
    assert_eq!(
        init.to_image().unwrap()[0],
        protocol::policy::POLICY_IMAGE_FORMAT_BOUNDARY
    );
    let config = LearnConfig {
        task: sim_harness::TaskId::Reach,
        algorithm: Algorithm::Power,
        settings: host_trainer::learn::tuning::settings(
            sim_harness::TaskId::Reach,
            Algorithm::Power,
            10,
        ),
        kinds: ParamKindSet::WEIGHTS,
        rollouts: 12,
        seed: 3,
        perturbation_scale: 0.0,
        perturbation_batch: 1,
        batch_mean: Default::default(),
        test: host_trainer::experiment::TestSet::NOMINAL,
        tracking: Default::default(),
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let (a, b) = both(&task, &init, &config);
    assert_eq!(a, b);
    assert!(a.contains("\"final_velocity\": -0.2"), "{a}");
}
