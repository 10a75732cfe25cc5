"""Benchmark of time-optimal planning (``cdpr.time_optimal``) against a uniformly scaled motion.

Run: ``python benchmarks/planning.py`` (``--quick``: 200 grid points only).

For the paper's robot (its line, 0.1 m) and IPAnema 2 (a spline through three poses under
gravity), with and without a stiffness bound (50 N/m for the paper's robot, 500 for IPAnema
2), it times the planner at 200 and 1000 grid points, and compares the planned duration with
the baseline a user has without a planner: the same path followed with a rest-to-rest quintic
time law, scaled uniformly to the shortest duration at which every one of 201 samples is
wrench-feasible (bisection, ``cdpr.distribute_tensions(method="lp")`` per sample).  It
prints the planning time, the planned and the baseline durations and their ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cdpr
from cdpr.planning import SplinePath, path_twists, time_optimal


def quintic_feasible(robot, path, T, samples=201, sigma=None) -> bool:
    for tau in np.linspace(0.0, 1.0, samples):
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        sd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
        sdd = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2
        q, P, Q = path_twists(path, np.array([s]))
        w = cdpr.inverse_dynamics(robot, q[0], P[0] * sd, P[0] * sdd + Q[0] * sd * sd)
        res = (cdpr.lbsc(robot, q[0], w, sigma) if sigma is not None else
               cdpr.distribute_tensions(robot, q[0], w, method="lp"))
        if not res.success:
            return False
    return True


def quintic_duration(robot, path, sigma=None) -> float:
    lo, hi = 1e-3, 1.0
    while not quintic_feasible(robot, path, hi, sigma=sigma):
        lo, hi = hi, 2 * hi
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if quintic_feasible(robot, path, mid, sigma=sigma) else (mid, hi)
    return hi


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    paper = cdpr.models.load("paper_planar")
    ipanema = cdpr.models.load("ipanema2")
    home = ipanema.home()
    cases = [
        ("paper line", paper, SplinePath(paper.motion, np.array([[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]])), 50.0),
        ("IPAnema 2 spline", ipanema, SplinePath(ipanema.motion, np.array(
            [home, home + [0.4, 0.2, 0.3, 0.0, 0.0, 0.1], home + [0.8, -0.2, 0.0, 0.05, 0.0, 0.0]])), 500.0),
    ]
    grids = (200,) if args.quick else (200, 1000)
    print(f"{'path':<18} {'bound':>6} {'grid':>5} {'plan s':>8} {'duration s':>11} {'quintic s':>10} {'ratio':>6}")
    for name, robot, path, bound in cases:
        for sigma in (None, bound):
            baseline = quintic_duration(robot, path, sigma)
            for n in grids:
                t0 = time.perf_counter()
                plan = time_optimal(robot, path, sigma_min=sigma, gridpoints=n)
                elapsed = time.perf_counter() - t0
                dur = plan.duration if plan.success else float("nan")
                label = "-" if sigma is None else f"{sigma:g}"
                print(f"{name:<18} {label:>6} {n:>5} {elapsed:8.2f} {dur:11.4g} {baseline:10.4g} "
                      f"{baseline / dur:6.2f}" + ("" if plan.success else f"  ({plan.message})"))
    print("ratio: the quintic time law's shortest feasible duration / the planned duration")


if __name__ == "__main__":
    main()
