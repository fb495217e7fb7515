//! The frame script the Cortex-M4F firmware replays in place of a CAN bus
//! (`tests/frame-script.bin`, format in `fixtures/src/frame_script.rs`):
//! it must be what the protocol crate generates today, and replayed through
//! the core node on the host it must give the pinned hashes, which the
//! firmware under QEMU must print too (`scripts/mcu-qemu.sh`).
//!
//! Rewrite the script with `cargo run -p firmware-core --example frame_script`,
//! then the frames' golden hash with the value this test prints.

use core_fixtures::frame_script::{
    bench_config, BenchNode, Replay, Script, ScriptError, HEADER_LEN,
};
use protocol::message::ControllerState;

const SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/frame-script.bin");

fn golden(text: &str) -> u64 {
    u64::from_str_radix(text.trim(), 16).expect("a golden hash is 16 hex digits")
}

#[test]
fn the_committed_script_is_current() {
    // The observations are perturbations of the expected state of a policy
    // computed with libm; micromath's policy expects other bits.
    if cfg!(feature = "micromath") {
        return;
    }
    let committed = std::fs::read(SCRIPT).unwrap_or_default();
    assert!(
        committed == core_fixtures::script_gen::generate(),
        "{SCRIPT} is missing or stale; run `cargo run -p firmware-core --example frame_script`"
    );
}

#[test]
fn a_node_that_replays_a_phase_table_sends_the_same_frames() {
    use firmware_core::phase_table::{PhaseEntry, PhaseTable};
    let bytes = std::fs::read(SCRIPT).expect("the frame script is committed");
    let script = Script::parse(&bytes).expect("the committed script is well formed");
    let mut plain_node = Box::new(BenchNode::new(bench_config()));
    let mut plain = Replay::new(&script);
    for t in 0..script.ticks() {
        plain.step(&mut plain_node, t);
    }
    // The table is built between ticks once a policy is armed, as a Linux
    // core builds it, then every rollout tick replays it.
    let mut node = Box::new(BenchNode::new(bench_config()));
    let mut replay = Replay::new(&script);
    let mut table: Option<PhaseTable<Vec<f32>, Vec<PhaseEntry>>> = None;
    let mut replayed_ticks = 0;
    for t in 0..script.ticks() {
        replay.deliver(&mut node, t);
        let tick = match &table {
            Some(table) => {
                let replays = node
                    .active_policy()
                    .is_some_and(|p| p.replays_next_tick(table));
                let tick = node.tick_replaying(t, table);
                replayed_ticks += usize::from(replays && tick.ran_policy);
                tick
            }
            None => node.tick(t),
        };
        replay.record(&node, &tick);
        Replay::take_frames(&mut node);
        if let (None, Some(policy)) = (&table, node.active_policy()) {
            let ticks = 2000;
            let values = vec![0.0; policy.phase_table_values(ticks)];
            table = policy
                .phase_table(vec![PhaseEntry::default(); ticks], values)
                .ok();
        }
    }
    assert_eq!(
        (replay.frame_hash, replay.command_hash, replay.frames_out),
        (plain.frame_hash, plain.command_hash, plain.frames_out)
    );
    assert_eq!(node.stats(), plain_node.stats());
    assert_eq!(replayed_ticks, replay.policy_ticks as usize);
    assert!(replayed_ticks > 1000, "{replayed_ticks}");
}

#[test]
fn replayed_through_the_node_the_script_gives_the_golden_hashes() {
    let bytes = std::fs::read(SCRIPT).expect("the frame script is committed");
    let script = Script::parse(&bytes).expect("the committed script is well formed");
    let mut node = Box::new(BenchNode::new(bench_config()));
    let mut replay = Replay::new(&script);
    let mut states = Vec::new();
    for t in 0..script.ticks() {
        let tick = replay.step(&mut node, t);
        if states.last() != Some(&tick.state) {
            states.push(tick.state);
        }
    }
    assert!(!replay.pending(), "every scripted frame is delivered");
    // A runner that gives the node its idle time after each tick (as the
    // Cortex-M4F firmware does) sees every frame the same.
    let mut idle_node = Box::new(BenchNode::new(bench_config()));
    let mut idle_replay = Replay::new(&script);
    for t in 0..script.ticks() {
        idle_replay.step(&mut idle_node, t);
        idle_node.idle(t);
    }
    assert_eq!(
        (idle_replay.frame_hash, idle_replay.frames_out),
        (replay.frame_hash, replay.frames_out)
    );
    assert_eq!(idle_node.stats(), node.stats());
    use ControllerState as S;
    assert_eq!(
        states,
        [S::Idle, S::Loading, S::Idle, S::Armed, S::Running, S::Armed]
    );
    let stats = node.stats();
    assert_eq!(
        (
            stats.bad_frames,
            stats.stale,
            stats.uploads_accepted,
            stats.rollouts,
            stats.dropped_out
        ),
        (0, 0, 1, 1, 0),
        "{stats:?}"
    );
    assert_eq!(
        replay.policy_ticks,
        core_fixtures::script_gen::ROLLOUT_TICKS
    );
    println!(
        "frame script: {} ticks, {} frames out, frames hash {:016x}, commands hash {:016x}",
        script.ticks(),
        replay.frames_out,
        replay.frame_hash,
        replay.command_hash
    );
    // The node's commands are the bare policy's, bit for bit: the same
    // golden hash as `golden_hash.rs` (libm backend).
    if cfg!(not(feature = "micromath")) {
        assert_eq!(
            replay.command_hash,
            golden(include_str!("golden-hash.txt")),
            "commands hash {:016x}",
            replay.command_hash
        );
        assert_eq!(
            replay.frame_hash,
            golden(include_str!("golden-frames-hash.txt")),
            "frames hash {:016x}",
            replay.frame_hash
        );
    }
}

