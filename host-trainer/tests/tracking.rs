//! `--tracking`: which ball-in-cup plant a command runs on, how it reaches
//! the task, and how a checkpoint keeps it (older checkpoints load as the
//! ideal plant they were made on).

use std::path::PathBuf;
use std::process::Command;

use host_trainer::experiment::{checkpoint_tracking, learn, LearnConfig, SimExecutor, TestSet};
use host_trainer::learn::{tuning, Algorithm, ParamKindSet, ParamSpace};
use host_trainer::tasks::{self, TaskError};
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::TaskId;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ht-tracking-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn host_trainer(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_host-trainer"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn realistic_is_the_default_and_only_the_ball_in_cup_tasks_have_a_choice() {
    for id in [TaskId::BallInCup, TaskId::BallInCupJoint] {
        assert_eq!(tasks::tracking(id, None), Ok(Tracking::Realistic));
        for t in Tracking::ALL {
            assert_eq!(tasks::tracking(id, Some(t)), Ok(t));
            let params = tasks::on_plant(id, t).info().parameters;
            let named = params.iter().find(|p| p.name == "tracking").unwrap();
            assert!(named.value.starts_with(t.name()), "{}", named.value);
        }
    }
    for id in [TaskId::Reach, TaskId::ViaPoint, TaskId::SwingUp] {
        assert_eq!(tasks::tracking(id, None), Ok(Tracking::Ideal));
        assert_eq!(
            tasks::tracking(id, Some(Tracking::Ideal)),
            Err(TaskError::TrackingNotApplicable)
        );
        assert!(tasks::select_on(id, None, Some(Tracking::Realistic)).is_err());
    }
}

#[test]
fn the_plant_reaches_the_task_with_alpha_and_changes_the_rollout() {
    // The imitated swing run on both plants: the same seed, different cups.
    let policy = tasks::initial_policy(TaskId::BallInCup).unwrap();
    let run = |t| {
        let task = tasks::select_on(TaskId::BallInCup, Some(10_000.0), Some(t)).unwrap();
        let info = task.info();
        let alpha = info.parameters.iter().find(|p| p.name == "alpha").unwrap();
        assert_eq!(alpha.value, "10000");
        let options = sim_harness::RolloutOptions {
            seed: 3,
            perturbation_scale: 1.0,
            record: true,
            ..Default::default()
        };
        sim_harness::rollout(task.as_ref(), &mut policy.to_policy().unwrap(), &options)
            .unwrap()
            .trace
            .unwrap()
            .column("cup_z")
            .unwrap()
    };
    let (ideal, realistic) = (run(Tracking::Ideal), run(Tracking::Realistic));
    assert_eq!(ideal.len(), realistic.len());
    assert_ne!(
        ideal, realistic,
        "the realistic plant does not track exactly"
    );
}

fn config(tracking: Tracking, rollouts: usize) -> LearnConfig {
    let init = tasks::initial_policy(TaskId::BallInCup).unwrap();
    let dims = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap().len();
    LearnConfig {
        task: TaskId::BallInCup,
        algorithm: Algorithm::Power,
        settings: tuning::settings(TaskId::BallInCup, Algorithm::Power, dims),
        kinds: ParamKindSet::WEIGHTS,
        rollouts,
        seed: 5,
        perturbation_scale: 0.0,
        perturbation_batch: 1,
        batch_mean: Default::default(),
        test: TestSet::NOMINAL,
        tracking,
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    }
}

fn run(config: &LearnConfig, dir: Option<&std::path::Path>) -> host_trainer::PolicyFile {
    let init = tasks::initial_policy(TaskId::BallInCup).unwrap();
    let task = tasks::on_plant(config.task, config.tracking);
    let executor = SimExecutor::serial(task.as_ref(), 0.0, config.seed);
    learn(task.as_ref(), &init, config, &executor, dir, |_| {})
        .unwrap()
        .policy
}

