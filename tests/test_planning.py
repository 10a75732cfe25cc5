"""Time-optimal planning (issue 22): the planned motion sampled densely (between grid points
too) against a linear program of its own (SciPy's linprog, not the planner's matrices) and,
with a stiffness bound, against LBSC and finite differences of the elastic wrench; its
velocity and acceleration against finite differences of its poses; optimality against a
uniformly time-scaled motion and against a brute-force reference (numerical integration of
the largest and smallest accelerations); honest failures."""

from __future__ import annotations

import dataclasses
import functools
import json
import re

import numpy as np
import pytest
from scipy.optimize import linprog

import cdpr
from cdpr.control.trajectories import CircleTrajectory
from cdpr.planning import SplinePath, TrajectoryPath, time_optimal
from conftest import fd_stiffness


@functools.lru_cache(maxsize=None)
def paper_plan(sigma=None, gridpoints=101):
    robot = cdpr.models.load("paper_planar")
    line = np.array([[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]])
    return robot, time_optimal(robot, line, sigma_min=sigma, gridpoints=gridpoints)


@functools.lru_cache(maxsize=None)
def spatial_plan():
    """IPAnema 2 under gravity along a spline through three poses (rotation included)."""
    robot = cdpr.models.load("ipanema2")
    home = robot.home()
    W = np.array([home, home + [0.4, 0.2, 0.3, 0.0, 0.0, 0.1], home + [0.8, -0.2, 0.0, 0.05, 0.0, 0.0]])
    return robot, time_optimal(robot, W, gridpoints=81)


def required_wrench(robot, plan, t):
    q, v, a = plan.evaluate(t)
    return q, cdpr.inverse_dynamics(robot, q, v, a)


def feasible(robot, q, w) -> bool:
    """An LP of the test's own: some tensions within the limits produce w."""
    AT = robot.structure_matrix(q)
    res = linprog(np.ones(robot.n_cables), A_eq=AT, b_eq=w, bounds=list(zip(robot.tension_min, robot.tension_max)),
                  method="highs")
    return bool(res.status == 0)


@pytest.mark.parametrize("which", ["paper", "spatial"])
def test_the_planned_motion_is_feasible_between_grid_points_too(which):
    robot, plan = paper_plan() if which == "paper" else spatial_plan()
    assert plan.success, plan.message
    assert plan.duration > 0 and np.isfinite(plan.duration)
    times = np.linspace(0.0, plan.duration, 601)
    bad = [t for t in times if not feasible(robot, *required_wrench(robot, plan, t))]
    assert not bad, f"{len(bad)} infeasible samples, first at t = {bad[0]:.4g} s"
    assert "tension" in plan.active  # a time-optimal motion presses a limit
    np.testing.assert_allclose(plan.evaluate(0.0)[1], 0.0, atol=1e-12)  # rest to rest
    np.testing.assert_allclose(plan.evaluate(plan.duration)[1], 0.0, atol=1e-9)
    np.testing.assert_allclose(plan.evaluate(plan.duration)[0], plan.path.poses([1.0])[0], atol=1e-12)
    for t in (-0.1, plan.duration + 1e-9, plan.duration + 1.0):  # at rest before and after
        q, v, a = plan.evaluate(t)
        np.testing.assert_allclose(q, plan.path.poses([0.0 if t < 0 else 1.0])[0], atol=1e-12)
        np.testing.assert_array_equal(v, 0.0)
        np.testing.assert_array_equal(a, 0.0)


