"""Static equilibrium (issue 18 item 4) against definitions.

The tensions balance gravity by the sum of forces and moments on the platform (cable forces
along the cable directions, the weight at the centre of mass), lie within the limits and
reach the optimum of ``scipy.optimize.linprog`` on the least-cost problem; the stiffness
matches central finite differences of the elastic cable wrench at rest lengths that give
those tensions; LBSC's cost is checked against a fine scan of the null space (redundancy
1); the capacity margin against the facets of the convex hull of the available wrench set's
2^n vertices (qhull); an infeasible pose reports so.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.optimize import linprog
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

import cdpr
from cdpr.cli import main
from cdpr.robot import perturb_pose
from cdpr.statics import static_equilibrium
from cdpr.workspace import conditions
from conftest import random_robot

MOTIONS = ["2T", "1R2T", "3T", "3R3T"]


def cases(seed: int, count: int):
    """Seeded random robots (4-9 cables, random gravity and COM) at random poses near the centre."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        motion = MOTIONS[k % 4]
        robot = random_robot(rng, motion)
        x = np.zeros(robot.dof)
        x[: robot.motion.dim] = rng.uniform(-0.3, 0.3, robot.motion.dim)
        x[robot.motion.dim:] = rng.uniform(-0.3, 0.3, robot.dof - robot.motion.dim)
        out.append((robot, x))
    return out


CASES = cases(seed=18, count=48)
IDS = [f"{r.motion.name}-{r.n_cables}-{i}" for i, (r, _) in enumerate(CASES)]


def frame(robot, x):
    """(p (d,), R (d, d)) of an array-form pose, from the definitions of docs/conventions.md."""
    d = robot.motion.dim
    p = np.asarray(x[:d], dtype=float)
    if robot.motion.name == "1R2T":
        c, s = np.cos(x[2]), np.sin(x[2])
        return p, np.array([[c, -s], [s, c]])
    if robot.motion.name == "3R3T":
        return p, Rotation.from_rotvec(x[3:6]).as_matrix()
    return p, np.eye(d)


def cross(a, b):
    """a x b: the scalar z-component in the plane, the vector in space."""
    return a[0] * b[1] - a[1] * b[0] if a.shape[0] == 2 else np.cross(a, b)


def net_wrench(robot, x, t, external=None):
    """Sum of forces and of moments about p on the platform at rest: the cables pull along
    ``a_i - (p + R b_i)``, the weight ``mass g`` acts at ``p + R c``; plus ``external``."""
    p, R = frame(robot, x)
    force = robot.mass * np.asarray(robot.gravity, dtype=float)
    moment = cross(R @ robot.center_of_mass, force)
    for a, b, ti in zip(robot.anchors, robot.attachments, t):
        rb = R @ b
        u = a - (p + rb)
        f = ti * u / np.linalg.norm(u)
        force = force + f
        moment = moment + cross(rb, f)
    w = np.r_[force, np.atleast_1d(moment)] if robot.motion.rot_dof else force
    return w if external is None else w + external


def least_cost_linprog(robot, x, w):
    """scipy's optimum of ``min sum t`` s.t. ``A^T t = w``, limits: (status, objective)."""
    n = robot.n_cables
    sol = linprog(np.ones(n), A_eq=robot.structure_matrix(x), b_eq=w,
                  bounds=list(zip(robot.tension_min, robot.tension_max)), method="highs")
    return sol.status, (sol.fun if sol.status == 0 else None)


def elastic_wrench(robot, pose, rest_lengths):
    """Cable wrench A^T t with t = k (l - l0), zero when slack: the definition."""
    L = robot.cable_lengths(pose)
    return robot.structure_matrix(pose) @ (robot.cable_stiffness * np.maximum(L - rest_lengths, 0.0))


