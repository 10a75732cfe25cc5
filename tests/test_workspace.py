"""Workspace conditions and metrics against independent per-pose definitions.

Closure and feasibility against ``scipy.optimize.linprog``, the capacity margin against the
facets of the zonotope's convex hull (qhull on all 2^n vertices), stiffness-feasibility,
``max-min-eigenvalue`` and ``lbsc-cost`` against cvxpy + Clarabel (K(t) built from
``cdpr.stiffness`` at unit tensions), interference against brute-force segment distances.
Poses within a stated tolerance of a boundary may go either way; all others must agree.
"""

from __future__ import annotations

import itertools
import math

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull

import cdpr
from cdpr import workspace as ws
from cdpr.dynamics import gravity_term
from cdpr.robot import MOTION_PATTERNS
from conftest import random_robot

#: (motion, cable counts) covering 4-10 cables on every motion pattern
ROBOTS = [("2T", (4, 7, 10)), ("1R2T", (4, 6, 10)), ("3T", (4, 6, 9)), ("3R3T", (7, 8, 10))]
CASES = [(mo, n) for mo, ns in ROBOTS for n in ns]


def make_robot(motion: str, n: int, seed: int = 0):
    """A seeded random robot whose workspace is neither empty nor everything.

    Point masses: ``conftest.random_robot``.  1R2T: anchors at roughly even angles on a
    circle, each wired to the plate point toward it; 3R3T: IPAnema 2's crossed wiring,
    scaled to a 2 m frame and perturbed (7 cables: one dropped; 9-10: random cables added).
    """
    rng = np.random.default_rng(1000 * seed + 17 * n + MOTION_PATTERNS[motion].dof)
    robot = random_robot(rng, motion, n)
    if motion == "1R2T":
        ang = np.sort(np.arange(n) * 2 * np.pi / n + rng.uniform(-0.3, 0.3, n))
        u = np.c_[np.cos(ang), np.sin(ang)]
        robot.anchors = u * rng.uniform(1.5, 2.5, (n, 1))
        robot.attachments = 0.2 * u + rng.uniform(-0.05, 0.05, (n, 2))
    elif motion == "3R3T":
        ip = cdpr.models.load("ipanema2")
        A = np.asarray(ip.anchors) / 2 - [0.0, 0.0, 1.5] + rng.uniform(-0.15, 0.15, (8, 3))
        B = np.asarray(ip.attachments) / 3 - [0.0, 0.0, 0.16] + rng.uniform(-0.03, 0.03, (8, 3))
        if n > 8:
            E = rng.normal(size=(n - 8, 3))
            E /= np.linalg.norm(E, axis=1, keepdims=True)
            A = np.vstack([A, 2 * E])
            B = np.vstack([B, 0.05 * E + rng.uniform(-0.03, 0.03, (n - 8, 3))])
        robot.anchors, robot.attachments = A[:n], B[:n]
    return robot


def spread_poses(rng, robot, count: int, reach: float = 1.3) -> np.ndarray:
    """Poses over a box that reaches past the anchors' inner radius (both outcomes occur)."""
    mp = robot.motion
    X = np.zeros((count, mp.dof))
    X[:, : mp.dim] = rng.uniform(-reach, reach, (count, mp.dim))
    if mp.rot_dof == 1:
        X[:, 2] = rng.uniform(-0.6, 0.6, count)
    elif mp.rot_dof == 3:
        X[:, 3:] = rng.uniform(-0.4, 0.4, (count, 3))
    return X


