"""A learning run driven from Python (ask, `Task.rollout` with the run's
rollout seeds, tell) ends with the policy `host-trainer learn` writes for
the same task, learner and seed, bit for bit (the JSON's f32 decimals)."""

import pytest

import motor_primitives as mp

from conftest import run


def python_run(task_name: str, algorithm: str, rollouts: int, seed: int, scale: float) -> mp.Policy:
    task = mp.Task(task_name)
    learner = mp.Learner(algorithm, task.initial_policy(), params=["weights"], task=task, seed=seed)
    done = 0
    # As `host-trainer learn`: whole batches only; rollout n of the run
    # gets the environment seed rollout_seed(seed, n).
    while done + learner.batch <= rollouts:
        for _ in range(learner.batch):
            candidate = learner.ask()
            _, _, trace = task.rollout(
                candidate, seed=mp.rollout_seed(seed, done), perturbation_scale=scale
            )
            learner.tell(candidate, trace["reward"])
            done += 1
    return learner.mean


@pytest.mark.parametrize(
    "task_name, algorithm, rollouts, seed, scale",
    [
        ("reach", "power", 40, 1, 0.0),
        ("reach", "power", 25, 7, 0.0),
        ("reach", "enac", 45, 1, 0.0),
        ("reach", "cmaes", 30, 2, 0.0),
        ("ball-in-cup", "power", 6, 3, 1.0),
    ],
)
def test_python_learning_run_is_bit_identical_to_host_trainer_learn(
    tmp_path, host_trainer, task_name, algorithm, rollouts, seed, scale
):
    out = tmp_path / "learned.json"
    run(host_trainer, "learn", "--task", task_name, "--algo", algorithm,
        "--rollouts", str(rollouts), "--seed", str(seed),
        "--perturbation-scale", str(scale), "-o", str(out))
    ours = python_run(task_name, algorithm, rollouts, seed, scale)
    assert ours.to_json() == out.read_text()
    assert ours == mp.Policy.load(out)


def test_the_same_seed_gives_the_same_run_and_another_seed_another():
    a = python_run("reach", "power", 12, 5, 0.0)
    b = python_run("reach", "power", 12, 5, 0.0)
    c = python_run("reach", "power", 12, 6, 0.0)
    assert a.to_json() == b.to_json()
    assert a.to_json() != c.to_json()
