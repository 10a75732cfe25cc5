"""Benchmark of the tension methods against generic baselines, in one process.

Run: ``python benchmarks/tensions.py`` (``--quick`` for fewer repetitions, ``--robots
paper_planar`` for some of the robots only, ``--clock cpu`` to time with the process's CPU
time, steadier than the wall clock on a shared, loaded machine).

Robots: the paper's planar 4-cable robot (degree of redundancy 1), IPAnema 2 and CoGiRo
(8 cables, 3R3T, degree 2; on IPAnema 2 tension only lowers the smallest eigenvalue, so
its bound is met at the least tensions; on CoGiRo it is active).  Every timing is the median per call from the pose and
the wrench to the tensions, on the same list of poses along a trajectory.  Baselines:

* ``linprog``: ``scipy.optimize.linprog(method="highs")`` on the same LP.
* ``cvxpy``: the LBSC problem built once with cvxpy Parameters and re-solved by Clarabel
  (the structure matrix, particular solution, null space and affine stiffness are
  computed for it by cdpr, as they would have to be anyway).

It checks that each method reaches the baseline's optimum and prints the ratios.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.optimize import linprog

import cdpr
from cdpr.tensions._problem import build_problem

CLOCK = time.perf_counter  # --clock cpu: time.process_time


def median_time(fn, items, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        for it in items:
            t0 = CLOCK()
            fn(it)
            times.append(CLOCK() - t0)
    return statistics.median(times)


def trajectory(robot: cdpr.CableRobot, count: int) -> list[np.ndarray]:
    home = robot.home()
    out = []
    for s in np.linspace(0.0, 1.0, count):
        x = home.copy()
        x[: robot.motion.dim] += 0.05 * np.sin(2 * np.pi * s + np.arange(robot.motion.dim))
        out.append(x)
    return out


def cvxpy_lbsc(robot: cdpr.CableRobot, sigma: float):
    import cvxpy as cp

    n, m, r = robot.n_cables, robot.dof, robot.redundancy
    K0 = cp.Parameter((m, m), symmetric=True)
    Kk = [cp.Parameter((m, m), symmetric=True) for _ in range(r)]
    tp = cp.Parameter(n)
    N = cp.Parameter((n, r))
    a = cp.Variable(r)
    t = tp + N @ a
    S = K0 + sum(a[k] * Kk[k] for k in range(r))
    # the LMI is scaled by sigma (S / sigma - I >= 0): the same set, better conditioned for Clarabel
    prob = cp.Problem(cp.Minimize(cp.sum(t)),
                      [t >= robot.tension_min, t <= robot.tension_max, S - np.eye(m) >> 0])

    def solve(item):
        x, w = item
        pb = build_problem(robot, x, w)
        K0v, Kkv = pb.affine_stiffness()
        K0.value = 0.5 * (K0v + K0v.T) / sigma
        for k in range(r):
            Kk[k].value = 0.5 * (Kkv[k] + Kkv[k].T) / sigma
        tp.value = pb.particular
        N.value = pb.null_space
        try:
            prob.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return None, "solver_error"
        return (None if a.value is None else pb.tension_of(a.value)), prob.status

    return solve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer poses and repetitions")
    ap.add_argument("--robots", nargs="+", default=["paper_planar", "ipanema2", "cogiro"],
                    help="models to run (default: paper_planar ipanema2 cogiro)")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="wall clock (default) or the process's CPU time (steadier on a shared, loaded machine)")
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    count, repeat = (20, 2) if args.quick else (100, 3)
    setups = args.robots
    print(f"{args.clock} clock")
    print(f"{'robot':13s} {'method':22s} {'median/call':>12s} {'baseline':>24s} {'ratio':>7s}  check")
    for name in setups:
        robot = cdpr.models.load(name)
        xs = trajectory(robot, count)
        items = []
        for x in xs:
            w = cdpr.gravity_term(robot, x) + np.r_[np.ones(robot.motion.dim), np.zeros(robot.motion.rot_dof)]
            items.append((x, w))
        # an LBSC bound that is active along the path: halfway between the LP stiffness and the best
        lam_lp, lam_best = [], []
        for x, w in items:
            lp = cdpr.distribute_tensions(robot, x, w, method="lp")
            lam_lp.append(float(cdpr.stiffness(robot, x, lp.tensions).min_eigenvalue))
            lam_best.append(cdpr.lbsc(robot, x, w, 1e12).min_eigenvalue)
        lam_lp, lam_best = np.array(lam_lp), np.array(lam_best)
        if np.all(lam_best > lam_lp + 1e-6):  # the bound can be made active everywhere
            sigma = float(np.min(lam_lp + 0.5 * (lam_best - lam_lp)))
        else:  # tension only lowers the stiffness here: a bound met at the least tensions
            sigma = float(0.95 * np.min(lam_best))

        def lp_baseline(item):
            x, w = item
            AT = robot.structure_matrix(x)
            return linprog(np.ones(robot.n_cables), A_eq=AT, b_eq=w,
                           bounds=list(zip(robot.tension_min, robot.tension_max)), method="highs")

        t_lp = median_time(lambda it: cdpr.distribute_tensions(robot, it[0], it[1], method="lp"), items, repeat)
        t_lin = median_time(lp_baseline, items, repeat)
        same = all(abs(cdpr.distribute_tensions(robot, x, w, method="lp").tensions.sum() - lp_baseline((x, w)).fun)
                   <= 1e-7 * abs(lp_baseline((x, w)).fun) for x, w in items[:10])
        print(f"{name:13s} {'lp':22s} {t_lp * 1e6:9.1f} us {'linprog ' + f'{t_lin * 1e6:.1f} us':>24s} "
              f"{t_lin / t_lp:7.1f}  same optimum: {same}")

        cvx = cvxpy_lbsc(robot, sigma)
        t_lb = median_time(lambda it: cdpr.lbsc(robot, it[0], it[1], sigma), items, repeat)
        t_cvx = median_time(cvx, items, max(1, repeat - 1))
        ok = []
        for x, w in items[:10]:
            ours = cdpr.lbsc(robot, x, w, sigma)
            ref, status = cvx((x, w))
            ok.append(ours.success == (status == "optimal") and
                      (not ours.success or abs(ours.tensions.sum() - ref.sum()) <= 1e-6 * abs(ref.sum())))
        active = sum(abs(cdpr.lbsc(robot, x, w, sigma).min_eigenvalue - sigma) < 1e-6 * max(1.0, sigma)
                     for x, w in items)
        print(f"{name:13s} {'lbsc (r=' + str(robot.redundancy) + f', {sigma:.4g})':22s} {t_lb * 1e6:9.1f} us "
              f"{'cvxpy+Clarabel ' + f'{t_cvx * 1e6:.0f} us':>24s} {t_cvx / t_lb:7.1f}  same optimum: {all(ok)}; "
              f"bound active at {active}/{len(items)} poses")
        for method in ["pinv", "closed-form", "improved-closed-form", "qp"]:
            t_m = median_time(lambda it: cdpr.distribute_tensions(robot, it[0], it[1], method=method), items, repeat)
            print(f"{name:13s} {method:22s} {t_m * 1e6:9.1f} us")


if __name__ == "__main__":
    main()
