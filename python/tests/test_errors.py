"""Bad input raises an ordinary Python exception with a clear message, never
pyo3's PanicException (a BaseException, which these `pytest.raises` would
not catch, so a panic fails the test)."""

import numpy as np
import pytest

import motor_primitives as mp

ORDINARY = (ValueError, TypeError, OSError, OverflowError)

T = np.linspace(0.0, 1.0, 101)
# Both start at rest, so the fitted policies have no start velocity (their
# images are format 1).
Y = np.stack([T**2, T**3], axis=1)


def policy() -> mp.Policy:
    return mp.imitate(T, Y, kernels=10)


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        ((T, Y[:-1]), {}, "shape"),
        ((T[::-1], Y), {}, "does not increase"),
        ((np.where(T > 0.5, np.nan, T), Y), {}, "finite"),
        ((T, np.where(Y > 0.5, np.inf, Y)), {}, "finite"),
        ((T, Y.astype(str)), {}, "real-valued"),
        ((T, Y.astype(complex)), {}, "real-valued"),
        ((T, "abc"), {}, "string"),
        ((T, None), {}, "numbers"),
        ((T, [[1.0, 2.0], [3.0]]), {}, "inhomogeneous"),
        ((T[:3], Y[:3]), {}, "at least"),
        ((T.reshape(101, 1), Y), {}, "one-dimensional"),
        ((T, Y), {"kernels": 1}, "kernel"),
        ((T, Y), {"kernels": 100000}, "kernels"),
        ((T, Y), {"kernels": -3}, "kernels"),
        ((T, Y), {"kernels": "many"}, "auto"),
        ((T, Y), {"kernels": 2.5}, "int"),
        ((T, Y), {"names": ["a"]}, "names"),
        ((T, Y), {"names": ["a", "a"]}, "duplicate"),
        ((T, Y), {"names": ["a", ""]}, "empty"),
        ((T, Y), {"ext": np.zeros((100, 3))}, "shape"),
        ((T, Y), {"ext": np.zeros(101), "coupling_kernels": 1}, "coupling"),
        ((T, Y), {"ext": np.zeros((101, 7))}, "at most 6"),
        ((T, np.zeros((101, 9))), {}, "at most 8"),
    ],
)
def test_imitate_refuses_bad_demonstrations(args, kwargs, match):
    with pytest.raises(ORDINARY, match=match):
        mp.imitate(*args, **kwargs)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("weights", np.zeros((2, 9)), "shape"),
        ("weights", np.full((2, 10), np.nan), "finite"),
        ("weights", np.full((2, 10), 1e300), "32-bit"),
        ("weights", np.full((2, 10), 1e30), "invalid policy"),
        ("weights", "zeros", "string"),
        ("weights", np.zeros((2, 10), dtype=object), "real-valued"),
        ("goals", [1.0], "shape"),
        ("goals", [[1.0, 2.0]], "shape"),
        ("amplitudes", [np.inf, 0.0], "finite"),
        ("starts", None, "numbers"),
        ("kappa", np.zeros((2, 1, 1)), "not perceptually coupled"),
        ("delta", np.zeros((2, 1, 1)), "not perceptually coupled"),
    ],
)
def test_setters_refuse_bad_values_and_change_nothing(field, value, match):
    p = policy()
    before = p.to_json()
    with pytest.raises(ORDINARY, match=match):
        setattr(p, field, value)
    assert p.to_json() == before


def test_core_refuses_bad_observations_and_starts():
    core = policy().core()
    for start in ([0.0], [[0.0, 0.0]], [np.nan, 0.0], "ab", np.zeros(2, dtype=complex)):
        with pytest.raises(ORDINARY):
            core.reset(start=start)
    for observation in ((np.zeros(1), np.zeros(1)), (np.zeros(0),), "xy", 3.0, (None, None)):
        with pytest.raises(ORDINARY):
            core.tick(observation)
    # An empty observation of an uncoupled policy is no observation.
    assert np.array_equal(core.tick((np.zeros(0), np.zeros(0)))[0], policy().core().tick()[0])


def test_a_coupled_core_holds_on_non_finite_observations_as_the_deployed_core():
    t = np.linspace(0.0, 1.0, 101)
    p = mp.imitate(t, t, ext=np.stack([t, -t], axis=1), coupling_kernels=5)
    p.kappa = np.full((1, 5, 2), 3.0)
    core = p.core()
    for _ in range(10):
        pos, vel, acc = core.tick((np.array([np.nan, np.inf]), np.array([0.0, np.nan])))
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(acc))


