#!/usr/bin/env bash
# The Python package's tick cost against movement_primitives' Cython step:
# builds the release wheel (`pip install ./python`, as a user installs it)
# into the throw-away virtualenv of scripts/bench-peers.sh (numpy and
# movement_primitives 0.9.1 built with its Cython step), then runs
# python/bench/bench_tick.py, which prints µs per call and the ratio.
# Not part of the test command.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/peer-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check "numpy<3" "cython<4" setuptools wheel pytransform3d scipy
"$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation "movement_primitives==0.9.1"
"$venv/bin/python" -c "import movement_primitives.dmp_fast" 2>/dev/null || {
  echo "bench-python: movement_primitives was installed without its Cython step (dmp_fast)" >&2
  exit 1
}
"$venv/bin/pip" install --quiet --disable-pip-version-check --force-reinstall --no-deps ./python
lscpu | grep -m1 'Model name' || true
"$venv/bin/python" python/bench/bench_tick.py
