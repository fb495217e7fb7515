//! A learner's batch runs across the cores inside one run (eNAC, FDG,
//! CMA-ES, PI^BB ask for many candidates; PoWER averages each over a
//! perturbation batch), and the run ends with the same bits whatever the
//! number of threads.

use host_trainer::experiment::{learn, LearnConfig, LearnOutcome, SimExecutor, TestSet};
use host_trainer::learn::{tuning, Algorithm, ParamKindSet, ParamSpace};
use sim_harness::{TaskId, VisionModel};

fn run(task: TaskId, algorithm: Algorithm, batch: usize, threads: usize) -> LearnOutcome {
    let t = task.task();
    let init = host_trainer::tasks::initial_policy(task).unwrap();
    let dims = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap().len();
    let config = LearnConfig {
        task,
        algorithm,
        settings: tuning::settings(task, algorithm, dims),
        kinds: ParamKindSet::WEIGHTS,
        rollouts: 90,
        seed: 5,
        perturbation_scale: if batch > 1 { 1.0 } else { 0.0 },
        perturbation_batch: batch,
        batch_mean: Default::default(),
        test: TestSet {
            trials: 4,
            perturbation_scale: if batch > 1 { 1.0 } else { 0.0 },
            seed: 5,
        },
        tracking: Default::default(),
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let executor = SimExecutor {
        task: t.as_ref(),
        perturbation_scale: config.perturbation_scale,
        vision: VisionModel::default(),
        seed: config.seed,
        parallel: true,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| learn(t.as_ref(), &init, &config, &executor, None, |_| {}).unwrap())
}

#[test]
fn batches_run_in_parallel_and_give_the_same_run_on_one_thread_or_three() {
    for (task, algorithm, batch) in [
        (TaskId::Reach, Algorithm::Enac, 1),
        (TaskId::Reach, Algorithm::Cmaes, 1),
        (TaskId::ViaPoint, Algorithm::Fdg, 1),
        (TaskId::Reach, Algorithm::Pibb, 1),
        (TaskId::BallInCup, Algorithm::Power, 3),
    ] {
        let one = run(task, algorithm, batch, 1);
        let three = run(task, algorithm, batch, 3);
        assert_eq!(one.policy, three.policy, "{task} {algorithm:?}");
        assert_eq!(one.curve, three.curve, "{task} {algorithm:?}");
        assert_eq!(one.rollout_log, three.rollout_log, "{task} {algorithm:?}");
        assert!(one.rollouts > 0);
    }
}
