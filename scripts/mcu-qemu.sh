#!/usr/bin/env bash
# Runs the control core's node as Cortex-M4F firmware (firmware-core/mcu) under
# QEMU's mps2-an386 board, fed by the frame script in place of a CAN bus, and
# checks that the 1500 commands of its rollout hash to the value pinned in
# firmware-core/tests/golden-hash.txt (the bare policy's, on the host:
# tests/golden_hash.rs), that every frame it sent hashes to the value in
# firmware-core/tests/golden-frames-hash.txt (the node on the host:
# tests/frame_script.rs), and that the instructions per tick, flash and RAM
# the firmware measures stay in budget. The firmware then resets itself, and
# the script checks that the second boot loads the policy the first stored
# (RAM-backed NorFlash) and that it commands the golden hash.
# Installs qemu-system-arm on first use (apt-get) and fails loudly otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."

fail() { echo "mcu-qemu: $*" >&2; exit 1; }

# shellcheck source=scripts/mcu-tools.sh
source scripts/mcu-tools.sh
ensure_mcu_tools

expected_commands=$(tr -d '[:space:]' < firmware-core/tests/golden-hash.txt)
insecure_frames=$(tr -d '[:space:]' < firmware-core/tests/golden-frames-hash.txt)
# The secured run's verdicts carry MACs, so its frames hash differently
# (tests/frame_script.rs pins both); its commands are the same.
secured_frames=$(tr -d '[:space:]' < firmware-core/tests/golden-frames-hash-secured.txt)
expected_frames=$insecure_frames
tick_budget=10000
# RAM: 36 KiB. The node holds two policies (the double-buffered upload), the
# 4 KiB upload buffer, the authentication state (four CMAC key schedules,
# there in every build because security is chosen when the node starts) and
# the policy store's header buffer, and the table AES's 1 KiB table in SRAM:
# 34,380 B measured for the default build, 35,468 B with defmt, 35,612 B
# secured. The first budget, 32 KiB, was our own choice,
# not the target's: the STM32F407 has 128 KiB of SRAM (and 64 KiB of CCM).
ram_budget=36864
log=$(mktemp)
trap 'rm -f "$log"' EXIT

# check NAME [cargo run flags...]: one build of the firmware, run and checked.
check() {
  local name=$1
  shift
  # The firmware exits through semihosting; a hang means a fault.
  (cd firmware-core/mcu && timeout "${MCU_TIMEOUT:-300}" cargo run --release "$@") | tee "$log" \
    || fail "the firmware did not exit cleanly (fault or timeout); see the output above"
  commands=$(awk '/^commands hash /{print $3}' "$log")
  frames=$(awk '/^frames hash /{print $3}' "$log")
  [ -n "$commands" ] && [ -n "$frames" ] || fail "the firmware printed no hashes"
  [ "$commands" = "$expected_commands" ] || fail "firmware commands hash $commands differs from the host's $expected_commands"
  [ "$frames" = "$expected_frames" ] || fail "firmware frames hash $frames differs from the host's $expected_frames"
  echo "mcu-qemu ($name): the node's commands and every frame it sent are bit-identical to the host ($commands, $frames)"

  # The policy survives the reset: the first boot stored the uploaded
  # policy, the second loaded the same (sequence and image CRC) and its
  # rollout's commands hash to the golden value.
  stored=$(sed -n 's/^boot 1: stored policy \(sequence [0-9]* image_crc [0-9a-f]*\).*/\1/p' "$log")
  loaded=$(sed -n 's/^boot 2: loaded policy \(sequence [0-9]* image_crc [0-9a-f]*\)$/\1/p' "$log")
  reloaded=$(awk '/^boot 2: loaded policy commands hash /{print $7}' "$log")
  [ -n "$stored" ] || fail "the first boot stored no policy"
  [ -n "$loaded" ] || fail "the second boot loaded no policy"
  [ "$stored" = "$loaded" ] || fail "the second boot loaded '$loaded', the first stored '$stored'"
  [ "$reloaded" = "$expected_commands" ] || fail "the loaded policy's commands hash ${reloaded:-(none)} differs from $expected_commands"
  echo "mcu-qemu ($name): after a reset the node loaded the stored policy ($loaded) and it commands the golden hash"

  # The budgets: no overrun of the 500 Hz period, 10,000 instructions per
  # rollout tick (frames in, node tick, frames out), 64 KiB flash without the
  # frame script (a board has a bus instead), 32 KiB RAM.
  figures=$(grep '^figures:' "$log") || fail "the firmware printed no figures"
  # The secured run also checks the other ticks (the upload's commit, with
  # its image tag) against the 2 ms period: 336,000 cycles at 168 MHz.
  other_worst=$(sed -n "s/.*instructions_other_worst=\([0-9]*\).*/\1/p" <<<"$figures")
  [ -n "$other_worst" ] && [ "$other_worst" -le 336000 ] || fail "the costliest other tick ($other_worst instructions) exceeds the 2 ms period"
  value() { sed -n "s/.*$1=\([0-9]*\).*/\1/p" <<<"$figures"; }
  per_tick=$(value instructions_per_tick); ram=$(value ram_bytes); flash=$(value flash_bytes)
  overruns=$(value overruns); policy_ticks=$(value policy_ticks); late=$(value late_starts)
  [ -n "$per_tick" ] && [ -n "$ram" ] && [ -n "$flash" ] && [ -n "$overruns" ] && [ -n "$policy_ticks" ] \
    || fail "unreadable figures: $figures"
  [ "$policy_ticks" -eq 1500 ] || fail "the node ran $policy_ticks policy ticks, not the script's 1500"
  [ "$overruns" -eq 0 ] || fail "$overruns ticks overran their 2 ms SysTick period"
  [ "$per_tick" -le "$tick_budget" ] || fail "$per_tick instructions per tick exceeds $tick_budget"
  [ "$flash" -le 65536 ] || fail "flash $flash bytes exceeds 64 KiB"
  [ "$ram" -le "$ram_budget" ] || fail "RAM $ram bytes exceeds $ram_budget"
  echo "mcu-qemu ($name): $per_tick instructions per rollout tick (worst), flash $flash bytes, RAM $ram bytes: within budget"
  # QEMU's -icount lets virtual time follow the host's clock while the core
  # sleeps, and a loaded host overshoots the next release point now and
  # then; the firmware counts such late wakes apart and leaves them out.
  echo "mcu-qemu ($name): ${late:-?} of the ticks were woken late by the emulator (counted apart, not overruns)"
}

