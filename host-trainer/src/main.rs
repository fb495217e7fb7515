//! `host-trainer`: the command line over the host-trainer library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};

/// Prints a status line; a closed stdout (`host-trainer … | head`) is not an
/// error worth dying for, the results are in the files.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}
use clap::{Args, Parser, Subcommand};
use host_trainer::learn::{Algorithm, ParamKindSet};
use host_trainer::{imitate, reproduce, BasisChoice, ImitationOptions, PolicyFile};
use sim_harness::{Demonstration, WriteOptions};

#[derive(Debug, Parser)]
#[command(
    name = "host-trainer",
    version,
    about = "Fit motor primitives to a demonstration and run them on the control core",
    after_help = "Example:\n  host-trainer imitate --demo sim-harness/demos/multi-hump.csv --basis auto -o policy.json\n  host-trainer rollout --policy policy.json -o trajectory.csv --with-derivatives"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fit a policy to a demonstration by locally weighted regression.
    #[command(
        after_help = "Example:\n  host-trainer imitate --demo sim-harness/demos/multi-hump.csv --basis auto -o policy.json\n\n\
The demonstration is CSV: a header row, `t` (seconds, strictly increasing) first,\n\
one column per degree of freedom, optional `<name>.vel`/`<name>.acc` columns, and\n\
external variables in columns named `ext_…` (fitted as the expected external state\n\
of a perceptually coupled policy)."
    )]
    Imitate(ImitateArgs),
    /// Run a policy on the core: open loop, or closed loop on a simulated task.
    #[command(after_help = "Examples:
  host-trainer rollout --policy policy.json -o trajectory.csv --with-derivatives
  host-trainer rollout --task ball-in-cup --policy cup.json -o rollout.csv --seed 3 --perturbation-scale 1 --plot rollout.svg

Without --task the policy runs open loop and the trajectory is written in the demonstration
format, one row per 2 ms control tick. With --task the core drives the task's simulated plant
at 500 Hz; the CSV holds time, the commands, the plant state, the true external state (ext0.., the
ball relative to the cup) and the reward of every tick.")]
    Rollout(RolloutArgs),
    /// Improve a policy on a simulated task by trial and error.
    #[command(after_help = "Example:
  host-trainer learn --task reach --algo power --rollouts 1000 --seed 1 -o out/reach/learned.json

Writes the learned policy and, next to it, curve.csv (rollout,return,success,success_rate): the return of the
mean policy without exploration after every update. With --checkpoint DIR the run can be killed
and rerun with the same arguments: it resumes and ends with the same policy, bit for bit.")]
    Learn(LearnArgs),
    /// Compare learners over independent runs and plot their learning curves.
    #[command(after_help = "Example:
  host-trainer compare --task reach --algos power,enac,vpg,fdg,rwr --runs 20 --rollouts 1000 --seed 1 -o out/compare-reach

