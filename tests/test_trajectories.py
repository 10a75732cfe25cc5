"""Ramp-in of the trajectories that start moving at t = 0 (issue 18 item 6): from rest, smooth,
derivatives that are the position's own (central finite differences), and a case-file field."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cdpr
from cdpr.cases import case_from_dict, run_case
from cdpr.control import CircleTrajectory, LinearTrajectory, trajectory_from_dict
from cdpr.control.trajectories import ramp_in_warp
from cdpr.robot import MOTION_PATTERNS


def _trajectories(ramp: float):
    p2, p6 = MOTION_PATTERNS["1R2T"], MOTION_PATTERNS["3R3T"]
    return [
        CircleTrajectory(p2, np.array([0.5, 0.5, 0.1]), 0.2, 1.5, phase=0.3, ramp_in=ramp),
        CircleTrajectory(p6, np.array([0.0, 0.0, 3.0, 0.1, -0.2, 0.05]), 0.2, 4.0, axes=(0, 2), ramp_in=ramp),
        LinearTrajectory(p2, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.3]), ramp_in=ramp),
    ]


@pytest.mark.parametrize("ramp", [0.3, 1.0])
def test_ramp_in_starts_from_rest(ramp):
    for traj in _trajectories(ramp):
        q0, v0, a0 = traj.evaluate(0.0)
        np.testing.assert_array_equal(v0, 0.0)
        np.testing.assert_array_equal(a0, 0.0)
        unramped = type(traj)(**{**traj.__dict__, "ramp_in": 0.0})
        np.testing.assert_allclose(q0, unramped.evaluate(0.0)[0], atol=1e-15)  # from the same start
        assert np.linalg.norm(unramped.evaluate(0.0)[1]) > 0.1  # which starts at full speed


@pytest.mark.parametrize("ramp", [0.3, 1.0])
def test_ramp_in_derivatives_match_finite_differences(ramp):
    """Velocity = d(position)/dt and acceleration = d(velocity)/dt by central differences, in the
    ramp, across its end and after it (coordinates; the 3R3T twist is checked by evaluate's own)."""
    h = 1e-6
    times = np.concatenate([np.linspace(1e-3, ramp - 1e-3, 17), [ramp - 2 * h, ramp, ramp + 2 * h],
                            np.linspace(ramp + 0.01, ramp + 2.0, 7)])
    for traj in _trajectories(ramp):
        for t in times:
            q, dq, ddq = traj.coordinates(t)
            qp, dqp, _ = traj.coordinates(t + h)
            qm, dqm, _ = traj.coordinates(t - h)
            np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-8, err_msg=f"{traj} t={t}")
            np.testing.assert_allclose(ddq, (dqp - dqm) / (2 * h), atol=1e-6, err_msg=f"{traj} t={t}")


def test_ramp_in_is_continuous_and_then_the_unramped_motion_half_a_ramp_behind():
    ramp = 0.8
    for traj in _trajectories(ramp):
        unramped = type(traj)(**{**traj.__dict__, "ramp_in": 0.0})
        for side in (ramp - 1e-9, ramp + 1e-9):  # position, velocity and acceleration continuous at the end
            np.testing.assert_allclose(np.concatenate(traj.coordinates(side)),
                                       np.concatenate(traj.coordinates(ramp)), atol=1e-7)
        for t in (ramp, ramp + 0.37, ramp + 3.1):
            for a, b in zip(traj.coordinates(t), unramped.coordinates(t - ramp / 2)):
                np.testing.assert_allclose(a, b, atol=1e-14)
    s, ds, dds = zip(*(ramp_in_warp(t, ramp) for t in np.linspace(0.0, ramp, 101)))
    assert np.all(np.diff(s) >= 0) and np.all(np.array(ds) >= 0) and np.all(np.array(ds) <= 1.0 + 1e-15)
    assert ramp_in_warp(-1.0, ramp) == (0.0, 0.0, 0.0) and ramp_in_warp(2.0, 0.0) == (2.0, 1.0, 0.0)


def test_ramp_in_is_a_field_of_the_trajectory_in_a_case_file():
    p2 = MOTION_PATTERNS["1R2T"]
    spec = {"type": "circle", "center": [0.5, 0.5, 0.0], "radius": 0.1, "period": 2.0, "ramp_in": 0.5}
    traj = trajectory_from_dict(p2, spec)
    assert isinstance(traj, CircleTrajectory) and traj.ramp_in == 0.5
    for bad, match in ((-1.0, "ramp_in"), (True, "ramp_in"), (float("nan"), "ramp_in"), ("1", "ramp_in")):
        with pytest.raises(ValueError, match=f"field 'trajectory.{match}'"):
            trajectory_from_dict(p2, {**spec, "ramp_in": bad})
    with pytest.raises(ValueError, match="field 'trajectory.ramp_in': expected no such key for a quintic"):
        trajectory_from_dict(p2, {"type": "quintic", "start": [0.5] * 3, "end": [0.6] * 3, "duration": 1.0,
                                  "ramp_in": 0.5})
    with pytest.raises(ValueError, match="ramp_in"):
        CircleTrajectory(p2, np.zeros(3), 0.1, 1.0, ramp_in=-0.5)


def _suspended_point(tmp_path):
    """The issue's user robot: a 3T point mass hung from four cables (spatial_point's upper anchors)."""
    r = cdpr.models.load("spatial_point")
    up = np.flatnonzero(r.anchors[:, 2] > 0.5)
    robot = dataclasses.replace(r, name="suspended3t", anchors=r.anchors[up], attachments=r.attachments[up],
                                cable_stiffness=r.cable_stiffness[up], tension_min=r.tension_min[up],
                                tension_max=r.tension_max[up], cable_names=[r.cable_names[i] for i in up])
    return cdpr.save_robot(robot, tmp_path / "suspended3t.yaml")


def test_a_short_circle_run_from_rest_has_no_start_up_failures(tmp_path):
    """The issue's reproducer: a vertical circle that starts downwards at full speed asks the cables of a
    suspended point mass to push (more than g downwards) in its first steps; from rest it does not."""
    circle = {"type": "circle", "center": [0.5, 0.5, 0.5], "radius": 0.2, "period": 2.0, "axes": [0, 2],
              "phase": float(np.pi)}
    data = {"name": "circle", "robot": str(_suspended_point(tmp_path)), "trajectory": circle, "duration": 0.2,
            "control_period": 0.001, "plant": {"type": "own", "step": 0.0001, "winch_mode": "length"},
            "controller": {"kp": 100.0, "kd": 20.0, "tension_method": "lp"}}
    full = run_case(case_from_dict(data, "full.yaml"))
    ramped_case = case_from_dict({**data, "trajectory": {**circle, "ramp_in": 0.5}}, "ramped.yaml")
    ramped = run_case(ramped_case)
    assert np.sum(full.solver_failures) > 20  # 47 of 200 steps here
    assert np.sum(ramped.solver_failures) == 0
    assert ramped.position_error.max() < 1e-3 < full.position_error.max()