def fd_stiffness(robot, x, t, h=1e-6):
    """-dw/dX by central differences of the elastic wrench, rest lengths giving tensions t at x."""
    l0 = robot.cable_lengths(x) - t / robot.cable_stiffness
    m = robot.dof
    fd = np.empty((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        fd[:, j] = -(elastic_wrench(robot, perturb_pose(robot.motion, x, e), l0)
                     - elastic_wrench(robot, perturb_pose(robot.motion, x, -e), l0)) / (2 * h)
    return fd


def hull_margin(robot, x, w):
    """Capacity margin of w: min signed distance (positive inside) to the facets of the convex
    hull of the 2^n corners ``A^T t``, t_i in {t_min_i, t_max_i} (qhull); None if flat."""
    AT = robot.structure_matrix(x)
    corners = np.array([AT @ np.where(c, robot.tension_max, robot.tension_min)
                        for c in itertools.product((False, True), repeat=robot.n_cables)])
    try:
        hull = ConvexHull(corners)
    except Exception:  # noqa: BLE001 - qhull refuses a flat set: no reference
        return None
    normals, offsets = hull.equations[:, :-1], hull.equations[:, -1]  # n.x + off <= 0 inside, |n| = 1
    return float(np.min(-(normals @ w + offsets)))


@pytest.mark.parametrize("robot,x", CASES, ids=IDS)
def test_least_cost_tensions_balance_gravity_within_limits_at_linprog_optimum(robot, x):
    rep = static_equilibrium(robot, x)
    w_def = -net_wrench(robot, x, np.zeros(robot.n_cables))  # what the cables must produce
    np.testing.assert_allclose(rep.wrench, w_def, atol=1e-12 * max(1.0, np.abs(w_def).max()))
    status, best = least_cost_linprog(robot, x, rep.wrench)
    assert status in (0, 2)
    scale = max(1.0, float(np.abs(rep.wrench).max()))
    if status == 2:  # linprog: no tensions within the limits hold the load
        assert not rep.success and rep.status == cdpr.Status.INFEASIBLE and not rep.feasible
        assert rep.capacity_margin is not None and rep.capacity_margin < 1e-6 * scale
        assert "cannot hold the load" in rep.message
        return
    assert rep.success, rep.message
    t = rep.tensions
    assert np.all(t >= robot.tension_min - 1e-9) and np.all(t <= robot.tension_max + 1e-9)
    np.testing.assert_allclose(net_wrench(robot, x, t), 0.0, atol=1e-8 * scale)
    assert rep.least_cost.residual <= 1e-8 * scale
    assert float(np.sum(t)) == pytest.approx(best, rel=1e-7, abs=1e-7)
    assert rep.feasible and rep.capacity_margin is not None and rep.capacity_margin > -1e-6 * scale


def test_random_cases_take_both_outcomes():
    """The seeded cases above include poses that hold the load and poses that cannot."""
    held = [static_equilibrium(r, x).success for r, x in CASES]
    assert 5 <= sum(held) <= len(held) - 5


@pytest.mark.parametrize("robot,x", CASES[:24], ids=IDS[:24])
def test_stiffness_at_equilibrium_matches_finite_differences(robot, x):
    rep = static_equilibrium(robot, x)
    if rep.tensions is None:
        pytest.skip("singular pose")
    fd = fd_stiffness(robot, x, rep.tensions)
    scale = np.abs(fd).max()
    np.testing.assert_allclose(rep.stiffness_matrix, fd, atol=1e-6 * scale)
    np.testing.assert_allclose(rep.eigenvalues, np.linalg.eigvalsh(0.5 * (fd + fd.T)), atol=1e-6 * scale)


def test_lbsc_meets_the_bound_at_the_least_cost_of_a_null_space_scan():
    """Redundancy 1: scan ``t = t_p + alpha N`` finely over the tension interval; LBSC's cost is
    the cheapest scanned tensions meeting the bound (to the scan's resolution), never above."""
    robot = cdpr.models.load("paper_planar")
    robot.gravity = [0.0, -9.81]  # a vertical plate: the load matters
    x = np.array([0.55, 0.6, 0.05])
    sigma = 60.0
    rep = static_equilibrium(robot, x, sigma_min=sigma)
    assert rep.success and rep.lbsc is not None and rep.lbsc.success, rep.message
    t = rep.lbsc.tensions
    np.testing.assert_allclose(net_wrench(robot, x, t), 0.0, atol=1e-8 * 10)
    assert np.all(t >= robot.tension_min - 1e-9) and np.all(t <= robot.tension_max + 1e-9)
    lam = np.linalg.eigvalsh(0.5 * (fd_stiffness(robot, x, t) + fd_stiffness(robot, x, t).T))[0]
    assert lam >= sigma - 1e-3 * sigma
    AT = robot.structure_matrix(x)
    tp = np.linalg.lstsq(AT, rep.wrench, rcond=None)[0]
    N = np.linalg.svd(AT)[2][-1]
    best = np.inf
    for a in np.linspace(-300.0, 300.0, 60001):
        ts = tp + a * N
        if np.all(ts >= robot.tension_min) and np.all(ts <= robot.tension_max):
            if cdpr.stiffness(robot, x, ts).eigenvalues[0] >= sigma:
                best = min(best, float(ts.sum()))
    assert np.isfinite(best)
    assert float(t.sum()) <= best + 1e-6
    assert float(t.sum()) >= best - 0.01 * np.abs(N).sum() * 2  # one scan step
    assert float(t.sum()) > float(rep.tensions.sum())  # the bound is active here: it costs tension


@pytest.mark.parametrize("robot,x", [c for c in CASES if c[0].n_cables <= 8][:16])
def test_capacity_margin_matches_convex_hull(robot, x):
    rep = static_equilibrium(robot, x)
    ref = hull_margin(robot, x, rep.wrench)
    if ref is None:
        pytest.skip("flat available wrench set: no hull")
    assert rep.capacity_margin == pytest.approx(ref, rel=1e-7, abs=1e-7 * np.sum(robot.tension_max))
    assert rep.feasible == (ref > -1e-7 * np.sum(robot.tension_max)) or abs(ref) < 1e-6


def test_infeasible_pose_reports_infeasible():
    """spatial_point near its top face: the upper cables' 200 N cannot hold 9.81 N there with
    the lower cables pulling at least 1 N each -- linprog agrees."""
    robot = cdpr.models.load("spatial_point")
    x = np.array([0.5, 0.5, 0.99])
    rep = static_equilibrium(robot, x)
    assert least_cost_linprog(robot, x, rep.wrench)[0] == 2
    assert not rep.success and rep.status == cdpr.Status.INFEASIBLE and not rep.feasible
    assert rep.capacity_margin < 0 and rep.capacity_margin == pytest.approx(hull_margin(robot, x, rep.wrench),
                                                                            rel=1e-7)
    assert "cannot hold the load" in rep.message and "NOT held" in str(rep)


def test_suspended_robot_is_not_closure_but_held():
    """The issue's reproducer: a suspended robot ('closure: no') holds its weight at home."""
    robot = cdpr.models.load("caspr_cogiro")
    rep = static_equilibrium(robot)
    assert not rep.closure.closure
    assert rep.success and rep.feasible and rep.capacity_margin > 0
    np.testing.assert_allclose(net_wrench(robot, robot.home(), rep.tensions), 0.0, atol=1e-8 * 1e3)
    assert np.all(rep.eigenvalues > 0)


def test_external_wrench_is_held_too():
    robot = cdpr.models.load("spatial_point")
    x = robot.home()
    push = np.array([3.0, -2.0, 1.0])
    rep = static_equilibrium(robot, x, external_wrench=push)
    assert rep.success
    np.testing.assert_allclose(net_wrench(robot, x, rep.tensions, push), 0.0, atol=1e-9)
    assert rep.capacity_margin == pytest.approx(hull_margin(robot, x, rep.wrench), rel=1e-7)


def test_unbounded_facets_give_the_condition_without_a_margin(monkeypatch):
    """Beyond MAX_COMBINATIONS the margin is not computed (and says why); feasibility still is."""
    monkeypatch.setattr(conditions, "MAX_COMBINATIONS", 0)
    robot = cdpr.models.load("spatial_point")
    rep = static_equilibrium(robot)
    assert rep.feasible and rep.capacity_margin is None and "MAX_COMBINATIONS" in rep.capacity_margin_note
    assert "MAX_COMBINATIONS" in str(rep)


@pytest.mark.parametrize("kwargs,match", [
    ({"pose": np.zeros((2, 3))}, "one pose, not a batch"),
    ({"pose": [0.5, 0.5]}, "shape"),
    ({"method": "nope"}, "unknown tension method"),
    ({"method": "lbsc"}, "give sigma_min"),
    ({"sigma_min": float("nan")}, "sigma_min"),
    ({"sigma_min": "50"}, "sigma_min"),
    ({"external_wrench": [1.0]}, "external_wrench"),
    ({"pose": [1.0, 1.0, 1.0]}, "zero length"),
])
def test_bad_arguments_are_value_errors(kwargs, match):
    robot = cdpr.models.load("spatial_point")
    with pytest.raises(ValueError, match=match):
        static_equilibrium(robot, **kwargs)


def run_cli(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_cli_info_prints_the_equilibrium_of_a_suspended_robot():
    r = run_cli("info", "caspr_cogiro", "--lbsc", "50")
    assert r.exit_code == 0, r.output
    rep = static_equilibrium(cdpr.models.load("caspr_cogiro"), sigma_min=50.0)
    assert "closure:      no" in r.output and "suspended: gravity keeps the cables taut" in r.output
    assert "equilibrium:  held" in r.output and "wrench-feasible: yes" in r.output
    assert f"capacity margin: {rep.capacity_margin:.4g}" in r.output
    assert np.array2string(rep.tensions, precision=4) in r.output
    assert "LBSC (lambda_min >= 50) tensions" in r.output
    assert "stiffness at" not in r.output  # no uniform-tension stiffness unless asked for


def test_cli_info_infeasible_pose_and_bad_bound():
    r = run_cli("info", "spatial_point", "--pose", "0.5,0.5,0.99")
    assert r.exit_code == 0 and "equilibrium:  NOT held" in r.output and "wrench-feasible: no" in r.output
    bad = run_cli("info", "spatial_point", "--lbsc", "inf")
    assert bad.exit_code == 2 and "--lbsc inf" in bad.output and "Traceback" not in bad.output


def test_singular_pose_and_unreachable_bound_are_reported():
    """A point on the line of its three anchors: rank 1, no tensions, not feasible; an LBSC
    bound beyond reach: held, but the report says the bound is not met."""
    from cdpr.robot import MOTION_PATTERNS, CableRobot

    line = CableRobot(name="line", motion=MOTION_PATTERNS["2T"], anchors=np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
                      attachments=np.zeros((3, 2)), cable_stiffness=np.full(3, 100.0), tension_min=np.full(3, 1.0),
                      tension_max=np.full(3, 100.0), mass=1.0, inertia=np.zeros((0, 0)), center_of_mass=np.zeros(2),
                      gravity=np.array([0.0, -9.81]))
    rep = static_equilibrium(line, [0.5, 0.0])
    assert not rep.success and rep.status == cdpr.Status.SINGULAR and rep.tensions is None and not rep.feasible
    assert rep.eigenvalues is None and "no tensions" in str(rep)
    robot = cdpr.models.load("caspr_example_point_xz")
    rep = static_equilibrium(robot, sigma_min=1e7)
    assert rep.least_cost.success and not rep.success and rep.status == cdpr.Status.INFEASIBLE
    assert "LBSC cannot meet" in rep.message and rep.lbsc.eigenvalues[0] < 1e7
