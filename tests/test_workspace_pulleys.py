"""Workspace analysis and trajectory verification with swivelling exit pulleys (issue 20).

The compiled workspace kernels take the pulleys from the robot model; each condition and
metric is checked here against the NumPy definitions of the pulley robot (its structure
matrix, Jacobian and ``cdpr.stiffness``, docs/pulleys.md) fed to independent solvers
(``linprog``, qhull, cvxpy + Clarabel) as in tests/test_workspace.py, and interference
against brute-force distances between the free segments from the attachment points to the
pulleys' exit points of the NumPy definition (``cdpr.pulleys.geometry_of``).  Seeded pulley
robots of every motion pattern (``conftest.with_pulleys``: radii 1-10 cm, random axes, one
point anchor).  Poses where a cable has no free segment (an attachment point inside a wheel
or on a swivel axis) are outside every workspace, with their metrics never NaN.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cdpr
from cdpr import workspace as ws
from cdpr._model import PULLEY_INSIDE, PULLEY_OK, PULLEY_ON_AXIS, robot_model
from cdpr._pulley_kernels import pulley_cable_point, pulley_exit_point
from cdpr.dynamics import gravity_term
from cdpr.pulleys import geometry_of, kernel_arrays, robot_pulleys
from cdpr.robot import pose_arrays
from cdpr.workspace import _kernels as K
from cdpr.workspace.conditions import _exempt_pairs
from conftest import with_pulleys
from test_workspace import (
    closure_margin_lp,
    cvx_stiffness,
    feasibility_margin_lp,
    hull_margin,
    make_robot,
    mixed_poses,
    segment_distance_brute,
    spread_poses,
)

#: (motion, cables): every motion pattern, two cable counts each
CASES = [("2T", 4), ("2T", 7), ("1R2T", 6), ("1R2T", 10), ("3T", 6), ("3T", 9), ("3R3T", 8), ("3R3T", 10)]
ALL_METRICS = ["condition-number", "capacity-margin", "max-min-eigenvalue", "lbsc-cost"]


def pulley_robot(motion: str, n: int, seed: int = 0):
    """tests/test_workspace.py's robot of (motion, n) with pulleys on all cables but one."""
    robot = make_robot(motion, n, seed)
    return robot, with_pulleys(np.random.default_rng(n + 5 + 100 * seed), robot)


def lift3(v: np.ndarray) -> np.ndarray:
    return np.concatenate([v, np.zeros(v.shape[:-1] + (3 - v.shape[-1],))], axis=-1)


def free_segments(robot, x):
    """(B (n, 3), C (n, 3)): the attachment points and the ends of the free segments toward
    the base (the exit points; the anchors for point anchors), from the NumPy definition."""
    p, R, _ = pose_arrays(robot, x)
    B = p[:, None, :] + np.einsum("kij,nj->kni", R, robot.attachments)
    g = geometry_of(np.asarray(robot.anchors, dtype=float), robot_pulleys(robot), B)
    assert np.all(g.status == PULLEY_OK)
    return lift3(B[0]), lift3(g.exit_points[0])


def test_exit_point_kernel_matches_the_definition():
    """pulley_exit_point from pulley_cable_point's values equals pulley_geometry's exit points
    (1e-13 m), 2-D and 3-D, point anchors (r = 0: the anchor exactly) included."""
    rng = np.random.default_rng(3)
    for d in (2, 3):
        k = 7
        A = rng.uniform(-2, 2, (k, d))
        axes = rng.normal(size=(k, d))
        radii = rng.uniform(0.003, 0.3, k)
        radii[2] = 0.0
        B = A[None] + rng.normal(size=(40, k, d)) * rng.uniform(0.4, 2.0, (40, k, 1))
        g = cdpr.pulleys.pulley_geometry(A, axes, radii, B)
        P = kernel_arrays(A, axes, radii)
        B3 = lift3(B)
        for q in range(B.shape[0]):
            for i in range(k):
                v = pulley_cable_point(i, P.anchors, P.axes, P.references, P.radii, P.offsets, *B3[q, i])
                C = pulley_exit_point(i, P.anchors, P.axes, P.radii, v[2], v[3], v[4], v[6], v[7])
                if g.status[q, i] != PULLEY_OK:
                    continue
                np.testing.assert_allclose(C, lift3(g.exit_points[q, i]), rtol=0, atol=1e-13)
                if radii[i] == 0.0:
                    assert C == tuple(P.anchors[i])
        assert np.max(np.linalg.norm(g.exit_points - A[None], axis=-1)[:, radii > 0]) > 0.05  # C is not A


