//! Replays the frame script through the core node, for an instruction
//! counter (`valgrind --tool=callgrind target/release/examples/node_profile`):
//! where a node tick's work goes (policy, command encoding, segmentation).

use core_fixtures::frame_script::{bench_config, BenchNode, Replay, Script};

fn main() -> std::io::Result<()> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/frame-script.bin");
    let bytes = std::fs::read(path)?;
    let script = Script::parse(&bytes).map_err(|e| std::io::Error::other(format!("{e:?}")))?;
    let mut node = Box::new(BenchNode::new(bench_config()));
    let mut replay = Replay::new(&script);
    for t in 0..script.ticks() {
        replay.step(&mut node, t);
    }
    println!(
        "{} ticks, {} frames out, frames hash {:016x}",
        script.ticks(),
        replay.frames_out,
        replay.frame_hash
    );
    Ok(())
}