def mixed_poses(rng, robot, count: int, reach: float = 1.3) -> np.ndarray:
    """Half of them where the robot has wrench closure (picked by the closure kernel, itself
    checked against linprog above), half anywhere: feasible and infeasible poses both occur."""
    X = spread_poses(rng, robot, 20 * count, reach)
    inside = X[ws.evaluate(robot, X, ["wrench-closure"]).masks["wrench-closure"]]
    k = min(count // 2, inside.shape[0])
    return np.vstack([inside[:k], X[-(count - k):]])


# --- references ---------------------------------------------------------------------------
def closure_margin_lp(AT: np.ndarray) -> float:
    """max s s.t. A^T t = 0, t >= s, sum t = 1 (> 0 iff wrench closure with rank m)."""
    m, n = AT.shape
    if np.linalg.matrix_rank(AT, tol=1e-9) < m:
        return -1.0
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.zeros((m + 1, n + 1))
    A_eq[:m, :n] = AT
    A_eq[m, :n] = 1.0
    b_eq = np.zeros(m + 1)
    b_eq[m] = 1.0
    A_ub = np.hstack([-np.eye(n), np.ones((n, 1))])
    sol = linprog(c, A_ub=A_ub, b_ub=np.zeros(n), A_eq=A_eq, b_eq=b_eq,
                  bounds=[(0, None)] * n + [(None, None)], method="highs")
    return float(sol.x[-1]) if sol.status == 0 else -1.0


def feasibility_margin_lp(AT: np.ndarray, w: np.ndarray, tmin, tmax) -> float:
    """max s s.t. A^T t = w, tmin + s <= t <= tmax - s (>= 0 iff w is reachable)."""
    m, n = AT.shape
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.hstack([AT, np.zeros((m, 1))])
    A_ub = np.vstack([np.hstack([-np.eye(n), np.ones((n, 1))]), np.hstack([np.eye(n), np.ones((n, 1))])])
    b_ub = np.concatenate([-tmin, tmax])
    sol = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=w, bounds=[(None, None)] * (n + 1), method="highs")
    return float(sol.x[-1]) if sol.status == 0 else -np.inf


def hull_margin(AT: np.ndarray, W: np.ndarray, tmin, tmax) -> float | None:
    """Capacity margin from the facets of the convex hull of the zonotope's 2^n vertices."""
    n = AT.shape[1]
    corners = np.array(list(itertools.product(*zip(tmin, tmax))))
    pts = corners @ AT.T
    try:
        hull = ConvexHull(pts)
    except Exception:  # flat zonotope (singular pose): no full-dimensional hull
        return None
    eq = hull.equations  # normal . x + offset <= 0 inside, unit normals
    d = -(W @ eq[:, :-1].T + eq[:, -1])
    assert n == corners.shape[1]
    return float(d.min())


def segment_distance_brute(P1, Q1, P2, Q2) -> float:
    """Smallest distance between two segments: a 101 x 101 sampling refined by L-BFGS-B."""
    s = np.linspace(0, 1, 101)
    A = P1[None, :] + s[:, None] * (Q1 - P1)
    B = P2[None, :] + s[:, None] * (Q2 - P2)
    D = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=-1)
    i, j = np.unravel_index(np.argmin(D), D.shape)
    f = lambda z: float(np.sum((P1 + z[0] * (Q1 - P1) - P2 - z[1] * (Q2 - P2)) ** 2))
    res = minimize(f, [s[i], s[j]], bounds=[(0, 1), (0, 1)], method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-12})
    return float(np.sqrt(min(res.fun, D[i, j] ** 2)))


def cable_segments(robot, x):
    mp = robot.motion
    pose = cdpr.robot.pose_arrays(robot, x)
    p, R = pose[0][0], pose[1][0]
    ends = p[None, :] + robot.attachments @ R.T
    d = mp.dim
    lift = lambda a: np.concatenate([a, np.zeros((a.shape[0], 3 - d))], axis=1)
    return lift(ends), lift(np.asarray(robot.anchors))


def affine_K(robot, x):
    """sym K(t) = S0 + sum_i t_i S_i from cdpr.stiffness at t = 0 and unit tensions."""
    n = robot.n_cables
    K0 = cdpr.stiffness(robot, x, np.zeros(n)).K
    Ki = [cdpr.stiffness(robot, x, np.eye(n)[i]).K - K0 for i in range(n)]
    sym = lambda M: 0.5 * (M + M.T)
    return sym(K0), [sym(M) for M in Ki]


