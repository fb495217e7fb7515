"""Per-call cost of `Core.tick` from Python against movement_primitives'
Cython DMP step (`DMP.step(..., step_function="euler-cython")`), both as a
Python user calls them: one call per 2 ms control step, in a Python loop.

Run by scripts/bench-python.sh (which installs both into a throw-away
virtualenv); prints a table with the ratio. The peer's step is measured by
scripts/peers/bench_peers.py's own function, the one the README's peer table
uses.
"""

import os
import sys

import numpy as np

import motor_primitives as mp

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts", "peers"))
from bench_peers import best_of, peer_step_ns  # noqa: E402

STEPS = 60_000


def policy(dofs: int, kernels: int, ext: int) -> mp.Policy:
    t = np.linspace(0.0, 1.5, 751)
    y = np.stack([np.sin((k + 1) * t) for k in range(dofs)], axis=1)
    e = np.stack([np.cos((k + 1) * t) for k in range(ext)], axis=1) if ext else None
    return mp.imitate(t, y, kernels=kernels, ext=e, coupling_kernels=13 if ext else 0)


def our_tick_ns(dofs: int, kernels: int, ext: int) -> float:
    core = policy(dofs, kernels, ext).core()
    observation = (np.full(ext, 0.1), np.zeros(ext)) if ext else None
    tick = core.tick

    def run():
        for i in range(STEPS):
            if i % 750 == 0:
                core.reset()
            tick(observation)

    return best_of(run, 5) / STEPS * 1e9


def main():
    rows = []
    for dofs, kernels in ((1, 10), (7, 31)):
        ours = our_tick_ns(dofs, kernels, 0)
        peer = peer_step_ns(dofs, kernels, 30_000)
        rows.append((f"{dofs} dof x {kernels} kernels", peer, ours))
    coupled = our_tick_ns(7, 31, 3)
    print("per call from Python (median of 5 runs; ours: Core.tick, peer: movement_primitives DMP.step euler-cython)")
    print(f"{'configuration':<38} {'peer':>10} {'ours':>10} {'ours faster by':>15}")
    for name, peer, ours in rows:
        print(f"{name:<38} {peer / 1000:>8.2f} µs {ours / 1000:>8.2f} µs {peer / ours:>14.1f}x")
    print(f"{'7 dof x 31 kernels, coupled, 3-d obs.':<38} {'-':>10} {coupled / 1000:>8.2f} µs")
    worst = max(r[2] for r in rows + [("", 0.0, coupled)])
    print(f"target: at most 2 µs per call; worst of ours {worst / 1000:.2f} µs: {'met' if worst <= 2000 else 'NOT met'}")


if __name__ == "__main__":
    main()
