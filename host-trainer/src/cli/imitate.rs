//! `host-trainer imitate`: a policy fitted to a demonstration.

use std::path::PathBuf;

use anyhow::Result;
use host_trainer::imitation::{derivatives, DEFAULT_COUPLING_KERNELS};
use host_trainer::{imitate, BasisChoice, ImitationOptions};

use super::io::{say, write};
use super::recorded;
use super::values;

pub const HELP: &str = "Examples:
  host-trainer imitate --demo sim-harness/demos/multi-hump.csv --basis auto -o policy.json
  host-trainer imitate --demo sim-harness/demos/teach.mcap -o policy.json   (lists the topics)
  host-trainer imitate --demo sim-harness/demos/teach.mcap --topic /joint_states -o policy.json
  host-trainer imitate --demo sim-harness/demos/cup.c3d --markers cup_rim_1,cup_rim_2,cup_rim_3,cup_rim_4 -o cup.json

The demonstration is CSV: a header row, `t` (seconds, strictly increasing) first,
one column per degree of freedom, optional `<name>.vel`/`<name>.acc` columns, and
external variables in columns named `ext_…` (fitted as the expected external state
of a perceptually coupled policy). A `.mcap` file (ROS 2 bag) gives the JointState, PoseStamped or
TransformStamped messages of --topic, timed by their headers; a `.c3d` file (motion capture) the
mean position of --markers, in metres, with dropouts up to 50 ms interpolated.";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Demonstration: CSV, MCAP (ROS 2 bag) or C3D (motion capture) file.
    #[arg(long, value_name = "FILE")]
    demo: PathBuf,
    #[command(flatten)]
    recorded: recorded::ReadArgs,
    /// Shape kernels per degree of freedom (2-128), or `auto` for cross-validation.
    #[arg(long, default_value = "31", value_parser = values::basis, value_name = "N|auto")]
    basis: BasisChoice,
    /// Coupling kernels per degree of freedom when the demonstration has `ext_` columns (0 or 2-32).
    #[arg(long, default_value_t = DEFAULT_COUPLING_KERNELS, value_name = "M")]
    coupling_kernels: u16,
    /// Half-width in samples of the derivative filter used when the file has no `.vel`/`.acc` columns.
    #[arg(long, default_value_t = derivatives::DEFAULT_HALF_WIDTH, value_name = "W")]
    derivative_window: usize,
    /// Where to write the policy (JSON).
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    let Some(demo) = recorded::load(&args.demo, &args.recorded)? else {
        return Ok(());
    };
    let options = ImitationOptions {
        basis: args.basis,
        coupling_kernels: args.coupling_kernels,
        derivative_half_width: args.derivative_window,
    };
    let imitation = imitate(&demo, &options)?;
    let policy = &imitation.policy;
    if let Some((chosen, best)) = imitation.held_out_errors() {
        say!(
            "cross-validation: {} kernels (held-out error {chosen:.4}, best over 2-128: {best:.4})",
            policy.kernels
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
    let errors = host_trainer::policy::relative_rms_error(policy, &demo)?;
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