def test_the_stiffness_bound_holds_along_the_motion():
    """With sigma_min the bound is met at every sample: LBSC reaches it (up to 1e-3 relative:
    between grid points the plan's margin is on the tensions, not on the bound) and the
    finite-difference stiffness at LBSC's tensions confirms it."""
    sigma = 70.0
    robot, plan = paper_plan(sigma)
    _, free = paper_plan(None)
    assert plan.success, plan.message
    assert plan.duration >= free.duration * (1 - 1e-9)  # a bound only slows the motion
    assert "stiffness" in plan.active or plan.duration > free.duration * (1 + 1e-6)
    for t in np.linspace(0.0, plan.duration, 41):
        q, w = required_wrench(robot, plan, t)
        res = cdpr.lbsc(robot, q, w, sigma * (1 - 1e-3))
        assert res.success, (t, res.message)
        K = fd_stiffness(robot, q, res.tensions)
        assert np.linalg.eigvalsh(0.5 * (K + K.T))[0] >= sigma * (1 - 2e-3)
    for i in range(0, len(plan.grid), 10):  # at the grid points the plan's own tensions meet it
        K = cdpr.stiffness(robot, plan.path.poses([plan.grid[i]])[0], plan.tensions[i])
        assert K.min_eigenvalue >= sigma * (1 - 1e-6)


def test_velocity_and_acceleration_are_the_derivatives_of_the_poses():
    for robot, plan in (paper_plan(), spatial_plan()):
        h = 1e-6
        for t in np.linspace(0.05, 0.95, 7) * plan.duration:
            q0, v, a = plan.evaluate(t)
            qm, vm, _ = plan.evaluate(t - h)
            qp, vp, _ = plan.evaluate(t + h)
            if robot.motion.name == "3R3T":  # the twist's angular part is J_l(theta) theta'
                dq = (qp - qm) / (2 * h)
                np.testing.assert_allclose(v[:3], dq[:3], atol=1e-6)
                np.testing.assert_allclose(v[3:], cdpr.robot.so3_left_jacobian(q0[3:]) @ dq[3:], atol=1e-6)
            else:
                np.testing.assert_allclose(v, (qp - qm) / (2 * h), atol=1e-6)
            np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-4 * max(1.0, np.abs(a).max()))


def quintic_time_law_feasible(robot, path, T, samples=301) -> bool:
    """The path followed with the rest-to-rest quintic s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5."""
    for tau in np.linspace(0.0, 1.0, samples):
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        sd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
        sdd = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2
        q, P, Q = cdpr.planning.path_twists(path, np.array([s]))
        w = cdpr.inverse_dynamics(robot, q[0], P[0] * sd, P[0] * sdd + Q[0] * sd * sd)
        if not feasible(robot, q[0], w):
            return False
    return True


def test_no_uniformly_scaled_motion_is_faster():
    """The planned motion sped up uniformly by 3 % breaks a limit; the fastest feasible
    uniform time scaling of a quintic time law (bisection) is slower than the plan."""
    robot, plan = paper_plan()
    fast = 1.03
    bad = 0
    for t in np.linspace(0.0, plan.duration / fast, 301):
        q, v, a = plan.evaluate(t * fast)
        bad += not feasible(robot, q, cdpr.inverse_dynamics(robot, q, v * fast, a * fast * fast))
    assert bad > 0
    lo, hi = 0.5 * plan.duration, 20 * plan.duration
    assert quintic_time_law_feasible(robot, plan.path, hi)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if quintic_time_law_feasible(robot, plan.path, mid) else (mid, hi)
    assert plan.duration < hi


