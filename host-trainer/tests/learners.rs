//! The learners: one conformance test for all, the hand-checkable pieces of
//! each, checkpoint-resume equality and determinism across thread counts.

use firmware_core::{HostParams, HostPolicy};
use host_trainer::experiment::{compare, learn, CompareConfig, LearnConfig, SimExecutor};
use host_trainer::learn::{
    Algorithm, AnyLearner, Covariance, Feedback, Learner, ParamKindSet, ParamSpace, Settings,
    SuccessCriterion, SuccessRule, VarianceRule,
};
use host_trainer::PolicyFile;
use sim_harness::tasks::reach::Benchmark;
use sim_harness::{rollout, RewardTransform, RolloutOptions, VisionModel};

fn small_reach_policy(kernels: u16) -> PolicyFile {
    let mut params = sim_harness::optimum::benchmark_params(&Benchmark::reach());
    params.shape.kernels = kernels;
    PolicyFile::from_params(&params, &["q".to_string()], &[])
}

/// A run of `algorithm` with its tuned settings for `kernels` weights on
/// `reach`, from the nominal start, scored on the nominal state.
fn reach_config(algorithm: Algorithm, kernels: usize, rollouts: usize, seed: u64) -> LearnConfig {
    LearnConfig {
        task: sim_harness::TaskId::Reach,
        algorithm,
        settings: host_trainer::learn::tuning::settings(
            sim_harness::TaskId::Reach,
            algorithm,
            kernels,
        ),
        kinds: ParamKindSet::WEIGHTS,
        rollouts,
        seed,
        perturbation_scale: 0.0,
        perturbation_batch: 1,
        batch_mean: Default::default(),
        test: host_trainer::experiment::TestSet::NOMINAL,
        tracking: Default::default(),
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    }
}

fn raw_return(params: &HostParams) -> f64 {
    let mut policy = HostPolicy::new(params.clone()).unwrap();
    rollout(&Benchmark::reach(), &mut policy, &RolloutOptions::default())
        .unwrap()
        .raw_return()
}

fn executor(task: &Benchmark, seed: u64) -> SimExecutor<'_> {
    SimExecutor {
        task,
        perturbation_scale: 0.0,
        vision: VisionModel::default(),
        seed,
        parallel: false,
    }
}

#[test]
fn every_learner_cuts_the_cost_of_the_reach_by_three_quarters_in_400_rollouts() {
    // The 1-DOF, 10-kernel reach of §4.2 with each learner's tuned settings.
    let task = Benchmark::reach();
    let init = small_reach_policy(10);
    let start = raw_return(&init.to_params().unwrap());
    for algorithm in Algorithm::ALL {
        let config = reach_config(algorithm, 10, 400, 3);
        let outcome = learn(&task, &init, &config, &executor(&task, 3), None, |_| {}).unwrap();
        let end = outcome.curve.last().unwrap().value;
        println!("{:>6}: {start:.1} -> {end:.1}", algorithm.name());
        assert!(
            end > 0.25 * start,
            "{} only reached {end} from {start}",
            algorithm.name()
        );
    }
}

#[test]
fn power_update_is_the_return_weighted_mean_exploration() {
    // One parameter, a goal, whose activation is 1 at every tick: the update
    // is Σ_m ε_m Σ_t Q_m(t) / Σ_m Σ_t Q_m(t).
    let init = small_reach_policy(3);
    let goals = ParamKindSet::parse("goals").unwrap();
    let space = ParamSpace::new(&init, goals).unwrap();
    let settings = Settings {
        sigma: 0.5,
        batch: 2,
        memory: 10,
        ..Settings::default()
    };
    let mut learner =
        AnyLearner::new(Algorithm::Power, space, settings, RewardTransform::None, 7).unwrap();
    let candidates = learner.ask();
    let eps: Vec<f64> = candidates
        .iter()
        .map(|c| f64::from(c.params.dofs[0].goal) - 1.0)
        .collect();
    // Rewards [0, 1, 0] → Q = [1, 1, 0], ΣQ = 2; rewards [3, 0, 0] → Q = [3, 0, 0], ΣQ = 3.
    let feedback = vec![
        Feedback::rewards(vec![0.0, 1.0, 0.0]),
        Feedback::rewards(vec![3.0, 0.0, 0.0]),
    ];
    learner.tell(&feedback).unwrap();
    let expected = 1.0 + (2.0 * eps[0] + 3.0 * eps[1]) / 5.0;
    let got = f64::from(learner.mean().dofs[0].goal);
    assert!((got - expected).abs() < 1e-6, "{got} vs {expected}");
}

#[test]
fn power_refuses_negative_rewards_and_says_why() {
    let init = small_reach_policy(3);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let settings = Settings {
        batch: 1,
        ..Settings::default()
    };
    let mut learner =
        AnyLearner::new(Algorithm::Power, space, settings, RewardTransform::None, 1).unwrap();
    learner.ask();
    let err = learner
        .tell(&[Feedback::rewards(vec![1.0, -0.5])])
        .unwrap_err();
    assert!(err.to_string().contains("needs positive returns"), "{err}");
}

#[test]
fn enac_recovers_the_gradient_of_a_linear_return_exactly() {
    // R^h = 5 + gᵀψ^h exactly: the regression must return g, and the step α g.
    let init = small_reach_policy(4);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let settings = Settings {
        sigma: 2.0,
        learning_rate: 0.5,
        batch: 9,
        ..Settings::default()
    };
    let mut learner = AnyLearner::new(
        Algorithm::Enac,
        space.clone(),
        settings,
        RewardTransform::None,
        5,
    )
    .unwrap();
    let before: Vec<f32> = learner.mean().dofs[0].weights[..4].to_vec();
    let candidates = learner.ask();
    let g = [0.3, -1.2, 0.7, 2.0];
    let ticks = 701;
    let mut space = space;
    let features = space.action_features(ticks).to_vec();
    let feedback: Vec<Feedback> = candidates
        .iter()
        .map(|c| {
            let psi = host_trainer::learn::bookkeeping::eligibilities(
                &features,
                &[0, 0, 0, 0],
                c.exploration.unwrap(),
                1,
                ticks,
            );
            let r: f64 = 5.0 + g.iter().zip(&psi).map(|(a, b)| a * b).sum::<f64>();
            let mut rewards = vec![0.0; ticks];
            rewards[0] = r;
            Feedback::rewards(rewards)
        })
        .collect();
    learner.tell(&feedback).unwrap();
    let after = learner.mean().dofs[0].weights;
    for i in 0..4 {
        let step = f64::from(after[i]) - f64::from(before[i]);
        assert!((step - 0.5 * g[i]).abs() < 1e-4, "weight {i}: step {step}");
    }
}

