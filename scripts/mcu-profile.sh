#!/usr/bin/env bash
# An instruction profile of the Cortex-M4F firmware (firmware-core/mcu) as
# scripts/mcu-qemu.sh runs it: QEMU logs every translated block and every
# execution of one (-d in_asm,exec,nochain), each block's executions times
# its instructions are summed per source line of the firmware's debug
# information (addr2line), and the lines and the blocks that cost most are
# printed. The whole run is counted (both boots: the frame script's 1,500
# rollout ticks and the second boot's 1,500 ticks of the stored policy,
# the upload and the frames); QEMU models no cycles, so these are
# instructions, as the firmware's own counts are.
#
#   scripts/mcu-profile.sh [LINES] [BLOCKS]     (default 40 lines, 15 blocks)
#
# Installs qemu-system-arm (apt-get) and the thumbv7em target as
# mcu-qemu.sh does; needs python3 and addr2line (binutils) or llvm-addr2line.
set -euo pipefail
cd "$(dirname "$0")/.."

fail() { echo "mcu-profile: $*" >&2; exit 1; }
lines=${1:-40}
blocks=${2:-15}

# shellcheck source=scripts/mcu-tools.sh
source scripts/mcu-tools.sh
ensure_mcu_tools
command -v python3 >/dev/null 2>&1 || fail "python3 is needed to sum the log"
addr2line=$(command -v llvm-addr2line || command -v addr2line) || fail "addr2line is needed"

(cd firmware-core/mcu && cargo build --release --quiet)
elf=firmware-core/mcu/target/thumbv7em-none-eabihf/release/core-mcu
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

timeout "${MCU_TIMEOUT:-600}" qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
  -semihosting-config enable=on,target=native -icount shift=0 \
  -device loader,file="$PWD/firmware-core/tests/test-keys.bin",addr=0x003FF000 \
  -kernel "$elf" -d in_asm,exec,nochain -D "$work/trace.log" >"$work/run.log" 2>&1 \
  || fail "the firmware did not exit cleanly; see its output: $(tail -3 "$work/run.log")"

python3 - "$work/trace.log" "$elf" "$addr2line" "$lines" "$blocks" <<'EOF'
import collections, subprocess, sys

trace, elf, addr2line, top_lines, top_blocks = sys.argv[1:4] + [int(a) for a in sys.argv[4:6]]
blocks, executions, current = {}, collections.Counter(), None
with open(trace, errors="replace") as log:
    for line in log:
        if line.startswith("IN:"):
            current = []
        elif line.startswith("0x") and current is not None:
            current.append(int(line[:10], 16))
        elif line.startswith("Trace"):
            pc = int(line.split("[")[1].split("/")[1], 16)
            if current:
                blocks[current[0]] = current
                current = None
            executions[pc] += 1
per_address = collections.Counter()
for pc, n in executions.items():
    for address in blocks.get(pc, [pc]):
        per_address[address] += n
total = sum(per_address.values())
addresses = sorted(per_address)
names = subprocess.run([addr2line, "-e", elf] + [hex(a) for a in addresses],
                       capture_output=True, text=True, check=True).stdout.split("\n")
per_line = collections.Counter()
for address, name in zip(addresses, names):
    per_line[name.split(" (")[0]] += per_address[address]
print(f"{total} instructions executed in the run")
print(f"\nthe {top_lines} source lines that cost most (instructions, share):")
for name, n in per_line.most_common(top_lines):
    print(f"{n:11d} {100 * n / total:5.1f} %  {name}")
print(f"\nthe {top_blocks} blocks that cost most (instructions, executions x length, start):")
costs = sorted(((n * len(blocks.get(pc, [pc])), n, pc) for pc, n in executions.items()), reverse=True)
for cost, n, pc in costs[:top_blocks]:
    print(f"{cost:11d} {n:9d} x {len(blocks.get(pc, [pc])):3d}  {pc:#x}")
EOF
