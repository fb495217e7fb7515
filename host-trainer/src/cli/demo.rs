//! `host-trainer demo`: the ball-in-a-cup pipeline end to end over many
//! runs, the swing-up, and every figure and file of it.

use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::Result;
use host_trainer::learn::tuning;
use host_trainer::pipeline::config::CouplingConfig;
use host_trainer::pipeline::{self, PipelineConfig};
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::TaskId;

use super::io::{progress_bar, say};
use super::values;

pub const HELP: &str = "Examples:
  host-trainer demo                      # 10 runs of each task on the realistic WAM, figures and table in out/demo
  host-trainer demo --runs 20            # the README's 20-run table (about 2 minutes on 2 cores)
  host-trainer demo --tracking ideal --vision-latency 0   # the cup moving exactly as commanded, the ball seen at once
  host-trainer demo --quick              # the Cartesian task only
  host-trainer demo --runs 3 --seed 7 -o out/seven

Imitates the bundled swing, learns its shape with PoWER until the ball goes in, fits the
expected ball motion to the learned swing, learns the coupling gains on perturbed initial states
and evaluates no, hand-tuned and learned coupling on perturbations never seen in training.
Writes to DIR: the policies, learning curves (CSV, SVG, PNG), trajectories with and without
coupling under one perturbation, an animated replay (HTML), the swing-up end to end,
summary.md with the table of results, and per task runs.csv with each run's figures.";

