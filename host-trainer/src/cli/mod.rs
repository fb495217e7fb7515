//! The command line: one module per subcommand, each with its arguments
//! (clap derive, validated while parsing) and its `run`. What a subcommand
//! computes lives in the library; here it is read, called and reported.

pub mod compare;
pub mod decode;
pub mod demo;
pub mod deploy;
pub mod evaluate;
pub mod image;
pub mod imitate;
pub mod io;
pub mod learn;
pub mod recorded;
pub mod rollout;
pub mod tasks;
pub mod values;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "host-trainer",
    version,
    about = "Fit motor primitives to a demonstration and run them on the control core",
    after_help = "Example:\n  host-trainer imitate --demo sim-harness/demos/multi-hump.csv --basis auto -o policy.json\n  host-trainer rollout --policy policy.json -o trajectory.csv --with-derivatives"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fit a policy to a demonstration by locally weighted regression.
    #[command(after_help = imitate::HELP)]
    Imitate(imitate::Args),
    /// Run a policy on the core: open loop, or closed loop on a simulated task.
    #[command(after_help = rollout::HELP)]
    Rollout(rollout::Args),
    /// Improve a policy on a simulated task by trial and error.
    #[command(after_help = learn::HELP)]
    Learn(learn::Args),
    /// Compare learners over independent runs and plot their learning curves.
    #[command(after_help = compare::HELP)]
    Compare(compare::Args),
    /// Evaluate a policy on perturbed initial states: success rate with a 95 % interval, return, misses.
    #[command(after_help = evaluate::HELP)]
    Evaluate(evaluate::Args),
    /// Upload a policy to a core over SocketCAN and report what the core accepted.
    #[command(after_help = deploy::HELP)]
    Deploy(deploy::Args),
    /// Write a policy's image: the bytes the core loads (C library, upload, flash).
    #[command(after_help = image::HELP)]
    Image(image::Args),
    /// Decode a `candump -L` log (`-` for standard input): every message, and every error.
    #[command(after_help = decode::HELP)]
    Decode(decode::Args),
    /// List the simulated tasks and their parameters.
    #[command(after_help = "Example:\n  host-trainer tasks")]
    Tasks,
    /// The ball-in-a-cup pipeline end to end: imitation, PoWER, learned perceptual coupling, robustness.
    #[command(after_help = demo::HELP)]
    Demo(demo::Args),
}

impl Cli {
    /// Runs the subcommand.
    pub fn run(&self) -> Result<()> {
        match &self.command {
            Command::Imitate(args) => imitate::run(args),
            Command::Rollout(args) => rollout::run(args),
            Command::Learn(args) => learn::run(args),
            Command::Compare(args) => compare::run(args),
            Command::Evaluate(args) => evaluate::run(args),
            Command::Deploy(args) => deploy::run(args),
            Command::Image(args) => image::run(args),
            Command::Decode(args) => decode::run(args),
            Command::Tasks => {
                tasks::run();
                Ok(())
            }
            Command::Demo(args) => demo::run(args),
        }
    }
}
