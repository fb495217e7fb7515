//! `host-trainer learn`: one learning run on a simulated task, in process or
//! over a CAN bus, resumable from a checkpoint.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use host_trainer::can::BusExecutor;
use host_trainer::experiment::{
    curve_csv, learn, rollouts_csv, BatchMean, Executor, LearnConfig, LearnOutcome, SimExecutor,
    TestSet,
};
use host_trainer::learn::{
    tuning, Algorithm, Baseline, Covariance, ParamKindSet, ParamSpace, Settings, SuccessCriterion,
    SuccessRule, VarianceRule,
};
use host_trainer::PolicyFile;
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{Task, TaskId, VisionModel};

use super::io::{progress_bar, read_policy, say, write};
use super::values::{self, Transport};

pub const HELP: &str = "Example:
  host-trainer learn --task reach --algo power --rollouts 1000 --seed 1 -o out/reach/learned.json

Writes the learned policy and, next to it, curve.csv (rollout,return,success,success_rate): the return of the
mean policy without exploration after every update, and rollouts.csv (rollout,return,success): every
exploratory rollout. With --keep-best the policy written is the mean that scored best on that curve, not
the last one. With --checkpoint DIR the run can be killed
and rerun with the same arguments: it resumes and ends with the same policy, bit for bit.";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: TaskId,
    /// Learner: power, enac, vpg, fdg, rwr, cmaes or pibb.
    #[arg(long, value_parser = values::algorithm, value_name = "NAME")]
    algo: Algorithm,
    /// Initial policy (default: the task's own, see the README).
    #[arg(long, value_name = "FILE")]
    init: Option<PathBuf>,
    /// Rollouts to run.
    #[arg(long, value_name = "N")]
    rollouts: usize,
    /// Seed of the learner and of the simulated environment.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Parameters to adapt: weights, goals, amplitudes, kappa, delta, coupling (comma-separated).
    #[arg(long, default_value = "weights", value_parser = values::kinds, value_name = "KINDS")]
    params: ParamKindSet,
    /// Multiple of the task's initial-state perturbation during training.
    #[arg(long, default_value_t = 0.0, value_parser = values::NON_NEGATIVE, value_name = "X")]
    perturbation_scale: f64,
    /// Rollouts per candidate, each on a freshly drawn perturbation, whose
    /// rewards are averaged (§3.4); --rollouts counts every one.
    #[arg(long, default_value_t = 1, value_parser = values::AT_LEAST_ONE, value_name = "K")]
    perturbation_batch: usize,
    /// How a candidate's --perturbation-batch rollouts combine:
    /// `log-domain` (the mean of the logarithms of the positive returns, for
    /// the ball-in-cup `exp(−α · mean d²)`) or `arithmetic`.
    #[arg(long, default_value = "log-domain", value_parser = values::batch_mean, value_name = "MEAN")]
    batch_mean: BatchMean,
    /// Score the learning curve on this many fixed perturbed initial states
    /// (at --test-scale) instead of the nominal one.
    #[arg(long, default_value_t = 1, value_parser = values::AT_LEAST_ONE, value_name = "N")]
    test_trials: usize,
    /// Perturbation scale of the learning curve's test states.
    #[arg(long, default_value_t = 0.0, value_parser = values::NON_NEGATIVE, value_name = "X")]
    test_scale: f64,
    /// Override the tuned exploration sigma.
    #[arg(long)]
    sigma: Option<f64>,
    /// Override the tuned learning rate.
    #[arg(long)]
    learning_rate: Option<f64>,
    /// Override the tuned rollouts per update.
    #[arg(long)]
    batch: Option<usize>,
    /// PoWER: adapt the exploration variance from the best rollouts (overrides the table).
    #[arg(long)]
    adapt_variance: Option<bool>,
    /// VPG: scale each parameter's step by the inverse of its Fisher
    /// information (overrides the table).
    #[arg(long)]
    fisher_step: Option<bool>,
    /// eNAC and VPG: `optimal` (the algorithm's own: eNAC's fitted constant,
    /// VPG's per-parameter optimal baseline), `mean` (the batch's mean return)
    /// or `none` (overrides the table).
    #[arg(long, value_parser = values::baseline, value_name = "B")]
    baseline: Option<Baseline>,
    /// PoWER: best rollouts each update reuses (overrides the table).
    #[arg(long, value_parser = values::AT_LEAST_ONE, value_name = "N")]
    memory: Option<usize>,
    /// PoWER: run the initial policy unexplored first, so it enters the memory (overrides the table).
    #[arg(long, value_name = "BOOL")]
    remember_initial: Option<bool>,
    /// PoWER: forget rollouts older than the last N (0: never; overrides the table).
    #[arg(long, value_name = "N")]
    window: Option<usize>,
    /// PoWER with --adapt-variance: `pooled` (one σ per group of parameters,
    /// the default) or `diagonal:PRIOR` (one σ per parameter, shrunk toward
    /// the pooled one with PRIOR pseudo-rollouts).
    #[arg(long, value_parser = values::variance_rule, value_name = "RULE")]
    variance_rule: Option<VarianceRule>,
    /// PoWER: the success rule on σ, on or off (overrides the table; on for
    /// the ball-in-cup shapes). Any --success-* value below turns it on,
    /// unless this is `false`.
    #[arg(long, value_name = "BOOL")]
    success_rule: Option<bool>,
    /// PoWER's success rule: the fraction of exploratory rollouts near the
    /// best it aims at, in (0, 1) [tuned: 0.95].
    #[arg(long, value_parser = values::FRACTION, value_name = "P")]
    success_target: Option<f64>,
    /// PoWER's success rule: "near the best" is a return of at least this
    /// ratio of the best remembered [tuned: 0.97].
    #[arg(long, value_parser = values::RATIO, value_name = "R")]
    success_ratio: Option<f64>,
    /// PoWER's success rule: log of the factor σ shrinks by per rollout
    /// that is not near the best [tuned: 0.5].
    #[arg(long, value_parser = values::POSITIVE, value_name = "D")]
    success_step: Option<f64>,
    /// PoWER's success rule: how many of the best remembered rollouts must
    /// be near the best for it to act (0: all of the memory) [tuned: 0].
    #[arg(long, value_name = "K")]
    success_quorum: Option<usize>,
    /// PoWER's success rule: what counts as good, `return` (at least
    /// --success-ratio of the best remembered) or `task` (the task's own
    /// success; --success-quorum then counts remembered successes) [tuned: return].
    #[arg(long, value_parser = values::success_criterion, value_name = "C")]
    success_criterion: Option<SuccessCriterion>,
    /// PoWER: explore with a learned covariance [tuned: `quadratic` on reach
    /// and via-point, `off` elsewhere]: `off` (σ fixed), `full:RATE` (Σ ← (1 − RATE) Σ + RATE Σ_w, its
    /// size learned too) or `shape:RATE` (the same, rescaled to its initial
    /// determinant: the size stays σ's, times the success rule's factor),
    /// each with `:rank` to weigh the remembered rollouts by rank; or
    /// `quadratic` (the shape from a quadratic model fitted to the recent
    /// rollouts' returns, the size from the (1+1)-ES success rule).
    #[arg(long, value_parser = values::covariance, value_name = "C")]
    covariance: Option<Covariance>,
    /// PoWER on returns used as they are: also weigh each remembered rollout
    /// by exp(B (R − R_best)) (0: off).
    #[arg(long, value_parser = values::NON_NEGATIVE, value_name = "B")]
    sharpness: Option<f64>,
    /// Where to write the learned policy; curve.csv goes next to it.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Save the run's state here after every update and resume from it.
    #[arg(long, value_name = "DIR")]
    checkpoint: Option<PathBuf>,
    /// Write the mean that scored best on the learning curve (on the
    /// --test-trials states; the most successes, then the highest return,
    /// the earliest of equals) instead of the last mean. The learning and
    /// curve.csv are the same either way.
    #[arg(long)]
    keep_best: bool,
    /// Where candidates run: `inprocess`; `loopback` (a core node and the
    /// simulated robot on an in-memory CAN bus, CAN FD frames); or
    /// `socketcan:IFACE` (the same on a SocketCAN interface with MTU 72).
    #[arg(long, default_value = "inprocess", value_name = "T")]
    transport: Transport,
    /// The ball-in-cup plant: `realistic` (the WAM's controller and
    /// rigid-body dynamics at 1 kHz) or `ideal` (the cup moves exactly as
    /// commanded). Default: realistic; a resumed run keeps its checkpoint's.
    #[arg(long, value_parser = values::tracking, value_name = "PLANT")]
    tracking: Option<Tracking>,
    /// Vision: delay from a 200 Hz sample of the ball to its use, seconds,
    /// in the training rollouts and the learning curve's (recorded in the
    /// checkpoint; a resumed run must give the same).
    #[arg(long, default_value_t = 0.0, value_parser = values::NON_NEGATIVE, value_name = "S")]
    vision_latency: f64,
}

