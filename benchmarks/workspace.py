"""Benchmark of the workspace evaluation against per-pose baselines, in one process.

Run: ``python benchmarks/workspace.py`` (``--quick``: smaller grids and samples; ``--no-dask``
skips the cluster).  Each line prints our time, the baseline's time measured in the same
run (a per-pose loop timed on a sample and scaled to the grid) and the ratio:

1. CASPR's IROS 2016 timing table: IPAnema 2 (8 cables), constant orientation, x in
   [-4, 4], y in [-3, 3], z in {2, 3, 4} m, step 0.1 m (14,823 poses), wrench closure.
   Baseline: ``scipy.optimize.linprog(method="highs")`` per pose (CASPR's best published
   time, 89 s in MATLAB on an i7-4770, is printed for reference, not measured).
2. wrench-feasible, gravity plus a +-10 N / +-1 N m box (64 wrenches), 10^6 poses of
   IPAnema 2; peak memory printed.  Baseline: one linprog per wrench and pose.
3. stiffness-feasible (sigma = 50) and lbsc-cost, 10^5 poses of the paper robot.
   Baseline: ``cdpr.lbsc`` per pose (its compiled one-call route).
4. interference-free (cables at least 5 cm apart), 10^6 poses of IPAnema 2.  Baseline: the closest points of every
   cable pair in NumPy, one pose at a time.
5. The Dask path on a LocalCluster of two worker processes against the in-process run on
   the same grid (wrench-feasible, 2 x 10^5 poses).

Kernels are compiled (or loaded from numba's cache) before anything is timed.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
from scipy.optimize import linprog

import cdpr
from cdpr import workspace as ws


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _line(what: str, ours: float, base: float, note: str = "") -> None:
    print(f"{what:62s} ours {ours:9.4g} s   baseline {base:9.4g} s   ratio {base / ours:8.1f}x  {note}")


def _feasible_lp(AT: np.ndarray, W: np.ndarray, tmin, tmax) -> bool:
    n = AT.shape[1]
    for w in W:
        sol = linprog(np.zeros(n), A_eq=AT, b_eq=w, bounds=list(zip(tmin, tmax)), method="highs")
        if sol.status != 0:
            return False
    return True


def _seg_numpy(P1, Q1, P2, Q2) -> float:
    d1, d2, r = Q1 - P1, Q2 - P2, P1 - P2
    a, e, f, b, c = d1 @ d1, d2 @ d2, d2 @ r, d1 @ d2, d1 @ r
    den = a * e - b * b
    s = np.clip((b * f - c * e) / den, 0, 1) if den > 1e-14 * a * e else 0.0
    t = (b * s + f) / e
    if t < 0:
        t, s = 0.0, np.clip(-c / a, 0, 1)
    elif t > 1:
        t, s = 1.0, np.clip((b - c) / a, 0, 1)
    return float(np.linalg.norm(P1 + s * d1 - P2 - t * d2))


def _interference_numpy(robot, x, d) -> bool:
    p = x[:3]
    R = cdpr.robot.pose_arrays(robot, x)[1][0]
    E = p + robot.attachments @ R.T
    A = robot.anchors
    n = robot.n_cables
    return all(_seg_numpy(E[i], A[i], E[j], A[j]) > d for i in range(n) for j in range(i + 1, n))


def _sample(X: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    idx = np.random.default_rng(seed).choice(X.shape[0], size=min(k, X.shape[0]), replace=False)
    return X[np.sort(idx)]


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def _per_pose(fn, X: np.ndarray) -> tuple[list, float]:
    t0 = time.perf_counter()
    out = [fn(x) for x in X]
    return out, (time.perf_counter() - t0) / X.shape[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller grids and baseline samples")
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster comparison")
    args = ap.parse_args()
    q = args.quick
    ip = cdpr.models.load("ipanema2")
    paper = cdpr.models.load("paper_planar")
    # compile (or load from the cache) every kernel on small inputs first
    t0 = time.perf_counter()
    ws.evaluate(ip, ws.Grid([-1, -1, 2], [1, 1, 3], 1.0), ["wrench-closure", "wrench-feasible", "interference-free"],
                ["capacity-margin"])
    ws.evaluate(paper, ws.Grid([0.4, 0.4], [0.6, 0.6], 0.1, orientation=0.0), ["stiffness-feasible:50"],
                ["lbsc-cost"])
    print(f"kernels compiled or loaded from the cache in {time.perf_counter() - t0:.1f} s (not in the timings)")

    # 1. CASPR's grid, wrench closure
    grid = ws.Grid([-4, -3, 2], [4, 3, 4], [0.1, 0.1, 1.0])
    times = []
    for _ in range(5):
        res, dt = _timed(ws.evaluate, ip, grid, ["wrench-closure"])
        times.append(dt)
    ours = float(np.median(times))
    X = res.poses
    S = _sample(X, 200 if q else 1000)
    got, per = _per_pose(lambda x: cdpr.wrench_closure(ip, x).closure, S)  # a linprog per pose
    mask = ws.evaluate(ip, S, ["wrench-closure"]).masks["wrench-closure"]
    agree = float(np.mean(np.array(got) == mask))
    _line(f"wrench closure, IPAnema 2, CASPR grid ({len(grid)} poses)", ours, per * len(grid),
          f"[linprog loop; agree on {100 * agree:.2f}% of {S.shape[0]} sampled poses; "
          f"{100 * res.fraction('wrench-closure'):.1f}% in closure; CASPR 2016: 89 s, ratio {89 / ours:.0f}x]")

    # 2. wrench-feasible on 10^6 poses
    half = np.r_[10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
    box = ws.wrench_box(-half, half)
    n_side = 40 if q else 100
    g2 = ws.Grid([-3.5, -2.5, 1.5], [3.5, 2.5, 4.5], [7.0 / (n_side - 1), 5.0 / (n_side - 1), 3.0 / (n_side - 1)])
    mem0 = _peak_mb()
    res2, ours2 = _timed(ws.evaluate, ip, g2, [ws.WrenchFeasible(wrenches=box)])
    S2 = _sample(g2.poses(0, len(g2), ip.motion), 20 if q else 60, 1)
    got2, per2 = _per_pose(lambda x: _feasible_lp(ip.structure_matrix(x), box + cdpr.gravity_term(ip, x),
                                                  ip.tension_min, ip.tension_max), S2)
    m2 = ws.evaluate(ip, S2, [ws.WrenchFeasible(wrenches=box)]).masks["wrench-feasible"]
    _line(f"wrench-feasible (64 wrenches), IPAnema 2, {len(g2)} poses", ours2, per2 * len(g2),
          f"[64 linprog per pose; agree {int(np.sum(np.array(got2) == m2))}/{S2.shape[0]}; "
          f"{100 * res2.fraction('wrench-feasible'):.1f}% feasible; peak RSS {_peak_mb():.0f} MB "
          f"(before {mem0:.0f} MB)]")

    # 3. stiffness-feasible and lbsc-cost, paper robot, 10^5 poses
    n3 = 100 if q else 317
    g3 = ws.Grid([0, 0], [1, 1], 1.0 / (n3 - 1), orientation=0.0)
    res3, ours3 = _timed(ws.evaluate, paper, g3, ["stiffness-feasible:50"], ["lbsc-cost"])
    S3 = _sample(g3.poses(0, len(g3), paper.motion), 300 if q else 2000, 2)
    got3, per3 = _per_pose(lambda x: cdpr.lbsc(paper, x, np.zeros(3), sigma_min=50.0).success, S3)
    m3 = ws.evaluate(paper, S3, ["stiffness-feasible:50"]).masks["stiffness-feasible"]
    _line(f"stiffness-feasible + lbsc-cost, paper robot, {len(g3)} poses", ours3, per3 * len(g3),
          f"[cdpr.lbsc loop; agree {int(np.sum(np.array(got3) == m3))}/{S3.shape[0]}; "
          f"{100 * res3.fraction('stiffness-feasible'):.1f}% feasible]")

    # 4. interference on 10^6 poses
    gap = 0.05  # m: cables closer than 5 cm count as interfering (at d = 0 3-D cables almost never meet)
    res4, ours4 = _timed(ws.evaluate, ip, g2, [ws.InterferenceFree(min_distance=gap)])
    S4 = _sample(g2.poses(0, len(g2), ip.motion), 200 if q else 1000, 3)
    got4, per4 = _per_pose(lambda x: _interference_numpy(ip, x, gap + 1e-9), S4)
    m4 = ws.evaluate(ip, S4, [ws.InterferenceFree(min_distance=gap)]).masks["interference-free"]
    _line(f"interference-free (5 cm), IPAnema 2, {len(g2)} poses", ours4, per4 * len(g2),
          f"[NumPy pair loop; agree {int(np.sum(np.array(got4) == m4))}/{S4.shape[0]}; "
          f"{100 * res4.fraction('interference-free'):.1f}% free]")

    # 5. the Dask path
    if not args.no_dask:
        from distributed import Client, LocalCluster

        g5 = ws.Grid([-3.5, -2.5, 1.5], [3.5, 2.5, 4.5], [7.0 / 99, 5.0 / 99, 3.0 / 19])
        local, t_local = _timed(ws.evaluate, ip, g5, [ws.WrenchFeasible(wrenches=box)])
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
            ws.evaluate(ip, ws.Grid([-1, -1, 2], [1, 1, 3], 1.0), [ws.WrenchFeasible(wrenches=box)],
                        client=client)  # workers load the kernels
            remote, t_remote = _timed(ws.evaluate, ip, g5, [ws.WrenchFeasible(wrenches=box)], client=client,
                                      chunk_size=25_000, timeout=600)
        same = bool(np.array_equal(local.masks["wrench-feasible"], remote.masks["wrench-feasible"]))
        print(f"{'Dask LocalCluster (2 workers) vs in process, ' + str(len(g5)) + ' poses':62s} "
              f"cluster {t_remote:9.4g} s   in process {t_local:9.4g} s   overhead {t_remote / t_local:6.2f}x  "
              f"[masks identical: {same}]")


if __name__ == "__main__":
    main()
