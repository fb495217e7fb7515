//! `host-trainer rollout`: a policy run on the core, open loop or closed
//! loop on a simulated task.

use std::path::PathBuf;

use anyhow::{Context, Result};
use host_trainer::{reproduce, PolicyFile};
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{TaskId, WriteOptions};

use super::io::{read_policy, say, write, write_bytes};
use super::recorded;
use super::values;

pub const HELP: &str = "Examples:
  host-trainer rollout --policy policy.json -o trajectory.csv --with-derivatives
  host-trainer rollout --policy policy.json --format mcap -o trajectory.mcap
  host-trainer rollout --task ball-in-cup --policy cup.json -o rollout.csv --seed 3 --perturbation-scale 1 --plot rollout.svg

Without --task the policy runs open loop and the trajectory is written in the demonstration
format, one row per 2 ms control tick; with --format mcap as a ROS 2 bag (sensor_msgs/msg/JointState
on /joint_states, or geometry_msgs/msg/PoseStamped on /pose for a policy of three dofs x, y, z)
that Foxglove or RViz plays back next to the recording. With --task the core drives the task's simulated plant
at 500 Hz; the CSV holds time, the commands, the plant state, the true external state (ext0.., the
ball relative to the cup) and the reward of every tick.";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Policy file (JSON).
    #[arg(long, value_name = "FILE")]
    policy: PathBuf,
    /// Where to write the trajectory.
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
    /// Format of the open-loop trajectory.
    #[arg(long, value_enum, default_value_t, conflicts_with = "task")]
    format: recorded::Format,
    /// Topic of the MCAP messages (default /joint_states, or /pose for a Cartesian policy).
    #[arg(long, value_name = "TOPIC", conflicts_with = "task")]
    topic: Option<String>,
    /// Add `<name>.vel` and `<name>.acc` columns (open loop CSV only).
    #[arg(long, conflicts_with = "task")]
    with_derivatives: bool,
    /// Run closed loop on this simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: Option<TaskId>,
    /// Seed of the initial-state perturbation and the vision noise.
    #[arg(long, default_value_t = 0, requires = "task")]
    seed: u64,
    /// Multiple of the task's nominal initial-state perturbation (0: none).
    #[arg(long, default_value_t = 0.0, requires = "task", value_parser = values::NON_NEGATIVE, value_name = "X")]
    perturbation_scale: f64,
    /// Reward scaling alpha of eq. 4.18 for the ball-in-cup tasks (100 or 10000).
    #[arg(long, requires = "task")]
    alpha: Option<f64>,
    /// The ball-in-cup plant: `realistic` (the WAM's controller and
    /// rigid-body dynamics at 1 kHz) or `ideal` (the cup moves exactly as
    /// commanded). Default: realistic.
    #[arg(long, value_parser = values::tracking, value_name = "PLANT", requires = "task")]
    tracking: Option<Tracking>,
    /// Vision: samples per second of the ball observation.
    #[arg(long, default_value_t = 200.0, requires = "task", value_parser = values::POSITIVE, value_name = "HZ")]
    vision_rate: f64,
    /// Vision: delay from a sample to its use, seconds.
    #[arg(long, default_value_t = 0.0, requires = "task", value_parser = values::NON_NEGATIVE, value_name = "S")]
    vision_latency: f64,
    /// Vision: standard deviation of position noise, metres (velocity noise is ten times this per second).
    #[arg(long, default_value_t = 0.0, requires = "task", value_parser = values::NON_NEGATIVE, value_name = "M")]
    vision_noise: f64,
    /// Draw the rollout to an SVG or PNG file.
    #[arg(long, value_name = "FILE.svg|FILE.png", requires = "task")]
    plot: Option<PathBuf>,
}

pub fn run(args: &Args) -> Result<()> {
    let policy = read_policy(&args.policy)?;
    match args.task {
        Some(task) => closed_loop(args, task, &policy),
        None => open_loop(args, &policy),
    }
}

fn open_loop(args: &Args, policy: &PolicyFile) -> Result<()> {
    let trajectory = reproduce(policy)?;
    match args.format {
        recorded::Format::Csv => {
            if args.topic.is_some() {
                anyhow::bail!("--topic applies to --format mcap");
            }
            let options = WriteOptions {
                derivatives: args.with_derivatives,
                single_precision: true,
            };
            write(&args.output, &trajectory.to_csv(options))?;
        }
        recorded::Format::Mcap => {
            if args.with_derivatives {
                anyhow::bail!("--with-derivatives applies to CSV output; the bag holds positions");
            }
            let (bytes, what) = recorded::bag_of(policy, &trajectory, args.topic.as_deref())?;
            write_bytes(&args.output, &bytes)?;
            say!("{} messages of {what}", trajectory.len());
        }
    }
    say!(
        "ran {} ticks ({:.3} s) of {} dof(s); wrote {}",
        trajectory.len(),
        trajectory.duration(),
        trajectory.dofs.len(),
        args.output.display()
    );
    Ok(())
}

fn closed_loop(args: &Args, task: TaskId, policy: &PolicyFile) -> Result<()> {
    let task = host_trainer::tasks::select_on(task, args.alpha, args.tracking)?;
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
        info.name(),
        result.rewards.len(),
        result.positive_return(),
        result.raw_return()
    );
    if let Some(success) = result.outcome.success {
        say!("success: {}", if success { "yes" } else { "no" });
    }
    if info.id.is_ball_in_cup() {
        match result.outcome.miss_distance {
            Some(d) => say!("miss distance at the rim plane: {:.1} mm", d * 1000.0),
            None => say!("the ball never came down through the rim plane"),
        }
    }
    // How well the arm followed: the same rollout with the cup moving
    // exactly as commanded.
    if host_trainer::tasks::tracking(info.id, args.tracking)? == Tracking::Realistic {
        let ideal = host_trainer::tasks::select_on(info.id, args.alpha, Some(Tracking::Ideal))?;
        let mut core = policy.to_policy()?;
        let commanded = sim_harness::rollout(ideal.as_ref(), &mut core, &options)?;
        if let Some((worst, rms)) = commanded.trace.as_ref().and_then(|c| c.cup_distance(trace)) {
            say!(
                "cup against the command (the ideal plant's cup): worst {:.1} mm, RMS {:.1} mm",
                worst * 1000.0,
                rms * 1000.0
            );
        }
    }
    if let Some(plot) = &args.plot {
        host_trainer::report::plot::rollout(&info, trace, plot)?;
        say!("drew {}", plot.display());
    }
    say!("wrote {}", args.output.display());
    Ok(())
}