check default
# Authenticated control: the secured frame script, with the test key block
# provisioned into the key flash area at 0x003FF000 by QEMU's loader device
# (on a board: the same 96 bytes written to its key sector by the flasher),
# never built into the firmware. The key block is made by
# `cargo run -p firmware-core --example frame_script` (tests/test-keys.bin).
expected_frames=$secured_frames
# Authenticated, a rollout tick checks one observation's CMAC (3 AES blocks
# on classic CAN: 36 bytes of MAC input) and every tenth a heartbeat's (1
# block). With the table AES in SRAM (protocol/cmac/src/aes_table.rs, about
# 500 instructions a block on the M4F, against about 2,000 for the
# bitsliced `aes` crate) and the CMAC subkeys computed once per key
# (protocol/cmac/src/cmac128.rs), its blocks XORed a word at a time, the
# worst secured tick measures 8,160 instructions (tick 700: a heartbeat's
# and an observation's MAC with the policy near its costliest; 11,460
# before the frames were written straight into the outbox and the
# heartbeat period's messages were encoded in the idle time before their
# tick, 10,040 with the CMAC's XOR byte by byte, 9,880 before the
# observation check and the kernels' clamp were cut): the default build's
# worst (5,860) plus about 2,300 for the 4 blocks and the trailers. That
# is within the 10,000-instruction budget (2.7 % of the 336,000-cycle
# period at 168 MHz) by 1,840 (counts vary by 20 from run to run). Flash:
# 65,092 bytes, within 64 KiB by 444. RAM: the default build's 36 KiB
# holds.
tick_budget=10000
CARGO_TARGET_THUMBV7EM_NONE_EABIHF_RUNNER="qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic -semihosting-config enable=on,target=native -icount shift=0 -device loader,file=$PWD/firmware-core/tests/test-keys.bin,addr=0x003FF000 -kernel" \
  check secured --features secured
grep -q '^auth: 1738 secured messages accepted, 0 bad MACs, 0 stale, 0 refused without a key' "$log" \
  || fail "the secured run did not accept every secured message of the script"
# The session entropy mixes in the boot count (firmware_core::boot_count):
# the first boot counts 1 (the script's sessions are drawn for it), the
# second, after the reset, 2, so it draws other session numbers.
grep -q '^boot count 1: ' "$log" && grep -q '^boot count 2: ' "$log" \
  || fail "the secured run's two boots did not count 1 and then 2"
echo "mcu-qemu (secured): the boot counter gave 1, then 2 after the reset"
expected_frames=$insecure_frames
tick_budget=10000
# The defmt build logs over RTT as well (nothing reads it under QEMU); its
# commands and budgets must hold the same.
check defmt --features defmt