def cvx_stiffness(robot, x, w, sigma=None):
    """(max lambda_min, least sum of tensions meeting sigma) by cvxpy + Clarabel; NaN where none."""
    n, m = robot.n_cables, robot.dof
    AT = robot.structure_matrix(x)
    S0, Si = affine_K(robot, x)
    t = cp.Variable(n)
    s = cp.Variable()
    S = S0 + sum(t[i] * Si[i] for i in range(n))
    S = 0.5 * (S + S.T)
    lim = [AT @ t == w, t >= robot.tension_min, t <= robot.tension_max]
    p1 = cp.Problem(cp.Maximize(s), lim + [S - s * np.eye(m) >> 0])
    p1.solve(solver=cp.CLARABEL)
    lam = float(s.value) if p1.status == cp.OPTIMAL else (np.inf if p1.status == cp.UNBOUNDED else np.nan)
    cost = np.nan
    if sigma is not None and lam >= sigma:  # (False for NaN)
        p2 = cp.Problem(cp.Minimize(cp.sum(t)), lim + [S - sigma * np.eye(m) >> 0])
        p2.solve(solver=cp.CLARABEL)
        cost = float(p2.value) if p2.status == cp.OPTIMAL else np.nan
    return lam, cost


# --- conditions against the references -----------------------------------------------------
@pytest.mark.parametrize("motion,n", CASES)
def test_wrench_closure_matches_linprog(motion, n):
    robot = make_robot(motion, n)
    rng = np.random.default_rng(n)
    X = spread_poses(rng, robot, 120)
    res = ws.evaluate(robot, X, [ws.WrenchClosure()])
    got = res.masks["wrench-closure"]
    agree = 0
    for k, x in enumerate(X):
        s = closure_margin_lp(robot.structure_matrix(x))
        if abs(s) < 1e-7:
            continue  # on the boundary: either answer
        assert got[k] == (s > 0), f"pose {x}: kernel {got[k]}, linprog margin {s}"
        agree += 1
    assert agree >= 100


def test_closure_both_outcomes_occur():
    """The agreement tests are not vacuous: each pattern has poses in and out of closure."""
    for motion, ns in ROBOTS:
        robot = make_robot(motion, ns[1])
        X = spread_poses(np.random.default_rng(ns[1]), robot, 120)
        got = ws.evaluate(robot, X, ["wrench-closure"]).masks["wrench-closure"]
        assert 0 < got.sum() < got.size, motion


@pytest.mark.parametrize("motion,n", CASES)
def test_wrench_feasible_matches_linprog(motion, n):
    robot = make_robot(motion, n)
    m = robot.dof
    rng = np.random.default_rng(100 + n)
    X = mixed_poses(rng, robot, 60)
    half = np.r_[np.full(robot.motion.dim, 10.0), np.full(m - robot.motion.dim, 1.0)]
    box = ws.wrench_box(-half, half)
    res = ws.evaluate(robot, X, [ws.WrenchFeasible(wrenches=box)], ["capacity-margin"])
    got = res.masks["wrench-feasible"]
    margin = res.metrics["capacity-margin"]
    inside = 0
    for k, x in enumerate(X):
        AT = robot.structure_matrix(x)
        g = gravity_term(robot, x)
        s = min(feasibility_margin_lp(AT, g + w, robot.tension_min, robot.tension_max) for w in box)
        if abs(s) < 1e-6:
            continue
        assert got[k] == (s > 0), f"pose {x}: kernel {got[k]}, linprog margin {s}"
        assert (margin[k] > 0) == (s > 0)
        inside += bool(s > 0)
    assert 0 < inside  # some poses are feasible


@pytest.mark.parametrize("motion,n", [c for c in CASES if not (c[0] == "3R3T" and c[1] > 8)])
def test_capacity_margin_matches_hull_facets(motion, n):
    robot = make_robot(motion, n, seed=1)
    rng = np.random.default_rng(200 + n)
    X = mixed_poses(rng, robot, 6 if robot.dof == 6 else 14)
    W = np.vstack([np.zeros(robot.dof), rng.normal(scale=20.0, size=(3, robot.dof))])
    res = ws.evaluate(robot, X, [ws.WrenchFeasible(wrenches=W)], ["capacity-margin"])
    checked = 0
    for k, x in enumerate(X):
        AT = robot.structure_matrix(x)
        ref = hull_margin(AT, W + gravity_term(robot, x), robot.tension_min, robot.tension_max)
        if ref is None:
            continue
        got = res.metrics["capacity-margin"][k]
        assert got == pytest.approx(ref, rel=1e-7, abs=1e-7 * np.sum(robot.tension_max)), f"pose {x}"
        checked += 1
    assert checked >= 4


