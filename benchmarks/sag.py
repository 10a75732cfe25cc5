"""Benchmark of the sagging cable (docs/sag.md): the catenary solve per cable and the own
plant's compiled loop with sag against without, each against its baseline in the same run.

Run: ``python benchmarks/sag.py`` (``--quick`` for a short run; ``--clock cpu`` times with
the process's CPU time, steadier on a shared machine).

* **catenary solve**: the compiled Newton solve (:func:`cdpr._catenary_kernels.solve_catenary`,
  cold: its own initial guess; warm: from the answer of a geometry 1 mm away, as the plant's
  previous step gives) over spans from taut to deeply sagging, against SciPy's
  ``scipy.optimize.root`` (``hybr``, MINPACK) and ``fsolve`` on the same end-point equations
  (written here in NumPy, with the same analytic flexibility matrix as Jacobian and the same
  initial guess), per cable; the answers are compared too.
* **plant loop**: ``OwnPlant.advance`` (the compiled RK4 loop, length mode) of the zoo's
  ``cogiro_sag`` against ``cogiro`` (the same robot with massless cables) holding the
  platform near home, per plant step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit
from scipy.optimize import fsolve, root

import cdpr
from cdpr import statics
from cdpr._catenary_kernels import _guess, solve_catenary
from cdpr.control import Command
from cdpr.dynamics import gravity_term
from cdpr.sim.plant import OwnPlant

CLOCK = time.perf_counter


def cases(count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 5) rows ``(lh, h, L0, w, EA)``: spans 1-15 m, rises -6..6 m, L0 from 0.999 to 1.5
    chords, w 0.1-5 N/m, EA 1e4-1e6 N."""
    lh = rng.uniform(1.0, 15.0, count)
    h = rng.uniform(-6.0, 6.0, count)
    c = np.hypot(lh, h)
    ratio = np.where(rng.random(count) < 0.5, rng.uniform(0.999, 1.01, count), rng.uniform(1.01, 1.5, count))
    return np.column_stack([lh, h, ratio * c, rng.uniform(0.1, 5.0, count), 10 ** rng.uniform(4, 6, count)])


@njit(cache=True)
def solve_all(C, guess, out):
    """Solve every row of C (warm from ``guess`` (N, 2) where its H is positive)."""
    for k in range(C.shape[0]):
        H, V, st, _ = solve_catenary(C[k, 0], C[k, 1], C[k, 2], C[k, 3], C[k, 4], guess[k, 0], guess[k, 1])
        out[k, 0], out[k, 1], out[k, 2] = H, V, st


def ends_numpy(H: float, V: float, L0: float, w: float, EA: float) -> tuple[np.ndarray, np.ndarray]:
    """The end-point relations and their Jacobian in NumPy (Irvine's closed form, as written in
    docs/sag.md, direct form: w > 0, H > 0)."""
    W = w * L0
    TA, TB = np.hypot(H, V + W), np.hypot(H, V)
    lh = H * L0 / EA + H / w * (np.arcsinh((V + W) / H) - np.arcsinh(V / H))
    h = (V * L0 + 0.5 * W * L0) / EA + (TA - TB) / w
    F11 = L0 / EA + (np.arcsinh((V + W) / H) - np.arcsinh(V / H)) / w - ((V + W) / TA - V / TB) / w
    F12 = (H / TA - H / TB) / w
    F22 = L0 / EA + ((V + W) / TA - V / TB) / w
    return np.array([lh, h]), np.array([[F11, F12], [F12, F22]])


def scipy_solve(row: np.ndarray, how: str) -> tuple[float, float]:
    lh, h, L0, w, EA = row
    x0 = np.array(_guess(lh, h, L0, w, EA))

    def fun(x):
        return ends_numpy(max(x[0], 1e-12), x[1], L0, w, EA)[0] - np.array([lh, h])

    def jac(x):
        return ends_numpy(max(x[0], 1e-12), x[1], L0, w, EA)[1]

    if how == "root":
        sol = root(fun, x0, jac=jac, method="hybr", tol=1e-12)
        return float(sol.x[0]), float(sol.x[1])
    x = fsolve(fun, x0, fprime=jac, xtol=1e-12)
    return float(x[0]), float(x[1])