def brute_force_duration(robot, path, steps=4000):
    """The classical reference (Bobrow's numerical integration): the largest acceleration
    integrated forward from rest and the smallest backward from rest at the end, each by
    linprog at every step; the duration of the lower envelope of the two speed curves."""
    s = np.linspace(0.0, 1.0, steps + 1)
    q, P, Q = cdpr.planning.path_twists(path, s)
    M = cdpr.mass_matrix(robot, q)
    a = np.einsum("kij,kj->ki", M, P)
    b = np.einsum("kij,kj->ki", M, Q) + cdpr.coriolis(robot, q, P)
    c = cdpr.gravity_term(robot, q)
    AT = robot.structure_matrix(q)
    bounds = [(None, None)] + list(zip(robot.tension_min, robot.tension_max))

    def extreme(k, x, sign):
        A_eq = np.hstack([a[k][:, None], -AT[k]])
        res = linprog(np.r_[-sign, np.zeros(robot.n_cables)], A_eq=A_eq, b_eq=-(b[k] * x + c[k]), bounds=bounds,
                      method="highs")
        return res.x[0] if res.status == 0 else None

    ds = 1.0 / steps
    fwd = np.zeros(steps + 1)
    for k in range(steps):
        u = extreme(k, fwd[k], +1)
        fwd[k + 1] = max(fwd[k] + 2 * ds * u, 0.0) if u is not None else 0.0
    bwd = np.zeros(steps + 1)
    for k in range(steps, 0, -1):
        u = extreme(k, bwd[k], -1)
        bwd[k - 1] = max(bwd[k] - 2 * ds * u, 0.0) if u is not None else 0.0
    x = np.minimum(fwd, bwd)
    sd = np.sqrt(x)
    return float(np.sum(2 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300)))


def test_duration_matches_a_brute_force_reference():
    """A 2T point mass on four cables along a line: the plan's duration within 1 % of the
    numerical integration's (which is exact to O(1/steps) on this path)."""
    robot = cdpr.models.load("planar_point")
    home = robot.home()
    path = SplinePath(robot.motion, np.array([home - [0.2, 0.1], home + [0.2, 0.15]]))
    plan = time_optimal(robot, path, gridpoints=201)
    assert plan.success, plan.message
    ref = brute_force_duration(robot, path)
    assert plan.duration == pytest.approx(ref, rel=1e-2)


def test_velocity_and_acceleration_limits():
    robot, free = paper_plan()
    peak = max(abs(free.evaluate(t)[1][1]) for t in np.linspace(0, free.duration, 101))
    vmax = 0.5 * peak
    slow = time_optimal(robot, free.path, velocity_limits=[np.inf, vmax, np.inf], gridpoints=101)
    assert slow.success and slow.duration > free.duration and "velocity" in slow.active
    gentle = time_optimal(robot, free.path, acceleration_limits=[np.inf, 5.0, np.inf], gridpoints=101)
    assert gentle.success and gentle.duration > free.duration and "acceleration" in gentle.active
    for plan in (slow, gentle):
        for t in np.linspace(0, plan.duration, 201):
            _, v, a = plan.evaluate(t)
            if plan is slow:
                assert abs(v[1]) <= vmax * (1 + 1e-6)
            else:
                assert abs(a[1]) <= 5.0 * (1 + 1e-6)
    # the triangle profile of a pure acceleration limit: 2 sqrt(distance / a_max)
    assert gentle.duration == pytest.approx(2 * np.sqrt(0.1 / 5.0), rel=2e-2)


def test_trajectory_shape_as_a_path():
    robot = cdpr.models.load("paper_planar")
    circle = CircleTrajectory(robot.motion, np.array([0.5, 0.5, 0.0]), 0.1, 2.0)
    plan = time_optimal(robot, TrajectoryPath(circle, 2.0), gridpoints=81)
    assert plan.success, plan.message
    np.testing.assert_allclose(plan.evaluate(plan.duration)[0], circle.coordinates(2.0)[0], atol=1e-12)
    assert plan.duration < 2.0  # faster than the circle's own period, within the limits


def test_a_path_out_of_the_workspace_fails_naming_where():
    """Under gravity, a line up to the top of the frame: near the top the cables cannot hold
    the plate; the plan fails there, naming s and the pose, and gives nothing to follow."""
    robot = dataclasses.replace(cdpr.models.load("paper_planar"), gravity=[0.0, -9.81])
    plan = time_optimal(robot, np.array([[0.5, 0.5, 0.0], [0.5, 0.995, 0.0]]), gridpoints=51)
    assert not plan.success and plan.status == cdpr.Status.INFEASIBLE
    s, pose = plan.failed_at
    assert 0.0 < s <= 1.0 and pose[1] > 0.5
    assert f"s = {s:.4g}" in plan.message and "cannot hold the platform at rest at the end" in plan.message
    assert not feasible(robot, pose, cdpr.gravity_term(robot, pose))
    assert np.isnan(plan.duration)
    with pytest.raises(ValueError, match="no planned motion to follow"):
        plan.evaluate(0.1)