def test_capacity_margin_weights_scale_coordinates():
    robot = make_robot("1R2T", 6)
    X = spread_poses(np.random.default_rng(3), robot, 8, reach=0.5)
    wts = np.array([1.0, 1.0, 4.0])
    got = ws.evaluate(robot, X, [ws.WrenchFeasible(weights=wts)], ["capacity-margin"]).metrics["capacity-margin"]
    for k, x in enumerate(X):
        AT = wts[:, None] * robot.structure_matrix(x)
        ref = hull_margin(AT, (wts * gravity_term(robot, x))[None, :], robot.tension_min, robot.tension_max)
        assert got[k] == pytest.approx(ref, rel=1e-7, abs=1e-6)


@pytest.mark.parametrize("motion,n", [c for c in CASES if c[0] in ("1R2T", "3R3T")])
def test_interference_matches_brute_force(motion, n):
    robot = make_robot(motion, n, seed=2)
    rng = np.random.default_rng(300 + n)
    X = spread_poses(rng, robot, 25, reach=1.0)
    d = 0.05
    got = ws.evaluate(robot, X, [ws.InterferenceFree(min_distance=d)]).masks["interference-free"]
    for k, x in enumerate(X):
        E, A = cable_segments(robot, x)
        dist = min(segment_distance_brute(E[i], A[i], E[j], A[j]) for i in range(n) for j in range(i + 1, n))
        if abs(dist - d) < 1e-6:
            continue
        assert got[k] == (dist > d), f"pose {x}: kernel {got[k]}, brute-force distance {dist}"


def _crosses_2d(p1, q1, p2, q2) -> bool:
    o = lambda a, b, c: np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    return o(p1, q1, p2) != o(p1, q1, q2) and o(p2, q2, p1) != o(p2, q2, q1)


def test_planar_crossing_cables_interfere():
    """d = 0 on a planar robot: interference exactly where two cables cross (orientation test)."""
    robot = make_robot("1R2T", 6, seed=4)
    X = spread_poses(np.random.default_rng(5), robot, 200, reach=1.0)
    X[:, 2] = np.random.default_rng(6).uniform(-2.5, 2.5, 200)  # large rotations cross cables
    got = ws.evaluate(robot, X, ["interference-free"]).masks["interference-free"]
    crossed = 0
    for k, x in enumerate(X):
        E, A = cable_segments(robot, x)
        cross = any(_crosses_2d(E[i, :2], A[i, :2], E[j, :2], A[j, :2])
                    for i in range(6) for j in range(i + 1, 6))
        crossed += cross
        assert got[k] == (not cross), f"pose {x}"
    assert 0 < crossed < 200


def test_shared_anchor_pair_is_exempt():
    robot = make_robot("1R2T", 4, seed=7)
    anchors = np.array(robot.anchors)
    anchors[1] = anchors[0]
    robot.anchors = anchors
    X = np.array([[0.0, 0.0, 0.0], [0.1, -0.1, 0.2]])
    got = ws.evaluate(robot, X, [ws.InterferenceFree(min_distance=0.01)]).masks["interference-free"]
    for k, x in enumerate(X):
        E, A = cable_segments(robot, x)
        dist = min(segment_distance_brute(E[i], A[i], E[j], A[j])
                   for i in range(4) for j in range(i + 1, 4) if (i, j) != (0, 1))
        assert got[k] == (dist > 0.01)


