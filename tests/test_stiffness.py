"""Stiffness checked against central finite differences of the elastic cable wrench."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr
from cdpr.stiffness import taut_stiffness_minimum
from conftest import fd_stiffness, fd_stiffness_at_rest, random_pose, random_robot, robot_cases, with_pulleys

CASES = robot_cases(seed=2, count=120)


@pytest.mark.parametrize("robot,x", CASES, ids=[f"{r.motion.name}-{i}" for i, (r, _) in enumerate(CASES)])
def test_stiffness_matches_minus_dw_dX(robot, x):
    rng = np.random.default_rng(5)
    t = rng.uniform(5.0, 200.0, robot.n_cables)
    fd = fd_stiffness(robot, x, t)
    S = cdpr.stiffness(robot, x, t)
    scale = np.abs(fd).max()
    np.testing.assert_allclose(S.K, fd, atol=1e-6 * scale)
    np.testing.assert_allclose(S.K, S.elastic + S.tension, rtol=1e-14, atol=1e-12 * scale)
    J = robot.jacobian(x)
    np.testing.assert_allclose(S.elastic, J.T @ np.diag(robot.cable_stiffness) @ J, rtol=1e-12, atol=1e-10 * scale)


def test_point_mass_tension_stiffness_is_psd_projector_sum():
    rng = np.random.default_rng(9)
    robot = cdpr.models.load("spatial_point")
    x = np.array([0.4, 0.55, 0.6])
    t = rng.uniform(1, 50, robot.n_cables)
    u = cdpr.unit_vectors(robot, x)
    L = robot.cable_lengths(x)
    expected = sum(t[i] / L[i] * (np.eye(3) - np.outer(u[i], u[i])) for i in range(robot.n_cables))
    np.testing.assert_allclose(cdpr.stiffness(robot, x, t).tension, expected, rtol=1e-12)
    assert np.linalg.eigvalsh(expected).min() >= 0


def test_tensor_H_contracts_to_tension_stiffness():
    robot, x = CASES[3]
    t = np.linspace(1, 10, robot.n_cables)
    H = cdpr.structure_matrix_derivative(robot, x)
    S = cdpr.stiffness(robot, x, t)
    np.testing.assert_allclose(-H @ t, S.tension, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("robot,x", CASES[:20], ids=[f"{r.motion.name}-{i}" for i, (r, _) in enumerate(CASES[:20])])
def test_affine_stiffness_in_null_space_coordinates(robot, x):
    AT = robot.structure_matrix(x)
    tp = np.linalg.pinv(AT) @ np.ones(robot.dof)
    N = np.linalg.svd(AT)[2][robot.dof:].T
    aff = cdpr.affine_stiffness(robot, x, tp, N)
    alpha = np.linspace(-3, 5, N.shape[1])
    np.testing.assert_allclose(aff(alpha), cdpr.stiffness(robot, x, tp + N @ alpha).K, rtol=1e-10, atol=1e-9)


def test_batched_stiffness_and_eigen():
    robot, _ = CASES[7]
    rng = np.random.default_rng(1)
    X = np.array([CASES[7][1] + rng.normal(scale=0.01, size=robot.dof) for _ in range(10)])
    T = rng.uniform(1, 50, (10, robot.n_cables))
    S = cdpr.stiffness(robot, X, T)
    for k in range(10):
        Sk = cdpr.stiffness(robot, X[k], T[k])
        np.testing.assert_allclose(S.K[k], Sk.K, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(S.eigenvalues[k], np.linalg.eigvalsh(0.5 * (Sk.K + Sk.K.T)), rtol=1e-10, atol=1e-8)
    V = S.principal_directions[0]
    np.testing.assert_allclose(V.T @ S.symmetric[0] @ V, np.diag(S.eigenvalues[0]), atol=1e-8)


def test_rotation_weights_scale_rotational_entries(paper_robot):
    w = cdpr.rotation_weights(paper_robot, 0.1)
    np.testing.assert_allclose(w, [1, 1, 10])
    with pytest.raises(ValueError, match="positive"):
        cdpr.rotation_weights(paper_robot, 0.0)


def test_bad_tensions_refused(paper_robot):
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        cdpr.stiffness(paper_robot, [0.5, 0.5, 0], [1, 2, 3])
    with pytest.raises(ValueError, match="NaN"):
        cdpr.stiffness(paper_robot, [0.5, 0.5, 0], [1, 2, 3, np.inf])


@pytest.mark.parametrize("pulleys", [False, True])
@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T", "3R3T"])
def test_taut_stiffness_minimum_is_the_smallest_eigenvalue_of_minus_dw_dX(motion, pulleys):
    """With some cables slack (zero tension, rest length 1 mm beyond the cable), the smallest
    eigenvalue of sym(-dw/dX) by finite differences of the pull-only elastic wrench."""
    rng = np.random.default_rng(17)
    robot = random_robot(rng, motion, robot_n := {"2T": 4, "1R2T": 5, "3T": 6, "3R3T": 8}[motion])
    if pulleys:
        robot = with_pulleys(rng, robot)
    X = np.array([random_pose(rng, robot) for _ in range(3)])
    T = rng.uniform(5.0, 200.0, (3, robot_n))
    T[:, :2] = 0.0  # two slack cables
    got = taut_stiffness_minimum(robot, X, T)
    for k, x in enumerate(X):
        l0 = robot.cable_lengths(x) - T[k] / robot.cable_stiffness
        l0[:2] += 1e-3
        fd = fd_stiffness_at_rest(robot, x, l0)
        want = np.linalg.eigvalsh(0.5 * (fd + fd.T))[0]
        assert got[k] == pytest.approx(want, abs=1e-5 * np.abs(fd).max())
