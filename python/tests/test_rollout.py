"""A policy run from Python is bit for bit what `host-trainer rollout` runs:
open loop (the CSV, single precision, against `Policy.rollout` and against a
Python loop over `Core.tick`) and closed loop on a task (`Task.rollout`)."""

import numpy as np
import pytest

import motor_primitives as mp

from conftest import read_csv, run


def demo_policy() -> mp.Policy:
    t = np.linspace(0.0, 1.2, 301)
    y = np.stack([np.sin(2.0 * t), 0.5 * t**2 - 0.2 * t, np.cos(t)], axis=1)
    return mp.imitate(t, y, names=["shoulder", "elbow", "wrist"], kernels=21)


def test_python_rollout_is_bit_identical_to_host_trainer_rollout(tmp_path, host_trainer):
    policy = demo_policy()
    policy.save(tmp_path / "p.json")
    run(host_trainer, "rollout", "--policy", str(tmp_path / "p.json"),
        "-o", str(tmp_path / "out.csv"), "--with-derivatives")
    header, rows = read_csv(tmp_path / "out.csv")
    cli = np.array(rows, dtype=np.float64)
    ours = policy.rollout()
    assert cli.shape[0] == ours["t"].shape[0] == policy.ticks
    for k, name in enumerate(policy.names):
        for key, column in (("pos", name), ("vel", f"{name}.vel"), ("acc", f"{name}.acc")):
            theirs = cli[:, header.index(column)].astype(np.float32)
            mine = ours[key][:, k]
            # The CSV holds the core's f32 values; ours are the same f32s widened.
            assert np.array_equal(mine.astype(np.float32), theirs), (key, name)
            assert np.array_equal(mine, theirs.astype(np.float64)), (key, name)
    # Times are written single precision too.
    assert np.array_equal(ours["t"].astype(np.float32), cli[:, 0].astype(np.float32))


def test_python_rollout_is_bit_identical_to_core_tick_in_a_python_loop():
    policy = demo_policy()
    ours = policy.rollout()
    core = policy.core()
    pos, vel, acc = [], [], []
    for _ in range(policy.ticks):
        p, v, a = core.tick()
        pos.append(p)
        vel.append(v)
        acc.append(a)
    assert np.array_equal(np.array(pos), ours["pos"])
    assert np.array_equal(np.array(vel), ours["vel"])
    assert np.array_equal(np.array(acc), ours["acc"])
    # After a reset the core runs the same movement again.
    core.reset()
    assert np.array_equal(core.tick()[2], ours["acc"][0])


def test_reset_to_another_start_moves_the_start_only_until_the_next_reset():
    policy = demo_policy()
    core = policy.core()
    core.reset(start=[0.5, -0.5, 0.25])
    assert np.array_equal(core.tick()[0], np.float32([0.5, -0.5, 0.25]).astype(np.float64))
    core.reset()
    assert np.array_equal(core.tick()[0], policy.rollout()["pos"][0])


@pytest.mark.parametrize("task_name", ["reach", "ball-in-cup"])
def test_task_rollout_is_bit_identical_to_host_trainer_rollout_with_a_task(tmp_path, host_trainer, task_name):
    task = mp.Task(task_name)
    policy = task.initial_policy()
    policy.save(tmp_path / "p.json")
    run(host_trainer, "rollout", "--task", task_name, "--policy", str(tmp_path / "p.json"),
        "-o", str(tmp_path / "trace.csv"), "--seed", "3", "--perturbation-scale", "1")
    header, rows = read_csv(tmp_path / "trace.csv")
    total, success, trace = task.rollout(policy, seed=3, perturbation_scale=1.0)
    assert list(trace) == header
    cli = np.array(rows, dtype=np.float64)
    for c, name in enumerate(header):
        assert np.array_equal(trace[name], cli[:, c]), name
    summed = 0.0
    for r in trace["reward"]:
        summed += float(r)
    assert total == summed
    if task_name == "ball-in-cup":
        assert success in (True, False)
    else:
        assert success is None


def test_policy_files_and_images_round_trip(tmp_path):
    # A demonstration that starts at rest: the image (format 1) carries no
    # start velocity, and refuses a policy that has one.
    t = np.linspace(0.0, 1.2, 301)
    y = np.stack([1.0 - np.cos(2.0 * t), 0.5 * t**2, np.cos(t)], axis=1)
    policy = mp.imitate(t, y, names=["shoulder", "elbow", "wrist"], kernels=21)
    policy.save(tmp_path / "sub" / "p.json")
    back = mp.Policy.load(tmp_path / "sub" / "p.json")
    assert back == policy
    assert back.to_json() == policy.to_json()
    image = policy.to_image()
    assert isinstance(image, bytes)
    again = mp.Policy.from_image(image, names=policy.names)
    assert again.to_json() == policy.to_json()
    assert np.array_equal(again.rollout()["pos"], policy.rollout()["pos"])