#[test]
fn a_damaged_script_is_a_typed_error() {
    let good = core_fixtures::script_gen::generate();
    assert!(Script::parse(&good).is_ok());
    assert_eq!(
        Script::parse(&good[..3]).err(),
        Some(ScriptError::BadHeader)
    );
    let mut magic = good.clone();
    magic[0] ^= 1;
    assert_eq!(Script::parse(&magic).err(), Some(ScriptError::BadHeader));
    // The first record: tick 0, then its id and length.
    assert_eq!(
        Script::parse(&good[..HEADER_LEN + 5]).err(),
        Some(ScriptError::Truncated(HEADER_LEN))
    );
    let mut long = good.clone();
    long[HEADER_LEN + 6] = 65;
    assert_eq!(
        Script::parse(&long).err(),
        Some(ScriptError::TooLong(HEADER_LEN))
    );
    let mut back = good[..HEADER_LEN].to_vec();
    back.extend_from_slice(&[5, 0, 0, 0, 0x10, 0x02, 0]);
    back.extend_from_slice(&[4, 0, 0, 0, 0x10, 0x02, 0]);
    assert_eq!(
        Script::parse(&back).err(),
        Some(ScriptError::OutOfOrder(HEADER_LEN + 7))
    );
}

proptest::proptest! {
    #[test]
    fn no_bytes_make_the_parser_or_the_replay_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..400)) {
        let mut file = b"DMPF".to_vec();
        file.extend_from_slice(&bytes);
        if let Ok(script) = Script::parse(&file) {
            let mut node = Box::new(BenchNode::new(bench_config()));
            let mut replay = Replay::new(&script);
            for t in 0..script.ticks().min(64) {
                replay.step(&mut node, t);
            }
        }
    }
}

const SECURED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/frame-script-secured.bin"
);
const KEYS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/test-keys.bin");

/// The secured script (issue 15): every host command and observation MAC'd
/// with the test keys that the QEMU run provisions. Replayed through a node
/// keyed from the test key block, the rollout's commands are the golden
/// ones, bit for bit, and its frames (the verdicts now carry MACs) hash to
/// `golden-frames-hash-secured.txt`.
#[test]
fn the_secured_script_is_current_and_gives_the_same_commands() {
    if cfg!(feature = "micromath") {
        return;
    }
    let committed = std::fs::read(SECURED).unwrap_or_default();
    assert!(
        committed == core_fixtures::script_gen::generate_secured(),
        "{SECURED} is missing or stale; run `cargo run -p firmware-core --example frame_script`"
    );
    let block = std::fs::read(KEYS).unwrap_or_default();
    assert_eq!(block, core_fixtures::frame_script::test_key_block());
    let (keys, seed) = firmware_core::auth::read_key_block(&block).unwrap();
    // The firmware's first boot: its boot counter gives 1.
    let entropy =
        firmware_core::auth::boot_entropy(&keys, seed, core_fixtures::frame_script::TEST_BOOT);
    let script = Script::parse(&committed).unwrap();
    let security = firmware_core::node::Security::Secured {
        keys: Some(keys),
        entropy,
    };
    let mut node = Box::new(BenchNode::with_security(bench_config(), security.clone()));
    let mut replay = Replay::new(&script);
    for t in 0..script.ticks() {
        replay.step(&mut node, t);
    }
    // The idle time's work ahead changes no frame, no freshness value.
    let mut idle_node = Box::new(BenchNode::with_security(bench_config(), security));
    let mut idle_replay = Replay::new(&script);
    for t in 0..script.ticks() {
        idle_replay.step(&mut idle_node, t);
        idle_node.idle(t);
    }
    assert_eq!(idle_replay.frame_hash, replay.frame_hash);
    let stats = node.stats();
    let auth = node.auth_stats();
    assert_eq!(
        (
            stats.bad_frames,
            stats.stale,
            stats.uploads_accepted,
            stats.rollouts
        ),
        (0, 0, 1, 1),
        "{stats:?}"
    );
    assert_eq!(
        (
            auth.bad_mac,
            auth.stale,
            auth.no_session,
            auth.bad_images,
            auth.sessions
        ),
        (0, 0, 0, 0, 1),
        "{auth:?}"
    );
    println!(
        "secured frame script: {} frames out, frames hash {:016x}, commands hash {:016x}, {} secured messages accepted",
        replay.frames_out, replay.frame_hash, replay.command_hash, auth.accepted
    );
    assert_eq!(replay.command_hash, golden(include_str!("golden-hash.txt")));
    assert_eq!(
        replay.frame_hash,
        golden(include_str!("golden-frames-hash-secured.txt")),
        "frames hash {:016x}",
        replay.frame_hash
    );
}
