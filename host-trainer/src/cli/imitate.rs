//! `host-trainer imitate`: a policy fitted to a demonstration, or to
//! several demonstrations of one skill.

use std::path::PathBuf;

use anyhow::Result;
use host_trainer::imitation::{
    derivatives, imitate_all, pool, FitChoice, FitMethod, GoalMotion, DEFAULT_COUPLING_KERNELS,
};
use host_trainer::{BasisChoice, ImitationOptions};

use super::io::{say, write};
use super::recorded;
use super::values;

pub const HELP: &str = "Examples:
  host-trainer imitate --demo sim-harness/demos/multi-hump.csv --basis auto -o policy.json
  host-trainer imitate --demo a.csv --demo b.csv --demo c.csv --basis 31 --fit global -o policy.json
  host-trainer imitate --demo sim-harness/demos/teach.mcap -o policy.json   (lists the topics)
  host-trainer imitate --demo sim-harness/demos/teach.mcap --topic /joint_states -o policy.json
  host-trainer imitate --demo sim-harness/demos/cup.c3d --markers cup_rim_1,cup_rim_2,cup_rim_3,cup_rim_4 -o cup.json
  host-trainer imitate --demo sim-harness/demos/strike.csv --final-velocity -o strike.json

The demonstration is CSV: a header row, `t` (seconds, strictly increasing) first,
one column per degree of freedom, optional `<name>.vel`/`<name>.acc` columns, and
external variables in columns named `ext_…` (fitted as the expected external state
of a perceptually coupled policy). A `.mcap` file (ROS 2 bag) gives the JointState, PoseStamped or
TransformStamped messages of --topic, timed by their headers; a `.c3d` file (motion capture) the
mean position of --markers, in metres, with dropouts up to 50 ms interpolated. Several --demo files
of one skill (same columns) are time-normalised to their mean duration and fitted together. A
demonstration that starts moving gives the policy a start velocity; with --final-velocity one that
ends moving gives it a moving goal (see docs/imitation.md).";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Demonstration: CSV, MCAP (ROS 2 bag) or C3D (motion capture) file; repeat for several
    /// demonstrations of one skill.
    #[arg(long, value_name = "FILE", required = true)]
    demo: Vec<PathBuf>,
    #[command(flatten)]
    recorded: recorded::ReadArgs,
    /// Shape kernels per degree of freedom (2-128), or `auto` for cross-validation.
    #[arg(long, default_value = "31", value_parser = values::basis, value_name = "N|auto")]
    basis: BasisChoice,
    /// Regression of the weights: `lwr` (the thesis's eq. 3.9), `global` (regularised least squares over all kernels) or `auto` (cross-validation picks); `auto` or `global` for recorded motion, see docs/imitation.md.
    #[arg(long, default_value = "lwr", value_name = "lwr|global|auto")]
    fit: FitChoice,
    /// Coupling kernels per degree of freedom when the demonstration has `ext_` columns (0 or 2-32).
    #[arg(long, default_value_t = DEFAULT_COUPLING_KERNELS, value_name = "M")]
    coupling_kernels: u16,
    /// Half-width in samples (1-25) of the derivative filter used when the file has no `.vel`/`.acc` columns, or `auto` (leave-one-out cross-validation per column).
    #[arg(long, default_value = "2", value_name = "W|auto")]
    derivative_window: derivatives::Window,
    /// The movement ends moving (a hit, a throw): the goal moves with the demonstration's final velocity (Mülling et al. 2013), so the reproduction passes its last sample at that velocity instead of coming to rest there.
    #[arg(long)]
    final_velocity: bool,
    /// Where to write the policy (JSON).
    #[arg(short, long, value_name = "FILE")]
    output: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    let mut demos = Vec::with_capacity(args.demo.len());
    for path in &args.demo {
        // `None`: the file's topics were listed, there is nothing to fit.
        let Some(demo) = recorded::load(path, &args.recorded)? else {
            return Ok(());
        };
        demos.push(demo);
    }
    let options = ImitationOptions {
        basis: args.basis,
        fit: args.fit,
        coupling_kernels: args.coupling_kernels,
        derivative_window: args.derivative_window,
        goal: if args.final_velocity {
            GoalMotion::Moving
        } else {
            GoalMotion::Fixed
        },
    };
    let imitation = imitate_all(&demos, &options)?;
    let policy = &imitation.policy;
    if let Some((chosen, best)) = imitation.held_out_errors() {
        match args.fit {
            FitChoice::Auto => say!(
                "cross-validation: {} kernels, {} fit (held-out error {chosen:.4}, best tried: {best:.4})",
                policy.kernels,
                imitation.method.name()
            ),
            FitChoice::Fixed(_) => say!(
                "cross-validation: {} kernels (held-out error {chosen:.4}, best over 2-128: {best:.4})",
                policy.kernels
            ),
        }
    }
    if let (FitChoice::Auto, Some(scores)) = (args.fit, &imitation.cross_validation) {
        let at: Vec<String> = scores
            .iter()
            .filter(|s| s.kernels == policy.kernels)
            .map(|s| format!("{} {:.4}", s.method.name(), s.error))
            .collect();
        say!(
            "held-out error at {} kernels: {}",
            policy.kernels,
            at.join(", ")
        );
    }
    let duration = pool::common_duration(&demos);
    let names: Vec<&str> = policy.dofs.iter().map(|d| d.name.as_str()).collect();
    // The thesis's LWR goes without saying, so its report reads as it always did.
    let fit = match imitation.method {
        FitMethod::Lwr => String::new(),
        other => format!(" ({} fit)", other.name()),
    };
    say!(
        "fitted {} dof(s) [{}] x {} kernels{fit} over {:.3} s (tau = {})",
        policy.dofs.len(),
        names.join(", "),
        policy.kernels,
        duration,
        policy.constants.tau
    );
    if policy.dofs.iter().any(|d| d.start_velocity != 0.0) {
        let v: Vec<String> = policy
            .dofs
            .iter()
            .map(|d| format!("{} {}", d.name, d.start_velocity))
            .collect();
        say!("starts moving: start velocity {} (unit/s)", v.join(", "));
    }
    if args.final_velocity {
        let v: Vec<String> = policy
            .dofs
            .iter()
            .map(|d| format!("{} {}", d.name, d.final_velocity))
            .collect();
        say!("ends moving: final velocity {} (unit/s)", v.join(", "));
    }
    if !policy.external.is_empty() {
        say!(
            "perceptual coupling: {} external variable(s), {} coupling kernels, gains start at zero",
            policy.external.len(),
            policy.coupling_kernels
        );
    }
    let per_dof = |values: &[f64]| -> String {
        policy
            .dofs
            .iter()
            .zip(values)
            .map(|(d, e)| format!("{} {:.3} %", d.name, 100.0 * e))
            .collect::<Vec<_>>()
            .join(", ")
    };
    // Each demonstration is compared on the common time axis the fit used.
    let mut errors = vec![0.0; policy.dofs.len()];
    for demo in &demos {
        let e =
            host_trainer::policy::relative_rms_error(policy, &pool::normalised(demo, duration))?;
        for (sum, e) in errors.iter_mut().zip(e) {
            *sum += e / demos.len() as f64;
        }
    }
    if demos.len() == 1 {
        say!(
            "reproduction RMS error relative to each dof's range: {}",
            per_dof(&errors)
        );
    } else {
        say!(
            "reproduction RMS error relative to each dof's range, mean over the {} demonstrations: {}",
            demos.len(),
            per_dof(&errors)
        );
        say!(
            "spread between the demonstrations (RMS from their mean): {}",
            per_dof(&pool::spread(&demos, policy.ticks()))
        );
    }
    write(&args.output, &policy.to_json())?;
    say!("wrote {}", args.output.display());
    Ok(())
}
