"""The GIL is released while the Rust side works: another Python thread
keeps running during an evaluation, task rollouts and an imitation.

The work is timed alone first. Run in a thread while this one spins, a
call that held the GIL would stall the spinning loop for about that long
(a call into Rust holding the GIL is never interrupted); released, the loop's
longest pause stays at the interpreter's switch interval (5 ms) plus
scheduling noise, far below it."""

import threading
import time

import numpy as np

import motor_primitives as mp


def longest_pause_during(work) -> float:
    """Runs `work` in a thread; returns the longest gap between two
    iterations of a Python loop on this thread meanwhile."""
    done = threading.Event()

    def target():
        work()
        done.set()

    thread = threading.Thread(target=target)
    thread.start()
    longest, last = 0.0, time.perf_counter()
    while not done.is_set():
        now = time.perf_counter()
        longest = max(longest, now - last)
        last = now
    thread.join()
    return longest


def check_releases(work_of_size):
    """`work_of_size(k)` is a call doing k units of work; k doubles until the
    call takes at least 0.2 s alone, so the check does not depend on the
    machine's speed."""
    k = 1
    while True:
        work = work_of_size(k)
        start = time.perf_counter()
        work()
        alone = time.perf_counter() - start
        if alone >= 0.2 or k >= 1 << 12:
            break
        k *= 2
    assert alone >= 0.2, f"the work ({alone:.3f} s at size {k}) is too short to tell"
    pause = longest_pause_during(work)
    assert pause < 0.5 * alone, (alone, pause)


def test_evaluate_releases_the_gil():
    task = mp.Task("ball-in-cup")
    policy = task.initial_policy()
    check_releases(
        lambda k: lambda: mp.evaluate(task, policy, trials=200 * k, perturbation_scale=1.0, seed=1)
    )


def test_task_rollouts_policy_rollouts_and_imitation_release_the_gil():
    task = mp.Task("ball-in-cup")
    policy = task.initial_policy()
    t = np.linspace(0.0, 2.0, 4001)
    y = np.stack([np.sin(k * t) for k in range(1, 8)], axis=1)
    check_releases(lambda k: lambda: [task.rollout(policy, seed=s) for s in range(100 * k)])
    check_releases(lambda k: lambda: [mp.imitate(t, y, kernels="auto") for _ in range(k)])
