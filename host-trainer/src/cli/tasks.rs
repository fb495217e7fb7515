//! `host-trainer tasks`: every task with its constants and their sources.

use sim_harness::TaskId;

use super::io::say;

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
        for p in &info.parameters {
            say!("  {:<14} {:<40} {}", p.name, p.value, p.source);
        }
        say!();
    }
}
