#!/usr/bin/env bash
# The Python package's check (a step of scripts/test-all.sh; runs alone too):
# `pip install ./python` into a throw-away virtualenv under target/, exactly
# as a user installs it (maturin builds the extension from source), then the
# import from outside the tree and the pytest suite.
#
# The wheel is built with cargo's debug profile in the workspace's target
# dir, so it reuses what `cargo test` compiled; PYTHON_PROFILE=release builds
# what a user gets. The venv and pip's cache make a warm run quick.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/python-venv
profile=${PYTHON_PROFILE:-dev}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" || {
    echo "python3 -m venv failed: install Python 3.9+ with its venv module (Debian: python3-venv)" >&2
    exit 1
  }
fi
py="$PWD/$venv/bin/python"
# mujoco: for the MuJoCo example's quick run (python/tests/test_mujoco_example.py).
"$py" -m pip install --quiet --disable-pip-version-check "numpy>=1.21" "pytest>=7" "mujoco==4.1.0"
MATURIN_PEP517_ARGS="--profile $profile" \
  "$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./python
(cd / && "$py" -c "import motor_primitives as mp; print('motor_primitives', mp.__version__, 'imports from', mp.__file__)")

# The bit-identity tests compare against this checkout's CLI.
cargo build --quiet -p host-trainer
HOST_TRAINER="$PWD/target/debug/host-trainer" "$py" -m pytest -q python/tests