Writes DIR/returns.csv (algorithm,run,rollout,return), DIR/summary.csv and DIR/returns.svg/.png
(mean and standard deviation over the runs on log-log axes, as the thesis's Fig. 4.6 and 4.8).")]
    Compare(CompareArgs),
    /// Evaluate a policy on perturbed initial states: success rate with a 95 % interval, return, misses.
    #[command(after_help = "Example:
  host-trainer evaluate --task ball-in-cup --policy out/cup/learned.json --trials 200 --perturbation-scale 2 --seed 9")]
    Evaluate(EvaluateArgs),
    /// Upload a policy to a core over SocketCAN and report what the core accepted.
    #[command(after_help = "Example:
  host-trainer deploy --can can0 --policy out/cup/learned.json --node 1")]
    Deploy {
        /// SocketCAN interface (MTU 72 for CAN FD frames, 16 with --classic).
        #[arg(long, value_name = "IFACE")]
        can: String,
        /// Policy file (JSON).
        #[arg(long, value_name = "FILE")]
        policy: PathBuf,
        /// The core's node number (0-15).
        #[arg(long, default_value_t = 1)]
        node: u8,
        /// Send classic 8-byte CAN frames instead of CAN FD.
        #[arg(long)]
        classic: bool,
    },
    /// Decode a `candump -L` log (`-` for standard input): every message, and every error.
    #[command(after_help = "Example:
  candump -L vcan0 | host-trainer decode -
  host-trainer decode bus.log")]
    Decode {
        /// The log file, or `-` for standard input.
        file: PathBuf,
    },
    /// List the simulated tasks and their parameters.
    #[command(after_help = "Example:\n  host-trainer tasks")]
    Tasks,
    /// The ball-in-a-cup pipeline end to end: imitation, PoWER, learned perceptual coupling, robustness.
    #[command(after_help = "Examples:
  host-trainer demo                      # 20 runs of each task, figures and table in out/demo
  host-trainer demo --quick              # the Cartesian task only
  host-trainer demo --runs 3 --seed 7 -o out/seven

Imitates the bundled swing, learns its shape with PoWER until the ball goes in, fits the
expected ball motion to the learned swing, learns the coupling gains on perturbed initial states
and evaluates no, hand-tuned and learned coupling on perturbations never seen in training.
Writes to DIR: the policies, learning curves (CSV, SVG, PNG), trajectories with and without
coupling under one perturbation, an animated replay (HTML), the swing-up end to end, and
summary.md with the table of results.")]
    Demo(DemoArgs),
}

#[derive(Debug, Args)]
struct DemoArgs {
    /// Output directory.
    #[arg(short, long, default_value = "out/demo", value_name = "DIR")]
    output: PathBuf,
    /// The Cartesian ball-in-a-cup only (no joint-space task, no swing-up).
    #[arg(long)]
    quick: bool,
    /// Independent runs for the table (the policies and trajectories come
    /// from the first; the learning curves are over all).
    #[arg(long, default_value_t = 20)]
    runs: usize,
    /// Seed of everything.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Rollouts of the coupling stage (every perturbation counted).
    #[arg(long, value_name = "N")]
    coupling_rollouts: Option<usize>,
    /// Perturbations each coupling candidate's reward is averaged over.
    #[arg(long, value_name = "K")]
    perturbation_batch: Option<usize>,
    /// PoWER's exploration σ on the coupling gains.
    #[arg(long, value_name = "SIGMA")]
    coupling_sigma: Option<f64>,
    /// Learn every coupling gain, not only x→x, y→y, z→z.
    #[arg(long)]
    full_coupling: bool,
    /// Reward scaling α of the coupling stage (eq. 4.18; 10000 in §4.5).
    #[arg(long, value_name = "A")]
    coupling_alpha: Option<f64>,
    /// Start the coupling's learning from zero gains instead of the hand-tuned ones.
    #[arg(long)]
    coupling_from_zero: bool,
}

#[derive(Debug, Args)]
struct ImitateArgs {
    /// Demonstration CSV file.
    #[arg(long, value_name = "FILE")]
    demo: PathBuf,
    /// Shape kernels per degree of freedom (2-128), or `auto` for cross-validation.
    #[arg(long, default_value = "31", value_parser = parse_basis, value_name = "N|auto")]
    basis: BasisChoice,
    /// Coupling kernels per degree of freedom when the demonstration has `ext_` columns (0 or 2-32).
    #[arg(long, default_value_t = host_trainer::imitation::DEFAULT_COUPLING_KERNELS, value_name = "M")]
    coupling_kernels: u16,
    /// Half-width in samples of the derivative filter used when the file has no `.vel`/`.acc` columns.
    #[arg(long, default_value_t = host_trainer::derivatives::DEFAULT_HALF_WIDTH, value_name = "W")]
    derivative_window: usize,
    /// Where to write the policy (JSON).
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
}

