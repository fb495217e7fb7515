"""Every learner driven from Python against a plant written in Python: the
core ticks in a Python loop (with a candidate's own exploration noise), the
plant and its reward are numpy code, and each learner improves the return
of its mean policy."""

import numpy as np
import pytest

import motor_primitives as mp

VIA_TIME = 0.5
VIA = 0.8


def plant_rollout(policy: mp.Policy) -> np.ndarray:
    """A 1-dof first-order servo (time constant 20 ms) tracking the core's
    commanded position, rewarded for passing through VIA at VIA_TIME and
    penalised a little for commanded acceleration."""
    core = policy.core()
    dt = 0.002
    x = float(policy.starts[0])
    rewards = np.zeros(policy.ticks)
    for i in range(policy.ticks):
        pos, _, acc = core.tick()
        x += dt / 0.02 * (pos[0] - x)
        rewards[i] = -1e-6 * acc[0] ** 2
        if i == round(VIA_TIME / dt):
            rewards[i] -= 100.0 * (x - VIA) ** 2
    return rewards


def base_policy() -> mp.Policy:
    t = np.linspace(0.0, 1.0, 201)
    return mp.imitate(t, t, names=["x"], kernels=8)


SETTINGS = {
    "power": dict(sigma=20.0, batch=1, memory=10, reward_transform="exp"),
    "pibb": dict(sigma=20.0, batch=12),
    "cmaes": dict(sigma=20.0, batch=8),
    "fdg": dict(sigma=0.05, batch=12, learning_rate=2.0e3),
    "rwr": dict(sigma=20.0, batch=13, reward_transform="exp"),
    "enac": dict(sigma=20.0, batch=13, learning_rate=1.0e2),
    "vpg": dict(sigma=20.0, batch=13, learning_rate=2.0e3),
}


def sequential_sum(values) -> float:
    """Left to right, as the learners sum (numpy's pairwise sum rounds differently)."""
    total = 0.0
    for v in values:
        total += float(v)
    return total


def mean_return(policy: mp.Policy) -> float:
    return float(np.sum(plant_rollout(policy)))


@pytest.mark.parametrize("algorithm", mp.Learner.algorithms())
def test_every_learner_improves_a_python_plant(algorithm):
    assert set(SETTINGS) == set(mp.Learner.algorithms())
    base = base_policy()
    learner = mp.Learner(algorithm, base, seed=11, **SETTINGS[algorithm])
    before = mean_return(learner.mean)
    for _ in range(120 // learner.batch):
        batch = [learner.ask() for _ in range(learner.batch)]
        for candidate in batch:
            learner.tell(candidate, plant_rollout(candidate))
    after = mean_return(learner.mean)
    # At least a tenth of the way from the start to the best return, 0.
    assert after > 0.9 * before, (algorithm, before, after)


def test_action_space_candidates_carry_their_noise_into_the_core():
    learner = mp.Learner("enac", base_policy(), sigma=20.0, batch=13, seed=3)
    candidate = learner.ask()
    assert candidate.exploration is not None
    seed, sigma = candidate.exploration
    assert sigma == 20.0
    noisy = plant_rollout(candidate)
    plain = plant_rollout(mp.Policy.from_json(candidate.to_json()))
    assert not np.array_equal(noisy, plain)
    # The noise replays from its seed: the same candidate, the same rewards.
    assert np.array_equal(noisy, plant_rollout(candidate))


def test_a_float_return_is_told_as_the_episode_s_reward():
    a = mp.Learner("pibb", base_policy(), sigma=20.0, batch=4, seed=2)
    b = mp.Learner("pibb", base_policy(), sigma=20.0, batch=4, seed=2)
    for _ in range(3):
        ca = [a.ask() for _ in range(4)]
        cb = [b.ask() for _ in range(4)]
        for x, y in zip(ca, cb):
            r = plant_rollout(x)
            a.tell(x, r)
            b.tell(y, sequential_sum(r))
    # PI^BB weighs episodes by their returns only: the two agree exactly.
    assert a.mean.to_json() == b.mean.to_json()
