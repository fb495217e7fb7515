//! The pieces the ball-in-a-cup pipeline is built from, each checked on its
//! own: perturbation-batch averaging, the diagonal and physical-unit coupling
//! parameters, `ȳ` from the learned motion, the hand-tuned gains, the
//! convergence measure, PoWER remembering its initial policy and the
//! perturbations the coupling learns on.

use std::sync::Mutex;

use firmware_core::{HostPolicy, ParamKind};
use host_trainer::experiment::{Averaging, BatchMean, CurvePoint, Executor, ExperimentError};
use host_trainer::learn::{
    Algorithm, AnyLearner, Candidate, Feedback, Learner, ParamKindSet, ParamSpace, Settings,
};
use host_trainer::pipeline::{converged_after, coupling_task, expected, hand_tuned};
use host_trainer::PolicyFile;
use sim_harness::{rollout, RewardTransform, RolloutOptions};

/// Records the rollout numbers it is asked to run; rewards `[number, 1]`.
struct Recorder(Mutex<Vec<u64>>);

impl Executor for Recorder {
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        let mut seen = self.0.lock().unwrap();
        Ok((0..batch.len() as u64)
            .map(|i| {
                seen.push(first + i);
                Feedback {
                    rewards: vec![(first + i) as f64, 1.0],
                    success: Some((first + i) % 2 == 0),
                    exploration_noise: None,
                    summed: None,
                }
            })
            .collect())
    }
}

fn cup_policy() -> PolicyFile {
    host_trainer::tasks::initial_policy(sim_harness::TaskId::BallInCup).unwrap()
}

#[test]
fn averaging_runs_each_candidate_on_fresh_rollouts_and_averages_per_step() {
    let recorder = Recorder(Mutex::new(Vec::new()));
    let averaging = Averaging {
        inner: &recorder,
        perturbations: 3,
        mean: BatchMean::Arithmetic,
        transform: RewardTransform::None,
    };
    let params = cup_policy().to_params().unwrap();
    let candidate = Candidate {
        params: params.into(),
        exploration: None,
    };
    let feedback = averaging
        .execute(&[candidate.clone(), candidate], 6)
        .unwrap();
    // Rollouts 6..12, each its own number (its own perturbation).
    assert_eq!(*recorder.0.lock().unwrap(), (6..12).collect::<Vec<_>>());
    assert_eq!(feedback.len(), 2);
    assert_eq!(feedback[0].rewards, vec![7.0, 1.0]);
    assert_eq!(feedback[1].rewards, vec![10.0, 1.0]);
    // Success only when every rollout of the candidate succeeded.
    assert_eq!(feedback[0].success, Some(false));
}

/// Rewards `exp(−α d²)` at tick 1 with `d²` = the rollout's number / 10,
/// or nothing at all for rollout 9.
struct Catches;

impl Executor for Catches {
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        Ok((first..first + batch.len() as u64)
            .map(|n| {
                let r = if n == 9 {
                    0.0
                } else {
                    (-(n as f64) / 10.0).exp()
                };
                Feedback::rewards(vec![0.0, r, 0.0])
            })
            .collect())
    }
}