@pytest.mark.parametrize("motion,n", CASES)
def test_stiffness_matches_cvxpy_clarabel(motion, n):
    robot = make_robot(motion, n, seed=3)
    rng = np.random.default_rng(400 + n)
    count = 6 if robot.dof == 6 else 8
    X = mixed_poses(rng, robot, count)
    ref = [cvx_stiffness(robot, x, gravity_term(robot, x)) for x in X]
    lams = np.array([r[0] for r in ref])
    fin = lams[np.isfinite(lams)]
    assert fin.size >= 3
    sigma = float(np.median(fin))  # both outcomes occur
    res = ws.evaluate(robot, X, [ws.StiffnessFeasible(sigma_min=sigma)], ["max-min-eigenvalue", "lbsc-cost"])
    got_lam = res.metrics["max-min-eigenvalue"]
    got_cost = res.metrics["lbsc-cost"]
    got_mask = res.masks["stiffness-feasible"]
    for k, x in enumerate(X):
        scale = 1.0 + abs(lams[k]) if np.isfinite(lams[k]) else 1.0
        if np.isfinite(lams[k]):
            assert got_lam[k] == pytest.approx(lams[k], rel=2e-5, abs=2e-5 * scale), f"pose {x}"
        else:
            assert np.isnan(got_lam[k])
        if np.isfinite(lams[k]) and abs(lams[k] - sigma) < 1e-4 * scale:
            continue
        feasible = bool(np.isfinite(lams[k]) and lams[k] > sigma)
        assert got_mask[k] == feasible, f"pose {x}: kernel {got_mask[k]}, cvxpy lambda {lams[k]} vs {sigma}"
        if feasible:
            _, cost = cvx_stiffness(robot, x, gravity_term(robot, x), sigma)
            assert got_cost[k] == pytest.approx(cost, rel=1e-5), f"pose {x}"
        else:
            assert np.isnan(got_cost[k])


def test_stiffness_weights_and_wrench_offset():
    robot = make_robot("1R2T", 5, seed=5)
    X = mixed_poses(np.random.default_rng(9), robot, 6)
    wts = np.array([1.0, 1.0, 3.0])
    off = np.array([5.0, -3.0, 0.5])
    checked = 0
    res = ws.evaluate(robot, X, [ws.StiffnessFeasible(sigma_min=10.0, wrench=off, weights=wts)],
                      ["max-min-eigenvalue"])
    for k, x in enumerate(X):
        n = robot.n_cables
        AT = robot.structure_matrix(x)
        S0, Si = affine_K(robot, x)
        t, s = cp.Variable(n), cp.Variable()
        S = np.diag(wts) @ (S0 + sum(t[i] * Si[i] for i in range(n))) @ np.diag(wts)
        S = 0.5 * (S + S.T)
        p = cp.Problem(cp.Maximize(s), [AT @ t == gravity_term(robot, x) + off, t >= robot.tension_min,
                                        t <= robot.tension_max, S - s * np.eye(3) >> 0])
        p.solve(solver=cp.CLARABEL)
        if p.status == cp.OPTIMAL:
            checked += 1
            assert res.metrics["max-min-eigenvalue"][k] == pytest.approx(float(s.value), rel=2e-5)
        else:
            assert np.isnan(res.metrics["max-min-eigenvalue"][k])
    assert checked >= 2


@pytest.mark.parametrize("motion,n", CASES)
def test_condition_number(motion, n):
    robot = make_robot(motion, n)
    X = spread_poses(np.random.default_rng(7), robot, 20, reach=0.8)
    got = ws.evaluate(robot, X, metrics=["condition-number"]).metrics["condition-number"]
    ref = np.array([np.linalg.cond(robot.jacobian(x)) for x in X])
    np.testing.assert_allclose(got, ref, rtol=1e-9)


def test_paper_robot_stiffness_exact_pencil_against_lbsc():
    """Redundancy 1 (the paper robot): the mask and cost agree with cdpr.lbsc pose by pose."""
    robot = cdpr.models.load("paper_planar")
    grid = ws.Grid([0.3, 0.3], [0.7, 0.8], 0.05, orientation=0.0)
    res = ws.evaluate(robot, grid, ["stiffness-feasible:50"], ["lbsc-cost"])
    X = res.poses
    for k, x in enumerate(X):
        r = cdpr.lbsc(robot, x, np.zeros(3), sigma_min=50.0)
        assert res.masks["stiffness-feasible"][k] == bool(r.success)
        if r.success:
            assert res.metrics["lbsc-cost"][k] == pytest.approx(float(np.sum(r.tensions)), rel=1e-9)