impl Args {
    /// The tuned settings for this task and learner, with the overrides.
    fn settings(&self, dims: usize) -> Settings {
        let mut settings = tuning::settings(self.task, self.algo, dims);
        settings.sigma = self.sigma.unwrap_or(settings.sigma);
        settings.learning_rate = self.learning_rate.unwrap_or(settings.learning_rate);
        settings.batch = self.batch.unwrap_or(settings.batch);
        settings.adapt_variance = self.adapt_variance.unwrap_or(settings.adapt_variance);
        settings.fisher_step = self.fisher_step.unwrap_or(settings.fisher_step);
        settings.baseline = self.baseline.unwrap_or(settings.baseline);
        settings.memory = self.memory.unwrap_or(settings.memory);
        settings.window = self.window.unwrap_or(settings.window);
        settings.remember_initial = self.remember_initial.unwrap_or(settings.remember_initial);
        settings.variance_rule = self.variance_rule.unwrap_or(settings.variance_rule);
        settings.sharpness = self.sharpness.unwrap_or(settings.sharpness);
        settings.covariance = self.covariance.unwrap_or(settings.covariance);
        settings.success_rule = self.success_rule(settings.success_rule);
        settings
    }

    /// The success rule: the table's (`tuned`), with what the command line
    /// changes; a value given without a tuned rule starts from the
    /// ball-in-cup shapes' ([`tuning::SHAPE_SUCCESS_RULE`]).
    fn success_rule(&self, tuned: Option<SuccessRule>) -> Option<SuccessRule> {
        let changed = self.success_target.is_some()
            || self.success_ratio.is_some()
            || self.success_step.is_some()
            || self.success_quorum.is_some()
            || self.success_criterion.is_some();
        match self.success_rule {
            Some(false) => return None,
            None if !changed => return tuned,
            _ => {}
        }
        let base = tuned.unwrap_or(tuning::SHAPE_SUCCESS_RULE);
        Some(SuccessRule {
            target: self.success_target.unwrap_or(base.target),
            ratio: self.success_ratio.unwrap_or(base.ratio),
            step: self.success_step.unwrap_or(base.step),
            quorum: self.success_quorum.unwrap_or(base.quorum),
            criterion: self.success_criterion.unwrap_or(base.criterion),
        })
    }

