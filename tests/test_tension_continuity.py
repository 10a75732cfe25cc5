"""Continuous tensions (issue 18, item 5): the tie-break between equal optima and the tension-step bound.

The reproducer: a point mass hung from four cables, on a smooth circle about the centre of
its anchors, had ``lp`` and ``lbsc`` tensions jumping by about 12 N within one 1 ms step at
t = 1, 2, 3 s; at the symmetric pose ``lp`` returned one vertex ([16.0, 2, 16.0, 2]) of a face
of optima where ``qp`` returns 9.01 N each.  Checked here against generic solvers (SciPy's
linprog, cvxpy) and by definition (a one-dimensional grid).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import linprog

import cdpr
from cdpr.cases import CaseFileError, case_from_dict
from cdpr.control import FeedbackLinearizationController
from cdpr.control.trajectories import CircleTrajectory
from cdpr.robot_file import robot_from_dict
from cdpr.sim import CableEvent, make_plant, simulate

SUSPENDED = {"name": "suspended", "motion": "3T", "gravity": [0.0, 0.0, -9.81], "platform": {"mass": 1.0},
             "tension_limits": [2.0, 100.0],
             "cables": [{"anchor": a, "stiffness": 1000.0} for a in ([0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1])]}
CENTRE = np.array([0.5, 0.5, 0.8])  # the symmetric pose: the sum of tensions is flat along the null space
HOLD = np.array([0.0, 0.0, 9.81])  # the wrench that holds the 1 kg mass there


@pytest.fixture(scope="module")
def suspended():
    return robot_from_dict(SUSPENDED, "suspended")


def optimum(robot, x, w, tmin=None, tmax=None):
    """linprog's least sum of tensions (the generic solver's optimum)."""
    AT = cdpr.structure_matrix(robot, np.asarray(x, float))
    lo = robot.tension_min if tmin is None else tmin
    hi = robot.tension_max if tmax is None else tmax
    res = linprog(np.ones(robot.n_cables), A_eq=AT, b_eq=w, bounds=list(zip(lo, hi)), method="highs")
    assert res.status == 0
    return AT, float(res.fun)


def closest_on_face(AT, w, lo, hi, opt, ref):
    """cvxpy: the least |t - ref| over {A^T t = w, limits, sum t <= opt + tol}."""
    t = cp.Variable(AT.shape[1])
    prob = cp.Problem(cp.Minimize(cp.sum_squares(t - ref)),
                      [AT @ t == w, t >= lo, t <= hi, cp.sum(t) <= opt + 1e-9 * max(1.0, abs(opt))])
    prob.solve()
    return float(np.sqrt(max(prob.value, 0.0))), t.value


def test_lp_at_the_symmetric_pose_takes_the_least_norm_optimum(suspended):
    AT, opt = optimum(suspended, CENTRE, HOLD)
    dist, t_ref = closest_on_face(AT, HOLD, suspended.tension_min, suspended.tension_max, opt, np.zeros(4))
    for direct in (True, False):
        r = cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp", direct=direct)
        assert r.success
        assert abs(r.tensions.sum() - opt) <= 1e-9 * opt
        assert abs(np.linalg.norm(r.tensions) - dist) <= 1e-6
        np.testing.assert_allclose(r.tensions, t_ref, atol=1e-5)
    qp = cdpr.distribute_tensions(suspended, CENTRE, HOLD, "qp")
    np.testing.assert_allclose(cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp").tensions, qp.tensions,
                               atol=1e-9)  # 9.01 N each, as qp, not a vertex (16.0, 2, 16.0, 2)
    # it does not flip with rounding: poses a rounding error away give the same tensions
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = CENTRE + rng.uniform(-1e-15, 1e-15, 3)
        np.testing.assert_allclose(cdpr.distribute_tensions(suspended, x, HOLD, "lp").tensions, qp.tensions,
                                   atol=1e-9)


def test_lp_at_the_symmetric_pose_takes_the_optimum_closest_to_previous(suspended):
    AT, opt = optimum(suspended, CENTRE, HOLD)
    rng = np.random.default_rng(11)
    for _ in range(12):
        prev = rng.uniform(2.0, 40.0, 4)
        r = cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp", previous=prev)
        assert r.success, r.message
        assert abs(r.tensions.sum() - opt) <= 1e-9 * opt
        dist, _ = closest_on_face(AT, HOLD, suspended.tension_min, suspended.tension_max, opt, prev)
        assert abs(np.linalg.norm(r.tensions - prev) - dist) <= 1e-6


def test_lbsc_tie_at_the_symmetric_pose_by_definition(suspended):
    """r = 1: every feasible alpha is optimal at the symmetric pose; LBSC takes the one closest to
    the previous tensions among those meeting the bound (checked on a fine grid of alpha)."""
    lp = cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp")
    N = lp.null_space[:, 0]
    grid = np.linspace(-60.0, 60.0, 240001)
    T = lp.particular[None, :] + grid[:, None] * N[None, :]
    within = np.all((T >= 2.0 - 1e-12) & (T <= 100.0 + 1e-12), axis=1)
    lam = np.array([np.linalg.eigvalsh(0.5 * (K + K.T))[0] for K in
                    (cdpr.stiffness(suspended, CENTRE, t).K for t in T[within][::200])])
    sigma = float(np.quantile(lam, 0.6))  # a bound that part of the face meets
    ok_alpha = grid[within][::200][lam >= sigma]
    rng = np.random.default_rng(5)
    for _ in range(6):
        prev = rng.uniform(2.0, 30.0, 4)
        r = cdpr.lbsc(suspended, CENTRE, HOLD, sigma, previous=prev)
        assert r.success, r.message
        a_prev = N @ (prev - lp.particular)
        best = ok_alpha[np.argmin(np.abs(ok_alpha - a_prev))]
        coarse = 200 * (grid[1] - grid[0])  # the bound's edge lies within one sampled step of the grid's
        assert abs(float(N @ (r.tensions - lp.particular)) - best) <= coarse + 1e-9
        assert r.min_eigenvalue >= sigma - 1e-6 * sigma
        assert abs(r.tensions.sum() - lp.tensions.sum()) <= 1e-9 * lp.tensions.sum()
    # with the bound inactive LBSC's tie-break is lp's
    prev = np.array([16.0, 2.0, 16.0, 2.0])
    np.testing.assert_allclose(cdpr.lbsc(suspended, CENTRE, HOLD, -1e6, previous=prev).tensions,
                               cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp", previous=prev).tensions,
                               atol=1e-9)


@pytest.mark.parametrize("tmax", [None, np.inf])  # vertex enumeration; HiGHS (unbounded tensions)
def test_lp_tie_break_at_higher_redundancy(tmax):
    robot = cdpr.models.load("spatial_point")  # eight cables, r = 5, a face of optima at the centre
    x, w = np.array([0.5, 0.5, 0.5]), np.array([0.0, 0.0, 9.81])
    hi = robot.tension_max if tmax is None else np.full(8, tmax)
    AT, opt = optimum(robot, x, w, tmax=hi)
    rng = np.random.default_rng(8)
    for prev in [None] + [rng.uniform(1.0, 30.0, 8) for _ in range(4)]:
        r = cdpr.distribute_tensions(robot, x, w, "lp", previous=prev, tension_max=tmax)
        assert r.success, r.message
        assert abs(r.tensions.sum() - opt) <= 1e-8 * opt
        ref = np.zeros(8) if prev is None else prev
        dist, _ = closest_on_face(AT, w, robot.tension_min, hi, opt, ref)
        assert abs(np.linalg.norm(r.tensions - ref) - dist) <= 1e-5 * max(1.0, dist)
    if tmax is None:  # LBSC with an inactive bound: the same face, the same tie-break
        prev = rng.uniform(1.0, 30.0, 8)
        np.testing.assert_allclose(cdpr.lbsc(robot, x, w, 1.0, previous=prev).tensions,
                                   cdpr.distribute_tensions(robot, x, w, "lp", previous=prev).tensions, atol=1e-6)


@pytest.mark.parametrize("method,options", [("lp", {}), ("lbsc", {"sigma_min": 300.0}), ("qp", {}),
                                            ("closed-form", {}), ("improved-closed-form", {})])
def test_step_bound_keeps_every_method_within_it(suspended, method, options):
    rng = np.random.default_rng(21)
    met = 0
    for _ in range(30):
        x = CENTRE + np.r_[rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.1, 0.1)]
        w = HOLD + rng.normal(0.0, 1.0, 3)
        prev = cdpr.distribute_tensions(suspended, x, w, "qp").tensions + rng.uniform(-3.0, 3.0, 4)
        prev = np.clip(prev, 2.0, 100.0)
        d = float(rng.choice([0.05, 0.5, 5.0]))
        r = cdpr.distribute_tensions(suspended, x, w, method, previous=prev, max_tension_step=d, **options)
        assert np.all(np.abs(r.tensions - prev) <= d * (1 + 1e-9) + 1e-9), r.message
        if method == "lp" and r.success:  # the least cost within the limits and the step bound (linprog)
            _, opt = optimum(suspended, x, w, np.maximum(2.0, prev - d), np.minimum(100.0, prev + d))
            assert abs(r.tensions.sum() - opt) <= 1e-9 * opt
        if not r.success:
            assert r.status == cdpr.tensions.Status.INFEASIBLE and "max_tension_step" in r.message, r.message
        met += r.success
    assert met > 0


def test_an_infeasible_step_bound_says_so(suspended):
    prev = cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp").tensions
    r = cdpr.distribute_tensions(suspended, CENTRE, 3 * HOLD, "lp", previous=prev, max_tension_step=0.5)
    assert not r.success and r.status == cdpr.tensions.Status.INFEASIBLE
    assert "the step bound makes it infeasible" in r.message
    assert np.all(np.abs(r.tensions - prev) <= 0.5 + 1e-9)  # the closest wrench within the bound
    assert cdpr.distribute_tensions(suspended, CENTRE, 3 * HOLD, "lp", previous=prev).success  # the bound alone
    far = cdpr.distribute_tensions(suspended, CENTRE, 100 * HOLD, "lp", previous=prev, max_tension_step=0.5)
    assert not far.success and "nor within max_tension_step" in far.message  # out of reach anyway
    for bad in (0.0, -1.0, float("nan"), True, "1"):
        with pytest.raises(ValueError, match="max_tension_step"):
            cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp", previous=prev, max_tension_step=bad)
    with pytest.raises(ValueError, match="give previous"):
        cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp", max_tension_step=1.0)
    with pytest.raises(ValueError, match="previous must be 4"):
        cdpr.distribute_tensions(suspended, CENTRE, HOLD, "lp", previous=[1.0, 2.0])


def circle_run(robot, method, options, duration, max_step=None, compiled=True, events=()):
    traj = CircleTrajectory(robot.motion, CENTRE.copy(), 0.1, 4.0)
    ctl = FeedbackLinearizationController(robot, traj, 100.0, 20.0, tension_method=method, tension_options=options,
                                          max_tension_step=max_step)
    return simulate(ctl, make_plant("own", robot, "force", 1e-4), duration, 1e-3,
                    initial_pose=traj.evaluate(0.0)[0], compiled=compiled, events=events)


def largest_step(res):
    return float(np.abs(np.diff(res.commanded, axis=0)).max())


@pytest.mark.parametrize("method,options", [("lp", {}), ("lbsc", {"sigma_min": 100.0})])
def test_smooth_circle_tensions_change_by_at_most_the_bound(suspended, method, options):
    free = circle_run(suspended, method, options, 4.0)
    jumps = np.flatnonzero(np.abs(np.diff(free.commanded, axis=0)).max(axis=1) > 5.0) + 1
    # without the bound the least-cost optimum itself switches vertex where the circle crosses a
    # symmetry plane of the anchors (t = 1, 2, 3 s): the tie-break cannot remove that, the bound does
    assert set(np.round(free.time[jumps], 3)) >= {1.001, 2.001, 3.001}
    bound = 0.05  # N per 1 ms control period: 50 N/s
    res = circle_run(suspended, method, options, 4.0, max_step=bound)
    assert res.completed and np.all(res.status == 0), res.message
    assert largest_step(res) <= bound + 1e-9
    assert np.abs(res.error).max() <= np.abs(free.error).max() + 1e-4  # tracking as good


@pytest.mark.parametrize("method,options", [("lp", {}), ("lbsc", {"sigma_min": 100.0})])
def test_compiled_loop_equals_python_loop_with_the_step_bound(suspended, method, options):
    fused = circle_run(suspended, method, options, 1.2, max_step=0.05)
    python = circle_run(suspended, method, options, 1.2, max_step=0.05, compiled=False)
    np.testing.assert_allclose(fused.commanded, python.commanded, atol=1e-9, rtol=0)
    np.testing.assert_allclose(fused.pose, python.pose, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(fused.status, python.status)


def test_the_bound_holds_across_the_hand_over_to_the_python_loop(suspended):
    """A cable event ends the compiled loop; the Python loop goes on from its last command
    (here amid the bounded move from one least-cost vertex to the other after t = 1.001 s)."""
    events = [CableEvent(1.1, 1, "winch_lock", 0.3)]
    fused = circle_run(suspended, "lp", {}, 1.2, max_step=0.05, events=events)
    python = circle_run(suspended, "lp", {}, 1.2, max_step=0.05, compiled=False, events=events)
    np.testing.assert_allclose(fused.commanded, python.commanded, atol=1e-9, rtol=0)
    assert largest_step(fused) <= 0.05 + 1e-9


def test_infeasible_steps_under_the_bound_are_failures_within_it(suspended):
    res = circle_run(suspended, "lp", {}, 0.3, max_step=1e-3)  # 1 N/s cannot follow the start-up
    bad = np.flatnonzero(res.status != 0)
    assert bad.size and all("max_tension_step" in res.messages[int(k)] for k in bad[:5])
    assert largest_step(res) <= 1e-3 + 1e-9
    fused_steps = circle_run(suspended, "lp", {}, 0.3, max_step=1e-3, compiled=False)
    np.testing.assert_allclose(res.commanded, fused_steps.commanded, atol=1e-9, rtol=0)


def test_controller_and_case_file_validate_the_bound(suspended):
    traj = CircleTrajectory(suspended.motion, CENTRE.copy(), 0.1, 4.0)
    for bad in (0.0, -2.0, float("nan"), "x", True):
        with pytest.raises(ValueError, match="max_tension_step"):
            FeedbackLinearizationController(suspended, traj, 1.0, 1.0, max_tension_step=bad)
    with pytest.raises(ValueError, match="controller's own"):
        FeedbackLinearizationController(suspended, traj, 1.0, 1.0, tension_options={"previous": np.ones(4)})
    data = {"name": "c", "robot": "paper_planar",
            "trajectory": {"type": "line", "start": [0.55, 0.5, 0.0], "velocity": [0.0, 0.1, 0.0]},
            "initial_pose": [0.5, 0.5, 0.0], "duration": 0.01, "control_period": 0.001,
            "plant": {"type": "own", "step": 0.0001}, "controller": {"kp": 1.0, "kd": 1.0}}
    assert case_from_dict(data, "c.yaml").max_tension_step is None
    data["controller"]["max_tension_step"] = 0.25
    assert case_from_dict(data, "c.yaml").max_tension_step == 0.25
    for bad in (0, -1.0, "fast", [1.0], True, float("inf")):
        data["controller"]["max_tension_step"] = bad
        with pytest.raises(CaseFileError, match=r"c\.yaml: field 'controller\.max_tension_step'"):
            case_from_dict(data, "c.yaml")
