"""Kinematics checked against definitions: finite differences of cable lengths, IK/FK."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr
from cdpr.robot import Pose, perturb_pose, pose_arrays
from conftest import MOTIONS, random_pose, random_robot, robot_cases

CASES = robot_cases(seed=1, count=120)


@pytest.mark.parametrize("robot,x", CASES, ids=[f"{r.motion.name}-{i}" for i, (r, _) in enumerate(CASES)])
def test_jacobian_matches_finite_differences_of_lengths(robot, x):
    h = 1e-6
    J = robot.jacobian(x)
    m = robot.dof
    fd = np.empty((robot.n_cables, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        fd[:, j] = (robot.cable_lengths(perturb_pose(robot.motion, x, e))
                    - robot.cable_lengths(perturb_pose(robot.motion, x, -e))) / (2 * h)
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_structure_matrix_is_minus_jacobian_transpose_and_wrench_direction(paper_robot):
    x = np.array([0.55, 0.6, 0.1])
    AT = paper_robot.structure_matrix(x)
    np.testing.assert_array_equal(AT, -paper_robot.jacobian(x).T)
    # a positive tension on cable 1 pulls the platform toward anchor (0, 0)
    w = AT @ np.array([1.0, 0, 0, 0])
    assert w[0] < 0 and w[1] < 0


@pytest.mark.parametrize("motion", MOTIONS)
def test_batched_equals_one_at_a_time(motion):
    rng = np.random.default_rng(7)
    robot = random_robot(rng, motion)
    X = np.array([random_pose(rng, robot) for _ in range(20)])
    J = robot.jacobian(X)
    L = cdpr.inverse_kinematics(robot, X)
    for k in range(20):
        np.testing.assert_allclose(J[k], robot.jacobian(X[k]), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(L[k], robot.cable_lengths(X[k]), rtol=1e-13)


def test_pose_object_and_array_forms_agree():
    rng = np.random.default_rng(3)
    robot = random_robot(rng, "3R3T")
    x = random_pose(rng, robot)
    p, R, _ = pose_arrays(robot, x)
    np.testing.assert_allclose(robot.cable_lengths(Pose(p[0], R[0])), robot.cable_lengths(x))


@pytest.mark.parametrize("robot,x", CASES[:40], ids=[f"{r.motion.name}-{i}" for i, (r, _) in enumerate(CASES[:40])])
def test_forward_kinematics_round_trip(robot, x):
    L = robot.cable_lengths(x)
    rng = np.random.default_rng(11)
    guess = x + rng.normal(scale=0.02, size=x.shape)
    res = cdpr.forward_kinematics(robot, L, guess)
    assert res.success, res.message
    np.testing.assert_allclose(robot.cable_lengths(res.pose), L, atol=1e-8)
    np.testing.assert_allclose(res.pose, x, atol=1e-6)


def test_forward_kinematics_reports_inconsistent_lengths(paper_robot):
    res = cdpr.forward_kinematics(paper_robot, [0.1, 0.1, 0.1, 0.1], [0.5, 0.5, 0.0])
    assert not res.success
    assert "not reproduced" in res.message


def test_wrench_closure(paper_robot):
    res = cdpr.wrench_closure(paper_robot, [0.5, 0.5, 0.0])
    assert res.closure and res.margin > 0
    np.testing.assert_allclose(paper_robot.structure_matrix([0.5, 0.5, 0.0]) @ res.null_vector, 0, atol=1e-10)
    # outside the frame the cables cannot balance each other
    out = cdpr.wrench_closure(paper_robot, [1.5, 0.5, 0.0])
    assert not out.closure


@pytest.mark.parametrize("bad,match", [
    (np.array([0.5, 0.5]), r"shape \(3,\) or \(N, 3\)"),
    (np.array([0.5, np.nan, 0.0]), "NaN"),
    (np.ones((2, 2, 3)), "shape"),
])
def test_bad_pose_is_refused(paper_robot, bad, match):
    with pytest.raises(ValueError, match=match):
        paper_robot.jacobian(bad)


def test_no_redundancy_is_stated():
    rng = np.random.default_rng(0)
    r = random_robot(rng, "1R2T", n=3)
    assert r.redundancy == 0
    assert "n = m" in cdpr.wrench_closure(r, [0, 0, 0]).message