#[test]
fn a_checkpoint_records_its_plant_and_one_without_loads_as_ideal() {
    // A version-3 checkpoint: what a run of this build writes, less the
    // plant, with the old version number, of a run with a fixed σ (a run
    // that adapted it cannot resume: the rule changed in version 5).
    let dir = scratch("v3");
    let fixed = |mut c: LearnConfig| {
        c.settings.adapt_variance = false;
        c
    };
    let short = fixed(config(Tracking::Ideal, 3));
    run(&short, Some(&dir));
    let file = dir.join("checkpoint.json");
    let mut state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(state["version"], 5);
    assert_eq!(state["config"]["tracking"], "ideal");
    state["config"].as_object_mut().unwrap().remove("tracking");
    state["config"]
        .as_object_mut()
        .unwrap()
        .remove("batch_mean");
    // Nor did any checkpoint written before the vision's latency was part
    // of the run: those had none.
    assert_eq!(state["config"]["vision_latency"], 0.0);
    state["config"]
        .as_object_mut()
        .unwrap()
        .remove("vision_latency");
    state["version"] = 3.into();
    let old = serde_json::to_string(&state).unwrap();
    std::fs::write(&file, &old).unwrap();
    assert_eq!(checkpoint_tracking(&dir).unwrap(), Some(Tracking::Ideal));

    // Resumed on the ideal plant it ends as an uninterrupted run does and
    // is rewritten in the current layout.
    // (A resumed run's configuration is its checkpoint's, rollouts
    // included: the old checkpoint is made one of a 6-rollout run.)
    let longer = fixed(config(Tracking::Ideal, 6));
    let straight = run(&longer, None);
    std::fs::write(&file, old.replace("\"rollouts\":3", "\"rollouts\":6")).unwrap();
    let resumed = run(&longer, Some(&dir));
    assert_eq!(resumed, straight);
    let rewritten: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(rewritten["version"], 5);
    assert_eq!(rewritten["config"]["tracking"], "ideal");

    // An old checkpoint of a run that adapted its variance is refused.
    let adapting = old
        .replace("\"rollouts\":3", "\"rollouts\":6")
        .replace("\"adapt_variance\":false", "\"adapt_variance\":true");
    assert_ne!(adapting, old.replace("\"rollouts\":3", "\"rollouts\":6"));
    std::fs::write(&file, adapting).unwrap();
    let init = tasks::initial_policy(TaskId::BallInCup).unwrap();
    let task = tasks::on_plant(TaskId::BallInCup, Tracking::Ideal);
    let adapts = config(Tracking::Ideal, 6);
    let executor = SimExecutor::serial(task.as_ref(), 0.0, adapts.seed);
    let refused = learn(task.as_ref(), &init, &adapts, &executor, Some(&dir), |_| {});
    assert!(matches!(
        refused,
        Err(host_trainer::experiment::ExperimentError::CheckpointOfOtherRun { .. })
    ));

    // Nor a run whose camera is late.
    std::fs::write(&file, old.replace("\"rollouts\":3", "\"rollouts\":6")).unwrap();
    let late = LearnConfig {
        vision_latency: 0.01,
        ..fixed(config(Tracking::Ideal, 6))
    };
    let executor = SimExecutor::serial(task.as_ref(), 0.0, late.seed);
    let refused = learn(task.as_ref(), &init, &late, &executor, Some(&dir), |_| {});
    assert!(matches!(
        refused,
        Err(host_trainer::experiment::ExperimentError::CheckpointOfOtherRun { .. })
    ));

    // The same checkpoint is not a run on the realistic plant.
    std::fs::write(&file, old.replace("\"rollouts\":3", "\"rollouts\":6")).unwrap();
    let realistic = fixed(config(Tracking::Realistic, 6));
    let task = tasks::on_plant(TaskId::BallInCup, Tracking::Realistic);
    let executor = SimExecutor::serial(task.as_ref(), 0.0, realistic.seed);
    let refused = learn(
        task.as_ref(),
        &init,
        &realistic,
        &executor,
        Some(&dir),
        |_| {},
    );
    assert!(refused.is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn learn_keeps_the_plant_of_the_checkpoint_it_resumes() {
    let dir = scratch("cli");
    let checkpoint = dir.join("ckpt");
    let output = dir.join("learned.json");
    let (checkpoint, output) = (checkpoint.to_str().unwrap(), output.to_str().unwrap());
    let base = [
        "learn",
        "--task",
        "ball-in-cup",
        "--algo",
        "power",
        "--seed",
        "2",
        "--checkpoint",
        checkpoint,
        "-o",
        output,
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    let args = with(&["--rollouts", "2", "--tracking", "ideal"]);
    let first = host_trainer(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(first.contains("(ideal tracking)"), "{first}");
    assert_eq!(
        checkpoint_tracking(std::path::Path::new(checkpoint)).unwrap(),
        Some(Tracking::Ideal)
    );
    // Rerun without the flag: it resumes on the checkpoint's ideal plant,
    // not on the default, realistic one.
    let args = with(&["--rollouts", "2"]);
    let again = host_trainer(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(again.contains("(ideal tracking)"), "{again}");
    // Asked for the other plant, the checkpoint is another run's.
    let args = with(&["--rollouts", "2", "--tracking", "realistic"]);
    let out = Command::new(env!("CARGO_BIN_EXE_host-trainer"))
        .args(&args)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}
