#!/usr/bin/env bash
# Our core's tick and our PoWER against Python peers (movement_primitives'
# Cython DMP step, a numpy PoWER), measured in one run on this machine; prints
# times and ratios (the README's performance table comes from here).
#
# Installs numpy and movement_primitives (built from source with Cython) into
# a throw-away virtualenv under target/, builds our release binaries, and runs
# scripts/peers/bench_peers.py. Not part of the test command.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/peer-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check "numpy<3" "cython<4" setuptools wheel pytransform3d scipy
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation "movement_primitives==0.9.1"
"$venv/bin/python" -c "import movement_primitives.dmp_fast" 2>/dev/null || {
  echo "bench-peers: movement_primitives was installed without its Cython step (dmp_fast)" >&2
  exit 1
}
cargo build --quiet --release -p firmware-core --example tick_profile
cargo build --quiet --release -p host-trainer
lscpu | grep -m1 'Model name' || true
"$venv/bin/python" scripts/peers/bench_peers.py
