//! Replays the frame script through the core node, for an instruction
//! counter (`valgrind --tool=callgrind target/release/examples/node_profile
//! [--replay]`): where a node tick's work goes (policy, command encoding,
//! segmentation). With `--replay` the rollout's ticks replay the armed
//! policy's phase table, as the Linux `core-runner` does, the table built
//! before the counted pass.

use core_fixtures::frame_script::{bench_config, BenchNode, Replay, Script};
use firmware_core::phase_table::{PhaseEntry, PhaseTable};

/// The script through a fresh node, its ticks replayed from `table` if
/// given. Never inlined, so that a profiler can count it alone
/// (`--toggle-collect='node_profile::counted_pass'`).
#[inline(never)]
fn counted_pass<'a>(
    script: &Script<'a>,
    table: Option<&PhaseTable<Vec<f32>, Vec<PhaseEntry>>>,
) -> (Replay<'a>, u32) {
    let mut node = Box::new(BenchNode::new(bench_config()));
    let mut replay = Replay::new(script);
    let mut replayed_ticks = 0u32;
    for t in 0..script.ticks() {
        replay.deliver(&mut node, t);
        let tick = match table {
            Some(table) => {
                replayed_ticks += u32::from(
                    node.active_policy()
                        .is_some_and(|p| p.replays_next_tick(table)),
                );
                node.tick_replaying(t, table)
            }
            None => node.tick(t),
        };
        replay.record(&node, &tick);
        Replay::take_frames(&mut node);
    }
    (replay, replayed_ticks)
}

fn main() -> std::io::Result<()> {
    let replayed = std::env::args().any(|a| a == "--replay");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/frame-script.bin");
    let bytes = std::fs::read(path)?;
    let script = Script::parse(&bytes).map_err(|e| std::io::Error::other(format!("{e:?}")))?;
    // The table of the script's policy, from a first pass, so that the
    // counted pass holds no table building.
    let mut table: Option<PhaseTable<Vec<f32>, Vec<PhaseEntry>>> = None;
    if replayed {
        let mut armed = Box::new(BenchNode::new(bench_config()));
        let mut first = Replay::new(&script);
        for t in 0..script.ticks() {
            first.step(&mut armed, t);
            if let (None, Some(p)) = (&table, armed.active_policy()) {
                let ticks = script.ticks() as usize;
                let values = vec![0.0; p.phase_table_values(ticks)];
                table = p
                    .phase_table(vec![PhaseEntry::default(); ticks], values)
                    .ok();
            }
        }
    }
    let (replay, replayed_ticks) = counted_pass(&script, table.as_ref());
    println!(
        "{} ticks ({} replayed), {} frames out, frames hash {:016x}",
        script.ticks(),
        replayed_ticks,
        replay.frames_out,
        replay.frame_hash
    );
    Ok(())
}
