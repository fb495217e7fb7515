//! `host-trainer evaluate`: success rate, return and misses of a policy on
//! perturbations it has never seen.

use std::path::PathBuf;

use anyhow::Result;
use host_trainer::experiment::{evaluate, TestSet, Trials};
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{TaskId, VisionModel};

use super::io::{read_policy, say};
use super::values;

pub const HELP: &str = "Example:
  host-trainer evaluate --task ball-in-cup --policy out/cup/learned.json --trials 200 --perturbation-scale 2 --seed 9";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: TaskId,
    /// Policy file (JSON).
    #[arg(long, value_name = "FILE")]
    policy: PathBuf,
    /// Rollouts, each with its own perturbation.
    #[arg(long, default_value_t = 100, value_parser = values::AT_LEAST_ONE)]
    trials: usize,
    /// Multiple of the task's initial-state perturbation.
    #[arg(long, default_value_t = 1.0, value_parser = values::NON_NEGATIVE, value_name = "X")]
    perturbation_scale: f64,
    /// Seed of the perturbations.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Reward scaling alpha of eq. 4.18 for the ball-in-cup tasks.
    #[arg(long)]
    alpha: Option<f64>,
    /// The ball-in-cup plant: `realistic` (the WAM's controller and
    /// rigid-body dynamics at 1 kHz) or `ideal` (the cup moves exactly as
    /// commanded). Default: realistic.
    #[arg(long, value_parser = values::tracking, value_name = "PLANT")]
    tracking: Option<Tracking>,
    /// Vision: delay from a 200 Hz sample of the ball to its use, seconds.
    #[arg(long, default_value_t = 0.0, value_parser = values::NON_NEGATIVE, value_name = "S")]
    vision_latency: f64,
}

pub fn run(args: &Args) -> Result<()> {
    let task = host_trainer::tasks::select_on(args.task, args.alpha, args.tracking)?;
    let policy = read_policy(&args.policy)?;
    let set = TestSet {
        trials: args.trials,
        perturbation_scale: args.perturbation_scale,
        seed: args.seed,
    };
    let e = evaluate(
        task.as_ref(),
        &policy.to_params()?,
        VisionModel::late(args.vision_latency),
        &set,
        Trials::HeldOut,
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
    let mm = |p: f64| e.miss_quantile(p).unwrap_or(f64::NAN) * 1000.0;
    if !e.misses.is_empty() {
        say!(
            "miss distance at the rim plane (mm): min {:.1}, quartiles {:.1} / {:.1} / {:.1}, max {:.1}; {} rollouts never came down through it",
            mm(0.0), mm(0.25), mm(0.5), mm(0.75), mm(1.0), e.never_crossed
        );
    } else if e.never_crossed > 0 {
        say!("the ball never came down through the rim plane");
    }
    Ok(())
}
