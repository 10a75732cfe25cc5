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
from cdpr.statics import static_equilibrium
from cdpr.workspace import conditions
from conftest import fd_stiffness, random_robot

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
    assert r.exit_code == 1 and "equilibrium:  NOT held" in r.output and "wrench-feasible: no" in r.output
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



# --- the fresh-eyes tester's items: exit status, failure wording, tie-break, Status in words -----
CUBE = """\
name: symmetric-cube
motion: 3T
gravity: [0.0, 0.0, {g}]
platform: {{mass: 2.0}}
tension_limits: [{tmin}, {tmax}]
cables:
  - {{anchor: [0.0, 0.0, 2.0], stiffness: 10000.0}}
  - {{anchor: [2.0, 0.0, 2.0], stiffness: 10000.0}}
  - {{anchor: [2.0, 2.0, 2.0], stiffness: 10000.0}}
  - {{anchor: [0.0, 2.0, 2.0], stiffness: 10000.0}}
"""


def cube_robot(tmp_path, g=-9.81, tmin=1.0, tmax=100.0, name="cube.yaml"):
    """The tester's point mass (2 kg) hung in a 2 m cube from its four top corners, limits [1, 100] N."""
    path = tmp_path / name
    path.write_text(CUBE.format(g=g, tmin=tmin, tmax=tmax))
    return path, cdpr.load_robot(path)


def run_split_cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_cli_info_exit_status_says_whether_the_pose_is_held(tmp_path):
    """`cdpr info` exited 0 on a pose it does not hold: 1 now, after the whole report."""
    path, robot = cube_robot(tmp_path)
    held = run_split_cli("info", path, "--pose", "1,1,1")
    assert held.exit_code == 0 and "equilibrium:  held" in held.stdout and held.stderr == ""
    for args, first in ([("--pose", "1.0,0.9,1.99"), "equilibrium:  NOT held"],        # out of reach
                        [("--pose", "1,1,1", "--lbsc", "1e9"), "equilibrium:  held"]):   # LBSC's bound not met
        r = run_split_cli("info", path, *args)
        assert r.exit_code == 1, r.output
        assert r.stderr == "" and "Traceback" not in r.output
        out = r.stdout.splitlines()
        # the whole report: robot header first, the tension and stiffness lines last
        assert out[0].startswith("robot:        symmetric-cube") and any(ln.startswith(first) for ln in out)
        assert out[-1].lstrip().startswith(("least-cost (lp) stiffness", "LBSC (lambda_min >= 1e+09) stiffness"))
    assert "LBSC cannot meet lambda_min >= 1e+09" in run_split_cli("info", path, "--pose", "1,1,1", "--lbsc",
                                                                   "1e9").stdout
    assert run_split_cli("info", path, "--pose", "1,1").exit_code == 2  # bad input stays 2


