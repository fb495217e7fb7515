#!/usr/bin/env python3
"""Re-runs the sweeps of the action-space learners (eNAC, VPG, RWR) in
docs/tuning.md and prints their tables as Markdown.

Every cell is the mean final return of `host-trainer learn` over the
section's tuning seeds (101-103 for the eNAC/VPG grids on `reach`, 1-3 for
the one-parameter sweeps), "diverged" when a run leaves the core's parameter
range (`learn` exits with an error). The action-space learners' results
depend on the core's exploration noise, so these tables are re-measured
whenever its generator changes.

Usage: scripts/sweep-action-space.py [--jobs N] [--binary PATH] > out.md
(builds nothing: run `cargo build --release -p host-trainer` first).
"""

import argparse
import concurrent.futures
import os
import subprocess
import sys
import tempfile

GRID_SIGMAS = [1, 3, 10, 30, 100, 0.3]
GRID_BATCHES = [11, 15, 20, 30]
GRID_C = [0.45, 0.9, 1.8, 3.6, 7.2]
PLAIN_VPG_SIGMAS = [1, 3, 10, 30, 100]
PLAIN_VPG_RATES = [0.1, 0.3, 1, 3]
GRID_SEEDS = [101, 102, 103]
SWEEP_SEEDS = [1, 2, 3]
FINALIST_SEEDS = list(range(101, 121))

# (task, learner, swept option, values, rollouts): the one-parameter rows,
# each grid extended once past its edge where its best value sat there.
ROWS = [
    ("reach", "rwr", "sigma", [1, 3, 10, 30, 100], 1000),
    ("via-point", "rwr", "sigma", [3, 10, 30, 100], 1000),
    ("via-point", "enac", "learning-rate", [0.0003, 0.001, 0.003, 0.01, 0.03, 0.1], 1000),
    ("via-point", "vpg", "learning-rate", [0.03, 0.1, 0.3, 1, 3], 1000),
    ("swing-up", "rwr", "sigma", [300, 1000, 3000, 10000], 300),
    ("swing-up", "enac", "learning-rate", [10000, 30000, 100000, 300000, 1000000], 300),
    ("swing-up", "vpg", "learning-rate", [10000, 30000, 100000, 300000], 300),
]


def number(x):
    """A cell as the tables print it."""
    if x is None:
        return "diverged"
    if abs(x) >= 1e5:
        return f"{x:.1e}"
    if abs(x) >= 1000:
        return f"{x:.0f}"
    if abs(x) >= 10:
        return f"{x:.1f}"
    return f"{x:.4g}"


