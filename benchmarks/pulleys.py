"""Benchmark of the pulley geometry: lengths + Jacobian with pulleys against point anchors.

Run: ``python benchmarks/pulleys.py`` (``--quick`` for a short run).

For the paper's 1R2T robot (4 cables) and IPAnema 2 (3R3T, 8 cables), at the same batch of
poses, it times the cable lengths and the structure matrix ``A^T = -J^T`` (the Jacobian) of
the point-anchor model and of the same robot with a swivelling exit pulley at every anchor
(the structure matrix keeps its form, with u the free segment's direction), and prints the
ratio (issue 20's goal: at most 2x per pose):

* numpy, batched: ``pose_arrays`` + ``_geometry.geometry_arrays`` + ``structure_from_geometry``
  against ``pose_arrays`` + the attachment points + :func:`cdpr.pulleys.pulley_lengths_and_units`
  + ``structure_from_geometry``;
* compiled, one pose at a time in a compiled loop: ``frame`` + ``cable_geometry_into`` +
  ``structure`` against ``frame`` + the attachment points + ``pulley_lengths_into`` + ``structure``;
* compiled+ (for information): the pulleys with ``pulley_geometry_into``, the whole pulley
  geometry (du/dB, exit points, the swivel angle: what the stiffness will need).

Until the robot carries its pulleys (issue 20's next phase) the pulley routes are put
together here from the pieces the next phase will use.

The pulleys (chosen for the benchmark; every pose regular): planar, radius 1 cm, the axis
along the frame's circle around the workspace centre; spatial, radius 5 cm, a vertical axis
(the cable arrives travelling toward the workspace's mid-height).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

import cdpr
from cdpr import _kinematics_kernels as kk
from cdpr import _pulley_kernels as pk
from cdpr._geometry import CableGeometry, geometry_arrays, structure_from_geometry
from cdpr._model import robot_model
from cdpr.pulleys import kernel_arrays, pulley_lengths_and_units
from cdpr.robot import pose_arrays


def paired_best_times(base, ours, repeat: int) -> tuple[float, float]:
    """The best of ``repeat`` timings of each, taken in turn (a shared machine's load then
    weighs on both alike)."""
    best = [np.inf, np.inf]
    for _ in range(repeat):
        for j, fn in enumerate((base, ours)):
            t0 = time.perf_counter()
            fn()
            best[j] = min(best[j], time.perf_counter() - t0)
    return best[0], best[1]


def poses(robot: cdpr.CableRobot, count: int, rng: np.random.Generator) -> np.ndarray:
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


@njit
def point_loop(model, X, units, lengths):
    """Point anchors, pose by pose: lengths (N, n), unit vectors (N, n, 3), structure matrix."""
    r = np.empty((model.anchors.shape[0], 3))
    trace = 0.0
    for k in range(X.shape[0]):
        p, R = kk.frame(model, X[k])
        kk.cable_geometry_into(model, p, R, r, units[k], lengths[k])
        trace += kk.structure(model, r, units[k])[0, 0]
    return trace


@njit
def attachment_points_into(model, x, r, B):
    """r (n, 3) = R b_i and B (n, 3) = p + R b_i at the array-form pose x."""
    p, R = kk.frame(model, x)
    b = model.attachments
    for i in range(b.shape[0]):
        for j in range(3):
            r[i, j] = R[j, 0] * b[i, 0] + R[j, 1] * b[i, 1] + R[j, 2] * b[i, 2]
            B[i, j] = p[j] + r[i, j]


@njit
def pulley_loop(model, anchors, axes, references, radii, offsets, X, units, lengths, status):
    """Pulleys, pose by pose: the attachment points, lengths, unit vectors, structure matrix."""
    r, B = np.empty((anchors.shape[0], 3)), np.empty((anchors.shape[0], 3))
    trace = 0.0
    for k in range(X.shape[0]):
        attachment_points_into(model, X[k], r, B)
        pk.pulley_lengths_into(anchors, axes, references, radii, offsets, B, units[k], lengths[k], status[k])
        trace += kk.structure(model, r, units[k])[0, 0]
    return trace


@njit
def pulley_full_loop(model, anchors, axes, references, radii, offsets, X, units, lengths, status):
    """Pulleys, pose by pose, with the whole geometry (du/dB, exit points, swivel angles)."""
    n = anchors.shape[0]
    r, B = np.empty((n, 3)), np.empty((n, 3))
    swivel, centers, exits, normals = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    dudB = np.empty((n, 3, 3))
    scalars = np.empty((n, 4))
    trace = 0.0
    for k in range(X.shape[0]):
        attachment_points_into(model, X[k], r, B)
        pk.pulley_geometry_into(anchors, axes, references, radii, offsets, B, swivel, centers, exits, units[k],
                                normals, dudB, scalars, status[k])
        for i in range(n):
            lengths[k, i] = scalars[i, 2]
        trace += kk.structure(model, r, units[k])[0, 0]
    return trace


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10^4 poses instead of 10^5")
    args = ap.parse_args()
    count = 10_000 if args.quick else 100_000
    rng = np.random.default_rng(0)
    print(f"{'robot':14s} {'route':10s} {'point anchors':>16s} {'pulleys':>16s} {'ratio':>7s} goal <= 2")
    for name in ["paper_planar", "ipanema2"]:
        robot = cdpr.models.load(name)
        X = poses(robot, count, rng)
        axes, radii = pulleys_for(robot)
        n = robot.n_cables

        def numpy_point():
            p, R, _ = pose_arrays(robot, X)
            g = geometry_arrays(robot, p, R)
            return g.lengths, structure_from_geometry(robot, g)

        def numpy_pulley():
            p, R, _ = pose_arrays(robot, X)
            r = np.einsum("kij,nj->kni", R, robot.attachments)
            L, U, status = pulley_lengths_and_units(robot.anchors, axes, radii, p[:, None, :] + r)
            # structure_from_geometry reads r and the unit vectors only
            return L, structure_from_geometry(robot, CableGeometry(r, U, L, U)), status

        L, _, status = numpy_pulley()
        assert np.all(status == 0), "the benchmark's poses are regular"
        model = robot_model(robot)
        P = kernel_arrays(robot.anchors, axes, radii)
        Xc = np.ascontiguousarray(X)
        u_pt, l_pt = np.empty((count, n, 3)), np.empty((count, n))
        u_pl, l_pl, st = np.empty((count, n, 3)), np.empty((count, n)), np.empty((count, n), dtype=np.int64)
        compiled_point = lambda: point_loop(model, Xc, u_pt, l_pt)
        compiled_pulley = lambda: pulley_loop(model, P.anchors, P.axes, P.references, P.radii, P.offsets, Xc,
                                              u_pl, l_pl, st)
        compiled_full = lambda: pulley_full_loop(model, P.anchors, P.axes, P.references, P.radii, P.offsets, Xc,
                                                 u_pl, l_pl, st)
        compiled_point()
        compiled_full()  # compile
        np.testing.assert_allclose(l_pl, L, rtol=1e-12)  # the routes agree
        compiled_pulley()
        np.testing.assert_allclose(l_pl, L, rtol=1e-12)
        extra = np.max(L - numpy_point()[0])
        for route, (base, ours) in {"numpy": (numpy_point, numpy_pulley),
                                    "compiled": (compiled_point, compiled_pulley),
                                    "compiled+": (compiled_point, compiled_full)}.items():
            t_base, t_ours = (t / count for t in paired_best_times(base, ours, 7))
            ratio = t_ours / t_base
            print(f"{name:14s} {route:10s} {1 / t_base:12.3g}/s {1 / t_ours:12.3g}/s {ratio:7.2f} "
                  f"{'met' if ratio <= 2 else 'NOT met'}")
        print(f"{'':14s} (the pulleys lengthen the cables by up to {extra * 1e3:.1f} mm at these poses)")
    print("(lengths + structure matrix per pose; ratio = pulley time / point-anchor time, same run)")


if __name__ == "__main__":
    main()