    /// The plant: the one asked for, else the checkpoint's (so a resumed
    /// run keeps its plant), else the default.
    fn tracking(&self) -> Result<Tracking> {
        let kept = match (&self.tracking, &self.checkpoint) {
            (None, Some(dir)) => host_trainer::experiment::checkpoint_tracking(dir)?,
            _ => None,
        };
        Ok(host_trainer::tasks::tracking(
            self.task,
            self.tracking.or(kept),
        )?)
    }

    fn config(&self, init: &PolicyFile, tracking: Tracking) -> Result<LearnConfig> {
        let dims = ParamSpace::new(init, self.params)?.len();
        Ok(LearnConfig {
            task: self.task,
            algorithm: self.algo,
            settings: self.settings(dims),
            kinds: self.params,
            rollouts: self.rollouts,
            seed: self.seed,
            perturbation_scale: self.perturbation_scale,
            perturbation_batch: self.perturbation_batch,
            batch_mean: self.batch_mean,
            test: TestSet {
                trials: self.test_trials,
                perturbation_scale: self.test_scale,
                seed: self.seed,
            },
            tracking,
            vision_latency: self.vision_latency,
            gain_map: None,
            score_every: 1,
            keep_best_scored: self.keep_best,
        })
    }
}

/// The policy a run starts from: the file given, or the task's own.
pub fn initial(task: TaskId, init: Option<&Path>) -> Result<PolicyFile> {
    match init {
        Some(path) => read_policy(path),
        None => Ok(host_trainer::tasks::initial_policy(task)?),
    }
}