def final_return(binary, args):
    """The final return of one `learn` run, None if it diverged."""
    with tempfile.TemporaryDirectory() as out:
        result = subprocess.run(
            [binary, "learn", *args, "-o", os.path.join(out, "p.json")],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        if result.returncode != 0:
            return None
        with open(os.path.join(out, "curve.csv")) as f:
            last = f.read().strip().splitlines()[-1]
        return float(last.split(",")[1])


def cell_args(task, algo, rollouts, options, seed):
    args = ["--task", task, "--algo", algo, "--rollouts", str(rollouts), "--seed", str(seed)]
    for key, value in options:
        args += [f"--{key}", str(value)]
    return args


class Sweep:
    def __init__(self, binary, jobs):
        self.binary = binary
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=jobs)

    def cell(self, task, algo, rollouts, options, seeds):
        """Futures of one cell's runs."""
        return [
            self.pool.submit(final_return, self.binary, cell_args(task, algo, rollouts, options, s))
            for s in seeds
        ]

    @staticmethod
    def mean(futures):
        values = [f.result() for f in futures]
        if any(v is None for v in values):
            return None
        return sum(values) / len(values)

    @staticmethod
    def mean_and_worst(futures):
        values = [f.result() for f in futures]
        if any(v is None for v in values):
            return None, None
        return sum(values) / len(values), min(values)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--binary", default="target/release/host-trainer")
    a = parser.parse_args()
    s = Sweep(a.binary, a.jobs)

    def grid(algo, extra):
        return {
            (sigma, batch, c): s.cell(
                "reach",
                algo,
                1000,
                [("sigma", sigma), ("learning-rate", c / sigma**2), ("batch", batch), *extra],
                GRID_SEEDS,
            )
            for sigma in GRID_SIGMAS
            for batch in GRID_BATCHES
            for c in GRID_C
        }

    enac = grid("enac", [])
    fisher = grid("vpg", [("fisher-step", "true")])
    small = {
        (batch, c): s.cell(
            "reach",
            "vpg",
            1000,
            [("sigma", 1), ("learning-rate", c), ("batch", batch), ("fisher-step", "true")],
            GRID_SEEDS,
        )
        for batch in [5, 8]
        for c in GRID_C[1:]
    }
    plain = {
        (sigma, batch, rate): s.cell(
            "reach",
            "vpg",
            1000,
            [("sigma", sigma), ("learning-rate", rate), ("batch", batch), ("fisher-step", "false")],
            GRID_SEEDS,
        )
        for sigma in PLAIN_VPG_SIGMAS
        for batch in GRID_BATCHES
        for rate in PLAIN_VPG_RATES
    }
    baselines = {
        (algo, baseline, batch, c): s.cell(
            "reach",
            algo,
            1000,
            [("sigma", 1), ("learning-rate", c), ("batch", batch), ("baseline", baseline)]
            + ([("fisher-step", "true")] if algo == "vpg" else []),
            GRID_SEEDS,
        )
        for algo in ["enac", "vpg"]
        for baseline in ["optimal", "mean", "none"]
        for batch in GRID_BATCHES
        for c in [1.8, 3.6, 7.2]
    }
    finalists = [
        (name, sigma, rate, batch, s.cell("reach", algo, 1000, options, FINALIST_SEEDS))
        for name, algo, sigma, rate, batch, options in [
            ("enac", "enac", 1, 3.6, 15, [("sigma", 1), ("learning-rate", 3.6), ("batch", 15)]),
            ("enac", "enac", 1, 2.5, 15, [("sigma", 1), ("learning-rate", 2.5), ("batch", 15)]),
            ("enac", "enac", 1, 5, 15, [("sigma", 1), ("learning-rate", 5), ("batch", 15)]),
            ("enac", "enac", 1, 3.6, 20, [("sigma", 1), ("learning-rate", 3.6), ("batch", 20)]),
            ("enac", "enac", 3, 0.4, 15, [("sigma", 3), ("learning-rate", 0.4), ("batch", 15)]),
            ("enac, mean baseline", "enac", 1, 3.6, 15,
             [("sigma", 1), ("learning-rate", 3.6), ("batch", 15), ("baseline", "mean")]),
            ("enac, mean baseline", "enac", 1, 3.6, 20,
             [("sigma", 1), ("learning-rate", 3.6), ("batch", 20), ("baseline", "mean")]),
            ("vpg (Fisher step)", "vpg", 1, 3.6, 20,
             [("sigma", 1), ("learning-rate", 3.6), ("batch", 20), ("fisher-step", "true")]),
            ("vpg (Fisher step)", "vpg", 1, 3.6, 15,
             [("sigma", 1), ("learning-rate", 3.6), ("batch", 15), ("fisher-step", "true")]),
            ("vpg (Fisher step), mean baseline", "vpg", 1, 3.6, 15,
             [("sigma", 1), ("learning-rate", 3.6), ("batch", 15), ("fisher-step", "true"),
              ("baseline", "mean")]),
            ("vpg (Fisher step), mean baseline", "vpg", 1, 3.6, 20,
             [("sigma", 1), ("learning-rate", 3.6), ("batch", 20), ("fisher-step", "true"),
              ("baseline", "mean")]),
        ]
    ]
    rows = [
        (task, algo, option, [(v, s.cell(task, algo, rollouts, [(option, v)], SWEEP_SEEDS)) for v in values])
        for task, algo, option, values, rollouts in ROWS
    ]

    def grid_table(title, cells):
        print(title)
        print()
        print("| σ | batch | " + " | ".join(f"{c}/σ²" for c in GRID_C) + " |")
        print("|---|---|" + "---|" * len(GRID_C))
        for sigma in GRID_SIGMAS:
            for batch in GRID_BATCHES:
                values = [number(Sweep.mean(cells[(sigma, batch, c)])) for c in GRID_C]
                print(f"| {sigma} | {batch} | " + " | ".join(values) + " |")
        print()

    grid_table("eNAC:", enac)
    grid_table("VPG with the Fisher step:", fisher)
    print("VPG with the Fisher step at σ = 1, batches 5 and 8 (c = 0.9, 1.8, 3.6, 7.2):")
    for batch in [5, 8]:
        print(f"- batch {batch}: " + ", ".join(number(Sweep.mean(small[(batch, c)])) for c in GRID_C[1:]))
    print()
    print("VPG without it:")
    print()
    print("| σ | batch | " + " | ".join(str(r) for r in PLAIN_VPG_RATES) + " |")
    print("|---|---|" + "---|" * len(PLAIN_VPG_RATES))
    for sigma in PLAIN_VPG_SIGMAS:
        for batch in GRID_BATCHES:
            values = [number(Sweep.mean(plain[(sigma, batch, r)])) for r in PLAIN_VPG_RATES]
            print(f"| {sigma} | {batch} | " + " | ".join(values) + " |")
    print()
    print("| learner | baseline | batch | 1.8 | 3.6 | 7.2 |")
    print("|---|---|---|---|---|---|")
    for algo in ["enac", "vpg"]:
        for baseline in ["optimal", "mean", "none"]:
            for batch in GRID_BATCHES:
                values = [number(Sweep.mean(baselines[(algo, baseline, batch, c)])) for c in [1.8, 3.6, 7.2]]
                print(f"| {algo} | {baseline} | {batch} | " + " | ".join(values) + " |")
    print()
    print("| learner | σ | learning rate | batch | mean | worst |")
    print("|---|---|---|---|---|---|")
    for name, sigma, rate, batch, futures in finalists:
        mean, worst = Sweep.mean_and_worst(futures)
        print(f"| {name} | {sigma} | {rate} | {batch} | {number(mean)} | {number(worst)} |")
    print()
    for task, algo, option, cells in rows:
        values = "; ".join(f"{v}: {number(Sweep.mean(f))}" for v, f in cells)
        print(f"{task}: | {algo} | {option} | {values} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