def bench_catenary(count: int, scipy_count: int, repeat: int) -> None:
    rng = np.random.default_rng(1)
    C = cases(count, rng)
    cold = np.full((count, 2), -1.0)
    out = np.empty((count, 3))
    solve_all(C, cold, out)  # compile
    best = np.inf
    for _ in range(repeat):
        t0 = CLOCK()
        solve_all(C, cold, out)
        best = min(best, CLOCK() - t0)
    ok = out[:, 2] == 0
    # warm: from the answer of the same cable with its attachment point 1 mm further along the span
    C_near = C.copy()
    C_near[:, 0] += 1e-3
    near = np.empty((count, 3))
    solve_all(C_near, cold, near)
    warm_best = np.inf
    warm = np.empty((count, 3))
    for _ in range(repeat):
        t0 = CLOCK()
        solve_all(C, np.ascontiguousarray(near[:, :2]), warm)
        warm_best = min(warm_best, CLOCK() - t0)
    per_cold = best / count
    per_warm = warm_best / count
    print(f"catenary solve, {count} cables (spans 1-15 m, L0 0.999-1.5 chords): converged {int(ok.sum())}/{count}")
    print(f"  compiled, cold start : {per_cold * 1e6:8.3f} us per cable")
    print(f"  compiled, warm start : {per_warm * 1e6:8.3f} us per cable")
    sub = C[:scipy_count]
    for how in ("root", "fsolve"):
        t0 = CLOCK()
        ans = np.array([scipy_solve(r, how) for r in sub])
        per = (CLOCK() - t0) / scipy_count
        T = np.hypot(out[:scipy_count, 0], out[:scipy_count, 1])
        diff = np.max(np.abs(ans - out[:scipy_count, :2]).max(axis=1) / T)
        print(f"  scipy.optimize.{how:6s}: {per * 1e6:8.1f} us per cable ({scipy_count} cables, same equations and "
              f"guess): {per / per_cold:6.0f}x the compiled cold solve; largest |dH, dV| / T {diff:.1e}")


def holding_lengths(robot: cdpr.CableRobot, x: np.ndarray) -> np.ndarray:
    g = gravity_term(robot, x)
    t = cdpr.distribute_tensions(robot, x, g, method="qp").tensions
    L0 = statics.unstrained_lengths(robot, x, t)
    L0 = np.r_[fsolve(lambda L: statics.wrench(robot, x, np.r_[L, L0[6:]]) - g, L0[:6], xtol=1e-13), L0[6:]]
    return L0


def bench_plant(duration: float, repeat: int) -> None:
    step = 1e-4
    rows = []
    for name in ("cogiro", "cogiro_sag"):
        robot = cdpr.models.load(name)
        x = robot.home()
        L0 = holding_lengths(robot, x)
        plant = OwnPlant(robot, "length", step=step)
        cmd = Command(np.zeros(robot.n_cables), L0 * (1 - 1e-4), "length")  # a small pull: it moves
        plant.reset(x)
        plant.advance(0.01, cmd)  # compile
        best = np.inf
        for _ in range(repeat):
            plant.reset(x)
            t0 = CLOCK()
            plant.advance(duration, cmd)
            best = min(best, CLOCK() - t0)
        rows.append((name, best / (duration / step), float(np.abs(plant.state().pose - x).max())))
    print(f"own plant, length mode, RK4 step {step:g} s, {duration:g} s simulated ({int(duration / step)} steps):")
    for name, per, moved in rows:
        print(f"  {name:11s}: {per * 1e6:7.2f} us per plant step (the platform moved {moved * 1e3:.3f} mm)")
    print(f"  sag / straight: {rows[1][1] / rows[0][1]:.2f}x per step")


def main() -> None:
    global CLOCK
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    args = ap.parse_args()
    if args.clock == "cpu":
        CLOCK = time.process_time
    bench_catenary(2000 if args.quick else 20000, 100 if args.quick else 500, 3 if args.quick else 7)
    bench_plant(0.2 if args.quick else 1.0, 2 if args.quick else 5)


if __name__ == "__main__":
    main()
