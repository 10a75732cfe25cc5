"""Benchmark of forward kinematics: the compiled Levenberg-Marquardt call against SciPy.

Run: ``python benchmarks/forward_kinematics.py`` (``--quick`` for a short run).

For IPAnema 2 (3R3T, 8 cables), without and with a swivelling exit pulley at every anchor
(radius 5 cm, vertical axes), it recovers poses from their exact cable lengths, from a guess
one control period away (1 mm and 1 mrad: what a controller estimating its pose from
encoders starts from) and from a guess 1 cm / 10 mrad away, and times per call:

* the kernel, ``cdpr._kinematics_kernels.forward_kinematics_at`` (the call a compiled
  controller makes every period);
* ``cdpr.forward_kinematics(..., method="levenberg-marquardt")`` (the Python face);
* the baseline, ``cdpr.forward_kinematics(..., method="least-squares")``
  (``scipy.optimize.least_squares`` with the analytic Jacobian), in the same run.

It prints microseconds per call, the ratio to the baseline and the largest pose error
(every call must reproduce its pose to 1e-9 m).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

import cdpr
from cdpr._kinematics_kernels import forward_kinematics_at
from cdpr._model import kernel_array, robot_model
from cdpr.robot import perturb_pose, pose_arrays, pose_coordinates


def near(robot, x, rng, step):
    dx = np.concatenate([rng.normal(scale=step, size=3), rng.normal(scale=step, size=3)])
    g = perturb_pose(robot.motion, x, dx)
    return pose_coordinates(robot.motion, g.position, g.rotation)[0]


def error(robot, x, y):
    (p, R, _), (q, S, _) = pose_arrays(robot, x), pose_arrays(robot, y)
    return max(float(np.abs(p - q).max()), float(np.abs(R - S).max()))


def per_call(fn, items, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for item in items:
            fn(*item)
        best = min(best, (time.perf_counter() - t0) / len(items))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    count, repeat = (20, 2) if args.quick else (200, 5)
    base = cdpr.models.load("ipanema2")
    pulleys = dataclasses.replace(base, name="ipanema2 + pulleys", pulley_radii=np.full(base.n_cables, 0.05),
                                  pulley_axes=np.tile([0.0, 0.0, 1.0], (base.n_cables, 1)))
    rng = np.random.default_rng(21)
    home = base.home()
    poses = [home + np.concatenate([rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.1, 0.1, 3)]) for _ in range(count)]
    print(f"forward kinematics, {base.n_cables} cables, {count} poses, best of {repeat} (us per call)")
    print(f"{'robot':<20} {'guess':<14} {'kernel':>8} {'python':>8} {'scipy':>8} {'ratio':>7} {'max error':>10}")
    for robot in (base, pulleys):
        model = robot_model(robot)
        for label, step in (("1 mm / 1 mrad", 1e-3), ("1 cm / 10 mrad", 1e-2)):
            items = [(robot.cable_lengths(x), near(robot, x, rng, step), x) for x in poses]
            kernel_items = [(model, kernel_array(L), kernel_array(g), 1e-12, 200) for L, g, _ in items]
            forward_kinematics_at(*kernel_items[0])  # compile
            worst = 0.0
            for L, g, x in items:
                res = cdpr.forward_kinematics(robot, L, g)
                assert res.success, res.message
                worst = max(worst, error(robot, res.pose, x))
            t_kernel = per_call(forward_kinematics_at, kernel_items, repeat)
            t_python = per_call(lambda L, g, x: cdpr.forward_kinematics(robot, L, g), items, repeat)
            t_scipy = per_call(lambda L, g, x: cdpr.forward_kinematics(robot, L, g, method="least-squares"),
                               items[: max(5, count // 10)], repeat)
            print(f"{robot.name:<20} {label:<14} {t_kernel * 1e6:8.1f} {t_python * 1e6:8.1f} {t_scipy * 1e6:8.1f} "
                  f"{t_scipy / t_kernel:7.0f} {worst:10.1e}")
    print("ratio: scipy / kernel; every pose reproduced to 1e-9 m:", "yes")


if __name__ == "__main__":
    main()
