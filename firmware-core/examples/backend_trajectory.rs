//! Measures what the math backend does to a trajectory.
//!
//! Runs the 7-DOF, 1.5 s benchmark policy (31 kernels per dof, 13 coupling
//! kernels over a 3-D external variable, perturbed observations) and either
//! writes every command's bits to a file or compares them with a file written
//! by a build with the other backend:
//!
//! ```text
//! cargo run --release -p firmware-core --example backend_trajectory -- write /tmp/libm.bin
//! cargo run --release -p firmware-core --example backend_trajectory --features micromath -- compare /tmp/libm.bin
//! ```

use std::process::ExitCode;

fn trajectory() -> Vec<f32> {
    let mut policy = core_fixtures::coupled_7dof();
    let mut out = Vec::new();
    for t in 0..750 {
        let o = core_fixtures::perturbed_observation(&policy, t);
        let tick = policy.tick(Some(&o));
        for d in tick.desired.iter().take(7) {
            out.extend([d.position, d.velocity, d.acceleration]);
        }
    }
    out
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let values = trajectory();
    match args.as_slice() {
        [cmd, path] if cmd == "write" => {
            let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            if let Err(e) = std::fs::write(path, bytes) {
                eprintln!("cannot write {path}: {e}");
                return ExitCode::FAILURE;
            }
            println!(
                "{} values from backend {} written to {path}",
                values.len(),
                firmware_core::math::BACKEND
            );
            ExitCode::SUCCESS
        }
        [cmd, path] if cmd == "compare" => {
            let bytes = match std::fs::read(path) {
                Ok(b) => b,
                Err(e) => {
                    eprintln!("cannot read {path}: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let other: Vec<f32> = bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            if other.len() != values.len() {
                eprintln!(
                    "{path} holds {} values, expected {}",
                    other.len(),
                    values.len()
                );
                return ExitCode::FAILURE;
            }
            for (what, offset) in [("position", 0), ("velocity", 1), ("acceleration", 2)] {
                let (mut worst, mut range) = (0.0f32, 0.0f32);
                for (a, b) in values.iter().zip(&other).skip(offset).step_by(3) {
                    worst = worst.max((a - b).abs());
                    range = range.max(b.abs());
                }
                println!(
                    "{what:>12}: max |{} - reference| = {worst:.3e} (max |reference| = {range:.3e}, {:.3e} relative)",
                    firmware_core::math::BACKEND,
                    worst / range
                );
            }
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!("usage: backend_trajectory write FILE | compare FILE");
            ExitCode::FAILURE
        }
    }
}
