//! Rewrites the bundled demonstrations under `sim-harness/demos/`.

use sim_harness::synthetic::{bundled, demos_dir};
use sim_harness::WriteOptions;

fn main() -> std::io::Result<()> {
    let dir = demos_dir();
    std::fs::create_dir_all(&dir)?;
    for (name, demo) in bundled() {
        let path = dir.join(name);
        std::fs::write(&path, demo.to_csv(WriteOptions::default()))?;
        println!("wrote {} ({} samples)", path.display(), demo.len());
    }
    Ok(())
}
