#!/usr/bin/env bash
# The one test command: formatting, lints, every test, and the no_std target
# builds. CI (.ci/run) runs exactly this; so should you before pushing.
# It installs what it needs on a fresh machine (the thumbv7em target, rustfmt,
# clippy) and fails loudly when something cannot be had.
set -euo pipefail
cd "$(dirname "$0")/.."

TARGET=thumbv7em-none-eabihf
# Each step's header says how long the run has taken so far, so a slow step
# shows in the log.
step() { printf '\n==> %s   [%d min %02d s in]\n' "$*" $((SECONDS / 60)) $((SECONDS % 60)); }

step "toolchain"
if ! command -v rustup >/dev/null 2>&1; then
  echo "rustup is required (the toolchain and the $TARGET target are installed through it)" >&2
  exit 1
fi
installed_targets=$(rustup target list --installed)
if ! grep -qx "$TARGET" <<<"$installed_targets"; then
  rustup target add "$TARGET"
fi
installed_components=$(rustup component list --installed)
for component in rustfmt clippy; do
  if ! grep -q "^$component" <<<"$installed_components"; then
    rustup component add "$component"
  fi
done
cargo --version

step "cargo fmt --check"
cargo fmt --all -- --check

step "no import cycles between modules"
python3 scripts/module-cycles.py host-trainer/src sim-harness/src can-ports/src \
  firmware-core/src firmware-core/fixtures/src firmware-core/linux/src firmware-core/ffi/src \
  protocol/src protocol/keyfile/src recordings/src

step "cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo doc: every crate's documentation, private items included, without a broken link"
RUSTDOCFLAGS="-D warnings" cargo doc --quiet --workspace --no-deps --document-private-items

step "cargo test (workspace)"
cargo test --workspace

step "the C library from C and C++: cc-built program reproduces the golden hash"
./scripts/ffi-check.sh

step "recordings: files made by the official MCAP and C3D writers, read as their own readers read them"
# A throw-away virtualenv under target/ with the official mcap writer, its
# ROS 2 support and the c3d package, pinned so the files come out the same.
recordings_venv=target/recordings-venv
if [ ! -x "$recordings_venv/bin/python" ]; then
  python3 -m venv "$recordings_venv"
fi
"$recordings_venv/bin/pip" install --quiet --disable-pip-version-check \
  "mcap==1.6.0" "mcap-ros2-support==0.6.0" "c3d==0.6.0" "zstandard==0.26.0" "lz4==4.4.5" "numpy==2.4.6"
recordings_out="$PWD/target/recordings-py"
"$recordings_venv/bin/python" -W ignore scripts/make-recordings.py cases "$recordings_out"
RECORDINGS_CASES="$recordings_out" cargo test -p recordings --test python_made -- --ignored
# The committed files (sim-harness/demos, the mutation test's seeds) are what the script makes.
"$recordings_venv/bin/python" -W ignore scripts/make-recordings.py demos "$recordings_out/demos"
"$recordings_venv/bin/python" -W ignore scripts/make-recordings.py seeds "$recordings_out/seeds"
for f in teach.mcap cup.c3d; do cmp "sim-harness/demos/$f" "$recordings_out/demos/$f"; done
for f in recordings/tests/seeds/*; do cmp "$f" "$recordings_out/seeds/$(basename "$f")"; done

step "recordings: 10^6 mutated MCAP and C3D files, no panic, bounded allocation (release)"
cargo test --release -p recordings --test fuzz -- --nocapture

step "Python package: pip install ./python in a throw-away venv, import, pytest (bit-identical to the CLI)"
./scripts/python-check.sh

step "an installed host-trainer runs outside the source tree"
# The debug build of the tests is reused (same target dir and profile); the
# binary runs from / with an empty environment but PATH.
install_root=target/install-check
cargo install --quiet --debug --locked --path host-trainer --root "$install_root" --target-dir target --force
install_out=$(mktemp -d)
(cd / && env -i PATH=/usr/bin:/bin "$OLDPWD/$install_root/bin/host-trainer" demo --quick --runs 1 -o "$install_out" >/dev/null)
test -s "$install_out/summary.md" && test -s "$install_out/ball-in-cup/replay.html"
rm -rf "$install_out"

step "reproductions written as bags decode with the official reader"
for demo in "teach.mcap --topic /joint_states:/joint_states" "cup.c3d --markers cup_rim_1,cup_rim_2,cup_rim_3,cup_rim_4:/pose"; do
  read -r file flag value <<<"${demo%%:*}"
  topic=${demo##*:}
  "$install_root/bin/host-trainer" imitate --demo "sim-harness/demos/$file" "$flag" "$value" -o "$recordings_out/$file.json" >/dev/null
  "$install_root/bin/host-trainer" rollout --policy "$recordings_out/$file.json" -o "$recordings_out/$file.csv" >/dev/null
  "$install_root/bin/host-trainer" rollout --policy "$recordings_out/$file.json" --format mcap -o "$recordings_out/$file.rollout.mcap" >/dev/null
  "$recordings_venv/bin/python" -W ignore scripts/make-recordings.py check-bag "$recordings_out/$file.rollout.mcap" "$topic" "$recordings_out/$file.csv"
done

step "cargo test -p firmware-core --features micromath (the other math backend)"
cargo test -p firmware-core --features micromath

step "no_std builds for $TARGET"
cargo build -p firmware-core -p protocol --target "$TARGET" --no-default-features
cargo build -p firmware-core -p protocol --target "$TARGET" --no-default-features --features defmt

step "Cortex-M4F firmware: fmt, clippy (its own workspace), then under QEMU: bit-identical to the host"
(cd firmware-core/mcu && cargo fmt -- --check && cargo clippy --release -- -D warnings \
  && cargo clippy --release --features defmt -- -D warnings \
  && cargo clippy --release --features secured -- -D warnings)
./scripts/mcu-qemu.sh

step "STM32F407 board firmware (bxcan): fmt, clippy, release build (it runs on a board only)"
(cd firmware-core/mcu/stm32f4 && cargo fmt -- --check && cargo clippy --release -- -D warnings \
  && cargo build --release)

step "the replay pages in headless Chromium: no script errors, nothing blank or off its canvas, the ball moves"
# Installs Chromium (Debian) and playwright-core (npm, into target/) on
# first use; screenshots stay in target/browser-check/screenshots.
./scripts/browser-check.sh

step "SocketCAN scenario: trainer and core on a real vcan interface, in a Linux VM"
MUSL=x86_64-unknown-linux-musl
if ! grep -qx "$MUSL" <<<"$(rustup target list --installed)"; then
  rustup target add "$MUSL"
fi
# The recordings' zstd (through host-trainer) is C: it needs musl's C compiler.
if ! command -v x86_64-linux-musl-gcc >/dev/null 2>&1; then
  command -v apt-get >/dev/null 2>&1 || { echo "musl-tools is missing and apt-get is not available" >&2; exit 1; }
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq musl-tools) >/dev/null \
    || { echo "could not install musl-tools (apt-get failed)" >&2; exit 1; }
fi
cargo build -p scenarios --bin vcan-scenario -p core-linux --bin core-runner -p sim-harness --bin sim-robot --target "$MUSL"
EXTRA_BINS="target/$MUSL/debug/core-runner target/$MUSL/debug/sim-robot" \
  ./scripts/vcan-vm.sh "target/$MUSL/debug/vcan-scenario"

step "all checks passed"
