//! The golden hash: every command of the 1,500-tick, 7-DOF coupled benchmark
//! rollout, hashed. The Cortex-M4F build under QEMU (`firmware-core/mcu`)
//! prints the same hash in the test command; both are pinned to
//! `golden-hash.txt`, so host and target compute the same bits. The hash is
//! the libm backend's (the default, and the firmware's); micromath's
//! approximations give other bits, so under that feature only the capacity
//! invariance is checked.

#[test]
fn host_commands_hash_to_the_golden_value_at_both_capacities() {
    let golden = u64::from_str_radix(include_str!("golden-hash.txt").trim(), 16).unwrap();
    let host = core_fixtures::command_hash(&mut core_fixtures::coupled_7dof(), 1500);
    let small = core_fixtures::command_hash(&mut core_fixtures::coupled_7dof_mcu(), 1500);
    assert_eq!(small, host, "the capacity must not change a bit");
    if cfg!(not(feature = "micromath")) {
        assert_eq!(host, golden, "host hash {host:016x}");
    }
}
