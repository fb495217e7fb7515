//! `host-trainer deploy`: a policy uploaded to a core over SocketCAN.

use std::path::PathBuf;

use anyhow::Result;

pub const HELP: &str = "Example:
  host-trainer deploy --can can0 --policy out/cup/learned.json --node 1 --key node1.key";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// SocketCAN interface (MTU 72 for CAN FD frames, 16 with --classic).
    #[arg(long, value_name = "IFACE")]
    can: String,
    /// Policy file (JSON).
    #[arg(long, value_name = "FILE")]
    policy: PathBuf,
    /// The core's node number (0-15).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(0..=15))]
    node: u8,
    /// Send classic 8-byte CAN frames instead of CAN FD.
    #[arg(long)]
    classic: bool,
    /// Key file (the `host` and `core` keys; must not be world-readable):
    /// authenticated control, protocol 2.
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with = "insecure",
        required_unless_present = "insecure"
    )]
    key: Option<PathBuf>,
    /// Speak the unauthenticated protocol 1 to a core run with --insecure.
    #[arg(long)]
    insecure: bool,
}

#[cfg(target_os = "linux")]
pub fn run(args: &Args) -> Result<()> {
    use anyhow::Context;
    use host_trainer::can::{deploy, Link};

    use super::io::{read_policy, say};

    let file = read_policy(&args.policy)?;
    let port = can_ports::socketcan::SocketCanPort::open(&args.can)
        .with_context(|| format!("cannot open SocketCAN interface {}", args.can))?;
    let mtu = if args.classic {
        protocol::framing::CLASSIC_MTU
    } else {
        protocol::framing::FD_MTU
    };
    let mut link = match &args.key {
        Some(path) => {
            let keys =
                host_trainer::can::HostKeys::from_file(&host_trainer::can::KeyFile::read(path)?)?;
            // The hello freshness must be above every one the core accepted
            // since it started: the wall clock in microseconds only grows
            // from one run of the trainer to the next.
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .context("the system clock is before 1970")?;
            Link::secured(port, mtu, &keys, now.as_micros() as u64)
        }
        None => Link::new(port, mtu),
    };
    let report = deploy(&mut link, args.node, &file, 500, || {
        std::thread::sleep(std::time::Duration::from_millis(2))
    })?;
    say!(
        "core {} on {}: protocol {}, schema {:#010x}, capacity {} dofs x {} kernels, {} coupling kernels, {} external dims",
        args.node,
        args.can,
        report.version.0,
        report.version.1,
        report.capacity.dofs,
        report.capacity.kernels,
        report.capacity.coupling_kernels,
        report.capacity.ext_dims
    );
    match report.stored_before {
        Some(s) => say!(
            "stored on the core before: policy #{} (image CRC {:#010x})",
            s.sequence,
            s.image_crc
        ),
        None => say!("stored on the core before: nothing (no storage, or nothing committed yet)"),
    }
    say!(
        "accepted {} ({} bytes, image CRC {:#010x}) after {} attempt(s); it becomes active when the core is armed",
        args.policy.display(),
        report.image_bytes,
        report.image_crc,
        report.attempts
    );
    match report.stored_after {
        Some(s) if report.persisted() => say!(
            "stored on the core as policy #{}: it survives a power cycle",
            s.sequence
        ),
        Some(s) => say!(
            "not stored: the core still holds policy #{} (image CRC {:#010x}); it is lost at the next power cycle",
            s.sequence,
            s.image_crc
        ),
        None => say!("not stored: the core keeps no policy across a power cycle"),
    }
    Ok(())
}

#[cfg(not(target_os = "linux"))]
pub fn run(_args: &Args) -> Result<()> {
    anyhow::bail!("deploy needs SocketCAN, which only Linux has")
}