def test_cli_info_exit_status_in_a_real_process(tmp_path):
    import subprocess
    import sys

    path, _ = cube_robot(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "cdpr", "info", str(path), "--pose", "1.0,0.9,1.99"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and proc.stderr == "" and "equilibrium:  NOT held" in proc.stdout


def test_no_gravity_failure_says_the_cables_cannot_balance_each_other(tmp_path):
    """Without gravity the load is zero: the report said 'the cables cannot hold the load'; the
    cause is that tensions >= t_min > 0 of a suspended layout cannot sum to zero (not
    wrench-closure). The net wrench named is the least |A^T t| over the limits (a generic
    bounded least-squares solver)."""
    from scipy.optimize import lsq_linear

    _, robot = cube_robot(tmp_path, g=0.0)
    x = np.array([1.0, 1.0, 1.0])
    rep = static_equilibrium(robot, x)
    assert not rep.success and rep.zero_load and not rep.closure.closure and not rep.feasible
    least = lsq_linear(cdpr.structure_matrix(robot, x), np.zeros(3), bounds=(robot.tension_min, robot.tension_max))
    net = float(np.linalg.norm(cdpr.structure_matrix(robot, x) @ least.x))
    assert net == pytest.approx(4.0 / np.sqrt(3.0), rel=1e-6)  # four 1 N pulls at 1/sqrt(3) upwards each
    assert rep.message == (f"the cables cannot balance each other at this pose: with every tension at or above its "
                           f"minimum they pull the platform with a net wrench of at least {net:.3g} N "
                           f"(not wrench-closure); no load to hold")
    text = str(rep)
    assert text.startswith("equilibrium:  NOT balanced -- the cables cannot balance") and "cannot hold" not in text
    # pinv's best effort is not the closest: no number then, the same cause
    other = static_equilibrium(robot, x, method="pinv")
    assert other.message.startswith("the cables cannot balance each other") and "at least" not in other.message
    assert "(not wrench-closure); no load to hold" in other.message
    # with gravity, the same layout at a pose out of reach cannot hold its load
    _, hung = cube_robot(tmp_path, name="hung.yaml")
    far = static_equilibrium(hung, [1.0, 0.9, 1.99])
    assert far.message.startswith("the cables cannot hold the load at this pose: infeasible")
    # an external wrench without gravity is a load too
    pushed = static_equilibrium(robot, x, external_wrench=[0.0, 0.0, 500.0])
    assert pushed.message.startswith("the cables cannot hold the load at this pose")
    assert "(no gravity: minus the external wrench)" in str(pushed)


def test_wrench_closure_pose_with_too_narrow_limits_is_said_so(tmp_path):
    """A planar point mass without gravity off the centre of its square: wrench-closure, but
    limits [10, 10.5] N are too narrow for tensions that balance (a cause apart from closure)."""
    path = tmp_path / "square.yaml"
    path.write_text("name: square\nmotion: 2T\ngravity: [0.0, 0.0]\nplatform: {mass: 1.0}\n"
                    "tension_limits: [10.0, 10.5]\ncables:\n"
                    + "".join(f"  - {{anchor: [{a}, {b}], stiffness: 1000.0}}\n"
                              for a, b in ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))))
    robot = cdpr.load_robot(path)
    rep = static_equilibrium(robot, [0.3, 0.6])
    assert rep.closure.closure and not rep.success and not rep.feasible
    assert "cannot balance each other" in rep.message and "tension limits are too narrow" in rep.message
    assert "not wrench-closure" not in rep.message
    # a method that misses tensions the limits allow is named as the cause
    wide = static_equilibrium(cdpr.models.load("paper_planar"), method="pinv")
    assert wide.feasible and not wide.success
    assert wide.message.startswith("the pinv tensions break the tension limits, although tensions within them")


def least_norm_optimum(robot, x, w):
    """The least-norm tensions of the least-cost optimal set, by generic solvers: linprog's
    optimum, then SLSQP minimising |t|^2 with the cost held at it; (optimal cost, tensions)."""
    from scipy.optimize import minimize

    AT = cdpr.structure_matrix(robot, x)  # (m, n): A^T t = w
    bounds = list(zip(robot.tension_min, robot.tension_max))
    lp = linprog(np.ones(robot.n_cables), A_eq=AT, b_eq=w, bounds=bounds, method="highs")
    assert lp.status == 0
    # the cost held by an inequality: where it is flat it is a combination of A^T's rows (an
    # equality would make the constraints dependent)
    cons = [{"type": "eq", "fun": lambda t: AT @ t - w},
            {"type": "ineq", "fun": lambda t: lp.fun * (1 + 1e-12) - np.sum(t)}]
    res = minimize(lambda t: t @ t, lp.x, jac=lambda t: 2 * t, bounds=bounds, constraints=cons, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})
    assert res.success
    return lp.fun, res.x


