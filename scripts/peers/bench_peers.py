"""The peer benchmark: our core's tick and our PoWER against Python peers,
measured in one run on one machine, printed as times and ratios.

Run by scripts/bench-peers.sh, which builds our binaries and installs the
peers (numpy, movement_primitives) in a throw-away virtualenv.

1. One step of a 1 x 10 and a 7 x 31 DMP: movement_primitives' DMP.step with
   its Cython Euler step ("euler-cython", one integration step per call)
   against our core's tick (firmware-core's tick_profile example, timed).
2. 1,000 rollouts of PoWER on the reach benchmark (thesis §4.2, eq. 4.14):
   a numpy PoWER written as the thesis's Algorithm 2.5, the basis
   precomputed over time, against `host-trainer learn --task reach --algo
   power --rollouts 1000 --covariance off`. Both run the same primitive (10 kernels, 2 ms
   ticks, T = 1.4 s: 701 ticks), the same plant and reward, σ = 10, the 10
   best rollouts reused, and both score the mean policy after every update
   (one more rollout), so both simulate 2,000 rollouts; compared per
   simulated tick.
"""

import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RELEASE = os.path.join(ROOT, "target", "release")


def best_of(fn, repeats=5):
    """Median wall time of `fn` over `repeats` runs, seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# ---------------------------------------------------------------- the step


def peer_step_ns(dofs, kernels, steps):
    from movement_primitives.dmp import DMP

    dmp = DMP(n_dims=dofs, execution_time=1.5, dt=0.002, n_weights_per_dim=kernels, int_dt=0.002)
    rng = np.random.default_rng(1)
    dmp.configure(start_y=np.zeros(dofs), goal_y=np.ones(dofs))
    dmp.set_weights(rng.normal(0.0, 40.0, dofs * kernels))
    y, yd = np.zeros(dofs), np.zeros(dofs)

    def run():
        nonlocal y, yd
        dmp.reset()
        y, yd = np.zeros(dofs), np.zeros(dofs)
        for i in range(steps):
            if i % 750 == 0:
                dmp.reset()
                y, yd = np.zeros(dofs), np.zeros(dofs)
            y, yd = dmp.step(y, yd, step_function="euler-cython")

    return best_of(run, 3) / steps * 1e9


def our_tick_ns(config, ticks):
    exe = os.path.join(RELEASE, "examples", "tick_profile")
    out = subprocess.run([exe, config, str(ticks), "--time"], check=True, capture_output=True, text=True)
    # "... ns per tick" is the last word but two of the timing line.
    for line in out.stdout.splitlines():
        if "ns per tick" in line:
            return float(line.split()[0])
    raise RuntimeError(f"tick_profile printed no timing: {out.stdout}")


# ------------------------------------------------------------ numpy PoWER

ALPHA_G, BETA_G = 25.0, 25.0 / 4.0
ALPHA_Z = ALPHA_G / 3.0
T, DT, KERNELS = 1.4, 0.002, 10
TAU = 0.5 / T
TICKS = int(round(T / DT)) + 1
C1, C2, GOAL = 1.0 / 100.0, 1000.0, 1.0


def basis_over_time():
    """Normalized Gaussian kernels at every tick's phase, times z: (TICKS, K)."""
    centers = np.exp(-ALPHA_Z * 0.5 * np.arange(KERNELS) / (KERNELS - 1))
    widths = 1.0 / (0.55 * np.diff(centers)) ** 2
    widths = np.append(widths, widths[-1])
    z = np.empty(TICKS)
    phase = 1.0
    for t in range(TICKS):
        z[t] = phase
        phase -= DT * TAU * (ALPHA_Z * phase)
    psi = np.exp(-widths * (z[:, None] - centers[None, :]) ** 2)
    psi /= psi.sum(axis=1, keepdims=True)
    return psi * z[:, None], psi