#[test]
fn enac_and_vpg_subtract_the_baseline_they_are_given() {
    // Returns R^h = 5 + ψ^h_0: eNAC without a baseline fits the 5 into the
    // gradient (its regression has no constant column), with the batch's mean
    // or its own fitted constant it does not; VPG's step with baseline b is
    // (1/H) Σ_h ψ^h (R^h − b), so "none" and "mean" differ by b (1/H) Σ_h ψ^h.
    use host_trainer::learn::Baseline;
    let init = small_reach_policy(4);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let ticks = 701;
    let mut features_space = space.clone();
    let features = features_space.action_features(ticks).to_vec();
    let run = |algorithm: Algorithm, baseline: Baseline| {
        let settings = Settings {
            sigma: 2.0,
            learning_rate: 1.0,
            batch: 9,
            baseline,
            ..Settings::default()
        };
        let mut learner =
            AnyLearner::new(algorithm, space.clone(), settings, RewardTransform::None, 5).unwrap();
        let before = learner.mean().dofs[0].weights;
        let candidates = learner.ask();
        let psis: Vec<Vec<f64>> = candidates
            .iter()
            .map(|c| {
                host_trainer::learn::bookkeeping::eligibilities(
                    &features,
                    &[0, 0, 0, 0],
                    c.exploration.unwrap(),
                    1,
                    ticks,
                )
            })
            .collect();
        let feedback: Vec<Feedback> = psis
            .iter()
            .map(|psi| {
                let mut rewards = vec![0.0; ticks];
                rewards[0] = 5.0 + psi[0];
                Feedback::rewards(rewards)
            })
            .collect();
        learner.tell(&feedback).unwrap();
        let after = learner.mean().dofs[0].weights;
        let step: Vec<f64> = (0..4)
            .map(|i| f64::from(after[i]) - f64::from(before[i]))
            .collect();
        (step, psis)
    };
    let (own, _) = run(Algorithm::Enac, Baseline::Optimal);
    assert!((own[0] - 1.0).abs() < 1e-4 && own[1..].iter().all(|s| s.abs() < 1e-4));
    let (none, _) = run(Algorithm::Enac, Baseline::None);
    assert!(
        (none[0] - 1.0).abs() > 1e-3,
        "the constant leaks into the gradient"
    );
    let (vpg_none, psis) = run(Algorithm::Vpg, Baseline::None);
    let (vpg_mean, _) = run(Algorithm::Vpg, Baseline::Mean);
    let h = psis.len() as f64;
    let returns: Vec<f64> = psis.iter().map(|p| 5.0 + p[0]).collect();
    let mean = returns.iter().sum::<f64>() / h;
    for n in 0..4 {
        let shift = mean * psis.iter().map(|p| p[n]).sum::<f64>() / h;
        let got = vpg_none[n] - vpg_mean[n];
        assert!(
            (got - shift).abs() < 1e-3 * shift.abs().max(1.0),
            "weight {n}: {got} vs {shift}"
        );
    }
}

#[test]
fn the_exact_fisher_diagonal_is_the_mean_squared_eligibility() {
    // E[(ψ^n)²] = Σ_t φ_n(t)² / σ² for independent per-tick noise; the
    // sample mean over 2,000 rollouts has a relative error of √(2/2000) ≈ 3 %.
    let init = small_reach_policy(4);
    let mut space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let sigma = 3.0;
    let settings = Settings {
        sigma,
        ..Settings::default()
    };
    let ticks = 701;
    let mut explorer = host_trainer::learn::action::ActionExplorer::new(space.clone(), settings, 1);
    let exact = explorer.fisher_diagonal(ticks);
    let features = space.action_features(ticks).to_vec();
    let runs = 2000;
    let mut mean_square = [0.0; 4];
    for seed in 0..runs {
        let psi = host_trainer::learn::bookkeeping::eligibilities(
            &features,
            &[0, 0, 0, 0],
            firmware_core::Exploration {
                seed,
                sigma: sigma as f32,
            },
            1,
            ticks,
        );
        for (m, p) in mean_square.iter_mut().zip(&psi) {
            *m += p * p / runs as f64;
        }
    }
    for n in 0..4 {
        let ratio = mean_square[n] / exact[n];
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "weight {n}: mean ψ² {} vs F_nn {}",
            mean_square[n],
            exact[n]
        );
    }
}

#[test]
fn a_batch_of_rollouts_of_different_lengths_has_their_mean_fisher_diagonal() {
    let init = small_reach_policy(4);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let mut explorer =
        host_trainer::learn::action::ActionExplorer::new(space, Settings::default(), 1);
    let long = explorer.fisher_diagonal(701);
    let short = explorer.fisher_diagonal(301);
    assert!(short.iter().zip(&long).all(|(s, l)| s < l));
    let batch = [
        Feedback::rewards(vec![0.0; 701]),
        Feedback::rewards(vec![0.0; 301]),
    ];
    let mean = explorer.batch_fisher_diagonal(&batch);
    for n in 0..4 {
        let expected = (long[n] + short[n]) / 2.0;
        assert!((mean[n] - expected).abs() < 1e-12 * expected, "weight {n}");
    }
    let same = explorer.batch_fisher_diagonal(&[batch[0].clone(), batch[0].clone()]);
    assert_eq!(same, long);
}