#[test]
fn issue_12_log_domain_batches_score_exp_of_the_mean_squared_distance() {
    let candidate = Candidate {
        params: cup_policy().to_params().unwrap().into(),
        exploration: None,
    };
    let batch = [candidate.clone(), candidate.clone(), candidate];
    let run = |mean, transform| {
        Averaging {
            inner: &Catches,
            perturbations: 3,
            mean,
            transform,
        }
        .execute(&batch, 1)
        .unwrap()
    };
    let log = run(BatchMean::LogDomain, RewardTransform::None);
    // Rollouts 1, 2, 3: exp(−mean d²) = exp(−0.2), at the tick it was earned.
    assert!((log[0].rewards[1] - (-0.2f64).exp()).abs() < 1e-15);
    assert_eq!((log[0].rewards[0], log[0].rewards[2]), (0.0, 0.0));
    let arithmetic = run(BatchMean::Arithmetic, RewardTransform::None);
    let mean = ((-0.1f64).exp() + (-0.2f64).exp() + (-0.3f64).exp()) / 3.0;
    assert!((arithmetic[0].rewards[1] - mean).abs() < 1e-15);
    assert!(log[0].rewards[1] < arithmetic[0].rewards[1]);
    // A rollout that earned nothing (9, in the third candidate) counts as
    // the smallest positive double, exp(−708.4): the candidate's score is
    // exp((−0.7 − 0.8 − 708.4) / 3), not 0.
    let floor = f64::MIN_POSITIVE.ln();
    let expected = ((-0.7 - 0.8 + floor) / 3.0).exp();
    assert!(
        (log[2].rewards[1] / expected - 1.0).abs() < 1e-9,
        "{:?}",
        log[2]
    );
    assert!(log[2].rewards[1] < 1e-100 && arithmetic[2].rewards[1] > 0.1);
    // With returns made positive as exp(R), the rewards' mean is already
    // the log domain's: both means agree.
    assert_eq!(
        run(BatchMean::LogDomain, RewardTransform::ExpOfReturn),
        run(BatchMean::Arithmetic, RewardTransform::ExpOfReturn)
    );
}

#[test]
fn diagonal_coupling_selects_same_axis_gains_and_physical_units_scale_them() {
    let coupled = expected::couple_to_own_motion(&coupling_task(), &cup_policy(), 13).unwrap();
    let full = ParamSpace::new(&coupled, ParamKindSet::parse("coupling").unwrap()).unwrap();
    let diagonal = ParamSpace::new(
        &coupled,
        ParamKindSet::parse("coupling,diagonal,physical").unwrap(),
    )
    .unwrap();
    assert_eq!(full.len(), 2 * 3 * 13 * 3);
    assert_eq!(diagonal.len(), 2 * 3 * 13);
    let tau = f64::from(coupled.constants.tau);
    for i in 0..diagonal.len() {
        let index = diagonal.index(i);
        assert_eq!(index.dof, index.ext);
        let d = &coupled.dofs[usize::from(index.dof)];
        let s = f64::from(d.goal - d.start + d.amplitude).abs();
        let unit = 1.0 / (tau * tau * s);
        let expected = match index.kind {
            ParamKind::Kappa => unit,
            ParamKind::Delta => unit * host_trainer::learn::space::VELOCITY_GAIN_TIME,
            other => panic!("{other:?} is not a coupling gain"),
        };
        assert!((diagonal.unit(i) - expected).abs() < 1e-9 * expected);
        assert_eq!(full.unit(0), 1.0, "raw units without `physical`");
    }
}

#[test]
fn the_still_axis_gets_a_forcing_scale_so_coupling_can_move_it() {
    // The bundled swing never moves the cup in y; imitation still gives it
    // |s| = MIN_FORCING_SCALE, or no gain could ever move the cup sideways.
    let policy = cup_policy();
    let y = &policy.dofs[1];
    assert_eq!(y.goal - y.start, 0.0);
    assert_eq!(
        f64::from(y.amplitude),
        host_trainer::imitation::MIN_FORCING_SCALE as f32 as f64
    );
}

#[test]
fn zero_gains_keep_the_learned_motion_and_expected_state_tracks_the_ball() {
    let task = coupling_task();
    let policy = cup_policy();
    let coupled = expected::couple_to_own_motion(&task, &policy, 13).unwrap();
    assert_eq!(coupled.dofs, policy.dofs);
    let run = |p: &PolicyFile| {
        let mut core: HostPolicy = p.to_policy().unwrap();
        let options = RolloutOptions {
            record: true,
            ..RolloutOptions::default()
        };
        rollout(&task, &mut core, &options).unwrap().trace.unwrap()
    };
    let (plain, with_expected) = (run(&policy), run(&coupled));
    for axis in ["cup_x", "cup_y", "cup_z"] {
        assert_eq!(plain.column(axis), with_expected.column(axis), "{axis}");
    }
    // ȳ follows the ball relative to the cup of that rollout.
    let mut core: HostPolicy = coupled.to_policy().unwrap();
    let truth = plain.column("ext0").unwrap();
    let mut worst: f64 = 0.0;
    for &x in &truth {
        worst = worst.max((f64::from(core.expected_external().position[0]) - x).abs());
        core.tick(None);
    }
    assert!(worst < 0.02, "ȳ_x is {worst} m off the ball's x");
}