#[derive(Debug, Args)]
struct RolloutArgs {
    /// Policy file (JSON).
    #[arg(long, value_name = "FILE")]
    policy: PathBuf,
    /// Where to write the trajectory (CSV).
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Add `<name>.vel` and `<name>.acc` columns (open loop only).
    #[arg(long, conflicts_with = "task")]
    with_derivatives: bool,
    /// Run closed loop on this simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: Option<String>,
    /// Seed of the initial-state perturbation and the vision noise.
    #[arg(long, default_value_t = 0, requires = "task")]
    seed: u64,
    /// Multiple of the task's nominal initial-state perturbation (0: none).
    #[arg(long, default_value_t = 0.0, requires = "task", value_name = "X")]
    perturbation_scale: f64,
    /// Reward scaling alpha of eq. 4.18 for the ball-in-cup tasks (100 or 10000).
    #[arg(long, requires = "task")]
    alpha: Option<f64>,
    /// Vision: samples per second of the ball observation.
    #[arg(long, default_value_t = 200.0, requires = "task", value_name = "HZ")]
    vision_rate: f64,
    /// Vision: delay from a sample to its use, seconds.
    #[arg(long, default_value_t = 0.0, requires = "task", value_name = "S")]
    vision_latency: f64,
    /// Vision: standard deviation of position noise, metres (velocity noise is ten times this per second).
    #[arg(long, default_value_t = 0.0, requires = "task", value_name = "M")]
    vision_noise: f64,
    /// Draw the rollout to an SVG or PNG file.
    #[arg(long, value_name = "FILE.svg|FILE.png", requires = "task")]
    plot: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct LearnArgs {
    /// Simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: String,
    /// Learner: power, enac, vpg, fdg, rwr, cmaes or pibb.
    #[arg(long, value_parser = parse_algorithm, value_name = "NAME")]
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
    #[arg(long, default_value = "weights", value_parser = parse_kinds, value_name = "KINDS")]
    params: ParamKindSet,
    /// Multiple of the task's initial-state perturbation during training.
    #[arg(long, default_value_t = 0.0, value_name = "X")]
    perturbation_scale: f64,
    /// Rollouts per candidate, each on a freshly drawn perturbation, whose
    /// rewards are averaged (§3.4); --rollouts counts every one.
    #[arg(long, default_value_t = 1, value_name = "K")]
    perturbation_batch: usize,
    /// Score the learning curve on this many fixed perturbed initial states
    /// (at --test-scale) instead of the nominal one.
    #[arg(long, default_value_t = 1, value_name = "N")]
    test_trials: usize,
    /// Perturbation scale of the learning curve's test states.
    #[arg(long, default_value_t = 0.0, value_name = "X")]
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
    /// Where to write the learned policy; curve.csv goes next to it.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Save the run's state here after every update and resume from it.
    #[arg(long, value_name = "DIR")]
    checkpoint: Option<PathBuf>,
    /// Where candidates run: `inprocess`; `loopback` (a core node and the
    /// simulated robot on an in-memory CAN bus, CAN FD frames); or
    /// `socketcan:IFACE` (the same on a SocketCAN interface with MTU 72).
    #[arg(long, default_value = "inprocess", value_name = "T")]
    transport: String,
}

#[derive(Debug, Args)]
struct CompareArgs {
    /// Simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: String,
    /// Learners, comma-separated.
    #[arg(long, default_value = "power,enac,vpg,fdg,rwr", value_name = "LIST")]
    algos: String,
    /// Independent runs per learner.
    #[arg(long, default_value_t = 20)]
    runs: usize,
    /// Rollouts per run.
    #[arg(long, value_name = "N")]
    rollouts: usize,
    /// Experiment seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Parameters to adapt (comma-separated kinds).
    #[arg(long, default_value = "weights", value_parser = parse_kinds, value_name = "KINDS")]
    params: ParamKindSet,
    /// Initial policy (default: the task's own).
    #[arg(long, value_name = "FILE")]
    init: Option<PathBuf>,
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
}

#[derive(Debug, Args)]
struct EvaluateArgs {
    /// Simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: String,
    /// Policy file (JSON).
    #[arg(long, value_name = "FILE")]
    policy: PathBuf,
    /// Rollouts, each with its own perturbation.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Multiple of the task's initial-state perturbation.
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    perturbation_scale: f64,
    /// Seed of the perturbations.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Reward scaling alpha of eq. 4.18 for the ball-in-cup tasks.
    #[arg(long)]
    alpha: Option<f64>,
}

fn run_evaluate(args: &EvaluateArgs) -> Result<()> {
    if !(args.perturbation_scale.is_finite() && args.perturbation_scale >= 0.0) {
        anyhow::bail!("--perturbation-scale must be a finite, non-negative number");
    }
    if args.trials == 0 {
        anyhow::bail!("--trials must be at least 1");
    }
    let task = host_trainer::tasks::select(&args.task, args.alpha)?;
    let policy = PolicyFile::from_json(&read(&args.policy)?)
        .with_context(|| format!("{} is not a valid policy", args.policy.display()))?;
    let e = host_trainer::evaluation::evaluate(
        task.as_ref(),
        &policy,
        args.trials,
        args.perturbation_scale,
        args.seed,
    )?;
    say!(
        "{} trials at {}x the perturbation: mean return {:.6}",
        e.trials,
        args.perturbation_scale,
        e.mean_return
    );
    if let (Some(k), Some((lo, hi))) = (e.successes, e.success_interval) {
        say!(
            "success {k}/{} = {:.1} % (95 % interval {:.1}–{:.1} %)",
            e.trials,
            100.0 * k as f64 / e.trials as f64,
            100.0 * lo,
            100.0 * hi
        );
    }
    if !e.misses.is_empty() || e.never_crossed > 0 {
        let q = |p: f64| e.misses[((e.misses.len() - 1) as f64 * p).round() as usize] * 1000.0;
        if e.misses.is_empty() {
            say!("the ball never came down through the rim plane");
        } else {
            say!(
                "miss distance at the rim plane (mm): min {:.1}, quartiles {:.1} / {:.1} / {:.1}, max {:.1}; {} rollouts never came down through it",
                q(0.0), q(0.25), q(0.5), q(0.75), q(1.0), e.never_crossed
            );
        }
    }
    Ok(())
}

fn parse_algorithm(s: &str) -> Result<Algorithm, String> {
    Algorithm::from_name(s)
        .ok_or_else(|| format!("unknown learner `{s}` (power, enac, vpg, fdg, rwr, cmaes, pibb)"))
}

fn parse_kinds(s: &str) -> Result<ParamKindSet, String> {
    ParamKindSet::parse(s)
}

fn initial(task: &str, init: &Option<PathBuf>) -> Result<PolicyFile> {
    match init {
        Some(path) => PolicyFile::from_json(&read(path)?)
            .with_context(|| format!("{} is not a valid policy", path.display())),
        None => Ok(host_trainer::tasks::initial_policy(task)?),
    }
}

fn run_learn(args: &LearnArgs) -> Result<()> {
    let task = host_trainer::tasks::select(&args.task, None)?;
    let init = initial(&args.task, &args.init)?;
    if !(args.perturbation_scale.is_finite() && args.perturbation_scale >= 0.0) {
        anyhow::bail!("--perturbation-scale must be a finite, non-negative number");
    }
    if !(args.test_scale.is_finite() && args.test_scale >= 0.0) {
        anyhow::bail!("--test-scale must be a finite, non-negative number");
    }
    if args.perturbation_batch == 0 || args.test_trials == 0 {
        anyhow::bail!("--perturbation-batch and --test-trials must be at least 1");
    }
    let dims = host_trainer::learn::ParamSpace::new(&init, args.params)?.len();
    let mut settings = host_trainer::tuning::settings(&args.task, args.algo, dims);
    if let Some(s) = args.sigma {
        settings.sigma = s;
    }
    if let Some(l) = args.learning_rate {
        settings.learning_rate = l;
    }
    if let Some(b) = args.batch {
        settings.batch = b;
    }
    if let Some(a) = args.adapt_variance {
        settings.adapt_variance = a;
    }
    let config = host_trainer::experiment::LearnConfig {
        task: args.task.clone(),
        algorithm: args.algo,
        settings,
        kinds: args.params,
        rollouts: args.rollouts,
        seed: args.seed,
        perturbation_scale: args.perturbation_scale,
        perturbation_batch: args.perturbation_batch,
        test: host_trainer::experiment::TestSet {
            trials: args.test_trials,
            perturbation_scale: args.test_scale,
            seed: args.seed,
        },
    };
    let in_process = host_trainer::experiment::SimExecutor {
        task: task.as_ref(),
        perturbation_scale: args.perturbation_scale,
        vision: sim_harness::VisionModel::default(),
        seed: args.seed,
        parallel: true,
    };
    let loopback;
    #[cfg(target_os = "linux")]
    let socketcan;
    let executor: &dyn host_trainer::experiment::Executor = match args.transport.as_str() {
        "inprocess" => &in_process,
        "loopback" => {
            loopback = host_trainer::bus_executor::BusExecutor::new(
                task.as_ref(),
                args.perturbation_scale,
                sim_harness::VisionModel::default(),
                args.seed,
                sim_harness::bus::FaultModel::default(),
            );
            &loopback
        }
        #[cfg(target_os = "linux")]
        other if other.starts_with("socketcan:") => {
            let iface = &other["socketcan:".len()..];
            socketcan = host_trainer::bus_executor::BusExecutor::socketcan(
                task.as_ref(),
                args.perturbation_scale,
                sim_harness::VisionModel::default(),
                args.seed,
                iface,
            )
            .with_context(|| format!("cannot open SocketCAN interface {iface}"))?;
            &socketcan
        }
        other => {
            anyhow::bail!("unknown --transport `{other}` (inprocess, loopback, socketcan:IFACE)")
        }
    };
    let bar = progress_bar(args.rollouts as u64, "rollouts");
    let outcome = host_trainer::experiment::learn(
        task.as_ref(),
        &init,
        &config,
        executor,
        args.checkpoint.as_deref(),
        |done| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    write(&args.output, &outcome.policy.to_json())?;
    let curve_path = args.output.with_file_name("curve.csv");
    write(
        &curve_path,
        &host_trainer::experiment::curve_csv(&outcome.curve),
    )?;
    if let (Some(first), Some(last)) = (outcome.curve.first(), outcome.curve.last()) {
        say!(
            "{} on {}: {} rollouts, return {:.6} after the first update, {:.6} at the end{}",
            args.algo.name(),
            args.task,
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
        "wrote {} and {}",
        args.output.display(),
        curve_path.display()
    );
    Ok(())
}

fn progress_bar(len: u64, unit: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{bar:40}} {{pos}}/{{len}} {unit} ({{eta}})"
    ))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

fn run_compare(args: &CompareArgs) -> Result<()> {
    let task = host_trainer::tasks::select(&args.task, None)?;
    let init = initial(&args.task, &args.init)?;
    let dims = host_trainer::learn::ParamSpace::new(&init, args.params)?.len();
    let learners = args
        .algos
        .split(',')
        .map(|a| {
            parse_algorithm(a.trim())
                .map(|a| (a, host_trainer::tuning::settings(&args.task, a, dims)))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::msg)?;
    if args.runs == 0 || args.rollouts == 0 {
        anyhow::bail!("--runs and --rollouts must be at least 1");
    }
    let config = host_trainer::experiment::CompareConfig {
        task: args.task.clone(),
        learners,
        kinds: args.params,
        runs: args.runs,
        rollouts: args.rollouts,
        seed: args.seed,
        perturbation_scale: 0.0,
    };
    let bar = progress_bar((config.learners.len() * args.runs) as u64, "runs");
    let comparison =
        host_trainer::experiment::compare(task.as_ref(), &init, &config, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let optimum = host_trainer::tasks::optimum(&args.task);
    let summaries = comparison.summaries(optimum);
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    write(&args.output.join("returns.csv"), &comparison.returns_csv())?;
    write(
        &args.output.join("summary.csv"),
        &host_trainer::experiment::summary_csv(&summaries),
    )?;
    for ext in ["svg", "png"] {
        host_trainer::plot::comparison(
            &args.task,
            &comparison,
            optimum,
            &args.output.join(format!("returns.{ext}")),
        )?;
    }
    if let Some(o) = optimum {
        say!(
            "optimum return {o:.4}; rollouts to 99 % of it over {} runs:",
            args.runs
        );
    }
    say!(
        "{:<8} {:>14} {:>12} {:>20} {:>26}",
        "learner",
        "final return",
        "std",
        "rollouts to 99 %",
        "rollouts to others' best"
    );
    for s in &summaries {
        let hit = match s.to_optimum {
            Some((m, d)) => format!("{m:.0} ± {d:.0} ({}/{})", s.reached, s.runs),
            None => "-".to_string(),
        };
        let other = s
            .to_best_other_final
            .map_or("never".to_string(), |r| r.to_string());
        say!(
            "{:<8} {:>14.4} {:>12.4} {:>20} {:>26}",
            s.algorithm.name(),
            s.final_mean,
            s.final_std,
            hit,
            other
        );
    }
    say!("wrote {}", args.output.display());
    Ok(())
}

fn parse_basis(s: &str) -> Result<BasisChoice, String> {
    if s.eq_ignore_ascii_case("auto") {
        return Ok(BasisChoice::Auto);
    }
    match s.parse::<u16>() {
        Ok(n) if (2..=128).contains(&n) => Ok(BasisChoice::Fixed(n)),
        _ => Err(format!(
            "`{s}` is neither `auto` nor a kernel count between 2 and 128"
        )),
    }
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

fn write(path: &Path, text: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

fn run_imitate(args: &ImitateArgs) -> Result<()> {
    let demo = Demonstration::parse_csv(&read(&args.demo)?)
        .with_context(|| format!("{} is not a valid demonstration", args.demo.display()))?;
    let options = ImitationOptions {
        basis: args.basis,
        coupling_kernels: args.coupling_kernels,
        derivative_half_width: args.derivative_window,
    };
    let imitation = imitate(&demo, &options)?;
    let policy = &imitation.policy;
    if let Some(scores) = &imitation.cross_validation {
        let best = scores.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        say!(
            "cross-validation: {} kernels (held-out error {:.4}, best over 2-128: {:.4})",
            policy.kernels,
            scores[usize::from(policy.kernels) - 2].1,
            best
        );
    }
    let names: Vec<&str> = policy.dofs.iter().map(|d| d.name.as_str()).collect();
    say!(
        "fitted {} dof(s) [{}] x {} kernels over {:.3} s (tau = {})",
        policy.dofs.len(),
        names.join(", "),
        policy.kernels,
        demo.duration(),
        policy.constants.tau
    );
    if !policy.external.is_empty() {
        say!(
            "perceptual coupling: {} external variable(s), {} coupling kernels, gains start at zero",
            policy.external.len(),
            policy.coupling_kernels
        );
    }
    let errors = host_trainer::reproduce::relative_rms_error(policy, &demo)?;
    let report: Vec<String> = policy
        .dofs
        .iter()
        .zip(&errors)
        .map(|(d, e)| format!("{} {:.3} %", d.name, 100.0 * e))
        .collect();
    say!(
        "reproduction RMS error relative to each dof's range: {}",
        report.join(", ")
    );
    write(&args.output, &policy.to_json())?;
    say!("wrote {}", args.output.display());
    Ok(())
}

fn run_rollout(args: &RolloutArgs) -> Result<()> {
    let policy = PolicyFile::from_json(&read(&args.policy)?)
        .with_context(|| format!("{} is not a valid policy", args.policy.display()))?;
    if let Some(task) = &args.task {
        return run_task_rollout(args, task, &policy);
    }
    let trajectory = reproduce(&policy)?;
    let options = WriteOptions {
        derivatives: args.with_derivatives,
        single_precision: true,
    };
    write(&args.output, &trajectory.to_csv(options))?;
    say!(
        "ran {} ticks ({:.3} s) of {} dof(s); wrote {}",
        trajectory.len(),
        trajectory.duration(),
        trajectory.dofs.len(),
        args.output.display()
    );
    Ok(())
}

fn run_task_rollout(args: &RolloutArgs, name: &str, policy: &PolicyFile) -> Result<()> {
    if !(args.perturbation_scale.is_finite() && args.perturbation_scale >= 0.0) {
        anyhow::bail!("--perturbation-scale must be a finite, non-negative number");
    }
    for (flag, value, positive) in [
        ("--vision-rate", args.vision_rate, true),
        ("--vision-latency", args.vision_latency, false),
        ("--vision-noise", args.vision_noise, false),
    ] {
        if !(value.is_finite() && (value > 0.0 || (!positive && value == 0.0))) {
            anyhow::bail!(
                "{flag} must be a finite {} number",
                if positive { "positive" } else { "non-negative" }
            );
        }
    }
    let task = host_trainer::tasks::select(name, args.alpha)?;
    let mut core = policy.to_policy()?;
    let options = sim_harness::RolloutOptions {
        seed: args.seed,
        perturbation_scale: args.perturbation_scale,
        vision: sim_harness::VisionModel {
            rate_hz: args.vision_rate,
            latency: args.vision_latency,
            position_noise: args.vision_noise,
            velocity_noise: 10.0 * args.vision_noise,
        },
        record: true,
        ..sim_harness::RolloutOptions::default()
    };
    let result = sim_harness::rollout(task.as_ref(), &mut core, &options)?;
    let trace = result
        .trace
        .as_ref()
        .context("the rollout recorded no trace")?;
    write(&args.output, &trace.to_csv())?;
    let info = task.info();
    say!(
        "{}: {} ticks, return {:.6} (raw {:.6})",
        info.name,
        result.rewards.len(),
        result.positive_return(),
        result.raw_return()
    );
    if let Some(success) = result.outcome.success {
        say!("success: {}", if success { "yes" } else { "no" });
    }
    if info.name.starts_with("ball-in-cup") {
        match result.outcome.miss_distance {
            Some(d) => say!("miss distance at the rim plane: {:.1} mm", d * 1000.0),
            None => say!("the ball never came down through the rim plane"),
        }
    }
    if let Some(plot) = &args.plot {
        host_trainer::plot::rollout(&info, trace, plot)?;
        say!("drew {}", plot.display());
    }
    say!("wrote {}", args.output.display());
    Ok(())
}

#[cfg(target_os = "linux")]
fn run_deploy(iface: &str, policy: &Path, node: u8, classic: bool) -> Result<()> {
    if node > 15 {
        anyhow::bail!("--node must be 0-15");
    }
    let file = PolicyFile::from_json(&read(policy)?)
        .with_context(|| format!("{} is not a valid policy", policy.display()))?;
    let port = host_trainer::socketcan_port::SocketCanPort::open(iface)
        .with_context(|| format!("cannot open SocketCAN interface {iface}"))?;
    let mtu = if classic {
        protocol::framing::CLASSIC_MTU
    } else {
        protocol::framing::FD_MTU
    };
    let mut link = host_trainer::link::Link::new(port, mtu);
    let report = host_trainer::deploy::deploy(&mut link, node, &file, 500, || {
        std::thread::sleep(std::time::Duration::from_millis(2))
    })?;
    say!(
        "core {node} on {iface}: protocol {}, schema {:#010x}, capacity {} dofs x {} kernels, {} coupling kernels, {} external dims",
        report.version.0,
        report.version.1,
        report.capacity.dofs,
        report.capacity.kernels,
        report.capacity.coupling_kernels,
        report.capacity.ext_dims
    );
    say!(
        "accepted {} ({} bytes) after {} attempt(s); it becomes active when the core is armed",
        policy.display(),
        report.image_bytes,
        report.attempts
    );
    Ok(())
}

#[cfg(not(target_os = "linux"))]
fn run_deploy(_iface: &str, _policy: &Path, _node: u8, _classic: bool) -> Result<()> {
    anyhow::bail!("deploy needs SocketCAN, which only Linux has")
}

fn run_decode(file: &Path) -> Result<()> {
    let text = if file.as_os_str() == "-" {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin(), &mut s)
            .context("cannot read standard input")?;
        s
    } else {
        read(file)?
    };
    let (mut messages, mut errors) = (0, 0);
    for entry in host_trainer::candump::decode_log(&text) {
        match entry {
            host_trainer::candump::LogEntry::Message {
                time,
                id,
                node,
                text,
                ..
            } => {
                messages += 1;
                say!("{time:.6} {id:03X} core {node}: {text}");
            }
            host_trainer::candump::LogEntry::Partial { .. } => {}
            host_trainer::candump::LogEntry::Error { line, reason } => {
                errors += 1;
                say!("line {line}: error: {reason}");
            }
        }
    }
    say!("{messages} messages, {errors} errors");
    Ok(())
}

fn run_tasks() {
    for name in sim_harness::tasks::NAMES {
        let Some(task) = sim_harness::tasks::by_name(name) else {
            continue;
        };
        let info = task.info();
        say!("{} ({}): {}", info.name, info.section, info.summary);
        say!(
            "  dofs: {}; external dims: {}; duration {} s; {} kernels per dof",
            info.dofs.join(", "),
            info.ext_dims,
            info.duration,
            info.kernels
        );
        for p in &info.parameters {
            say!("  {:<14} {:<40} {}", p.name, p.value, p.source);
        }
        say!();
    }
}

/// Progress bars per pipeline stage, shared by the parallel runs.
struct StageBars {
    bars: indicatif::MultiProgress,
    stages: std::sync::Mutex<Vec<(String, indicatif::ProgressBar)>>,
    runs: usize,
}

impl host_trainer::pipeline::Progress for StageBars {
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

/// Rollouts of the swing-up's PoWER in the demo (its tuning budget, docs/tuning.md).
const SWING_UP_ROLLOUTS: usize = 300;

fn run_demo(args: &DemoArgs) -> Result<()> {
    use host_trainer::pipeline;
    if args.runs == 0 {
        anyhow::bail!("--runs must be at least 1");
    }
    let start = std::time::Instant::now();
    let bars = StageBars {
        bars: indicatif::MultiProgress::new(),
        stages: std::sync::Mutex::new(Vec::new()),
        runs: args.runs,
    };
    let positive = |v: Option<f64>| v.is_none_or(|v| v.is_finite() && v > 0.0);
    if args.perturbation_batch == Some(0)
        || !positive(args.coupling_sigma)
        || !positive(args.coupling_alpha)
    {
        anyhow::bail!(
            "--perturbation-batch must be at least 1, --coupling-sigma and --coupling-alpha positive"
        );
    }
    let adjust = |mut config: pipeline::PipelineConfig| {
        if let Some(c) = config.coupling.as_mut() {
            c.rollouts = args.coupling_rollouts.unwrap_or(c.rollouts);
            c.perturbation_batch = args.perturbation_batch.unwrap_or(c.perturbation_batch);
            c.sigma = args.coupling_sigma.unwrap_or(c.sigma);
            c.diagonal = !args.full_coupling;
            c.from_hand_tuned = !args.coupling_from_zero;
            c.alpha = args.coupling_alpha.unwrap_or(c.alpha);
        }
        config
    };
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
    if let Ok(stages) = bars.stages.lock() {
        for (_, bar) in stages.iter() {
            bar.finish_and_clear();
        }
    }
    let written = pipeline::artifacts::write(&study, swing.as_ref(), &args.output)?;
    let table = study.table();
    say!("{}", pipeline::study::markdown(&table));
    say!(
        "{} run(s) in {:.1} s; wrote {} files to {}",
        args.runs,
        start.elapsed().as_secs_f64(),
        written,
        args.output.display()
    );
    Ok(())
}

fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    match &cli.command {
        Command::Imitate(args) => run_imitate(args)?,
        Command::Rollout(args) => run_rollout(args)?,
        Command::Tasks => run_tasks(),
        Command::Decode { file } => run_decode(file)?,
        Command::Deploy {
            can,
            policy,
            node,
            classic,
        } => run_deploy(can, policy, *node, *classic)?,
        Command::Evaluate(args) => run_evaluate(args)?,
        Command::Learn(args) => run_learn(args)?,
        Command::Compare(args) => run_compare(args)?,
        Command::Demo(args) => run_demo(args)?,
    }
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