#[test]
fn vpg_with_the_fisher_step_divides_each_parameter_step_by_its_fisher_information() {
    // The same batch and returns told to VPG with and without the scaled
    // step: parameter n moves by α g_n and by α g_n / F_nn.
    let init = small_reach_policy(4);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let plain = Settings {
        sigma: 2.0,
        learning_rate: 0.5,
        batch: 6,
        ..Settings::default()
    };
    let scaled = Settings {
        fisher_step: true,
        ..plain
    };
    let ticks = 701;
    let fisher = host_trainer::learn::action::ActionExplorer::new(space.clone(), plain, 1)
        .fisher_diagonal(ticks);
    let mut steps = Vec::new();
    for settings in [plain, scaled] {
        let mut learner = AnyLearner::new(
            Algorithm::Vpg,
            space.clone(),
            settings,
            RewardTransform::None,
            5,
        )
        .unwrap();
        let before = learner.mean().dofs[0].weights;
        let candidates = learner.ask();
        // Returns that depend on the noise: the sum of the first dozen deviates.
        let feedback: Vec<Feedback> = candidates
            .iter()
            .map(|c| {
                let eps = host_trainer::learn::bookkeeping::replay_noise(
                    c.exploration.unwrap(),
                    1,
                    ticks,
                );
                let mut rewards = vec![0.0; ticks];
                rewards[0] = (0..12).map(|t| eps.at(t, 0)).sum::<f64>();
                Feedback::rewards(rewards)
            })
            .collect();
        learner.tell(&feedback).unwrap();
        let after = learner.mean().dofs[0].weights;
        steps.push(
            (0..4)
                .map(|i| f64::from(after[i]) - f64::from(before[i]))
                .collect::<Vec<f64>>(),
        );
    }
    for n in 0..4 {
        let expected = steps[0][n] / fisher[n];
        assert!(steps[0][n].abs() > 1e-3, "weight {n} did not move");
        assert!(
            (steps[1][n] - expected).abs() < 1e-3 * expected.abs().max(1e-3),
            "weight {n}: {} vs {expected}",
            steps[1][n]
        );
    }
}

#[test]
fn fdg_recovers_the_gradient_of_a_linear_return_exactly() {
    let init = small_reach_policy(3);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let settings = Settings {
        sigma: 1.0,
        learning_rate: 1.0,
        batch: 6,
        ..Settings::default()
    };
    let mut learner =
        AnyLearner::new(Algorithm::Fdg, space, settings, RewardTransform::None, 2).unwrap();
    let candidates = learner.ask();
    let g = [1.5, -0.25, 4.0];
    let feedback: Vec<Feedback> = candidates
        .iter()
        .map(|c| {
            let r = -7.0
                + (0..3)
                    .map(|i| g[i] * f64::from(c.params.dofs[0].weights[i]))
                    .sum::<f64>();
            Feedback::rewards(vec![r])
        })
        .collect();
    learner.tell(&feedback).unwrap();
    let w = learner.mean().dofs[0].weights;
    for i in 0..3 {
        assert!(
            (f64::from(w[i]) - g[i]).abs() < 1e-4,
            "weight {i}: {}",
            w[i]
        );
    }
}

/// The run of `config` on `task` killed after its `kill_after`-th update
/// (a panic in the progress callback, with a checkpoint in `dir`) and
/// resumed from that checkpoint.
fn killed_and_resumed(
    task: &Benchmark,
    init: &PolicyFile,
    config: &LearnConfig,
    dir: &std::path::Path,
    kill_after: usize,
) -> host_trainer::experiment::LearnOutcome {
    let _ = std::fs::remove_dir_all(dir);
    let mut updates = 0;
    let killed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        learn(task, init, config, &executor(task, 9), Some(dir), |done| {
            if done > 0 {
                updates += 1;
            }
            if updates == kill_after {
                panic!("killed");
            }
        })
    }));
    assert!(killed.is_err());
    learn(task, init, config, &executor(task, 9), Some(dir), |_| {}).unwrap()
}