#[test]
fn hand_tuned_gains_become_kappa_and_delta_of_the_horizontal_axes() {
    let coupled = expected::couple_to_own_motion(&coupling_task(), &cup_policy(), 13).unwrap();
    let structure = hand_tuned::structure(&coupling_task(), &coupled).unwrap();
    let tuned = hand_tuned::with_gains(&coupled, &structure, 25.0, 5.0).unwrap();
    let tau = f64::from(coupled.constants.tau);
    for dof in 0..3 {
        let d = &coupled.dofs[dof];
        let s = f64::from(d.goal - d.start + d.amplitude);
        for j in 0..13 {
            for e in 0..3 {
                let (k, dl) = (tuned.kappa[dof][j][e], tuned.delta[dof][j][e]);
                if dof < 2 && e == dof {
                    assert!((f64::from(k) - 25.0 / (tau * tau * s)).abs() < 1e-2);
                    assert!((f64::from(dl) - 5.0 / (tau * tau * s)).abs() < 1e-2);
                } else {
                    assert_eq!((k, dl), (0.0, 0.0));
                }
            }
        }
    }
}

#[test]
fn joint_space_hand_tuned_gains_go_through_the_wam_jacobian() {
    let task = sim_harness::tasks::ball_in_cup::BallInCup::joint();
    let policy = host_trainer::tasks::initial_policy(sim_harness::TaskId::BallInCupJoint).unwrap();
    let coupled = expected::couple_to_own_motion(&task, &policy, 13).unwrap();
    let structure = hand_tuned::structure(&task, &coupled).unwrap();
    assert_eq!(structure.gains.len(), 7);
    let all: Vec<f64> = structure
        .gains
        .iter()
        .flatten()
        .flatten()
        .copied()
        .collect();
    assert!(all.iter().all(|g| g.is_finite()));
    // Moving the cup sideways takes several joints, and some of them a lot.
    assert!(all.iter().filter(|g| g.abs() > 0.1).count() > 13);
    let tuned = hand_tuned::with_gains(&coupled, &structure, 25.0, 5.0).unwrap();
    assert!(tuned.to_policy().is_ok());
    assert!(
        tuned.kappa.iter().flatten().all(|gains| gains[2] == 0.0),
        "no vertical coupling"
    );
}

fn point(rollout: usize, value: f64) -> CurvePoint {
    CurvePoint {
        rollout,
        value,
        success: None,
        success_rate: None,
    }
}

#[test]
fn convergence_is_reaching_and_keeping_the_final_level() {
    let curve: Vec<CurvePoint> = [0.1, 0.5, 0.96, 0.8, 0.97, 1.0, 0.99, 1.0, 1.0, 1.0]
        .iter()
        .enumerate()
        .map(|(i, &v)| point(10 * (i + 1), v))
        .collect();
    // 0.96 at 30 is within 5 % of the final 1.0 but 0.8 follows: not yet.
    assert_eq!(converged_after(&curve), Some(50));
    assert_eq!(converged_after(&[point(5, 0.0), point(10, 0.0)]), None);
}

#[test]
fn power_can_run_its_initial_policy_first_and_keep_it() {
    let policy = cup_policy();
    let space = ParamSpace::new(&policy, ParamKindSet::WEIGHTS).unwrap();
    let theta = space.initial();
    let settings = Settings {
        sigma: 10.0,
        batch: 1,
        remember_initial: true,
        ..Settings::default()
    };
    let mut learner =
        AnyLearner::new(Algorithm::Power, space, settings, RewardTransform::None, 1).unwrap();
    let first = learner.ask();
    assert_eq!(first.len(), 2, "the initial policy, then one explored");
    let mut rewards = vec![0.0; 801];
    rewards[700] = 1.0;
    // The unexplored initial policy earns everything, the explored one nothing:
    // the mean stays where it was.
    learner
        .tell(&[
            Feedback::rewards(rewards),
            Feedback::rewards(vec![0.0; 801]),
        ])
        .unwrap();
    let mean = learner.mean();
    let again = ParamSpace::new(&policy, ParamKindSet::WEIGHTS).unwrap();
    let back: Vec<f64> = (0..again.len())
        .map(|i| f64::from(mean.get(again.index(i)).unwrap()))
        .collect();
    assert_eq!(back, theta);
    assert_eq!(learner.ask().len(), 1, "later batches are the usual size");
}

