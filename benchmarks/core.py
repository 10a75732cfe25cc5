"""Benchmark of the core layer: lengths + Jacobian + stiffness, per pose.

Run: ``python benchmarks/core.py`` (``--quick`` for a short run).

For a 1R2T 4-cable robot (the paper's) and a 3R3T 8-cable robot (IPAnema 2) it times
one pose at a time (the baseline a user loop would be) and a batch of 10^5 poses, and
prints poses per second and the ratio.  Goals on a 2-core machine: planar Jacobian
batched >= 10^6 poses/s; spatial stiffness batched >= 10^5 poses/s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cdpr


def best_time(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def poses(robot: cdpr.CableRobot, count: int, rng: np.random.Generator) -> np.ndarray:
    X = np.tile(robot.home(), (count, 1))
    d = robot.motion.dim
    X[:, :d] += rng.uniform(-0.05, 0.05, (count, d))
    if robot.motion.rot_dof:
        X[:, d:] += rng.uniform(-0.05, 0.05, (count, robot.motion.rot_dof))
    return X


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10^4 poses instead of 10^5")
    args = ap.parse_args()
    count = 10_000 if args.quick else 100_000
    single = 300 if args.quick else 2000
    rng = np.random.default_rng(0)
    goals = {("paper_planar", "jacobian"): 1e6, ("ipanema2", "stiffness"): 1e5}
    print(f"{'robot':14s} {'quantity':10s} {'one-at-a-time':>16s} {'batched':>16s} {'ratio':>8s} goal")
    for name in ["paper_planar", "ipanema2"]:
        robot = cdpr.models.load(name)
        X = poses(robot, count, rng)
        T = np.full((count, robot.n_cables), 10.0)
        jobs = {
            "lengths": (lambda x: robot.cable_lengths(x), lambda: cdpr.inverse_kinematics(robot, X)),
            "jacobian": (lambda x: robot.jacobian(x), lambda: robot.jacobian(X)),
            "stiffness": (lambda x: cdpr.stiffness(robot, x, T[0]).K, lambda: cdpr.stiffness(robot, X, T).K),
        }
        for q, (one, batch) in jobs.items():
            t_one = best_time(lambda: [one(X[k]) for k in range(single)], 3) / single
            t_batch = best_time(batch, 3) / count
            goal = goals.get((name, q))
            verdict = "" if goal is None else f">= {goal:.0e}/s: {'met' if 1 / t_batch >= goal else 'NOT met'}"
            print(f"{name:14s} {q:10s} {1 / t_one:12.3g}/s {1 / t_batch:12.3g}/s {t_one / t_batch:8.1f} {verdict}")


if __name__ == "__main__":
    main()