def test_symmetric_pose_least_cost_is_the_least_norm_optimum_and_says_so(tmp_path):
    """The tester's check: at the centre of the symmetric cube every tension set of the null
    space's interval costs the same; lp returns the least-norm one, four equal tensions
    m g L / (4 h) = 8.4957 N, and the report says which tie-break applied."""
    _, robot = cube_robot(tmp_path)
    rep = static_equilibrium(robot, [1.0, 1.0, 1.0])
    expected = 2.0 * 9.81 * np.sqrt(3.0) / 4.0
    assert expected == pytest.approx(8.4957, abs=5e-5)
    np.testing.assert_allclose(rep.tensions, expected, rtol=1e-12)
    cost, least = least_norm_optimum(robot, np.array([1.0, 1.0, 1.0]), rep.wrench)
    np.testing.assert_allclose(rep.tensions, least, atol=1e-6)
    assert rep.least_cost.tie_break.startswith("optimum not unique")
    assert "least-norm tensions of the optimal set" in rep.message and "[8.4957 8.4957 8.4957 8.4957] N" in str(rep)
    # seeded poses on the symmetry plane x = 1: still a tie, still the least-norm optimum;
    # off every symmetry plane: unique, no tie-break named
    rng = np.random.default_rng(7)
    for _ in range(4):
        x = np.array([1.0, rng.uniform(0.6, 1.4), rng.uniform(0.6, 1.4)])
        rep = static_equilibrium(robot, x)
        cost, least = least_norm_optimum(robot, x, rep.wrench)
        assert float(np.sum(rep.tensions)) == pytest.approx(cost, rel=1e-9)
        np.testing.assert_allclose(rep.tensions, least, atol=1e-5)
        assert rep.least_cost.tie_break
        off = np.array([rng.uniform(0.6, 0.9), rng.uniform(1.1, 1.4), rng.uniform(0.6, 1.4)])
        rep_off = static_equilibrium(robot, off)
        assert rep_off.success and rep_off.least_cost.tie_break == "" and "not unique" not in str(rep_off)
        assert float(np.sum(rep_off.tensions)) == pytest.approx(least_norm_optimum(robot, off, rep_off.wrench)[0],
                                                                rel=1e-9)
    # LBSC with an inactive bound: the same tie, the same tensions; methods with one answer name none
    with_bound = static_equilibrium(robot, [1.0, 1.0, 1.0], sigma_min=100.0)
    assert with_bound.success and with_bound.lbsc.tie_break
    lbsc_line = next(ln for ln in str(with_bound).splitlines() if ln.lstrip().startswith("LBSC (lambda_min >= 100) t"))
    assert "optimum not unique" in lbsc_line and "least-norm tensions of the optimal set" in lbsc_line
    assert static_equilibrium(robot, [1.0, 1.0, 1.0], method="qp").least_cost.tie_break == ""


def test_status_prints_in_words_and_stores_as_a_code():
    """`print(rep.status)` printed 0 / 1: str() is the name in lower case now; the integer code
    is unchanged (int(), a numeric format, JSON, numpy arrays), so result files keep codes."""
    import json

    from cdpr import Status

    assert [str(s) for s in Status] == ["optimal", "infeasible", "singular", "unbounded", "solver_error"]
    assert f"{Status.INFEASIBLE}" == "infeasible" and f"{Status.INFEASIBLE:d}" == "1" and "%d" % Status.SINGULAR == "2"
    assert repr(Status.OPTIMAL) == "<Status.OPTIMAL: 0>"
    assert json.dumps({"status": Status.INFEASIBLE}) == '{"status": 1}'
    assert np.array([Status.OPTIMAL, Status.SINGULAR]).tolist() == [0, 2]
    assert float(Status.UNBOUNDED) == 3.0 and Status(1) is Status.INFEASIBLE
    rep = static_equilibrium(cdpr.models.load("spatial_point"), [0.5, 0.5, 0.99])
    assert str(rep.status) == "infeasible"


def test_tie_break_named_after_highs_only_where_the_optimum_is_not_unique():
    """HiGHS's message always reads 'the optimum closest to the least-norm tensions': the report
    measures the optimal set instead, and agrees with the exact vertex enumeration (which says
    whether it found a second optimum) on the same robot with unbounded upper limits."""
    import dataclasses

    robot = cdpr.models.load("spatial_point")
    unbounded = dataclasses.replace(robot, tension_max=np.full(robot.n_cables, np.inf))
    rng = np.random.default_rng(11)
    off = []  # seeded poses at least 5 cm off the four vertical symmetry planes of the cube
    while len(off) < 3:
        x = rng.uniform(0.3, 0.7, 3)
        if min(abs(x[0] - 0.5), abs(x[1] - 0.5), abs(x[0] - x[1]), abs(x[0] + x[1] - 1.0)) > 0.05:
            off.append(x)
    poses = [np.array([0.5, 0.5, 0.5]), np.array([0.5, 0.5, 0.3]), np.array([0.5, 0.4, 0.5])] + off
    seen = set()
    for x in poses:
        exact = static_equilibrium(robot, x)
        highs = static_equilibrium(unbounded, x)
        assert "vertex enumeration" in exact.least_cost.message and "HiGHS" in highs.least_cost.message
        assert bool(exact.least_cost.tie_break) == bool(highs.least_cost.tie_break), x
        seen.add(bool(highs.least_cost.tie_break))
    assert seen == {True, False}  # both kinds of pose among them