#[test]
fn a_killed_run_resumed_from_its_checkpoint_ends_bit_for_bit_as_an_uninterrupted_one() {
    let task = Benchmark::reach();
    let init = small_reach_policy(6);
    for algorithm in [
        Algorithm::Power,
        Algorithm::Enac,
        Algorithm::Vpg,
        Algorithm::Cmaes,
    ] {
        let config = reach_config(algorithm, 6, 120, 9);
        let straight = learn(&task, &init, &config, &executor(&task, 9), None, |_| {}).unwrap();
        let dir = std::env::temp_dir().join(format!(
            "ht-ckpt-{}-{}",
            std::process::id(),
            algorithm.name()
        ));
        // "Kill" the run after its third update.
        let resumed = killed_and_resumed(&task, &init, &config, &dir, 3);
        assert_eq!(
            resumed.policy.to_json(),
            straight.policy.to_json(),
            "{}",
            algorithm.name()
        );
        assert_eq!(resumed.curve, straight.curve);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_sparser_learning_curve_learns_the_same_and_scores_a_subset_of_the_points() {
    let task = Benchmark::reach();
    let init = small_reach_policy(6);
    // eNAC: a batch of candidates per update, so updates come every few rollouts.
    let every = reach_config(Algorithm::Enac, 6, 600, 4);
    let sparse = LearnConfig {
        score_every: 100,
        ..every.clone()
    };
    let dense = learn(&task, &init, &every, &executor(&task, 4), None, |_| {}).unwrap();
    let run = learn(&task, &init, &sparse, &executor(&task, 4), None, |_| {}).unwrap();
    assert_eq!(
        run.policy.to_json(),
        dense.policy.to_json(),
        "the curve does not steer the learning"
    );
    assert_eq!(run.rollout_log, dense.rollout_log);
    // The first update, one past each multiple of 100, and the last.
    let mut want = Vec::new();
    for p in &dense.curve {
        let first = want.is_empty();
        let crossed = want
            .last()
            .is_some_and(|l: &host_trainer::experiment::CurvePoint| {
                p.rollout / 100 > l.rollout / 100
            });
        if first || crossed || Some(p) == dense.curve.last() {
            want.push(*p);
        }
    }
    assert!(
        want.len() < dense.curve.len() / 2,
        "{} of {}",
        want.len(),
        dense.curve.len()
    );
    assert_eq!(run.curve, want);
    // Killed and resumed, it scores the same points.
    let dir = std::env::temp_dir().join(format!("ht-ckpt-sparse-{}", std::process::id()));
    let resumed = killed_and_resumed(&task, &init, &sparse, &dir, 7);
    assert_eq!(resumed.curve, run.curve);
    assert_eq!(resumed.policy.to_json(), run.policy.to_json());
    let _ = std::fs::remove_dir_all(&dir);
}

/// With `keep_best_scored` the run also hands back the mean at its curve's
/// best point (the highest return here, `reach` has no success; the
/// earliest of equals), whose policy scores that point again; keeping it
/// does not steer the learning, and it survives a kill and a resume.
#[test]
fn the_best_scored_mean_is_the_curves_best_point_and_survives_a_resume() {
    let task = Benchmark::reach();
    let init = small_reach_policy(6);
    let plain = reach_config(Algorithm::Power, 6, 300, 5);
    let config = LearnConfig {
        keep_best_scored: true,
        ..plain.clone()
    };
    let without = learn(&task, &init, &plain, &executor(&task, 9), None, |_| {}).unwrap();
    assert!(without.best_scored.is_none(), "kept only when asked");
    let run = learn(&task, &init, &config, &executor(&task, 9), None, |_| {}).unwrap();
    assert_eq!(run.policy.to_json(), without.policy.to_json());
    assert_eq!(run.curve, without.curve);
    let best = run.best_scored.as_ref().expect("a curve has a best point");
    let top = run
        .curve
        .iter()
        .map(|p| p.value)
        .fold(f64::NEG_INFINITY, f64::max);
    let first_top = run.curve.iter().find(|p| p.value == top).unwrap();
    assert_eq!(best.point, *first_top);
    assert!(
        best.point.rollout < run.rollouts,
        "on this seed the curve's best point is not its last, so the kept \
         mean is not the final one"
    );
    let again = host_trainer::experiment::curve_point(
        &task,
        &best.policy.to_params().unwrap(),
        config.vision(),
        &config.test,
        host_trainer::experiment::Trials::LearningCurve,
    )
    .unwrap();
    assert_eq!(again.value.to_bits(), best.point.value.to_bits());

    let dir = std::env::temp_dir().join(format!("ht-ckpt-best-{}", std::process::id()));
    let resumed = killed_and_resumed(&task, &init, &config, &dir, 40);
    let kept = resumed.best_scored.expect("kept across the resume");
    assert_eq!(kept.point, best.point);
    assert_eq!(kept.policy.to_json(), best.policy.to_json());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_checkpoint_of_another_run_is_refused() {
    let task = Benchmark::reach();
    let init = small_reach_policy(4);
    let dir = std::env::temp_dir().join(format!("ht-ckpt-other-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut config = reach_config(Algorithm::Power, 4, 5, 1);
    learn(
        &task,
        &init,
        &config,
        &executor(&task, 1),
        Some(&dir),
        |_| {},
    )
    .unwrap();
    config.seed = 2;
    let err = learn(
        &task,
        &init,
        &config,
        &executor(&task, 2),
        Some(&dir),
        |_| {},
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("belongs to a different run"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn comparisons_are_the_same_whatever_the_thread_count() {
    let task = Benchmark::reach();
    let init = small_reach_policy(4);
    let config = CompareConfig {
        task: sim_harness::TaskId::Reach,
        learners: [Algorithm::Power, Algorithm::Vpg, Algorithm::Pibb]
            .into_iter()
            .map(|a| {
                (
                    a,
                    host_trainer::learn::tuning::settings(sim_harness::TaskId::Reach, a, 4),
                )
            })
            .collect(),
        kinds: ParamKindSet::WEIGHTS,
        runs: 3,
        rollouts: 60,
        seed: 4,
        perturbation_scale: 0.0,
        tracking: Default::default(),
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            compare(&task, &init, &config, &|| {})
                .unwrap()
                .returns_csv()
        })
    };
    assert_eq!(run(1), run(3));
}

/// The exploration PoWER draws with after `updates` updates on a return of
/// the distance from `θ*` (the initial mean), as the RMS over the weights
/// of 200 draws, in units of the initial σ.
fn exploration_after(updates: usize, adapt: bool, reward: impl Fn(&[f64]) -> f64) -> f64 {
    let init = small_reach_policy(10);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let sigma = 2.0;
    let settings = Settings {
        sigma,
        batch: 1,
        memory: 10,
        adapt_variance: adapt,
        ..Settings::default()
    };
    let start: Vec<f64> = init.dofs[0].weights.iter().map(|&w| f64::from(w)).collect();
    let mut learner =
        AnyLearner::new(Algorithm::Power, space, settings, RewardTransform::None, 5).unwrap();
    let offsets = |c: &host_trainer::learn::Candidate, from: &[f64]| -> Vec<f64> {
        c.params.dofs[0].weights[..10]
            .iter()
            .zip(from)
            .map(|(&w, s)| f64::from(w) - s)
            .collect()
    };
    for _ in 0..updates {
        let candidate = learner.ask().remove(0);
        let mut rewards = vec![0.0; 700];
        rewards[699] = reward(&offsets(&candidate, &start));
        learner.tell(&[Feedback::rewards(rewards)]).unwrap();
    }
    let mean: Vec<f64> = learner.mean().dofs[0].weights[..10]
        .iter()
        .map(|&w| f64::from(w))
        .collect();
    let draws: Vec<f64> = (0..200)
        .flat_map(|_| offsets(&learner.ask()[0], &mean))
        .collect();
    (draws.iter().map(|d| d * d).sum::<f64>() / draws.len() as f64).sqrt() / sigma
}

#[test]
fn issue_12_power_shrinks_its_exploration_once_the_mean_is_where_the_reward_is() {
    // The reward peaks at the start: the better rollouts are those that
    // explored least, so the exploration shrinks, here to its floor.
    let peak = |d: &[f64]| (-d.iter().map(|x| x * x).sum::<f64>() / 20.0).exp();
    let fixed = exploration_after(300, false, peak);
    let adapted = exploration_after(300, true, peak);
    assert!((fixed - 1.0).abs() < 0.1, "{fixed}");
    assert!(adapted < 0.3, "{adapted}");
    // A reward that keeps rising along one direction, far from its peak:
    // the better rollouts are those that explored that way, as far as
    // any, and the exploration keeps most of its size (0.85–1 along the run).
    let slope = |d: &[f64]| (d.iter().sum::<f64>() / 10.0).exp();
    let climbing = exploration_after(300, true, slope);
    assert!(climbing > 0.8, "{climbing}");
}

#[test]
fn the_activation_weighted_sums_have_the_bits_of_the_plain_sums() {
    // Weights, a goal and an amplitude: kernels active over part of the
    // movement only, and parameters active over all of it.
    let kinds = ParamKindSet {
        goals: true,
        amplitudes: true,
        ..ParamKindSet::WEIGHTS
    };
    let mut space = ParamSpace::new(&small_reach_policy(12), kinds).unwrap();
    let ticks = 700;
    let activations: Vec<Vec<f64>> = space.activations(ticks).to_vec();
    let plain = |q: &[f64]| -> Vec<f64> {
        activations
            .iter()
            .map(|a| a.iter().zip(q).map(|(a, q)| a * q).sum())
            .collect()
    };
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    let mut state = 7u64;
    let mut draw = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    // A ball-in-cup reward-to-go (zero after the catch), dense positive
    // values, all zeros, and a `−0.0` and a negative value that must take
    // the plain path.
    let mut cases: Vec<Vec<f64>> = vec![
        (0..ticks)
            .map(|t| if t < 400 { 0.3 } else { 0.0 })
            .collect(),
        (0..ticks).map(|_| draw() * 5.0).collect(),
        vec![0.0; ticks],
    ];
    let mut signed: Vec<f64> = (0..ticks).map(|_| draw()).collect();
    signed[650] = -0.0;
    cases.push(signed.clone());
    signed[10] = -1.5;
    cases.push(signed);
    for q in &cases {
        assert_eq!(bits(space.activation_weighted_sums(q)), bits(plain(q)));
    }
}

#[test]
fn the_sums_of_every_group_size_have_the_bits_of_the_plain_sums() {
    // The sums run four at a time over supports of different lengths:
    // 1 to 9 kernels leave every remainder of a group, and a policy's
    // goal parameter (active at every tick) sits among the kernels.
    let kinds = ParamKindSet {
        goals: true,
        ..ParamKindSet::WEIGHTS
    };
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    for kernels in 1..=9 {
        let mut space = ParamSpace::new(&small_reach_policy(kernels), kinds).unwrap();
        let ticks = 300 + 37 * usize::from(kernels);
        let activations: Vec<Vec<f64>> = space.activations(ticks).to_vec();
        let q: Vec<f64> = (0..ticks)
            .map(|t| ((t * 7919 % 1009) as f64 - 300.0) * 1e-3)
            .collect();
        let plain: Vec<f64> = activations
            .iter()
            .map(|a| a.iter().zip(&q).map(|(a, q)| a * q).sum())
            .collect();
        assert_eq!(
            bits(space.activation_weighted_sums(&q)),
            bits(plain),
            "{kernels} kernels"
        );
    }
}

#[test]
fn the_feature_noise_sums_have_the_bits_of_the_plain_sums() {
    use firmware_core::Exploration;
    use host_trainer::learn::bookkeeping::rollout_noise;
    let mut space = ParamSpace::new(&small_reach_policy(12), ParamKindSet::WEIGHTS).unwrap();
    let ticks = 700;
    let features: Vec<Vec<f64>> = space.action_features(ticks).to_vec();
    let dof_of = vec![0; features.len()];
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    let exploration = Exploration {
        seed: 3,
        sigma: 1.0,
    };
    let mut cases: Vec<Vec<f32>> = vec![
        // Noise as the core draws it, of both signs.
        (0..ticks)
            .map(|t| ((t * 37 % 101) as f32 - 50.0) * 0.01)
            .collect(),
        // Zero everywhere, of either sign: zero sums whose sign the ticks
        // outside each kernel decide.
        vec![-0.0; ticks],
        vec![0.0; ticks],
        (0..ticks)
            .map(|t| if t < 350 { -0.0 } else { 0.0 })
            .collect(),
    ];
    let mut bad = cases[0].clone();
    bad[699] = f32::NAN;
    cases.push(bad);
    let mut infinite = cases[0].clone();
    infinite[0] = f32::INFINITY;
    cases.push(infinite);
    for recorded in &cases {
        let eps = rollout_noise(exploration, 1, ticks, Some(recorded));
        let plain: Vec<f64> = features
            .iter()
            .map(|phi| {
                phi.iter()
                    .zip(recorded)
                    .map(|(p, &e)| p * f64::from(e))
                    .sum()
            })
            .collect();
        assert_eq!(bits(space.feature_noise_sums(&eps, &dof_of)), bits(plain));
    }
}

#[test]
fn the_feature_noise_sums_of_a_three_dof_policy_read_each_dofs_noise() {
    use firmware_core::Exploration;
    use host_trainer::learn::bookkeeping::rollout_noise;
    let init = host_trainer::tasks::initial_policy(sim_harness::TaskId::BallInCup).unwrap();
    let mut space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let dofs = space.dofs();
    assert_eq!(dofs, 3);
    let ticks = 500;
    let features: Vec<Vec<f64>> = space.action_features(ticks).to_vec();
    let dof_of: Vec<usize> = (0..space.len())
        .map(|i| usize::from(space.index(i).dof))
        .collect();
    let exploration = Exploration {
        seed: 3,
        sigma: 1.0,
    };
    // Dof-innermost noise whose dofs differ in sign and size, and one
    // dof all `−0.0`.
    let recorded: Vec<f32> = (0..ticks * dofs)
        .map(|n| match n % dofs {
            0 => ((n * 37 % 101) as f32 - 50.0) * 0.01,
            1 => -0.0,
            _ => (n % 7) as f32 * 1e-3,
        })
        .collect();
    let eps = rollout_noise(exploration, dofs, ticks, Some(&recorded));
    let plain: Vec<f64> = features
        .iter()
        .zip(&dof_of)
        .map(|(phi, &k)| {
            phi.iter()
                .enumerate()
                .map(|(t, p)| p * f64::from(recorded[t * dofs + k]))
                .sum()
        })
        .collect();
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    assert_eq!(bits(space.feature_noise_sums(&eps, &dof_of)), bits(plain));
    // A dof the noise does not have: zero sums, as the plain ones.
    let beyond = vec![dofs; dof_of.len()];
    let zero: Vec<f64> = features
        .iter()
        .map(|phi| phi.iter().map(|p| p * 0.0).sum())
        .collect();
    assert_eq!(bits(space.feature_noise_sums(&eps, &beyond)), bits(zero));
}

#[test]
fn the_return_an_executor_reports_is_its_rewards_summed_and_every_learner_reads_it_alike() {
    use firmware_core::Exploration;
    use host_trainer::experiment::Executor;

    let task = Benchmark::reach();
    let init = small_reach_policy(10);
    let kinds = ParamKindSet::WEIGHTS;
    for algorithm in Algorithm::ALL {
        let new = || {
            let space = ParamSpace::new(&init, kinds).unwrap();
            let settings = Settings {
                sigma: 2.0,
                ..Settings::default()
            };
            let transform = sim_harness::Task::info(&task).reward_transform;
            AnyLearner::new(algorithm, space, settings, transform, 3).unwrap()
        };
        let (mut summed, mut unsummed) = (new(), new());
        for update in 0..4u64 {
            let batch = summed.ask();
            let feedback = executor(&task, 5).execute(&batch, update * 100).unwrap();
            for f in &feedback {
                let sum: f64 = f.rewards.iter().sum();
                assert_eq!(f.summed.map(f64::to_bits), Some(sum.to_bits()));
                assert_eq!(f.total_return().to_bits(), sum.to_bits());
            }
            // The same rewards with the return left for the learner to sum.
            let bare: Vec<Feedback> = feedback
                .iter()
                .map(|f| Feedback {
                    summed: None,
                    ..f.clone()
                })
                .collect();
            assert_eq!(unsummed.ask().len(), batch.len());
            summed.tell(&feedback).unwrap();
            unsummed.tell(&bare).unwrap();
            // (Not `assert_eq!`: a policy's `Debug` is thousands of zeros.)
            assert!(
                summed.mean() == unsummed.mean(),
                "{algorithm:?}, update {update}"
            );
        }
    }
    // A batch the executor runs across threads reports the same sums.
    let params = sim_harness::optimum::benchmark_params(&task);
    let batch: Vec<host_trainer::learn::Candidate> = (0..6)
        .map(|seed| host_trainer::learn::Candidate {
            params: params.clone().into(),
            exploration: Some(Exploration { seed, sigma: 2.0 }),
        })
        .collect();
    let parallel = SimExecutor {
        parallel: true,
        ..executor(&task, 5)
    };
    for f in parallel.execute(&batch, 0).unwrap() {
        let sum: f64 = f.rewards.iter().sum();
        assert_eq!(f.summed.map(f64::to_bits), Some(sum.to_bits()));
    }
}

#[test]
fn the_noise_an_executor_reports_is_the_noise_a_learner_would_replay() {
    use firmware_core::Exploration;
    use host_trainer::experiment::Executor;
    use host_trainer::learn::bookkeeping::{replay_noise, rollout_noise};
    use host_trainer::learn::Candidate;

    let task = Benchmark::reach();
    let params = sim_harness::optimum::benchmark_params(&task);
    let exploration = Exploration {
        seed: 42,
        sigma: 3.0,
    };
    let candidate = Candidate {
        params: params.clone().into(),
        exploration: Some(exploration),
    };
    let feedback = executor(&task, 5).execute(&[candidate], 0).unwrap();
    let f = &feedback[0];
    let ticks = f.rewards.len();
    let drawn = f
        .exploration_noise
        .as_deref()
        .expect("an in-process rollout reports its noise");
    assert_eq!(drawn.len(), ticks);
    let replayed = replay_noise(exploration, 1, ticks);
    for (t, &d) in drawn.iter().enumerate() {
        assert_eq!(
            f64::from(d).to_bits(),
            replayed.at(t, 0).to_bits(),
            "tick {t}"
        );
    }
    // Reported noise of the wrong length is not trusted: the seed is replayed.
    let short = rollout_noise(exploration, 1, ticks, Some(&drawn[..ticks - 1]));
    assert_eq!(
        short.at(ticks - 1, 0).to_bits(),
        replayed.at(ticks - 1, 0).to_bits()
    );
    // Without exploration there is nothing to report.
    let plain = Candidate {
        params: params.into(),
        exploration: None,
    };
    let feedback = executor(&task, 5).execute(&[plain], 0).unwrap();
    assert!(feedback[0].exploration_noise.is_none());
}

#[test]
fn an_update_that_leaves_the_mean_as_it_was_runs_no_test_rollout() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    /// The reach task, counting the plants its rollouts get.
    struct Counting {
        inner: Benchmark,
        plants: AtomicUsize,
    }
    impl sim_harness::Task for Counting {
        fn layout(&self) -> sim_harness::TaskLayout {
            self.inner.layout()
        }
        fn info(&self) -> sim_harness::TaskInfo {
            self.inner.info()
        }
        fn plant(
            &self,
            rng: &mut rand_chacha::ChaCha8Rng,
            scale: f64,
        ) -> Box<dyn sim_harness::Plant> {
            self.plants.fetch_add(1, Ordering::Relaxed);
            self.inner.plant(rng, scale)
        }
    }
    let task = Counting {
        inner: Benchmark::reach(),
        plants: AtomicUsize::new(0),
    };
    let init = host_trainer::tasks::initial_policy(sim_harness::TaskId::Reach).unwrap();
    let mut config = reach_config(Algorithm::Power, 10, 300, 1);
    // With its fixed σ (the quadratic covariance, tuned on reach, moves the
    // mean after about a third of the updates).
    config.settings.covariance = Covariance::Off;
    let executor = SimExecutor::serial(&task, 0.0, 1);
    let outcome = learn(&task, &init, &config, &executor, None, |_| {}).unwrap();
    let curve = &outcome.curve;
    // A changed score means a changed mean, which was scored anew.
    let changes = curve
        .windows(2)
        .filter(|w| w[0].value != w[1].value)
        .count();
    let plants = task.plants.load(Ordering::Relaxed);
    assert!(plants >= outcome.rollouts + 1 + changes, "{plants}");
    // Most of PoWER's updates keep its mean on reach: far fewer test
    // rollouts than updates.
    assert!(
        plants < outcome.rollouts + curve.len() / 2,
        "{plants} for {} updates",
        curve.len()
    );
}

/// PoWER (without the `AnyLearner` wrapper, so its σ and the success
/// rule's factor can be read) on 10 weights of the small `reach` policy,
/// σ = 2, one rollout per update, told `outcome(offsets from the start)`
/// (its terminal reward and the task's success) for `updates` updates.
fn power_after(
    updates: usize,
    settings: Settings,
    outcome: impl Fn(&[f64]) -> (f64, Option<bool>),
) -> host_trainer::learn::power::Power {
    let init = small_reach_policy(10);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    let start: Vec<f64> = init.dofs[0].weights.iter().map(|&w| f64::from(w)).collect();
    let mut learner =
        host_trainer::learn::power::Power::new(space, settings, RewardTransform::None, 5);
    for _ in 0..updates {
        let batch = learner.ask();
        let feedback: Vec<Feedback> = batch
            .iter()
            .map(|c| {
                let offsets: Vec<f64> = c.params.dofs[0].weights[..10]
                    .iter()
                    .zip(&start)
                    .map(|(&w, s)| f64::from(w) - s)
                    .collect();
                let (reward, success) = outcome(&offsets);
                let mut rewards = vec![0.0; 700];
                rewards[699] = reward;
                Feedback {
                    success,
                    ..Feedback::rewards(rewards)
                }
            })
            .collect();
        learner.tell(&feedback).unwrap();
    }
    learner
}

fn power_settings() -> Settings {
    Settings {
        sigma: 2.0,
        batch: 1,
        memory: 10,
        window: 50,
        adapt_variance: true,
        ..Settings::default()
    }
}

/// A near-binary reward like the ball-in-cup's: 1 inside a ball of radius²
/// `r2` around the start, 0.5 outside, and the task's success inside.
fn plateau(r2: f64) -> impl Fn(&[f64]) -> (f64, Option<bool>) {
    move |d: &[f64]| {
        let inside = d.iter().map(|x| x * x).sum::<f64>() < r2;
        (if inside { 1.0 } else { 0.5 }, Some(inside))
    }
}

#[test]
fn the_new_power_options_are_off_by_default_and_leave_the_settings_json_as_it_was() {
    let s = Settings::default();
    assert_eq!(s.variance_rule, VarianceRule::Pooled);
    assert_eq!(s.success_rule, None);
    assert_eq!(s.sharpness, 0.0);
    let json = serde_json::to_string(&s).unwrap();
    assert_eq!(s.covariance, Covariance::Off);
    for key in ["variance_rule", "success_rule", "sharpness", "covariance"] {
        assert!(!json.contains(key), "{json}");
    }
    // Without them PoWER never scales its σ.
    let learner = power_after(200, power_settings(), plateau(40.0));
    assert_eq!(learner.scale(), 1.0);
}

#[test]
fn the_success_rule_shrinks_the_exploration_once_the_memory_is_all_near_the_best() {
    // About half the draws at σ = 2 land inside (E|ε|² = 40): the memory
    // fills with returns of 1, and each miss after that shrinks σ.
    let rule = SuccessRule {
        target: 0.9,
        ratio: 0.9,
        step: 0.5,
        quorum: 0,
        criterion: SuccessCriterion::Return,
    };
    // σ fixed but for the rule (the pooled adaptation alone would shrink
    // it until nearly every draw lands inside).
    let fixed = Settings {
        adapt_variance: false,
        ..power_settings()
    };
    let settings = Settings {
        success_rule: Some(rule),
        ..fixed
    };
    let learner = power_after(300, settings, plateau(40.0));
    assert!(learner.scale() < 0.7, "{}", learner.scale());
    // On the task's success the same.
    let settings = Settings {
        success_rule: Some(SuccessRule {
            criterion: SuccessCriterion::Task,
            ..rule
        }),
        ..fixed
    };
    let learner = power_after(300, settings, plateau(40.0));
    assert!(learner.scale() < 0.7, "{}", learner.scale());
    // A return that never clusters near the best (a smooth peak far wider
    // than the draws' spread is not: use a steep one) leaves it at 1, as
    // do rollouts whose success the task never reports.
    let steep = |d: &[f64]| ((-d.iter().map(|x| x * x).sum::<f64>()).exp(), None);
    let learner = power_after(
        300,
        Settings {
            success_rule: Some(rule),
            ..fixed
        },
        steep,
    );
    assert_eq!(learner.scale(), 1.0);
    let learner = power_after(
        300,
        Settings {
            success_rule: Some(SuccessRule {
                criterion: SuccessCriterion::Task,
                ..rule
            }),
            ..fixed
        },
        |d: &[f64]| (plateau(40.0)(d).0, None),
    );
    assert_eq!(learner.scale(), 1.0);
}

#[test]
fn the_diagonal_variance_rule_shrinks_the_direction_the_reward_depends_on() {
    // Only the first weight matters: the remembered rollouts are those that
    // explored it least, the others are as drawn.
    let first = |d: &[f64]| ((-d[0] * d[0] / 2.0).exp(), None);
    let diagonal = Settings {
        variance_rule: VarianceRule::Diagonal { prior: 0.0 },
        ..power_settings()
    };
    let learner = power_after(300, diagonal, first);
    let sigma = learner.sigma();
    let rest = sigma[1..].iter().sum::<f64>() / 9.0;
    assert!(sigma[0] < 0.5 * rest, "{sigma:?}");
    // With an overwhelming prior it is the pooled rule.
    let pooled = power_after(100, power_settings(), first);
    let shrunk = power_after(
        100,
        Settings {
            variance_rule: VarianceRule::Diagonal { prior: 1e12 },
            ..power_settings()
        },
        first,
    );
    for (a, b) in pooled.sigma().iter().zip(shrunk.sigma()) {
        assert!((a - b).abs() < 1e-6 * a, "{a} {b}");
    }
}

#[test]
fn sharpness_moves_the_mean_toward_the_best_remembered_rollout() {
    // Two rollouts, returns 1 and 0.5: plain PoWER moves to their
    // return-weighted mean, a sharp one nearly onto the better one.
    let mean_after = |sharpness: f64| {
        let init = small_reach_policy(10);
        let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
        let settings = Settings {
            sigma: 2.0,
            batch: 2,
            memory: 10,
            sharpness,
            ..Settings::default()
        };
        let mut learner =
            host_trainer::learn::power::Power::new(space, settings, RewardTransform::None, 3);
        let batch = learner.ask();
        let w = |k: usize| -> Vec<f64> {
            batch[k].params.dofs[0].weights[..10]
                .iter()
                .map(|&w| f64::from(w))
                .collect()
        };
        let (good, bad) = (w(0), w(1));
        let feedback: Vec<Feedback> = [1.0, 0.5]
            .iter()
            .map(|&r| {
                let mut rewards = vec![0.0; 700];
                rewards[699] = r;
                Feedback::rewards(rewards)
            })
            .collect();
        learner.tell(&feedback).unwrap();
        (learner.theta()[..10].to_vec(), good, bad)
    };
    let (plain, good, bad) = mean_after(0.0);
    for k in 0..10 {
        let expected = (good[k] + 0.5 * bad[k]) / 1.5;
        assert!(
            (plain[k] - expected).abs() < 1e-3,
            "{} {}",
            plain[k],
            expected
        );
    }
    let (sharp, good, _) = mean_after(40.0);
    for k in 0..10 {
        assert!(
            (sharp[k] - good[k]).abs() < 1e-3,
            "{} {}",
            sharp[k],
            good[k]
        );
    }
}

#[test]
fn a_learned_covariance_starts_as_the_diagonal_exploration() {
    // Before anything is learned, Σ = diag(σ²): the same first draws.
    let init = small_reach_policy(10);
    let space = ParamSpace::new(&init, ParamKindSet::WEIGHTS).unwrap();
    for covariance in [
        Covariance::Full {
            rate: 0.01,
            ranked: false,
        },
        Covariance::Shape {
            rate: 0.1,
            ranked: true,
        },
        Covariance::Quadratic,
    ] {
        let settings = Settings {
            sigma: 10.0,
            batch: 3,
            remember_initial: true,
            covariance,
            ..Settings::default()
        };
        settings.check().unwrap();
        let plain = Settings {
            covariance: Covariance::Off,
            ..settings
        };
        let new = |s| {
            host_trainer::learn::power::Power::new(
                space.clone(),
                s,
                RewardTransform::ExpOfReturn,
                7,
            )
        };
        assert_eq!(new(plain).ask(), new(settings).ask(), "{covariance:?}");
    }
    let bad = Settings {
        covariance: Covariance::Full {
            rate: 0.0,
            ranked: false,
        },
        ..Settings::default()
    };
    assert!(bad.check().is_err());
}

#[test]
fn a_learned_covariance_is_deterministic_and_resumes_bit_for_bit() {
    let task = Benchmark::reach();
    let init = small_reach_policy(10);
    for covariance in [
        Covariance::Full {
            rate: 0.01,
            ranked: true,
        },
        Covariance::Quadratic,
    ] {
        let mut config = reach_config(Algorithm::Power, 10, 300, 9);
        config.settings.covariance = covariance;
        let straight = learn(&task, &init, &config, &executor(&task, 9), None, |_| {}).unwrap();
        let again = learn(&task, &init, &config, &executor(&task, 9), None, |_| {}).unwrap();
        assert_eq!(straight.curve, again.curve);
        let dir = std::env::temp_dir().join(format!(
            "ht-ckpt-cov-{}-{}",
            std::process::id(),
            covariance.rate().is_some()
        ));
        // "Kill" the run after its 150th update, once the quadratic model's
        // shape is in use.
        let resumed = killed_and_resumed(&task, &init, &config, &dir, 150);
        assert_eq!(resumed.policy.to_json(), straight.policy.to_json());
        assert_eq!(resumed.curve, straight.curve);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn the_quadratic_covariance_gets_within_one_percent_of_the_reach_optimum() {
    // The return is quadratic in the weights: once the model's shape is in
    // use the search is well conditioned (the fixed σ ends 11 % above).
    let task = Benchmark::reach();
    let init = small_reach_policy(10);
    let optimum = sim_harness::optimum::benchmark_optimum(&task).raw_return;
    let mut config = reach_config(Algorithm::Power, 10, 500, 4);
    config.settings.covariance = Covariance::Quadratic;
    let outcome = learn(&task, &init, &config, &executor(&task, 4), None, |_| {}).unwrap();
    let last = outcome.curve.last().unwrap().value;
    assert!(last > 1.01 * optimum, "{last} against {optimum}");
}

#[test]
fn the_quadratic_covariance_refuses_more_parameters_than_it_can_model() {
    use host_trainer::learn::learner::QUADRATIC_MAX_PARAMETERS;
    let settings = Settings {
        covariance: Covariance::Quadratic,
        ..Settings::default()
    };
    let new = |kernels: usize| {
        let space =
            ParamSpace::new(&small_reach_policy(kernels as u16), ParamKindSet::WEIGHTS).unwrap();
        AnyLearner::new(
            Algorithm::Power,
            space,
            settings,
            RewardTransform::ExpOfReturn,
            1,
        )
    };
    assert!(new(QUADRATIC_MAX_PARAMETERS).is_ok());
    let err = new(QUADRATIC_MAX_PARAMETERS + 1).err().unwrap().to_string();
    assert!(err.contains("at most 100 parameters, here 101"), "{err}");
    assert!(err.contains("5253 coefficients"), "{err}");
    // The other covariances have no such limit.
    let space = ParamSpace::new(&small_reach_policy(120), ParamKindSet::WEIGHTS).unwrap();
    let full = Settings {
        covariance: Covariance::Full {
            rate: 0.01,
            ranked: false,
        },
        ..Settings::default()
    };
    assert!(AnyLearner::new(
        Algorithm::Power,
        space,
        full,
        RewardTransform::ExpOfReturn,
        1
    )
    .is_ok());
}