@pytest.mark.parametrize("motion,n", CASES)
def test_closure_feasibility_and_condition_match_the_numpy_pulley_model(motion, n):
    """Wrench closure, wrench feasibility, the capacity margin and the condition number of the
    compiled evaluation against linprog / qhull / numpy.linalg.cond on the NumPy structure
    matrix and Jacobian of the pulley robot; the pulleys change some answers (not vacuous)."""
    point, robot = pulley_robot(motion, n)
    m = robot.dof
    count = 40 if m == 6 else 60  # 64 linprog per pose for a 6-D wrench box
    X = np.vstack([spread_poses(np.random.default_rng(n), robot, count),
                   mixed_poses(np.random.default_rng(100 + n), robot, count // 2)])
    half = np.r_[np.full(robot.motion.dim, 10.0), np.full(m - robot.motion.dim, 1.0)]
    box = ws.wrench_box(-half, half)
    res = ws.evaluate(robot, X, ["wrench-closure", ws.WrenchFeasible(wrenches=box)],
                      ["capacity-margin", "condition-number"])
    assert np.all(ws.cable_status(robot, X) == PULLEY_OK)
    closure, feasible = res.masks["wrench-closure"], res.masks["wrench-feasible"]
    checked = 0
    for k, x in enumerate(X):
        AT = robot.structure_matrix(x)
        s = closure_margin_lp(AT)
        if abs(s) >= 1e-7:
            assert closure[k] == (s > 0), f"closure at pose {x}: kernel {closure[k]}, linprog margin {s}"
            checked += 1
        g = gravity_term(robot, x)
        f = min(feasibility_margin_lp(AT, g + w, robot.tension_min, robot.tension_max) for w in box)
        if abs(f) >= 1e-6:
            assert feasible[k] == (f > 0), f"feasibility at pose {x}: kernel {feasible[k]}, linprog margin {f}"
            assert (res.metrics["capacity-margin"][k] > 0) == (f > 0)
        assert res.metrics["condition-number"][k] == pytest.approx(np.linalg.cond(robot.jacobian(x)), rel=1e-9)
    assert checked >= 0.85 * len(X) and 0 < closure.sum() < closure.size
    if n <= 7 or motion in ("1R2T", "3T"):  # few enough hull vertices (2^n) for qhull
        W = np.zeros((1, m))
        margins = ws.evaluate(robot, X[:8], [ws.WrenchFeasible(wrenches=W)], ["capacity-margin"])
        for k, x in enumerate(X[:8]):
            ref = hull_margin(robot.structure_matrix(x), W + gravity_term(robot, x), robot.tension_min,
                              robot.tension_max)
            if ref is not None:
                got = margins.metrics["capacity-margin"][k]
                assert got == pytest.approx(ref, rel=1e-7, abs=1e-7 * np.sum(robot.tension_max)), f"pose {x}"
    # the pulleys are in it: the point-anchor robot's condition numbers differ
    plain = ws.evaluate(point, X, metrics=["condition-number"]).metrics["condition-number"]
    assert np.max(np.abs(plain / res.metrics["condition-number"] - 1)) > 1e-3


def test_pulleys_change_the_closure_workspace():
    """Over the seeded cases, the pulley robot's closure mask differs from the point-anchor
    robot's at some poses, and there it follows the pulley model's linprog margin."""
    differ = 0
    for motion, n in CASES:
        point, robot = pulley_robot(motion, n)
        X = spread_poses(np.random.default_rng(n), robot, 120)
        a = ws.evaluate(robot, X, ["wrench-closure"]).masks["wrench-closure"]
        b = ws.evaluate(point, X, ["wrench-closure"]).masks["wrench-closure"]
        for k in np.flatnonzero(a != b):
            s = closure_margin_lp(robot.structure_matrix(X[k]))
            if abs(s) >= 1e-7:
                assert a[k] == (s > 0)
                differ += 1
    assert differ >= 5


@pytest.mark.parametrize("motion,n", [("2T", 4), ("1R2T", 6), ("3T", 6), ("3R3T", 8)])
def test_stiffness_matches_cvxpy_with_the_pulley_stiffness(motion, n):
    """stiffness-feasible, max-min-eigenvalue and lbsc-cost against cvxpy + Clarabel on
    K(t) from cdpr.stiffness of the pulley robot (its geometric term over the pulleys)."""
    _, robot = pulley_robot(motion, n, seed=5)
    X = mixed_poses(np.random.default_rng(400 + n), robot, 6)
    ref = [cvx_stiffness(robot, x, gravity_term(robot, x)) for x in X]
    lams = np.array([r[0] for r in ref])
    fin = lams[np.isfinite(lams)]
    assert fin.size >= 3
    sigma = float(np.median(fin))
    res = ws.evaluate(robot, X, [ws.StiffnessFeasible(sigma_min=sigma)], ["max-min-eigenvalue", "lbsc-cost"])
    for k, x in enumerate(X):
        got = res.metrics["max-min-eigenvalue"][k]
        if not np.isfinite(lams[k]):
            assert np.isnan(got) and not res.masks["stiffness-feasible"][k]
            continue
        scale = 1.0 + abs(lams[k])
        assert got == pytest.approx(lams[k], rel=2e-5, abs=2e-5 * scale), f"pose {x}"
        if abs(lams[k] - sigma) < 1e-4 * scale:
            continue
        assert res.masks["stiffness-feasible"][k] == (lams[k] > sigma)
        if lams[k] > sigma:
            cost = cvx_stiffness(robot, x, gravity_term(robot, x), sigma)[1]
            assert res.metrics["lbsc-cost"][k] == pytest.approx(cost, rel=1e-5), f"pose {x}"


def test_barrier_least_cost_on_a_redundancy_3_pulley_instance():
    """An instance where LBSC's interior-point method once stopped 0.57 N above the least
    cost cvxpy + Clarabel finds: its first centring needed more than the 50 Newton steps it
    had, and a gap bound was claimed off the central path (now: centred before claimed)."""
    _, robot = pulley_robot("3T", 6, seed=3)
    x = mixed_poses(np.random.default_rng(406), robot, 6)[2]
    g = gravity_term(robot, x)
    sigma = 3091.2172912578726  # the median of the cases' largest lambda_min (the test above, seed 3)
    assert cvx_stiffness(robot, x, g)[0] > sigma * (1 + 1e-4)
    cost = cvx_stiffness(robot, x, g, sigma)[1]
    got = ws.evaluate(robot, x[None], [ws.StiffnessFeasible(sigma_min=sigma)], ["lbsc-cost"]).metrics["lbsc-cost"][0]
    assert got == pytest.approx(cost, rel=1e-5)


@pytest.mark.parametrize("motion,n", [("1R2T", 6), ("1R2T", 10), ("3R3T", 8), ("3R3T", 10)])
def test_interference_uses_the_free_segments_to_the_exit_points(motion, n):
    """The compiled smallest distance between free segments equals brute-force distances
    between the segments B_i - C_i (C_i the NumPy definition's exit points); the mask follows
    it; the anchors' segments give other distances (the exit points matter)."""
    point, robot = pulley_robot(motion, n, seed=2)
    X = spread_poses(np.random.default_rng(300 + n), robot, 20, reach=1.0)
    model = robot_model(robot)
    exempt = _exempt_pairs(robot)
    dist = np.empty(len(X))
    K.distance_batch(model, np.ascontiguousarray(X), exempt, dist)
    plain = np.empty(len(X))
    K.distance_batch(robot_model(point), np.ascontiguousarray(X), exempt, plain)
    ref = np.empty(len(X))
    for k, x in enumerate(X):
        B, C = free_segments(robot, x)
        ref[k] = min(segment_distance_brute(B[i], C[i], B[j], C[j]) for i in range(n) for j in range(i + 1, n))
    np.testing.assert_allclose(dist, ref, rtol=0, atol=1e-7)
    assert np.max(np.abs(plain - dist)) > 1e-3
    d = float(np.median(ref))  # both outcomes
    got = ws.evaluate(robot, X, [ws.InterferenceFree(min_distance=d)]).masks["interference-free"]
    for k in range(len(X)):
        if abs(ref[k] - d) > 1e-6:
            assert got[k] == (ref[k] > d)
    assert 0 < got.sum() < got.size


def test_planar_crossing_free_segments_interfere():
    """Planar, d = 0: interference exactly where two free segments B_i - C_i cross (the
    orientation test on the NumPy definition's exit points), at poses with large rotations;
    at some of them the segments to the anchors would answer otherwise."""
    point, robot = pulley_robot("1R2T", 6, seed=4)
    rng = np.random.default_rng(5)
    X = spread_poses(rng, robot, 300, reach=1.0)
    X[:, 2] = rng.uniform(-2.5, 2.5, 300)
    got = ws.evaluate(robot, X, ["interference-free"]).masks["interference-free"]
    plain = ws.evaluate(point, X, ["interference-free"]).masks["interference-free"]
    crossed = 0
    for k, x in enumerate(X):
        B, C = free_segments(robot, x)
        cross = any(_crosses(B[i, :2], C[i, :2], B[j, :2], C[j, :2]) for i in range(6) for j in range(i + 1, 6))
        crossed += cross
        assert got[k] == (not cross), f"pose {x}"
    assert 0 < crossed < 300
    assert np.any(got != plain)


def _crosses(p1, q1, p2, q2) -> bool:
    o = lambda a, b, c: np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    return o(p1, q1, p2) != o(p1, q1, q2) and o(p2, q2, p1) != o(p2, q2, q1)


# --- poses without cable geometry ------------------------------------------------------------
def edge_pulley_robot():
    """The paper's robot with 5 cm pulleys whose wheels lie along the frame's bottom and top
    edges (the cables arrive travelling along x): cable 0's anchor (0, 0) with axis +x, so
    that B_0 = (0, 0.05) is the wheel's centre and any B_0 with y = 0 and x > 0 is on its
    axis in front of the anchor."""
    robot = cdpr.models.load("paper_planar")
    axes = np.array([[1.0, 0.0], [-1.0, 0.0], [-1.0, 0.0], [1.0, 0.0]])
    return dataclasses.replace(robot, name="edge-pulleys", pulley_radii=np.full(4, 0.05), pulley_axes=axes)


def test_grid_poses_inside_a_wheel_are_outside_never_nan():
    robot = edge_pulley_robot()
    b0 = np.asarray(robot.attachments[0])
    grid = ws.Grid([0.1, 0.1], [0.9, 0.9], 0.025, orientation=0.0)
    conds = ["wrench-closure", "wrench-feasible", "interference-free", "stiffness-feasible:5"]
    res = ws.evaluate(robot, grid, conds, ALL_METRICS)
    X = res.poses
    status = ws.cable_status(robot, X)
    bad = np.any(status != PULLEY_OK, axis=1)
    centre = np.argmin(np.linalg.norm(X[:, :2] + b0 - [0.0, 0.05], axis=1))  # B_0 at the wheel's centre
    assert status[centre, 0] == PULLEY_INSIDE and bad[centre]
    assert 0 < bad.sum() < 0.2 * bad.size
    assert len(res.masks) == len(conds)
    for name, mask in res.masks.items():
        assert not np.any(mask[bad]), name
    for name in ALL_METRICS:
        v = res.metrics[name]
        assert not np.any(np.isnan(v[bad])), name
        np.testing.assert_array_equal(v[bad], ws.NO_GEOMETRY[name])
    # the NumPy path refuses these poses by name, and agrees with the status elsewhere
    with pytest.raises(ValueError, match="inside or on the pulley's wheel"):
        robot.cable_lengths(X[centre])
    for k in np.flatnonzero(bad)[:5]:
        with pytest.raises(ValueError, match="no cable geometry"):
            robot.structure_matrix(X[k])
    ok = np.flatnonzero(~bad)
    assert np.all(np.isfinite(robot.cable_lengths(X[ok])))
    # the good poses: the same numbers as evaluating them alone
    alone = ws.evaluate(robot, X[ok], conds, ALL_METRICS)
    for name in res.masks:
        np.testing.assert_array_equal(alone.masks[name], res.masks[name][ok])
    for name in ALL_METRICS:
        np.testing.assert_array_equal(alone.metrics[name], res.metrics[name][ok])
    assert res.masks["wrench-closure"][ok].any()


def test_on_axis_and_inside_poses_of_every_motion_pattern():
    """On seeded pulley robots of every motion pattern: a pose that puts an attachment point at
    its wheel's centre (PULLEY_INSIDE) and one that puts it on the swivel axis in front of the
    anchor (PULLEY_ON_AXIS) are outside every condition, their metrics NO_GEOMETRY."""
    for motion, n in [("2T", 4), ("1R2T", 6), ("3T", 6), ("3R3T", 8)]:
        _, robot = pulley_robot(motion, n)
        i = int(np.flatnonzero(robot.pulley_radii > 0)[0])
        d = robot.motion.dim
        A, a, r = np.asarray(robot.anchors[i]), np.asarray(robot.pulley_axes[i]), robot.pulley_radii[i]
        e = np.eye(d)[np.argmin(np.abs(a))]
        e = e - (e @ a) * a
        e /= np.linalg.norm(e)
        X = np.zeros((3, robot.dof))
        for k, B in enumerate([A + r * e, A + 0.5 * a, A + 0.4 * a + 0.3 * e]):
            X[k, :d] = B - robot.attachments[i]  # orientation 0: B_i = p + b_i
        status = ws.cable_status(robot, X)
        assert status[0, i] == PULLEY_INSIDE
        # on the axis to rounding (p + b_i is rounded): on-axis where within PULLEY_TOL, else regular
        assert status[1, i] in (PULLEY_ON_AXIS, PULLEY_OK)
        assert status[2, i] == PULLEY_OK
        conds = ["wrench-closure", "wrench-feasible", "stiffness-feasible:1"]
        if not robot.motion.is_point:
            conds.append("interference-free")
        res = ws.evaluate(robot, X[:1], conds, ALL_METRICS)
        assert len(res.masks) == len(conds)
        for name, mask in res.masks.items():
            assert not mask[0], (motion, name)
        for name in ALL_METRICS:
            assert res.metrics[name][0] == ws.NO_GEOMETRY[name], (motion, name)
    # exactly on an axis: the edge robot's cable 0 with B_0 = (0.15, 0) (p_y + b_y = 0 exactly)
    edge = edge_pulley_robot()
    x = np.array([0.3, 0.075, 0.0])
    assert ws.cable_status(edge, x)[0, 0] == PULLEY_ON_AXIS
    res = ws.evaluate(edge, x[None], ["wrench-closure", "interference-free", "stiffness-feasible:1"], ALL_METRICS)
    assert not res.masks["wrench-closure"][0] and not res.masks["interference-free"][0]
    assert all(res.metrics[name][0] == ws.NO_GEOMETRY[name] for name in ALL_METRICS)


# --- verify_trajectory ---------------------------------------------------------------------
def test_verify_trajectory_uses_the_pulley_model():
    """verify_trajectory on pulley robots: its masks follow linprog on the pulley robot's NumPy
    structure matrix, at samples chosen where the point-anchor model answers otherwise."""
    checked = 0
    for motion, n in [("1R2T", 10), ("3R3T", 8)]:
        point, robot = pulley_robot(motion, n)
        X = spread_poses(np.random.default_rng(n), robot, 120)
        a = ws.evaluate(robot, X, ["wrench-closure"]).masks["wrench-closure"]
        b = ws.evaluate(point, X, ["wrench-closure"]).masks["wrench-closure"]
        path = np.vstack([X[a != b], X[:10]])
        t = np.linspace(0.0, 1.0, path.shape[0])
        chk = ws.verify_trajectory(robot, path, ["wrench-closure"], times=t, metrics=["condition-number"])
        plain = ws.verify_trajectory(point, path, ["wrench-closure"], times=t)
        assert np.any(chk.masks["wrench-closure"] != plain.masks["wrench-closure"])
        assert chk.cable_status is not None and chk.cable_status.shape == (path.shape[0], n)
        assert np.all(chk.cable_status == PULLEY_OK)
        for k, x in enumerate(path):
            s = closure_margin_lp(robot.structure_matrix(x))
            if abs(s) >= 1e-7:
                assert chk.masks["wrench-closure"][k] == (s > 0), f"{motion} sample {k}: linprog margin {s}"
                checked += 1
            assert chk.metrics["condition-number"][k] == pytest.approx(np.linalg.cond(robot.jacobian(x)),
                                                                       rel=1e-9)
        assert not any(line.startswith("cable geometry") for line in chk.report())
    assert checked >= 15


def test_verify_trajectory_through_a_wheel():
    """A line that takes cable 0's attachment point through its wheel: those samples fail
    every condition, the report says where the cable geometry is missing and why, and the
    other samples are the pulley robot's evaluation."""
    from cdpr.control.trajectories import LinearTrajectory

    robot = edge_pulley_robot()
    # B_0 = p + b_0 moves from (0, 0.425) straight down to (0, -0.025): within r = 0.05 of the
    # wheel's centre (0, 0.05 sign(y)) once |y| <= 0.1 (from t = 0.72 s), on the anchor at y = 0
    start = np.array([0.15, 0.5, 0.0])
    traj = LinearTrajectory(robot.motion, start, np.array([0.0, -0.45, 0.0]))
    t = np.linspace(0.0, 1.0, 91)
    chk = ws.verify_trajectory(robot, traj, ["wrench-closure", "stiffness-feasible:5"], times=t,
                               metrics=["lbsc-cost"])
    X = traj.sample(t)
    status = ws.cable_status(robot, X)
    np.testing.assert_array_equal(chk.cable_status, status)
    bad = np.any(status != PULLEY_OK, axis=1)
    assert bad.any() and not bad[0]
    assert not np.any(chk.holds[bad])
    assert not np.any(np.isnan(chk.metrics["lbsc-cost"][bad]))
    first = int(np.flatnonzero(bad)[0])
    line = [s for s in chk.report() if s.startswith("cable geometry")]
    assert len(line) == 1 and f"missing at {bad.sum()} of {t.size} samples" in line[0]
    assert f"t = {t[first]:.6g} s" in line[0] and "cable 0" in line[0] and "pulley" in line[0]
    res = ws.evaluate(robot, X, ["wrench-closure", "stiffness-feasible:5"], ["lbsc-cost"])
    for name in res.masks:
        np.testing.assert_array_equal(chk.masks[name], res.masks[name])
    np.testing.assert_array_equal(chk.metrics["lbsc-cost"], res.metrics["lbsc-cost"])
    assert chk.first_failure["wrench-closure"] is not None
    assert chk.first_failure["wrench-closure"] <= t[first]
