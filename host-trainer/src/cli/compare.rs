//! `host-trainer compare`: learners over independent runs, their curves
//! tabulated and plotted.

use std::path::PathBuf;

use anyhow::{Context, Result};
use host_trainer::experiment::{compare, summary_csv, CompareConfig};
use host_trainer::learn::{tuning, Algorithm, Covariance, ParamKindSet, ParamSpace};
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::TaskId;

use super::io::{progress_bar, say, write};
use super::learn::initial;
use super::values;

pub const HELP: &str = "Example:
  host-trainer compare --task reach --algos power,enac,vpg,fdg,rwr --runs 20 --rollouts 1000 --seed 1 -o out/compare-reach

Writes DIR/returns.csv (algorithm,run,rollout,return), DIR/summary.csv and DIR/returns.svg/.png
(mean and standard deviation over the runs on log-log axes, as the thesis's Fig. 4.6 and 4.8).";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Simulated task (see `host-trainer tasks`).
    #[arg(long, value_name = "NAME")]
    task: TaskId,
    /// Learners, comma-separated.
    #[arg(long, default_value = "power,enac,vpg,fdg,rwr", value_delimiter = ',', value_parser = values::algorithm, value_name = "LIST")]
    algos: Vec<Algorithm>,
    /// Independent runs per learner.
    #[arg(long, default_value_t = 20, value_parser = values::AT_LEAST_ONE)]
    runs: usize,
    /// Rollouts per run.
    #[arg(long, value_parser = values::AT_LEAST_ONE, value_name = "N")]
    rollouts: usize,
    /// Experiment seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Parameters to adapt (comma-separated kinds).
    #[arg(long, default_value = "weights", value_parser = values::kinds, value_name = "KINDS")]
    params: ParamKindSet,
    /// Initial policy (default: the task's own).
    #[arg(long, value_name = "FILE")]
    init: Option<PathBuf>,
    /// The ball-in-cup plant: `realistic` (the WAM's controller and
    /// rigid-body dynamics at 1 kHz) or `ideal` (the cup moves exactly as
    /// commanded). Default: realistic.
    #[arg(long, value_parser = values::tracking, value_name = "PLANT")]
    tracking: Option<Tracking>,
    /// PoWER's exploration covariance, as `learn --covariance` (e.g. `off`
    /// for Algorithm 2.5's fixed σ) [default: the tuned one].
    #[arg(long, value_parser = values::covariance, value_name = "C")]
    power_covariance: Option<Covariance>,
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    let tracking = host_trainer::tasks::tracking(args.task, args.tracking)?;
    let task = host_trainer::tasks::on_plant(args.task, tracking);
    let init = initial(args.task, args.init.as_deref())?;
    let dims = ParamSpace::new(&init, args.params)?.len();
    let config = CompareConfig {
        task: args.task,
        learners: args
            .algos
            .iter()
            .map(|&a| {
                let mut settings = tuning::settings(args.task, a, dims);
                if a == Algorithm::Power {
                    settings.covariance = args.power_covariance.unwrap_or(settings.covariance);
                }
                (a, settings)
            })
            .collect(),
        kinds: args.params,
        runs: args.runs,
        rollouts: args.rollouts,
        seed: args.seed,
        perturbation_scale: 0.0,
        tracking,
    };
    let bar = progress_bar((config.learners.len() * args.runs) as u64, "runs");
    let comparison = compare(task.as_ref(), &init, &config, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let optimum = host_trainer::tasks::optimum(args.task);
    let summaries = comparison.summaries(optimum);
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    write(&args.output.join("returns.csv"), &comparison.returns_csv())?;
    write(&args.output.join("summary.csv"), &summary_csv(&summaries))?;
    for ext in ["svg", "png"] {
        host_trainer::report::plot::comparison(
            args.task,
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