/// Rollouts of the swing-up's PoWER in the demo (its tuning budget, docs/tuning.md).
const SWING_UP_ROLLOUTS: usize = 300;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory.
    #[arg(short, long, default_value = "out/demo", value_name = "DIR")]
    output: PathBuf,
    /// The Cartesian ball-in-a-cup only (no joint-space task, no swing-up).
    #[arg(long)]
    quick: bool,
    /// Independent runs for the table (the policies and trajectories come
    /// from the first; the learning curves are over all). 10 keep the demo
    /// within two minutes on two cores on the realistic plant.
    #[arg(long, default_value_t = 10, value_parser = values::AT_LEAST_ONE)]
    runs: usize,
    /// Seed of everything.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Rollouts of the coupling stage (every perturbation counted).
    #[arg(long, value_name = "N")]
    coupling_rollouts: Option<usize>,
    /// Perturbations each coupling candidate's reward is averaged over.
    #[arg(long, value_parser = values::AT_LEAST_ONE, value_name = "K")]
    perturbation_batch: Option<usize>,
    /// PoWER's exploration σ on the coupling gains.
    #[arg(long, value_parser = values::POSITIVE, value_name = "SIGMA")]
    coupling_sigma: Option<f64>,
    /// Coupling kernels per dof (13 in §4.5).
    #[arg(long, value_parser = values::coupling_kernels, value_name = "N")]
    coupling_kernels: Option<u16>,
    /// With `--joint-coupling cartesian`: learned Cartesian gains per axis
    /// and kind, each spanning a run of the coupling kernels (default: one
    /// per coupling kernel).
    #[arg(long, value_parser = values::learned_kernels, value_name = "N")]
    learned_kernels: Option<u16>,
    /// Learn every coupling gain on the Cartesian task too, not only x→x,
    /// y→y, z→z (the joint-space task always learns every gain).
    #[arg(long)]
    full_coupling: bool,
    /// Reward scaling α of the coupling stage (eq. 4.18; 10000 in §4.5).
    #[arg(long, value_parser = values::POSITIVE, value_name = "A")]
    coupling_alpha: Option<f64>,
    /// Where the coupling's learning starts: `zero` (κ = δ = 0, as imitation
    /// leaves them; the default, but with `--joint-coupling every-gain`) or
    /// `hand-tuned` (the hand-tuned gains).
    #[arg(long, value_enum, value_name = "START")]
    coupling_start: Option<CouplingStart>,
    /// What the joint-space coupling stage learns: `cartesian` (the
    /// Cartesian same-axis gains x→x, y→y, z→z, carried to the seven joints
    /// through the WAM's Jacobian along the learned motion; from zero gains)
    /// or `every-gain` (each gain from the ball's three axes to the seven
    /// joints on its own; from the hand-tuned gains, with its own σ and
    /// memory). The other coupling options apply on top.
    #[arg(long, value_enum, default_value_t = JointCoupling::Cartesian, value_name = "GAINS")]
    joint_coupling: JointCoupling,
    /// How a coupling candidate's perturbations are averaged: `log-domain`
    /// (`exp(−α · mean d²)`) or `arithmetic` (the mean of `exp(−α d²)`).
    #[arg(long, value_parser = values::batch_mean, value_name = "MEAN")]
    batch_mean: Option<host_trainer::experiment::BatchMean>,
    /// Rollouts between the coupling's learning-curve scores (1: after
    /// every update; the Cartesian stage's default, 30 joint-space).
    #[arg(long, value_parser = values::AT_LEAST_ONE, value_name = "N")]
    coupling_score_every: Option<usize>,
    /// PoWER on the gains: best rollouts each update reuses.
    #[arg(long, value_parser = values::AT_LEAST_ONE, value_name = "N")]
    coupling_memory: Option<usize>,
    /// PoWER on the gains: forget rollouts older than the last N (0: never).
    #[arg(long, value_name = "N")]
    coupling_window: Option<usize>,
    /// PoWER on the gains: adapt the exploration variance.
    #[arg(long, value_name = "BOOL")]
    coupling_adapt_variance: Option<bool>,
    /// The coupling stage's result is the mean that scored best on its
    /// learning curve (its own test states, not the evaluation's) instead of
    /// the last mean (the joint-space stage's default; `false` there keeps
    /// the last).
    #[arg(long, value_name = "BOOL")]
    coupling_keep_best: Option<bool>,
    /// PoWER's exploration σ on the shape weights.
    #[arg(long, value_parser = values::POSITIVE, value_name = "SIGMA")]
    shape_sigma: Option<f64>,
    /// PoWER on the shape: best rollouts each update reuses.
    #[arg(long, value_parser = values::AT_LEAST_ONE, value_name = "N")]
    shape_memory: Option<usize>,
    /// PoWER on the shape: forget rollouts older than the last N (0: never).
    #[arg(long, value_name = "N")]
    shape_window: Option<usize>,
    /// PoWER on the shape: adapt the exploration variance.
    #[arg(long, value_name = "BOOL")]
    shape_adapt_variance: Option<bool>,
    /// PoWER on the shape: shrink the exploration once the swing succeeds
    /// (the success rule, `learn --success-rule`).
    #[arg(long, value_name = "BOOL")]
    shape_success_rule: Option<bool>,
    /// The ball-in-cup plant: `realistic` (the WAM's controller and
    /// rigid-body dynamics at 1 kHz) or `ideal` (the cup moves exactly as
    /// commanded). Default: realistic.
    #[arg(long, value_parser = values::tracking, value_name = "PLANT")]
    tracking: Option<Tracking>,
    /// Vision: delay from a 200 Hz sample of the ball to its use, seconds,
    /// in every stage's rollouts, the hand tuning and the evaluations (a
    /// real camera's is one or two samples, 0.005–0.01; 0: none).
    #[arg(long, default_value_t = host_trainer::pipeline::config::CAMERA_LATENCY, value_parser = values::NON_NEGATIVE, value_name = "S")]
    vision_latency: f64,
    /// Scale of the ball's perturbations the coupling learns on, in units
    /// of §4.5's σ ("according to the desired stability region").
    #[arg(long, default_value_t = host_trainer::learn::tuning::COUPLING_TRAINING_SCALE, value_parser = values::POSITIVE, value_name = "S")]
    coupling_training_scale: f64,
    /// Scale of the perturbations the hand-tuned gains are picked on, in
    /// units of §4.5's σ.
    #[arg(long, default_value_t = 1.0, value_parser = values::POSITIVE, value_name = "S")]
    hand_tuning_scale: f64,
}

/// What the joint-space coupling stage learns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum JointCoupling {
    /// Cartesian same-axis gains through the arm's Jacobian.
    Cartesian,
    /// Every gain from the ball's axes to the joints.
    EveryGain,
}

/// Where the coupling stage's learning starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum CouplingStart {
    /// κ = δ = 0, as imitation leaves them.
    Zero,
    /// The hand-tuned gains.
    HandTuned,
}