@pytest.mark.parametrize("motion,n", CASES)
def test_closure_null_space_vertices_and_facet_normals_agree(motion, n):
    """Both exact closure tests (evaluate picks the cheaper) give the same answer off the boundary."""
    from cdpr._model import robot_model
    from cdpr.workspace import _kernels as K
    from cdpr.workspace.conditions import _combinations

    robot = make_robot(motion, n)
    X = np.vstack([mixed_poses(np.random.default_rng(50 + n), robot, 100),
                   spread_poses(np.random.default_rng(n), robot, 50, 2.2)])
    combos, combos_r = _combinations(n, robot.dof - 1), _combinations(n, n - robot.dof)
    a = np.empty(len(X), dtype=bool)
    b = np.empty(len(X), dtype=bool)
    model = robot_model(robot)
    K.closure_batch(model, X, True, combos, combos_r, a)
    K.closure_batch(model, X, False, combos, combos_r, b)
    for k in np.flatnonzero(a != b):
        assert abs(closure_margin_lp(robot.structure_matrix(X[k]))) < 1e-7, f"pose {X[k]}"
    assert a.any() and not a.all()


def test_unbounded_limits_hand_over_to_the_conic_path():
    """Redundancy 3 with no upper tension limit: the compiled kernel hands the poses over to
    cdpr.lbsc (Clarabel); the answers still match cvxpy + Clarabel, and the capacity margin
    is infinite where the columns positively span (the available wrench set is everything)."""
    robot = make_robot("3T", 6, seed=8)
    robot.tension_max = np.inf
    X = mixed_poses(np.random.default_rng(12), robot, 6)
    ref = [cvx_stiffness(robot, x, gravity_term(robot, x)) for x in X]
    lams = np.array([r[0] for r in ref])
    fin = lams[np.isfinite(lams)]
    sigma = float(np.median(fin)) if fin.size else 100.0
    res = ws.evaluate(robot, X, ["wrench-closure", ws.StiffnessFeasible(sigma_min=sigma)],
                      ["max-min-eigenvalue", "lbsc-cost", "capacity-margin"])
    closure = res.masks["wrench-closure"]
    assert closure.any() and np.isposinf(lams).any()
    assert np.all(np.isposinf(res.metrics["capacity-margin"][closure]))
    for k, x in enumerate(X):
        got = res.metrics["max-min-eigenvalue"][k]
        if np.isnan(lams[k]):
            assert not res.masks["stiffness-feasible"][k] and np.isnan(got)
            continue
        if np.isposinf(lams[k]):
            assert np.isposinf(got)
        else:
            assert got == pytest.approx(lams[k], rel=2e-5)
        if abs(lams[k] - sigma) < 1e-4 * (1 + abs(lams[k])):
            continue
        assert res.masks["stiffness-feasible"][k] == (lams[k] > sigma)
        if lams[k] > sigma:
            cost = cvx_stiffness(robot, x, gravity_term(robot, x), sigma)[1]
            assert res.metrics["lbsc-cost"][k] == pytest.approx(cost, rel=1e-5)


# --- solver fallback (beyond MAX_COMBINATIONS) ----------------------------------------------
def _lp_references(robot, X, box):
    """Per-pose linprog margins: closure, and feasibility (the smallest over the box's vertices)."""
    closure, feasible = [], []
    for x in X:
        AT = robot.structure_matrix(x)
        g = gravity_term(robot, x)
        closure.append(closure_margin_lp(AT))
        feasible.append(min(feasibility_margin_lp(AT, g + w, robot.tension_min, robot.tension_max) for w in box))
    return np.array(closure), np.array(feasible)


