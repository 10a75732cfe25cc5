"""Benchmark of the pulley model against point anchors: kinematics and the co-simulation.

Run: ``python benchmarks/pulleys.py`` (``--quick`` for a short run; ``--part kinematics`` or
``--part cosim`` for one part; ``--clock cpu`` times with the process's CPU time, steadier
than the wall clock on a shared, loaded machine).  Each row times the robot with a swivelling exit pulley at
every anchor and the same robot without pulleys in the same run, taken in turn (best of
several), and prints the ratio against issue 20's goals:

* **kinematics**, the goal: ``robot.cable_lengths(X)`` + ``robot.jacobian(X)`` on an
  (N, m) batch of poses (the NumPy path, :mod:`cdpr._geometry` over
  :func:`cdpr.pulleys.cable_paths`) costs at most 2x the point-anchor model per pose.  For
  information, the compiled route (one pose at a time in a compiled loop, the robot
  model's ``cable_geometry_into`` + ``structure``, pulleys part of the one model).
* **co-simulation**, the goal: ``cdpr.cases.run_case`` of a case through the compiled loop
  (controller and own plant in one compiled call) runs at least half as fast with pulleys:
  the paper's disturbance case with LBSC (``disturbance_lbsc``), and IPAnema 2's
  (``spatial_lbsc``) for information; the case's robot replaced by the pulley robot
  (controller and plant both), its peak tracking error printed beside the plain one.

The pulleys (chosen for the benchmark; every pose it times is regular): planar, radius
1 cm, the axis along the frame's circle around the home pose (the wheel in the plane);
spatial, radius 5 cm, a vertical axis (the cable arrives travelling toward the home
pose's height).  The pulley robots are built here from the zoo's models (no robot file).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from numba import njit

import cdpr
from cdpr import _kinematics_kernels as kk
from cdpr._model import robot_model
from cdpr.cases import load_case, run_case
from cdpr.robot import pose_arrays


def paired_best_times(base, ours, repeat: int) -> tuple[float, float]:
    """The best of ``repeat`` timings of each, taken in turn (a shared machine's load then
    weighs on both alike)."""
    best = [np.inf, np.inf]
    for _ in range(repeat):
        for j, fn in enumerate((base, ours)):
            t0 = CLOCK()
            fn()
            best[j] = min(best[j], CLOCK() - t0)
    return best[0], best[1]


CLOCK = time.perf_counter  # --clock cpu: time.process_time


def poses(robot: cdpr.CableRobot, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` array-form poses within 5 cm and 0.05 rad of the home pose."""
    X = np.tile(robot.home(), (count, 1))
    d = robot.motion.dim
    X[:, :d] += rng.uniform(-0.05, 0.05, (count, d))
    if robot.motion.rot_dof:
        X[:, d:] += rng.uniform(-0.05, 0.05, (count, robot.motion.rot_dof))
    return X


def pulleys_for(robot: cdpr.CableRobot) -> tuple[np.ndarray, np.ndarray]:
    """(axes (n, d), radii (n,)) of the benchmark's pulleys (module docstring)."""
    A = robot.anchors
    home = pose_arrays(robot, robot.home())[0][0]
    if robot.motion.dim == 2:
        out = A - home
        axes = np.stack([-out[:, 1], out[:, 0]], axis=-1)
        return axes / np.linalg.norm(axes, axis=1, keepdims=True), np.full(len(A), 0.01)
    axes = np.zeros_like(A)
    axes[:, 2] = -np.sign(A[:, 2] - home[2])
    return axes, np.full(len(A), 0.05)


def with_benchmark_pulleys(robot: cdpr.CableRobot) -> cdpr.CableRobot:
    """``robot`` with the benchmark's pulleys on every cable."""
    axes, radii = pulleys_for(robot)
    return dataclasses.replace(robot, name=robot.name + "-pulleys", pulley_radii=radii, pulley_axes=axes)


@njit
def compiled_loop(model, X, units, lengths):
    """Pose by pose: the cable geometry (lengths (N, n), unit vectors (N, n, 3)) and the
    structure matrix, over the robot model (pulleys where it has them)."""
    r = np.empty((model.anchors.shape[0], 3))
    trace = 0.0
    for k in range(X.shape[0]):
        p, R = kk.frame(model, X[k])
        kk.cable_geometry_into(model, p, R, r, units[k], lengths[k])
        trace += kk.structure(model, r, units[k])[0, 0]
    return trace


def verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def kinematics(count: int, repeat: int) -> bool:
    """The kinematics rows; True when the goal (numpy ratio <= 2) is met on every robot."""
    rng = np.random.default_rng(0)
    print(f"lengths + Jacobian per pose, {count} poses per batch (ratio = pulley time / point-anchor time)")
    print(f"{'robot':14s} {'route':9s} {'point anchors':>16s} {'pulleys':>16s} {'ratio':>7s} goal <= 2")
    met = True
    for name in ["paper_planar", "ipanema2"]:
        robot = cdpr.models.load(name)
        pulley = with_benchmark_pulleys(robot)
        X = poses(robot, count, rng)

        def numpy_route(r: cdpr.CableRobot):
            return lambda: (r.cable_lengths(X), r.jacobian(X))

        L = pulley.cable_lengths(X)  # every pose regular (a ValueError otherwise)
        n = robot.n_cables
        Xc = np.ascontiguousarray(X)
        models = robot_model(robot), robot_model(pulley)
        bufs = [(np.empty((count, n, 3)), np.empty((count, n))) for _ in models]
        for mdl, (u, lengths) in zip(models, bufs):
            compiled_loop(mdl, Xc, u, lengths)  # compile, and check against the NumPy path
        np.testing.assert_allclose(bufs[1][1], L, rtol=1e-12)
        np.testing.assert_allclose(bufs[0][1], robot.cable_lengths(X), rtol=1e-12)
        extra = float(np.max(L - bufs[0][1]))
        routes = {"numpy": (numpy_route(robot), numpy_route(pulley)),
                  "compiled": (lambda: compiled_loop(models[0], Xc, *bufs[0]),
                               lambda: compiled_loop(models[1], Xc, *bufs[1]))}
        for route, (base, ours) in routes.items():
            t_base, t_ours = (t / count for t in paired_best_times(base, ours, repeat))
            ratio = t_ours / t_base
            goal = verdict(ratio <= 2) if route == "numpy" else "(information)"
            met &= ratio <= 2 or route != "numpy"
            print(f"{name:14s} {route:9s} {1 / t_base:12.3g}/s {1 / t_ours:12.3g}/s {ratio:7.2f} {goal}")
        print(f"{'':14s} (the pulleys lengthen the cables by up to {extra * 1e3:.1f} mm at these poses)")
    return met


def cosim(repeat: int) -> bool:
    """The co-simulation rows; True when the goal (at least half as fast) is met on the paper's case."""
    print("co-simulation through the compiled loop, cdpr.cases.run_case (speed ratio = point-anchor time / "
          "pulley time)")
    print(f"{'case':18s} {'point anchors':>14s} {'pulleys':>10s} {'speed':>7s} goal >= 0.5   "
          "peak error (point, pulleys)")
    met = True
    for name in ["disturbance_lbsc", "spatial_lbsc"]:
        case = load_case(name)
        pulley_case = dataclasses.replace(case, robot=with_benchmark_pulleys(case.robot))
        results = [run_case(c) for c in (case, pulley_case)]  # compile, warm up
        t_base, t_ours = paired_best_times(lambda: run_case(case), lambda: run_case(pulley_case), repeat)
        speed = t_base / t_ours
        goal = verdict(speed >= 0.5) if name == "disturbance_lbsc" else "(information)"
        if name == "disturbance_lbsc":
            met &= speed >= 0.5
        peaks = []
        for res in results:
            w = res.window(*case.metrics_window)
            peaks.append(float(res.position_error[w].max()) * 1e3)
        print(f"{name:18s} {t_base:12.3f} s {t_ours:8.3f} s {speed:7.2f} {goal:13s} "
              f"{peaks[0]:.4f} mm, {peaks[1]:.4f} mm ({case.duration:g} s simulated)")
    return met


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10^4 poses instead of 10^5, fewer repeats")
    ap.add_argument("--part", choices=["kinematics", "cosim", "all"], default="all", help="which part to run")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="wall clock (default) or the process's CPU time (steadier on a shared, loaded machine)")
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    print(f"({args.clock} clock)")
    count, repeat = (10_000, 3) if args.quick else (100_000, 7)
    outcome = {}
    if args.part in ("kinematics", "all"):
        outcome["kinematics (<= 2x per pose)"] = kinematics(count, repeat)
    if args.part in ("cosim", "all"):
        if outcome:
            print()
        outcome["co-simulation (>= 0.5x speed)"] = cosim(3 if args.quick else 5)
    print()
    for goal, ok in outcome.items():
        print(f"goal {goal}: {verdict(ok)}")


if __name__ == "__main__":
    main()