impl Args {
    /// `config` with this command line's overrides of the coupling stage.
    fn adjust(&self, mut config: PipelineConfig) -> PipelineConfig {
        config.tracking = self.tracking.unwrap_or(config.tracking);
        config.vision_latency = self.vision_latency;
        config.shape_sigma = self.shape_sigma.unwrap_or(config.shape_sigma);
        let p = &mut config.shape_power;
        p.memory = self.shape_memory.unwrap_or(p.memory);
        p.window = self.shape_window.unwrap_or(p.window);
        p.adapt_variance = self.shape_adapt_variance.unwrap_or(p.adapt_variance);
        match self.shape_success_rule {
            Some(false) => p.success_rule = None,
            Some(true) => {
                p.success_rule = p.success_rule.or(Some(tuning::SHAPE_SUCCESS_RULE));
            }
            None => {}
        }
        if config.task == TaskId::BallInCupJoint && self.joint_coupling == JointCoupling::EveryGain
        {
            if let Some(c) = config.coupling.as_mut() {
                *c = CouplingConfig::joint_every_gain();
            }
        }
        if let Some(c) = config.coupling.as_mut() {
            c.batch_mean = self.batch_mean.unwrap_or(c.batch_mean);
            c.kernels = self.coupling_kernels.unwrap_or(c.kernels);
            c.learned_kernels = self.learned_kernels.or(c.learned_kernels);
            c.power.memory = self.coupling_memory.unwrap_or(c.power.memory);
            c.power.window = self.coupling_window.unwrap_or(c.power.window);
            c.power.adapt_variance = self
                .coupling_adapt_variance
                .unwrap_or(c.power.adapt_variance);
            c.rollouts = self.coupling_rollouts.unwrap_or(c.rollouts);
            c.keep_best_scored = self.coupling_keep_best.unwrap_or(c.keep_best_scored);
            c.score_every = self.coupling_score_every.unwrap_or(c.score_every);
            c.perturbation_batch = self.perturbation_batch.unwrap_or(c.perturbation_batch);
            c.sigma = self.coupling_sigma.unwrap_or(c.sigma);
            // Only a request for every gain overrides the task's choice: the
            // joint-space task learns them all already, and an unconditional
            // `diagonal = true` left it the three gains x→joint 1, y→joint 2,
            // z→joint 3, which mean nothing for an arm.
            if self.full_coupling {
                c.diagonal = false;
            }
            if let Some(start) = self.coupling_start {
                c.from_hand_tuned = start == CouplingStart::HandTuned;
            }
            c.alpha = self.coupling_alpha.unwrap_or(c.alpha);
            c.training_scale = self.coupling_training_scale;
            c.hand_tuning_scale = self.hand_tuning_scale;
        }
        config
    }
}

/// Progress bars per pipeline stage, shared by the parallel runs.
struct StageBars {
    bars: indicatif::MultiProgress,
    stages: Mutex<Vec<(String, indicatif::ProgressBar)>>,
    runs: usize,
}

impl pipeline::Progress for StageBars {
    fn advance(&self, stage: &str, rollouts: usize, total: usize) {
        let Ok(mut stages) = self.stages.lock() else {
            return;
        };
        if !stages.iter().any(|(s, _)| *s == stage) {
            let bar = self.bars.add(progress_bar(
                (total * self.runs) as u64,
                &format!("rollouts: {stage}"),
            ));
            stages.push((stage.to_string(), bar));
        }
        if let Some((_, bar)) = stages.iter().find(|(s, _)| *s == stage) {
            bar.inc(rollouts as u64);
        }
    }
}

impl StageBars {
    fn finish(&self) {
        if let Ok(stages) = self.stages.lock() {
            for (_, bar) in stages.iter() {
                bar.finish_and_clear();
            }
        }
    }
}

pub fn run(args: &Args) -> Result<()> {
    let start = std::time::Instant::now();
    let bars = StageBars {
        bars: indicatif::MultiProgress::new(),
        stages: Mutex::new(Vec::new()),
        runs: args.runs,
    };
    let adjust = |config| args.adjust(config);
    let study = pipeline::study::study(args.runs, args.seed, !args.quick, &adjust, &bars)?;
    let swing = if args.quick {
        None
    } else {
        Some(pipeline::swing_up::run(
            args.seed,
            SWING_UP_ROLLOUTS,
            &bars,
        )?)
    };
    bars.finish();
    let written = host_trainer::report::artifacts::write(&study, swing.as_ref(), &args.output)?;
    let table = study.table();
    say!("{}", pipeline::study::markdown(&table));
    let camera = if args.vision_latency > 0.0 {
        format!(", vision {} ms late", args.vision_latency * 1000.0)
    } else {
        String::new()
    };
    say!(
        "{} run(s) on the {} plant{camera} in {:.1} s; wrote {} files to {}",
        args.runs,
        args.tracking.unwrap_or_default(),
        start.elapsed().as_secs_f64(),
        written,
        args.output.display()
    );
    Ok(())
}