#[test]
fn parameter_space_learners_explore_coupling_gains_in_physical_units() {
    let coupled = expected::couple_to_own_motion(&coupling_task(), &cup_policy(), 13).unwrap();
    let kinds = ParamKindSet::parse("kappa,diagonal,physical").unwrap();
    let scale = |dof: usize| {
        let d = &coupled.dofs[dof];
        f64::from(d.goal - d.start + d.amplitude).abs()
    };
    // Units go as 1/s: the cup's x (s = 0.1) explores 6 times wider than z (s = 0.6).
    let expected_ratio = scale(2) / scale(0);
    for algorithm in [Algorithm::Power, Algorithm::Pibb, Algorithm::Fdg] {
        let space = ParamSpace::new(&coupled, kinds).unwrap();
        let dofs: Vec<u8> = (0..space.len()).map(|i| space.index(i).dof).collect();
        let settings = Settings {
            sigma: 1.0,
            batch: 200,
            ..Settings::default()
        };
        let mut learner =
            AnyLearner::new(algorithm, space, settings, RewardTransform::None, 5).unwrap();
        // `kappa[kernel][ext][dof]` of the core's parameters.
        let mut spread = |dof: u8| {
            let candidates = learner.ask();
            let mut sum = 0.0;
            let mut n = 0.0;
            for c in &candidates {
                for gains in c.params.kappa.iter().take(13) {
                    sum += f64::from(gains[usize::from(dof)][usize::from(dof)]).abs();
                    n += 1.0;
                }
            }
            sum / n
        };
        assert!(dofs.contains(&0) && dofs.contains(&2));
        let ratio = spread(0) / spread(2);
        assert!(
            (ratio / expected_ratio - 1.0).abs() < 0.15,
            "{}: x explores {ratio:.2} times wider than z, expected {expected_ratio:.2}",
            algorithm.name()
        );
    }
}

#[test]
fn the_coupling_learns_and_the_hand_tuned_gains_are_picked_on_the_theses_perturbations() {
    use host_trainer::learn::tuning::COUPLING_TRAINING_SCALE;
    use host_trainer::pipeline::PipelineConfig;
    for config in [PipelineConfig::cartesian(1), PipelineConfig::joint(1)] {
        let coupling = config.coupling.unwrap();
        assert_eq!(coupling.training_scale, COUPLING_TRAINING_SCALE);
        // The baseline stays the thesis's: gains that cope with small
        // perturbations.
        assert_eq!(coupling.hand_tuning_scale, 1.0);
        // Both learn from zero gains, as imitation leaves them (§3.4).
        assert!(!coupling.from_hand_tuned);
    }
    // The joint-space task learns Cartesian gains through the arm's
    // Jacobian; learned one by one, its gains start from the hand-tuned ones.
    use host_trainer::pipeline::config::CouplingConfig;
    assert!(CouplingConfig::joint().cartesian_gains);
    assert!(!CouplingConfig::joint().diagonal);
    let every = CouplingConfig::joint_every_gain();
    assert!(!every.cartesian_gains && !every.diagonal && every.from_hand_tuned);
    // The joint-space stage's result is its best-scored mean, as swept on
    // the tuning seeds; the Cartesian stage (a tie) and every gain on its
    // own (not swept with it) keep the last mean.
    assert!(CouplingConfig::joint().keep_best_scored);
    assert!(!CouplingConfig::default().keep_best_scored);
    assert!(!every.keep_best_scored);
}

