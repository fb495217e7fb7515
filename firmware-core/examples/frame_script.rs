//! Rewrites `tests/frame-script.bin`, the frame script the Cortex-M4F
//! firmware replays in place of a CAN bus (see `tests/frame_script.rs`):
//!
//! ```text
//! cargo run -p firmware-core --example frame_script
//! ```

fn main() -> std::io::Result<()> {
    // The script's observations come from the policy computed with libm, the
    // firmware's backend; a micromath build would write another script.
    if cfg!(feature = "micromath") {
        return Err(std::io::Error::other(
            "the frame script is generated with the default (libm) backend",
        ));
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/frame-script.bin");
    let script = core_fixtures::script_gen::generate();
    std::fs::write(path, &script)?;
    println!("wrote {path} ({} bytes)", script.len());
    Ok(())
}
