"""Benchmark of calibration: 8 cables x (anchors, attachments, offsets) from 50 poses.

Run: ``python benchmarks/calibration.py`` (``--quick`` for fewer repeats).

IPAnema 2 (3R3T, 8 cables) is the initial guess; the plant has its anchors off by 5 mm,
its attachments by 3 mm (standard deviations per coordinate) and encoder offsets of 1 cm.
Noise-free readings at 50 random poses of its wrench-feasible workspace (rotations within 0.3 rad,
:func:`cdpr.calibration.candidate_poses`).  Two cases:

* the poses measured (exact): 56 unknowns;
* self-calibration, the poses unknown: 56 + 50 x 6 unknowns (12 of them unidentifiable: the
  base and the platform frames' placements, fixed by the gauge).

Each is solved by :func:`cdpr.calibration.calibrate` (MINPACK's Levenberg-Marquardt with
the analytic Jacobian; the poses eliminated by variable projection) and, in the same run,
by the baseline ``scipy.optimize.least_squares`` (``trf``) with a finite-difference
(``2-point``) Jacobian on the same residuals (for self-calibration the joint problem over
the geometry and every pose, which is what a finite-difference code solves).  It prints
the time, the iterations (Jacobian evaluations), the largest error of the identifiable
result and the ratio of the times.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from scipy.optimize import least_squares

import cdpr
from cdpr.calibration import calibrate, candidate_poses, simulate_measurements
from cdpr.calibration._model import geometry_at, initial_vector, layout_of, readings, start_of


def procrustes_error(A, B):
    """Largest distance between the rows of A and of B after the best rigid motion of A."""
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    D = np.eye(3)
    D[-1, -1] = np.sign(np.linalg.det(U @ Vt))
    R = (U @ D @ Vt).T
    return float(np.max(np.linalg.norm((A - ca) @ R.T + cb - B, axis=1)))


def baseline(robot, meas, names, X0, known):
    """scipy.optimize.least_squares (trf) with 2-point finite differences on the readings'
    residuals; the poses are unknowns (from X0) unless ``known``."""
    layout = layout_of(robot, names)
    start = start_of(robot, np.zeros(robot.n_cables))
    z0 = initial_vector(layout, start)
    k, P, m = layout.size, meas.n_poses, robot.dof

    def fun(z):
        X = meas.poses if known else z[k:].reshape(P, m)
        g, _ = geometry_at(layout, start, z[:k])
        return (readings(robot, g, X).values - meas.lengths).ravel()

    x0 = z0 if known else np.concatenate([z0, X0.ravel()])
    sol = least_squares(fun, x0, jac="2-point", method="trf", xtol=1e-13, ftol=1e-14, gtol=1e-14, max_nfev=200)
    g, _ = geometry_at(layout, start, sol.x[:k])
    return sol, g


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeat = 1 if args.quick else 3
    rng = np.random.default_rng(2026)
    nominal = cdpr.models.load("ipanema2")
    n = nominal.n_cables
    plant = dataclasses.replace(nominal, anchors=nominal.anchors + rng.normal(0, 0.005, (n, 3)),
                                attachments=nominal.attachments + rng.normal(0, 0.003, (n, 3)))
    offsets = rng.normal(0, 0.01, n)
    X = candidate_poses(nominal, 50, seed=1, max_rotation=0.3)
    names = ["anchors", "attachments", "offsets"]
    print(f"{nominal.name}: {n} cables x (anchors, attachments, offsets) = {layout_of(nominal, names).size} "
          f"parameters, 50 poses")
    for label, pose_std in (("poses measured", 0.0), ("self-calibration (poses unknown)", None)):
        meas = simulate_measurements(plant, X, offsets=offsets, pose_std=pose_std)
        known = pose_std is not None
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = calibrate(nominal, meas, names)
            best = min(best, time.perf_counter() - t0)
        err = (float(np.max(np.abs(res.robot.anchors - plant.anchors))) if known
               else procrustes_error(res.robot.anchors, plant.anchors))
        from cdpr.calibration.solve import _initial_poses

        X0 = None if known else _initial_poses(nominal, meas.lengths, np.zeros(n))
        t0 = time.perf_counter()
        sol, g = baseline(nominal, meas, names, X0, known)
        tb = time.perf_counter() - t0
        err_b = (float(np.max(np.abs(g.anchors - plant.anchors))) if known
                 else procrustes_error(g.anchors, plant.anchors))
        print(f"{label}:")
        print(f"  cdpr.calibration.calibrate (analytic)  {best:8.3f} s  {res.iterations:4d} iterations  "
              f"{res.evaluations:4d} evaluations  anchor error {err:.2e} m  {res.message}")
        print(f"  least_squares trf, 2-point FD         {tb:8.3f} s  {int(sol.njev or 0):4d} iterations  "
              f"{int(sol.nfev):4d} evaluations (+ {int(sol.njev or 0) * sol.x.size} for the differences)  "
              f"anchor error {err_b:.2e} m  {sol.message}")
        print(f"  ratio (baseline / cdpr)               {tb / best:8.1f}")


if __name__ == "__main__":
    main()
