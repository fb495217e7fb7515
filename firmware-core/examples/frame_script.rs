//! Rewrites `tests/frame-script.bin` and `tests/frame-script-secured.bin`,
//! the frame scripts the Cortex-M4F firmware replays in place of a CAN bus
//! (unauthenticated, and secured with the test keys; see
//! `tests/frame_script.rs`), and `tests/test-keys.bin`, the test key block
//! the QEMU run provisions into the firmware's key flash area:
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
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests");
    for (name, bytes) in [
        ("frame-script.bin", core_fixtures::script_gen::generate()),
        (
            "frame-script-secured.bin",
            core_fixtures::script_gen::generate_secured(),
        ),
        (
            "test-keys.bin",
            core_fixtures::frame_script::test_key_block().to_vec(),
        ),
    ] {
        let path = format!("{dir}/{name}");
        std::fs::write(&path, &bytes)?;
        println!("wrote {path} ({} bytes)", bytes.len());
    }
    Ok(())
}
