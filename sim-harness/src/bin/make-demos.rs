//! Rewrites the bundled demonstrations under `sim-harness/demos/`.

use sim_harness::bundled::{generate, source_dir};
use sim_harness::WriteOptions;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = source_dir();
    std::fs::create_dir_all(&dir)?;
    for (name, demo) in generate()? {
        let path = dir.join(name);
        std::fs::write(&path, demo.to_csv(WriteOptions::default()))?;
        println!("wrote {} ({} samples)", path.display(), demo.len());
    }
    Ok(())
}
