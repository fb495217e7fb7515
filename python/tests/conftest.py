"""Shared fixtures: the `host-trainer` binary the bit-identity tests compare
against, built from this checkout by cargo (or taken from $HOST_TRAINER)."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def host_trainer() -> pathlib.Path:
    given = os.environ.get("HOST_TRAINER")
    if given:
        return pathlib.Path(given)
    subprocess.run(["cargo", "build", "--quiet", "-p", "host-trainer"], cwd=REPO, check=True)
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    )
    return pathlib.Path(json.loads(meta.stdout)["target_directory"]) / "debug" / "host-trainer"


def run(binary: pathlib.Path, *args: str) -> str:
    """Runs `host-trainer args…` and returns its standard output."""
    done = subprocess.run([str(binary), *args], check=True, capture_output=True, text=True)
    return done.stdout


def read_csv(path: pathlib.Path) -> tuple[list[str], list[list[float]]]:
    """A CSV file's header and rows of floats (Python's float() reads the
    shortest round-trip decimals the tools write back to the same bits)."""
    lines = [l for l in path.read_text().splitlines() if l and not l.startswith("#")]
    header = lines[0].split(",")
    return header, [[float(x) for x in l.split(",")] for l in lines[1:]]