def rollout(features, w):
    """One rollout of the primitive driving the point mass; returns the
    per-tick rewards (eq. 4.14)."""
    f = features @ w  # forcing at every tick, the basis precomputed over time
    q = v = 0.0  # the primitive
    pq = pqd = 0.0  # the plant
    half = (TICKS - 1) // 2
    rewards = np.empty(TICKS)
    for t in range(TICKS):
        inner = ALPHA_G * (BETA_G * (GOAL - q) - v) + 1.0 * f[t]
        acc = TAU * TAU * inner
        v += DT * TAU * inner
        q += DT * TAU * v
        if t <= half:
            rewards[t] = -C1 * acc * acc
        else:
            e = pq - GOAL
            rewards[t] = -C2 * (e * e + pqd * pqd)
        pqd += DT * acc
        pq += DT * pqd
    return rewards


def numpy_power(rollouts=1000, sigma=10.0, memory=10, seed=1):
    """PoWER (Alg. 2.5) with exp(R) returns, the `memory` best rollouts
    reused; the mean scored after every update. Returns the final return."""
    rng = np.random.default_rng(seed)
    features, psi = basis_over_time()
    activation = psi.sum(axis=0)  # per parameter: sum over the ticks of its activation
    theta = np.zeros(KERNELS)
    best = []  # (return, theta)
    final = None
    for _ in range(rollouts):
        candidate = theta + sigma * rng.standard_normal(KERNELS)
        ret = rollout(features, candidate).sum()
        best.append((ret, candidate))
        best.sort(key=lambda b: -b[0])
        del best[memory:]
        top = best[0][0]
        q = np.array([math.exp(r - top) for r, _ in best])
        eps = np.array([c - theta for _, c in best])
        weights = q[:, None] * activation[None, :]
        theta = theta + (weights * eps).sum(axis=0) / weights.sum(axis=0)
        final = rollout(features, theta).sum()
    return final


def our_power():
    exe = os.path.join(RELEASE, "host-trainer")
    out_dir = os.path.join(ROOT, "target", "bench-peers")
    # Algorithm 2.5 with its fixed σ, as the numpy PoWER (the task's default
    # also learns the exploration's shape, `--covariance quadratic`).
    cmd = [exe, "learn", "--task", "reach", "--algo", "power", "--rollouts", "1000",
           "--covariance", "off", "--seed", "1", "-o", os.path.join(out_dir, "learned.json")]
    subprocess.run(cmd, check=True, capture_output=True)


def main():
    rows = []
    for dofs, kernels, config in [(1, 10, "a1"), (7, 31, "b")]:
        peer = peer_step_ns(dofs, kernels, 30_000)
        ours = our_tick_ns(config, 20_000_000)
        rows.append((f"step, {dofs} dof x {kernels} kernels", f"{peer:,.0f} ns", f"{ours:,.1f} ns", peer / ours))

    final = numpy_power(rollouts=20)  # warm up numpy
    peer_time = best_of(lambda: numpy_power(), 3)
    final = numpy_power()
    our_time = best_of(our_power, 5)
    ticks = 2 * 1000 * TICKS
    # The job, not the ticks each side simulates: ours keeps the score of a
    # mean whose parameters did not change instead of running it again.
    rows.append(("PoWER on reach, 1,000 rollouts and the mean scored after each update, per tick of the job (2,000 rollouts' worth)",
                 f"{peer_time / ticks * 1e9:,.0f} ns", f"{our_time / ticks * 1e9:,.1f} ns",
                 peer_time / our_time))

    print(f"numpy PoWER's final return {final:.1f} (ours: see target/bench-peers/curve.csv)")
    print()
    print("| measure | peer | ours | ours faster by |")
    print("|---|---|---|---|")
    for name, peer, ours, ratio in rows:
        print(f"| {name} | {peer} | {ours} | {ratio:,.1f}x |")


if __name__ == "__main__":
    sys.exit(main())