def test_the_bound_out_of_reach_fails():
    robot = cdpr.models.load("paper_planar")
    plan = time_optimal(robot, np.array([[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]]), sigma_min=1e4, gridpoints=21)
    assert not plan.success and "stiffness bound" in plan.message


@pytest.mark.parametrize("kwargs,match", [
    ({"gridpoints": 2}, "gridpoints: expected an integer >= 3"),
    ({"gridpoints": 10.5}, "gridpoints"),
    ({"sigma_min": float("nan")}, "sigma_min: expected a finite number"),
    ({"velocity_limits": [1, -1, 1]}, "velocity_limits: expected a positive number"),
    ({"acceleration_limits": [1, 1]}, "acceleration_limits"),
    ({"wrench": [0, 0]}, "wrench: expected 3 finite numbers"),
    ({"tension_limits": (10.0, 5.0)}, "tension_limits"),
    ({"tension_margin": 60.0}, "tension_margin"),
])
def test_bad_arguments(kwargs, match):
    robot = cdpr.models.load("paper_planar")
    with pytest.raises(ValueError, match=match):
        time_optimal(robot, np.array([[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]]), **kwargs)


@pytest.mark.parametrize("waypoints,match", [
    ([[0.5, 0.5, 0.0]], r"waypoints: expected a \(k, 3\) array with k >= 2"),
    ([[0.5, 0.5, 0.0], [0.5, 0.5, 0.0]], "0 and 1 are the same pose"),
    ([[0.5, 0.5], [0.6, 0.5]], r"\(k, 3\)"),
    ([[0.5, np.nan, 0.0], [0.6, 0.5, 0.0]], "finite"),
])
def test_bad_waypoints(waypoints, match):
    with pytest.raises(ValueError, match=match):
        time_optimal(cdpr.models.load("paper_planar"), np.array(waypoints))


@pytest.mark.parametrize("plant", ["own", "mujoco"])
def test_the_planned_motion_runs_in_the_co_simulation_without_slack(plant):
    """The paper's line, planned time-optimally within narrowed limits (5-80 N of 1-100 N: the
    rest is the feedback's headroom), followed by the LBSC controller (tensions of at least 5 N)
    with length winches on both plants: the run completes, no cable goes slack, the error stays
    small, before, during and after the motion (the reference at rest after its end)."""
    from cdpr.control import FeedbackLinearizationController
    from cdpr.sim import make_plant, simulate

    robot = cdpr.models.load("paper_planar")
    plan = time_optimal(robot, np.array([[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]]), tension_limits=(5.0, 80.0),
                        gridpoints=101)
    assert plan.success, plan.message
    ctl = FeedbackLinearizationController(robot, plan, kp=400, kd=40, tension_method="lbsc",
                                          tension_options={"sigma_min": 50.0, "tension_min": 5.0},
                                          winch_mode="length")
    res = simulate(ctl, make_plant(plant, robot, "length", 1e-4), plan.duration + 0.2, 1e-3,
                   initial_pose=plan.evaluate(0.0)[0])
    assert res.completed, res.message
    assert np.all(res.actual[1:] > 0.0), "a cable went slack"  # (step 0 is logged before any command)
    assert np.abs(res.error[:, :2]).max() < 3e-3 and np.abs(res.error[-1, :2]).max() < 1e-4
    assert np.all(res.commanded <= 100.0 + 1e-9) and np.all(res.commanded >= 1.0 - 1e-9)


# --- the command line ---------------------------------------------------------------------

def run_cli(*args):
    from click.testing import CliRunner

    from cdpr.cli import main

    return CliRunner().invoke(main, list(args))


