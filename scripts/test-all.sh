#!/usr/bin/env bash
# The one test command: formatting, lints, every test, and the no_std target
# builds. CI (.ci/run) runs exactly this; so should you before pushing.
# It installs what it needs on a fresh machine (the thumbv7em target, rustfmt,
# clippy) and fails loudly when something cannot be had.
set -euo pipefail
cd "$(dirname "$0")/.."

TARGET=thumbv7em-none-eabihf
step() { printf '\n==> %s\n' "$*"; }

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
  firmware-core/src firmware-core/fixtures/src firmware-core/linux/src protocol/src

step "cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo test (workspace)"
cargo test --workspace

step "an installed host-trainer runs outside the source tree"
# The debug build of the tests is reused (same target dir and profile); the
# binary runs from / with an empty environment but PATH.
install_root=target/install-check
cargo install --quiet --debug --locked --path host-trainer --root "$install_root" --target-dir target --force
install_out=$(mktemp -d)
(cd / && env -i PATH=/usr/bin:/bin "$OLDPWD/$install_root/bin/host-trainer" demo --quick --runs 1 -o "$install_out" >/dev/null)
test -s "$install_out/summary.md" && test -s "$install_out/ball-in-cup/replay.html"
rm -rf "$install_out"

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
cargo build -p scenarios --bin vcan-scenario -p core-linux --bin core-runner -p sim-harness --bin sim-robot --target "$MUSL"
EXTRA_BINS="target/$MUSL/debug/core-runner target/$MUSL/debug/sim-robot" \
  ./scripts/vcan-vm.sh "target/$MUSL/debug/vcan-scenario"

step "all checks passed"
