//! `host-trainer image`: a policy file in its wire form, the postcard image
//! that the core's upload, the C library (`mp_core_load`) and the Python
//! package's `Policy.to_image` all carry.

use std::path::PathBuf;

use anyhow::{Context, Result};

use super::io::{read_policy, say, write_bytes};

pub const HELP: &str = "Example:
  host-trainer image --policy policy.json -o policy.bin";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The policy file (JSON).
    #[arg(long)]
    policy: PathBuf,
    /// Where to write the image.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    let policy = read_policy(&args.policy)?;
    let image = policy
        .to_image()
        .with_context(|| format!("cannot encode {}", args.policy.display()))?;
    write_bytes(&args.output, &image)?;
    say!(
        "wrote {} ({} bytes, {} dofs x {} kernels)",
        args.output.display(),
        image.len(),
        policy.dofs.len(),
        policy.kernels
    );
    Ok(())
}