pub fn run(args: &Args) -> Result<()> {
    let tracking = args.tracking()?;
    let task = host_trainer::tasks::on_plant(args.task, tracking);
    let init = initial(args.task, args.init.as_deref())?;
    let config = args.config(&init, tracking)?;
    let mut outcome = match &args.transport {
        Transport::InProcess => {
            let executor = SimExecutor {
                task: task.as_ref(),
                perturbation_scale: args.perturbation_scale,
                vision: config.vision(),
                seed: args.seed,
                parallel: true,
            };
            run_with(args, task.as_ref(), &init, &config, &executor)?
        }
        Transport::Loopback => {
            let executor = BusExecutor::new(
                task.as_ref(),
                args.perturbation_scale,
                config.vision(),
                args.seed,
                can_ports::bus::FaultModel::default(),
            );
            run_with(args, task.as_ref(), &init, &config, &executor)?
        }
        Transport::SocketCan(iface) => {
            let executor = socketcan_executor(task.as_ref(), args, config.vision(), iface)?;
            run_with(args, task.as_ref(), &init, &config, executor.as_ref())?
        }
    };
    if let Some(best) = outcome.keep_best_as_policy() {
        say!(
            "the best-scored mean: after {} rollouts, return {:.6}",
            best.rollout,
            best.value
        );
    }
    write(&args.output, &outcome.policy.to_json())?;
    let curve_path = args.output.with_file_name("curve.csv");
    write(&curve_path, &curve_csv(&outcome.curve))?;
    let rollouts_path = args.output.with_file_name("rollouts.csv");
    write(&rollouts_path, &rollouts_csv(&outcome.rollout_log))?;
    if let (Some(first), Some(last)) = (outcome.curve.first(), outcome.curve.last()) {
        say!(
            "{} on {} ({} tracking): {} rollouts, return {:.6} after the first update, {:.6} at the end{}",
            args.algo.name(),
            args.task,
            tracking,
            outcome.rollouts,
            first.value,
            last.value,
            match last.success {
                Some(true) => ", success",
                Some(false) => ", no success",
                None => "",
            }
        );
    }
    say!(
        "wrote {}, {} and {}",
        args.output.display(),
        curve_path.display(),
        rollouts_path.display()
    );
    Ok(())
}

fn run_with(
    args: &Args,
    task: &dyn Task,
    init: &PolicyFile,
    config: &LearnConfig,
    executor: &dyn Executor,
) -> Result<LearnOutcome> {
    let bar = progress_bar(args.rollouts as u64, "rollouts");
    let outcome = learn(
        task,
        init,
        config,
        executor,
        args.checkpoint.as_deref(),
        |done| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    Ok(outcome)
}

#[cfg(target_os = "linux")]
fn socketcan_executor<'a>(
    task: &'a dyn Task,
    args: &Args,
    vision: VisionModel,
    iface: &str,
) -> Result<Box<dyn Executor + 'a>> {
    let executor = BusExecutor::socketcan(task, args.perturbation_scale, vision, args.seed, iface)
        .with_context(|| format!("cannot open SocketCAN interface {iface}"))?;
    Ok(Box::new(executor))
}

#[cfg(not(target_os = "linux"))]
fn socketcan_executor<'a>(
    _task: &'a dyn Task,
    _args: &Args,
    _vision: VisionModel,
    _iface: &str,
) -> Result<Box<dyn Executor + 'a>> {
    anyhow::bail!("the socketcan transport needs SocketCAN, which only Linux has")
}