@pytest.mark.parametrize("motion,n", [("2T", 7), ("1R2T", 6), ("3T", 6), ("3R3T", 8)])
def test_solver_fallback_matches_exact_methods(monkeypatch, motion, n):
    """With the enumeration limit lowered below these robots' needs, closure and feasibility go
    through the LP fallback (on chunks) and give the exact methods' masks off the boundary."""
    from cdpr.workspace import conditions

    robot = make_robot(motion, n)
    m = robot.dof
    X = np.vstack([mixed_poses(np.random.default_rng(300 + n), robot, 40),
                   spread_poses(np.random.default_rng(301 + n), robot, 20, 2.2)])
    half = np.r_[np.full(robot.motion.dim, 10.0), np.full(m - robot.motion.dim, 1.0)]
    conds = ["wrench-closure", ws.WrenchFeasible(wrenches=ws.wrench_box(-half, half))]
    exact = ws.evaluate(robot, X, conds)
    assert exact.parameters["wrench-closure"]["method"].startswith("exact")
    assert exact.parameters["wrench-feasible"]["method"] == "exact: facet normals"
    monkeypatch.setattr(conditions, "MAX_COMBINATIONS", 0)
    spec = conditions.make_spec(robot, conds, ())
    assert spec.closure_lp and spec.feasible_lp and spec.combos.shape[0] == 0
    lp = ws.evaluate(robot, X, conds, chunk_size=16)
    for name in ("wrench-closure", "wrench-feasible"):
        assert "HiGHS LP" in lp.parameters[name]["method"] and "MAX_COMBINATIONS = 0" in lp.parameters[name]["method"]
        assert lp.summary()[name]["method"] == lp.parameters[name]["method"]
    ref_c, ref_f = _lp_references(robot, X, ws.wrench_box(-half, half))
    for name, ref, tol in (("wrench-closure", ref_c, 1e-7), ("wrench-feasible", ref_f, 1e-6)):
        a, b = exact.masks[name], lp.masks[name]
        assert 0 < b.sum() < b.size, name
        for k in np.flatnonzero(a != b):
            assert abs(ref[k]) < tol, f"{name} at pose {X[k]}: exact {a[k]}, LP {b[k]}, linprog margin {ref[k]}"
        assert np.count_nonzero(a == b) >= 0.9 * a.size
    with pytest.raises(ValueError, match=r"metric 'capacity-margin'.*MAX_COMBINATIONS = 0"):
        ws.evaluate(robot, X, conds, ["capacity-margin"])


def test_many_cables_beyond_the_enumeration_limit():
    """A 3R3T robot with 50 cables: C(50, 5) facet normals exceed MAX_COMBINATIONS (40 cables,
    C(40, 5) = 658,008, do not), so closure and feasibility go through the LP fallback; the
    masks agree with per-pose linprog; the capacity margin is refused by name."""
    from cdpr.workspace.conditions import MAX_COMBINATIONS

    robot = make_robot("3R3T", 50)
    assert math.comb(50, 5) > MAX_COMBINATIONS and math.comb(50, 6) > MAX_COMBINATIONS
    X = spread_poses(np.random.default_rng(5), robot, 36, reach=1.6)
    half = np.r_[np.full(3, 60.0), np.full(3, 6.0)]
    box = ws.wrench_box(-half, half)
    res = ws.evaluate(robot, X, ["wrench-closure", ws.WrenchFeasible(wrenches=box), "interference-free"],
                      ["condition-number"])
    for name in ("wrench-closure", "wrench-feasible"):
        assert "HiGHS LP" in res.summary()[name]["method"]
    ref_c, ref_f = _lp_references(robot, X, box)
    checked = 0
    for name, ref, tol in (("wrench-closure", ref_c, 1e-7), ("wrench-feasible", ref_f, 1e-6)):
        got = res.masks[name]
        assert 0 < got.sum() < got.size, name
        for k, x in enumerate(X):
            if abs(ref[k]) < tol:
                continue
            assert got[k] == (ref[k] > 0), f"{name} at pose {x}: LP {got[k]}, linprog margin {ref[k]}"
            checked += 1
    assert checked >= 60
    assert np.any(res.masks["wrench-closure"] & ~res.masks["wrench-feasible"])
    with pytest.raises(ValueError, match=r"metric 'capacity-margin'.*MAX_COMBINATIONS = 2000000"):
        ws.evaluate(robot, X, ["wrench-closure"], ["capacity-margin"])