def test_files_raise_os_errors_and_bad_files_value_errors(tmp_path):
    with pytest.raises(OSError, match="cannot read"):
        mp.Policy.load(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{ not json")
    with pytest.raises(ValueError, match="is not a valid policy"):
        mp.Policy.load(tmp_path / "bad.json")
    (tmp_path / "dir.json").mkdir()
    with pytest.raises(OSError, match="cannot write"):
        policy().save(tmp_path / "dir.json")
    with pytest.raises(ValueError):
        mp.Policy.from_json('{"format": "motor-primitive-policy"}')
    for image in (b"", b"\x00" * 7, policy().to_image()[:-3], bytes(range(256))):
        with pytest.raises(ORDINARY):
            mp.Policy.from_image(image)
    with pytest.raises(ValueError, match="names"):
        mp.Policy.from_image(policy().to_image(), names=["only-one"])
    # A policy that starts moving travels as a format-2 image, and back.
    moving = mp.imitate(T, np.stack([T, T**2], axis=1), kernels=10)
    image = moving.to_image()
    assert image[0] == 2
    back = mp.Policy.from_image(image, names=moving.names)
    assert np.array_equal(back.start_velocities, moving.start_velocities)
    # A format-2 image cut short of its velocities is refused, not misread.
    with pytest.raises(ValueError):
        mp.Policy.from_image(image[:-4])


def test_tasks_and_evaluation_refuse_bad_arguments():
    with pytest.raises(ValueError, match="unknown task"):
        mp.Task("juggling")
    with pytest.raises(ValueError, match="alpha"):
        mp.Task("reach", alpha=3.0)
    with pytest.raises(ValueError, match="alpha"):
        mp.Task("ball-in-cup", alpha=-1.0)
    task = mp.Task("reach")
    with pytest.raises(ValueError, match="degrees of freedom"):
        task.rollout(policy())
    with pytest.raises(ValueError, match="perturbation_scale"):
        task.rollout(task.initial_policy(), perturbation_scale=np.nan)
    with pytest.raises(OverflowError):
        task.rollout(task.initial_policy(), seed=-1)
    with pytest.raises(ValueError, match="trials"):
        mp.evaluate(task, task.initial_policy(), trials=0)
    with pytest.raises(ValueError, match="perturbation_scale"):
        mp.evaluate(task, task.initial_policy(), perturbation_scale=-1.0)
    with pytest.raises(TypeError):
        mp.evaluate(task, "policy.json")


def test_learners_refuse_bad_settings_and_misused_candidates():
    base = policy()
    with pytest.raises(ValueError, match="unknown learner"):
        mp.Learner("sgd", base)
    with pytest.raises(ValueError, match="unknown parameter kind"):
        mp.Learner("power", base, params=["wheels"])
    with pytest.raises(TypeError, match="params"):
        mp.Learner("power", base, params=[1, 2])
    with pytest.raises(ValueError, match="sigma"):
        mp.Learner("power", base, sigma=np.nan)
    with pytest.raises(ValueError, match="sigma"):
        mp.Learner("power", base, sigma=-1.0)
    with pytest.raises(ValueError, match="batch"):
        mp.Learner("power", base, batch=0)
    with pytest.raises(ValueError, match="weights"):
        mp.Learner("enac", base, params=["goals"])
    with pytest.raises(ValueError, match="empty"):
        mp.Learner("power", base, params=["kappa"])
    with pytest.raises(ValueError, match="reward_transform"):
        mp.Learner("power", base, reward_transform="log")
    with pytest.raises(ValueError, match="unknown covariance `full:2`"):
        mp.Learner("power", base, covariance="full:2")
    assert mp.Learner("power", base, covariance="shape:0.01:rank").settings["covariance"] == "shape:0.01:rank"
    assert mp.Learner("power", base, task=mp.Task("reach")).settings["covariance"] == "quadratic"

    learner = mp.Learner("power", base, batch=2, sigma=1.0)
    other = mp.Learner("power", base, batch=2, sigma=1.0)
    first, second = learner.ask(), learner.ask()
    with pytest.raises(ValueError, match="tell their rewards"):
        learner.ask()
    with pytest.raises(ValueError, match="not a candidate of this learner"):
        learner.tell(base, np.ones(base.ticks))
    with pytest.raises(ValueError, match="not a candidate of this learner"):
        other.tell(first, np.ones(base.ticks))
    changed = second.copy()
    with pytest.raises(ValueError, match="not a candidate"):
        learner.tell(changed, np.ones(base.ticks))
    for rewards in (np.array([]), np.full(base.ticks, np.nan), "high", np.ones((2, 2)), float("inf")):
        with pytest.raises(ORDINARY):
            learner.tell(first, rewards)
    learner.tell(first, np.ones(base.ticks))
    with pytest.raises(ValueError, match="already told"):
        learner.tell(first, np.ones(base.ticks))
    # PoWER needs positive returns: the batch is refused, nothing of it kept.
    with pytest.raises(ValueError, match="positive returns"):
        learner.tell(second, -np.ones(base.ticks))
    learner.tell(first, np.ones(base.ticks))
    learner.tell(second, np.ones(base.ticks))
    with pytest.raises(ValueError, match="earlier batch"):
        learner.tell(first, np.ones(base.ticks))
    assert learner.ask().exploration is None