def test_parameters_are_settable_and_change_the_movement():
    policy = demo_policy()
    assert (policy.dofs, policy.kernels, policy.names) == (3, 21, ["shoulder", "elbow", "wrist"])
    assert policy.weights.shape == (3, 21)
    goals = policy.goals + 0.25
    policy.goals = goals
    assert np.array_equal(policy.goals, goals.astype(np.float32).astype(np.float64))
    weights = policy.weights
    weights[1, 4] += 100.0
    before = policy.rollout()["pos"]
    policy.weights = weights
    after = policy.rollout()["pos"]
    assert np.array_equal(after[:, 0], before[:, 0])
    assert not np.array_equal(after[:, 1], before[:, 1])
    policy.amplitudes = np.zeros(3)
    assert np.array_equal(policy.amplitudes, np.zeros(3))
    assert policy.kappa.shape == (3, 0, 0)


def test_a_demonstration_that_starts_moving_gives_start_velocities():
    t = np.linspace(0.0, 1.2, 301)
    y = np.stack([np.sin(2.0 * t), np.cos(t)], axis=1)
    policy = mp.imitate(t, y, kernels=21)
    v = policy.start_velocities
    assert v.shape == (2,) and abs(v[0] - 2.0) < 0.05 and v[1] == 0.0
    # The first command moves already; set to rest, the policy starts at rest.
    assert policy.rollout()["vel"][0, 0] > 1.0
    policy.start_velocities = np.zeros(2)
    assert abs(policy.rollout()["vel"][0, 0]) < 0.1
    assert isinstance(policy.to_image(), bytes)


def test_a_demonstration_that_ends_moving_gives_final_velocities():
    # A strike: from rest to 0.8 at 1.6 times the mean speed, recorded up to impact.
    t = np.linspace(0.0, 0.6, 301)
    s = t / 0.6
    k = 1.6
    y = 0.8 * s**3 * ((10 - 4 * k) + s * ((7 * k - 15) + s * (6 - 3 * k)))
    fixed = mp.imitate(t, y, kernels=31)
    moving = mp.imitate(t, y, kernels=31, final_velocity=True)
    impact = 1.6 * 0.8 / 0.6
    assert fixed.final_velocities[0] == 0.0
    assert abs(moving.final_velocities[0] - impact) < 0.01
    # The moving goal arrives at the demonstrated speed, the fixed one short of it.
    v_moving = moving.rollout()["vel"][-1, 0]
    v_fixed = fixed.rollout()["vel"][-1, 0]
    assert abs(v_moving - impact) < abs(v_fixed - impact) / 3
    moving.final_velocities = np.array([3.0])
    assert abs(moving.rollout()["vel"][-1, 0] - 3.0) < 0.1
    assert moving.to_image()[0] == 2 and fixed.to_image()[0] == 1
    with pytest.raises(ValueError):
        moving.final_velocities = np.array([np.nan])


def test_issue_12_a_task_on_the_realistic_plant_is_the_cli_rollout_with_tracking_realistic(tmp_path, host_trainer):
    task = mp.Task("ball-in-cup", tracking="realistic")
    assert task.tracking == "realistic" and mp.Task("ball-in-cup").tracking == "realistic"
    assert mp.Task("ball-in-cup", tracking="ideal").tracking == "ideal"
    policy = task.initial_policy()
    policy.save(tmp_path / "p.json")
    run(host_trainer, "rollout", "--task", "ball-in-cup", "--tracking", "realistic", "--policy",
        str(tmp_path / "p.json"), "-o", str(tmp_path / "trace.csv"), "--seed", "3", "--perturbation-scale", "1")
    header, rows = read_csv(tmp_path / "trace.csv")
    _, _, trace = task.rollout(policy, seed=3, perturbation_scale=1.0)
    cli = np.array(rows, dtype=np.float64)
    for c, name in enumerate(header):
        assert np.array_equal(trace[name], cli[:, c]), name
    # The plants differ: the realistic cup does not follow the command exactly.
    _, _, ideal = mp.Task("ball-in-cup", tracking="ideal").rollout(policy, seed=3, perturbation_scale=1.0)
    assert not np.array_equal(ideal["cup_x"], trace["cup_x"])
    with pytest.raises(ValueError, match="tracking"):
        mp.Task("reach", tracking="realistic")
    with pytest.raises(ValueError, match="unknown tracking"):
        mp.Task("ball-in-cup", tracking="perfect")
