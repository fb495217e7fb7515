//! `core-runner`: the control core at 500 Hz on a SocketCAN interface.
//!
//! Runs `firmware-core`'s node with absolute deadlines, optionally under
//! `SCHED_FIFO` with locked memory, reports its period statistics in its
//! status messages and on exit, and stops cleanly on SIGINT or SIGTERM:
//! it holds position for a few ticks first.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use can_ports::socketcan::SocketCanPort;
use clap::Parser;
use core_linux::clock::{go_realtime, Release};
use core_linux::period::PeriodStats;
use core_linux::replay::ReplayTable;
use embedded_can::nb::Can;
use firmware_core::node::{HostNode, NodeConfig, Security};
use protocol::can::CanFrame;

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

#[derive(Debug, Parser)]
#[command(
    name = "core-runner",
    version,
    about = "The motor-primitive control core at 500 Hz on SocketCAN",
    after_help = "Example:\n  core-runner --can can0 --node 1 --key node1.key --realtime"
)]
struct Args {
    /// SocketCAN interface (MTU 72 unless --classic).
    #[arg(long, value_name = "IFACE")]
    can: String,
    /// This core's node number (0-15).
    #[arg(long, default_value_t = 1)]
    node: u8,
    /// Send classic 8-byte frames instead of CAN FD.
    #[arg(long)]
    classic: bool,
    /// Run under SCHED_FIFO with locked memory (needs privileges; says so if refused).
    #[arg(long)]
    realtime: bool,
    /// SCHED_FIFO priority.
    #[arg(long, default_value_t = 80)]
    priority: i32,
    /// Control period, µs.
    #[arg(long, default_value_t = 2000)]
    period_us: u64,
    /// Host heartbeat timeout, ms, after which a rollout holds.
    #[arg(long, default_value_t = 50)]
    heartbeat_timeout_ms: u64,
    /// Stop after this many ticks (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    ticks: Option<u64>,
    /// Key file of authenticated control (protocol 2; must not be world-readable).
    #[arg(long, value_name = "FILE", conflicts_with = "insecure")]
    key: Option<std::path::PathBuf>,
    /// Run the unauthenticated protocol 1 (tests, benches); without it and
    /// without --key the core refuses every secured command.
    #[arg(long)]
    insecure: bool,
    /// Ticks of the active policy's movement whose kernel activations are
    /// computed once, 250 a period from when the policy is armed, and
    /// replayed by every rollout (the same commands, bit for bit; the other
    /// ticks are computed). 640 bytes a tick, allocated at start; 0
    /// computes every tick.
    #[arg(long, value_name = "TICKS", default_value_t = 2500,
          value_parser = clap::value_parser!(u32).range(0..=100_000))]
    phase_table_ticks: u32,
}

type Core = HostNode<32768>;

/// One control period: the node's tick, replayed where `replay` holds the
/// active policy's table; its frames sent; then, after the frames, a
/// period's share of the table of a newly armed policy built.
fn period(
    node: &mut Core,
    replay: &mut ReplayTable,
    tick: u32,
    port: &mut SocketCanPort,
    dropped: &mut u64,
) {
    match replay.table() {
        Some(table) => node.tick_replaying(tick, table),
        None => node.tick(tick),
    };
    send_all(node, port, dropped);
    replay.refresh(node.active_policy());
}

fn send_all(node: &mut Core, port: &mut SocketCanPort, dropped: &mut u64) {
    while let Some(out) = node.pop_frame() {
        match CanFrame::standard(out.id, out.data()) {
            Some(frame) if port.transmit(&frame).is_ok() => {}
            _ => *dropped += 1,
        }
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    if args.node > 15 {
        anyhow::bail!("--node must be 0-15");
    }
    if args.period_us == 0 {
        anyhow::bail!("--period-us must be positive");
    }
    // SAFETY: installing an async-signal-safe handler that only stores an atomic.
    #[allow(unsafe_code)]
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
    if args.realtime {
        for problem in go_realtime(args.priority) {
            eprintln!("core-runner: {problem}");
        }
    }
    let mut port = SocketCanPort::open(&args.can)
        .with_context(|| format!("cannot open SocketCAN interface {}", args.can))?;
    let period_ns = args.period_us * 1_000;
    let ticks_of = |ms: u64| ((ms * 1_000_000).div_ceil(period_ns)) as u32;
    let mtu = if args.classic {
        protocol::framing::CLASSIC_MTU
    } else {
        protocol::framing::FD_MTU
    };
    let config = NodeConfig {
        heartbeat_timeout: ticks_of(args.heartbeat_timeout_ms),
        heartbeat_period: ticks_of(500),
        reassembly_timeout: ticks_of(50),
        observation_timeout: ticks_of(20),
        ..NodeConfig::new(args.node, mtu)
    };
    let security = if args.insecure {
        Security::Insecure
    } else {
        let keys = args
            .key
            .as_deref()
            .map(core_linux::keys::read_key_file)
            .transpose()?;
        if keys.is_none() {
            eprintln!(
                "core-runner: no --key: refusing every authenticated command (Hello, uploads, Arm, StartRollout); Stop is still obeyed"
            );
        }
        Security::Secured {
            keys,
            entropy: core_linux::keys::entropy()?,
        }
    };
    let mut node = Box::new(Core::with_security(config, security));
    let mut replay = ReplayTable::new(args.phase_table_ticks as usize)
        .context("cannot allocate the phase table's storage (--phase-table-ticks)")?;
    let mut stats = PeriodStats::new();
    let mut release = Release::new(period_ns);
    let mut dropped = 0u64;
    let mut tick: u64 = 0;
    eprintln!(
        "core-runner: node {} on {} at {} µs",
        args.node, args.can, args.period_us
    );
    // The loop allocates nothing: the node, the statistics, the phase
    // table's storage and the port are set up above.
    while !STOP.load(Ordering::SeqCst) && args.ticks.is_none_or(|n| tick < n) {
        let wake = release.wait();
        if let Some(p) = wake.period_ns {
            stats.record(p);
        }
        stats.overruns += wake.missed;
        while let Ok(frame) = port.receive() {
            node.receive_frame(&frame, tick as u32);
        }
        // The statistics are summarised twice a second, not every tick: the
        // 99th percentile walks the histogram.
        if tick % 250 == 0 {
            node.set_timing(stats.report());
        }
        period(&mut node, &mut replay, tick as u32, &mut port, &mut dropped);
        tick += 1;
    }
    // A clean stop holds position first.
    node.hold();
    for _ in 0..10 {
        release.wait();
        period(&mut node, &mut replay, tick as u32, &mut port, &mut dropped);
        tick += 1;
    }
    let r = stats.report();
    println!(
        "core-runner: {} ticks; period min {} µs, mean {} µs, max {} µs, p99 {} µs; {} missed release points; {} frames not sent; {:?}",
        tick,
        r.min_us,
        r.mean_us,
        r.max_us,
        r.p99_us,
        stats.overruns,
        dropped,
        node.stats()
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("core-runner: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