/// The joint-space task's coupled policy (2 coupling kernels) and its
/// Jacobian structure along the imitated motion.
fn joint_coupled() -> (PolicyFile, host_trainer::learn::GainMap) {
    let task = sim_harness::tasks::ball_in_cup::BallInCup::joint();
    let policy = host_trainer::tasks::initial_policy(sim_harness::TaskId::BallInCupJoint).unwrap();
    let coupled = expected::couple_to_own_motion(&task, &policy, 2).unwrap();
    let map = hand_tuned::structure(&task, &coupled).unwrap();
    (coupled, map)
}

#[test]
fn joint_space_gains_learned_as_cartesian_ones_move_every_joint_along_the_jacobian() {
    use firmware_core::ParamIndex;
    let (coupled, map) = joint_coupled();
    let space =
        ParamSpace::through(&coupled, ParamKindSet::parse("coupling").unwrap(), &map).unwrap();
    // κ and δ, of x, y, z, around 2 kernels: 12 instead of 84.
    assert_eq!(space.len(), 2 * 3 * 2);
    assert!(space.initial().iter().all(|&g| g == 0.0));
    let base = coupled.to_params().unwrap();
    assert_eq!(
        space.params(&space.initial()),
        base,
        "θ = 0 is the base policy"
    );
    for i in 0..space.len() {
        let index = space.index(i);
        let want = match index.kind {
            ParamKind::Kappa => 1.0,
            ParamKind::Delta => host_trainer::learn::space::VELOCITY_GAIN_TIME,
            other => panic!("{other:?} is not a coupling gain"),
        };
        assert_eq!(
            space.unit(i),
            want,
            "already in units of the cup's acceleration"
        );
    }
    // The hand-tuned PD is the point of this space with the horizontal
    // gains K_p and K_d around every kernel and no vertical ones.
    let (kp, kd) = (25.0, 5.0);
    let theta: Vec<f64> = (0..space.len())
        .map(|i| {
            let index = space.index(i);
            match (index.kind, index.ext) {
                (_, 2) => 0.0,
                (ParamKind::Kappa, _) => kp,
                _ => kd,
            }
        })
        .collect();
    let mapped = space.params(&theta);
    let tuned = hand_tuned::with_gains(&coupled, &map, kp, kd)
        .unwrap()
        .to_params()
        .unwrap();
    let mut moved = 0;
    for kind in [ParamKind::Kappa, ParamKind::Delta] {
        for dof in 0..7u8 {
            for kernel in 0..2u16 {
                for ext in 0..3u8 {
                    let at = ParamIndex {
                        kind,
                        dof,
                        kernel,
                        ext,
                    };
                    let (a, b) = (mapped.get(at).unwrap(), tuned.get(at).unwrap());
                    assert!((a - b).abs() <= 1e-6 * b.abs(), "{at:?}: {a} against {b}");
                    moved += usize::from(a != 0.0);
                }
            }
        }
    }
    assert!(
        moved > 2 * 2 * 2 * 3,
        "one Cartesian gain moves several joints: {moved}"
    );
    // What the rest of the policy holds is the base's.
    assert_eq!(mapped.dofs, base.dofs);
    // A checkpoint keeps the mapping.
    let again: ParamSpace = serde_json::from_str(&serde_json::to_string(&space).unwrap()).unwrap();
    assert_eq!(again, space);
    assert_eq!(again.params(&theta), mapped);
}

#[test]
fn a_gain_map_of_another_shape_or_not_finite_is_refused() {
    use host_trainer::learn::{GainMap, SpaceError};
    let (coupled, map) = joint_coupled();
    let kinds = ParamKindSet::parse("coupling").unwrap();
    let short = GainMap::per_kernel(map.gains[..6].to_vec());
    assert!(matches!(
        ParamSpace::through(&coupled, kinds, &short),
        Err(SpaceError::Shape {
            map_dofs: 6,
            dofs: 7,
            ..
        })
    ));
    let mut three_kernels = map.clone();
    for row in &mut three_kernels.gains {
        row.push([0.0; 3]);
    }
    assert!(matches!(
        ParamSpace::through(&coupled, kinds, &three_kernels),
        Err(SpaceError::Shape { kernels: 2, .. })
    ));
    for learned in [0, 3] {
        let spans = GainMap {
            learned: Some(learned),
            ..map.clone()
        };
        assert!(matches!(
            ParamSpace::through(&coupled, kinds, &spans),
            Err(SpaceError::Learned { kernels: 2, .. })
        ));
    }
    let mut nan = map;
    nan.gains[3][1][2] = f64::NAN;
    assert!(matches!(
        ParamSpace::through(&coupled, kinds, &nan),
        Err(SpaceError::NotFinite { dof: 3, kernel: 1 })
    ));
}

