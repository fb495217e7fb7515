//! `host-trainer tasks`: every task with its constants and their sources,
//! and for the ball-in-cup tasks every constant of each plant
//! (`--tracking`).

use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{TaskId, TaskParameter};

use super::io::say;

fn show(p: &TaskParameter) {
    say!("  {:<14} {:<40} {}", p.name, p.value, p.source);
}

pub fn run() {
    for id in TaskId::ALL {
        let info = id.task().info();
        say!("{} ({}): {}", info.name(), info.section, info.summary);
        say!(
            "  dofs: {}; external dims: {}; duration {} s; {} kernels per dof",
            info.dofs.join(", "),
            info.ext_dims,
            info.duration,
            info.kernels
        );
        let plants = host_trainer::tasks::tracking(id, Some(Tracking::Ideal)).is_ok();
        if !plants {
            info.parameters.iter().for_each(show);
            say!();
            continue;
        }
        // The constants both plants share, then each plant's own.
        let each: Vec<(Tracking, Vec<TaskParameter>)> = Tracking::ALL
            .iter()
            .map(|&t| (t, host_trainer::tasks::on_plant(id, t).info().parameters))
            .collect();
        let shared = |p: &TaskParameter| each.iter().all(|(_, ps)| ps.contains(p));
        info.parameters.iter().filter(|p| shared(p)).for_each(show);
        let default = host_trainer::tasks::tracking(id, None).unwrap_or_default();
        for (t, parameters) in &each {
            let note = if *t == default { " (the default)" } else { "" };
            say!("  with --tracking {t}{note}:");
            parameters.iter().filter(|p| !shared(p)).for_each(show);
        }
        say!();
    }
}