def test_cli_plans_and_writes_the_trajectory(tmp_path):
    out = tmp_path / "plan"
    res = run_cli("plan", "paper_planar", "--waypoint", "0.55,0.5,0", "--waypoint", "0.55,0.6,0", "--gridpoints", "51",
                  "--out", str(out))
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "plan.json").read_text())
    assert summary["success"] and summary["duration"] > 0
    rows = np.loadtxt(out / "plan.csv", delimiter=",", skiprows=1)
    assert rows.shape[1] == 1 + 3 * 3 and rows[-1, 0] == pytest.approx(summary["duration"], rel=1e-9)
    np.testing.assert_allclose(rows[-1, 1:4], [0.55, 0.6, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.diff(rows[:-1, 0]), 1e-3, atol=1e-12)
    assert (out / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_failure_says_where_and_exits_1(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text("poses:\n  - [0.55, 0.5, 0.0]\n  - [0.55, 0.6, 0.0]\n")
    res = run_cli("plan", "paper_planar", "--waypoints", str(path), "--sigma-min", "1000", "--gridpoints", "21",
                  "--out", str(tmp_path / "o"))
    assert res.exit_code == 1 and "no admissible motion" in res.output and "s = 0" in res.output
    assert not json.loads((tmp_path / "o" / "plan.json").read_text())["success"]
    assert not (tmp_path / "o" / "plan.csv").exists()


@pytest.mark.parametrize("text,match", [
    ("poses: [[0.5, 0.5, 0.0]]\n", "field 'poses': expected a list of at least two poses"),
    ("poses:\n  - [0.5, 0.5, 0.0]\n  - [0.5, true, 0.0]\n", r"field 'poses\[1\]': expected 3 finite numbers"),
    ("path: []\n", "expected a mapping with one key, 'poses'"),
    ("poses:\n  - [0.5, 0.5]\n  - [0.5, 0.6]\n", r"field 'poses\[0\]'"),
])
def test_cli_bad_waypoints_file(tmp_path, text, match):
    path = tmp_path / "w.yaml"
    path.write_text(text)
    res = run_cli("plan", "paper_planar", "--waypoints", str(path), "--out", str(tmp_path / "o"))
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1, res.output
    assert re.search(match, res.output) and "Traceback" not in res.output


@pytest.mark.parametrize("args,match", [
    (["--waypoint", "0.5,0.5"], "expected 3 finite numbers"),
    (["--waypoint", "a,b,c"], "expected 3 numbers"),
    ([], "give the path as --waypoint"),
    (["--waypoint", "0.5,0.5,0"], "at least two poses"),
])
def test_cli_bad_waypoints(tmp_path, args, match):
    res = run_cli("plan", "paper_planar", *args, "--out", str(tmp_path / "o"))
    assert res.exit_code == 2 and match in res.output and len(res.output.strip().splitlines()) == 1, res.output


def test_cli_path_from_a_case_with_speed_limits(tmp_path):
    """--path CASE: the case's line (0.2 m along y in tracking_lbsc), here limited by a speed
    of 0.5 m/s: the motion takes longer than 0.2 / 0.5 s (it must start and stop) and its
    speed never exceeds the limit."""
    out = tmp_path / "plan"
    res = run_cli("plan", "paper_planar", "--path", "tracking_lbsc", "--tension-limits", "5", "80",
                  "--velocity-limits", "0.5,0.5,1", "--gridpoints", "101", "--out", str(out))
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "plan.json").read_text())
    assert summary["path_case"] == "tracking_lbsc" and summary["velocity_limits"] == [0.5, 0.5, 1.0]
    assert summary["duration"] > 0.2 / 0.5 and summary["active"].get("velocity", 0) > 50
    rows = np.loadtxt(out / "plan.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[-1, 1:4], [0.55, 0.7, 0.0], atol=1e-9)
    assert np.abs(rows[:, 4:7]).max(axis=0)[1] <= 0.5 * (1 + 1e-6)


@pytest.mark.parametrize("args,match", [
    (["--path", "spatial_lbsc"], "the case's trajectory is for a 3R3T robot"),
    (["--path", "tracking_lbsc", "--velocity-limits", "1,2"], "--velocity-limits '1,2': expected 3 finite numbers"),
    (["--path", "tracking_lbsc", "--wrench", "0,x,0"], "--wrench '0,x,0': expected 3 numbers"),
    (["--path", "tracking_lbsc", "--waypoint", "0.5,0.5,0"], "one of them"),
    (["--path", "no_such_case"], "no_such_case"),
])
def test_cli_bad_path_or_limits(tmp_path, args, match):
    res = run_cli("plan", "paper_planar", *args, "--out", str(tmp_path / "o"))
    assert res.exit_code == 2 and match in res.output and len(res.output.strip().splitlines()) == 1, res.output


# --- a case file's planned reference --------------------------------------------------------

def test_planned_reference_from_a_case_mapping():
    from cdpr.planning import planned_from_dict

    robot = cdpr.models.load("paper_planar")
    spec = {"type": "time_optimal", "waypoints": [[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]], "tension_limits": [5, 80],
            "acceleration_limits": [10, 10, 10], "gridpoints": 41, "sigma_min": 30}
    plan = planned_from_dict(robot, spec)
    assert plan.success and plan.sigma_min == 30.0 and plan.duration == pytest.approx(0.2, rel=2e-2)


def test_a_case_plan_is_planned_once_per_robot_and_options():
    """planned_from_dict keeps the plans it made: the same robot and options give the same
    plan again; another cable stiffness, another option or another waypoint plan anew (and a
    stiffer robot under a stiffness bound moves faster)."""
    import dataclasses

    from cdpr.planning import planned_from_dict

    robot = cdpr.models.load("paper_planar")
    spec = {"type": "time_optimal", "waypoints": [[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]], "tension_limits": [5, 80],
            "gridpoints": 31, "sigma_min": 60}
    plan = planned_from_dict(robot, spec)
    assert planned_from_dict(cdpr.models.load("paper_planar"), dict(spec)) is plan
    stiffer = dataclasses.replace(robot, cable_stiffness=robot.cable_stiffness * 2.0)
    other = planned_from_dict(stiffer, spec)
    assert other is not plan and other.duration < plan.duration
    assert planned_from_dict(robot, spec | {"gridpoints": 33}) is not plan
    assert planned_from_dict(robot, spec | {"waypoints": [[0.55, 0.5, 0.0], [0.55, 0.61, 0.0]]}) is not plan


@pytest.mark.parametrize("change,match", [
    ({"waypoints": [[0.55, 0.5, 0.0]]}, r"field 'trajectory.waypoints': expected a list of at least two poses"),
    ({"waypoints": [[0.55, 0.5, 0.0], [0.55, True, 0.0]]}, r"field 'trajectory.waypoints\[1\]\[1\]'"),
    ({"speed": 1}, r"field 'trajectory.speed': expected no such key"),
    ({"gridpoints": 2.5}, r"field 'trajectory.gridpoints': expected an integer >= 3"),
    ({"tension_limits": [80, 5]}, r"field 'trajectory.tension_limits'"),
    ({"velocity_limits": [1, 0, 1]}, r"field 'trajectory.velocity_limits\[1\]': expected a positive number"),
    ({"sigma_min": 1e4}, r"field 'trajectory': expected a path with an admissible motion \(no admissible "
                         r"motion: .*cannot hold"),
])
def test_bad_planned_reference(change, match):
    from cdpr.planning import planned_from_dict

    spec = {"type": "time_optimal", "waypoints": [[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]], "gridpoints": 21}
    spec.update(change)
    with pytest.raises(ValueError, match=match):
        planned_from_dict(cdpr.models.load("paper_planar"), spec)