#[test]
fn a_learned_gain_spans_a_run_of_coupling_kernels_each_along_its_own_jacobian() {
    use firmware_core::ParamIndex;
    let task = sim_harness::tasks::ball_in_cup::BallInCup::joint();
    let policy = host_trainer::tasks::initial_policy(sim_harness::TaskId::BallInCupJoint).unwrap();
    let coupled = expected::couple_to_own_motion(&task, &policy, 5).unwrap();
    let per_kernel = hand_tuned::structure(&task, &coupled).unwrap();
    let kinds = ParamKindSet::parse("coupling").unwrap();
    let map = host_trainer::learn::GainMap {
        learned: Some(2),
        ..per_kernel.clone()
    };
    let mut space = ParamSpace::through(&coupled, kinds, &map).unwrap();
    let mut fine = ParamSpace::through(&coupled, kinds, &per_kernel).unwrap();
    // κ and δ of x, y, z, over 2 runs of the 5 kernels (0–2 and 3–4).
    assert_eq!(space.len(), 2 * 3 * 2);
    assert_eq!(fine.len(), 2 * 3 * 5);
    assert_eq!(space.params(&space.initial()), coupled.to_params().unwrap());
    // One learned gain is the per-kernel space's gains of its run, all at
    // the same value: the same joint gains to the bit.
    let runs = 2;
    for i in 0..space.len() {
        let index = space.index(i);
        let mut theta = vec![0.0; space.len()];
        theta[i] = 7.5;
        let mut same = vec![0.0; fine.len()];
        for (j, slot) in same.iter_mut().enumerate() {
            let f = fine.index(j);
            let run = usize::from(f.kernel) * runs / 5;
            if f.kind == index.kind && f.ext == index.ext && run == usize::from(index.kernel) {
                *slot = 7.5;
            }
        }
        assert_eq!(space.params(&theta), fine.params(&same), "parameter {i}");
        let moved = space.params(&theta);
        let kernels_moved: std::collections::BTreeSet<u16> = (0..5u16)
            .filter(|&kernel| {
                (0..7u8).any(|dof| {
                    let at = ParamIndex {
                        kind: index.kind,
                        dof,
                        kernel,
                        ext: index.ext,
                    };
                    moved.get(at) != coupled.to_params().unwrap().get(at)
                })
            })
            .collect();
        let want: Vec<u16> = if index.kernel == 0 {
            vec![0, 1, 2]
        } else {
            vec![3, 4]
        };
        assert_eq!(kernels_moved.into_iter().collect::<Vec<_>>(), want);
    }
    // PoWER weights a learned gain by the activations of its run's kernels.
    let ticks = 400;
    let a = space.activations(ticks).to_vec();
    let f = fine.activations(ticks).to_vec();
    for (i, row) in a.iter().enumerate() {
        let index = space.index(i);
        for t in 0..ticks {
            let want: f64 = (0..fine.len())
                .filter(|&j| {
                    let g = fine.index(j);
                    g.kind == index.kind
                        && g.ext == index.ext
                        && usize::from(g.kernel) * runs / 5 == usize::from(index.kernel)
                })
                .map(|j| f[j][t])
                .sum();
            assert!((row[t] - want).abs() <= 1e-12, "parameter {i}, tick {t}");
        }
    }
    // A checkpoint keeps the runs.
    let again: ParamSpace = serde_json::from_str(&serde_json::to_string(&space).unwrap()).unwrap();
    assert_eq!(again, space);
}
