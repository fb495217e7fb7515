"""The MuJoCo ball-in-a-cup example (python/examples/mujoco_ball_in_cup.py):
its controller, its vision model and a `--quick` run of the whole pipeline.

The quick run checks the machinery (every stage runs, PoWER is told every
candidate, the files are written, a seed gives the same results), not a
learning result; the full run's figures are in the README.
"""

import json
import pathlib
import sys

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES))
import mujoco_ball_in_cup as example  # noqa: E402

mp = example.mp


def test_the_stage_tracks_the_bundled_swing_within_its_force_limits():
    t, cup, _ = example.load_demo()
    world = example.World()
    result = example.run(world, example.Playback(t, cup), len(t), example.ALPHA_SHAPE, record=True)
    # The 0.6 m yank in 0.25 s is the hardest part; 10 Hz PD plus
    # feedforward keeps the cup within a centimetre of it.
    assert result.tracking_error < 0.01, result.tracking_error
    assert result.saturated == 0.0
    forces = np.column_stack([result.trace[f"force_{a}"] for a in example.AXES])
    assert np.all(np.abs(forces) < np.array([example.FORCE_LIMIT[a] for a in example.AXES]))
    # The string is a length limit, not a spring: it barely stretches.
    assert 0.0 <= result.max_stretch < 0.002, result.max_stretch
    # The cup really moved (the test would pass trivially on a still cup).
    assert result.trace["cup_z"].max() > 0.59


def test_forces_saturate_at_the_motor_limits():
    world = example.World()
    world.reset()
    f = world.forces([1.0, -1.0, 1.0], [0.0] * 3, [0.0] * 3)
    assert f == [example.FORCE_LIMIT["x"], -example.FORCE_LIMIT["y"], example.FORCE_LIMIT["z"]]


def test_vision_samples_at_200_hz_and_delivers_after_its_latency():
    vision = example.Vision(rate=200.0, latency=0.010)
    assert (vision.period, vision.delay) == (5, 10)
    for step in range(60):
        vision.record(step, np.array([float(step), 0.0, 0.0]), np.zeros(3))
    for step in range(60):
        seen = vision.observe(step)
        if step < 10:
            assert seen is None
        else:
            # The newest sample (every 5th step) at least 10 steps old.
            assert seen[0][0] == 5 * ((step - 10) // 5)


class Recorder:
    """A still cup that keeps what the core would have been shown."""

    def __init__(self):
        self.seen = []

    def reset(self):
        self.seen = []

    def tick(self, observation=None):
        self.seen.append(None if observation is None else observation[0].copy())
        return [0.0] * 3, [0.0] * 3, [0.0] * 3


def test_the_world_shows_the_ball_late_and_held():
    world = example.World(example.Vision(latency=0.010))
    recorder = Recorder()
    truth = []

    class Both(Recorder):
        def tick(self, observation=None):
            truth.append(world.relative()[0].copy())
            return recorder.tick(observation)

    # A swinging ball: the observation changes, so a wrong delay shows.
    example.run(world, Both(), 100, example.ALPHA_SHAPE, offset=(0.02, 0.0), velocity=(0.0, 0.3))
    assert recorder.seen[:5] == [None] * 5  # ticks at 0..8 ms: nothing yet
    for k in range(5, 100):
        step = 2 * k
        sample = 5 * ((step - 10) // 5)  # a physics step; the truth at even steps is at ticks
        if sample % 2 == 0:
            np.testing.assert_array_equal(recorder.seen[k], truth[sample // 2])
    assert not np.array_equal(recorder.seen[10], recorder.seen[90])


def test_quick_run_drives_the_whole_pipeline(tmp_path):
    out = tmp_path / "quick"
    assert example.main(["--quick", "--out", str(out)]) == 0
    report = json.loads((out / "results.json").read_text())
    (run,) = report["runs"]
    cfg = example.Config.quick()
    # PoWER was told every candidate: one per shape rollout, one per coupling
    # candidate (each averaged over its perturbation batch).
    assert run["shape_tells"] == cfg.shape_rollouts
    assert run["coupling_tells"] == cfg.coupling_rollouts // cfg.perturbation_batch
    assert len(run["shape_curve"]) == cfg.shape_rollouts
    for key, value in run["held_out"].items():
        assert value["trials"] == cfg.held_out, key
    for name in ["results.md", "results.json", "shape-curve.svg", "coupling-curve.svg"]:
        assert (out / name).stat().st_size > 0, name
    assert "MuJoCo" in (out / "results.md").read_text()
    assert (out / "shape-curve.svg").read_text().startswith("<svg")
    run_dir = out / "run-1"
    learned = mp.Policy.load(str(run_dir / "coupled-learned.json"))
    tuned = mp.Policy.load(str(run_dir / "coupled-hand-tuned.json"))
    # Diagonal coupling: no gain from one ball axis to another cup axis.
    for gains in (learned.kappa, learned.delta, tuned.kappa):
        off = gains.copy()
        for k in range(3):
            off[k, :, k] = 0.0
        assert not off.any()
    assert learned.kappa.shape == (3, example.COUPLING_KERNELS, 3)
    # The controller kept the cup near the core's command in every rollout.
    assert run["worst_tracking_error"] < 0.05
    assert (run_dir / "learned-rollout.csv").read_text().startswith("t,")
    # Deterministic by seed: a second run gives the same figures.
    again = tmp_path / "again"
    example.main(["--quick", "--out", str(again)])
    (rerun,) = json.loads((again / "results.json").read_text())["runs"]
    for key in ["shape_curve", "coupling_curve", "held_out", "hand_tuned", "first_success"]:
        assert rerun[key] == run[key], key
