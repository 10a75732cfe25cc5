"""Dynamics checked against a numerical Newton-Euler derivation from momenta.

For a motion with pose X(t), twist V(t) = V + A t, the linear momentum ``m v_c`` and
the angular momentum about the base origin ``I_b w + m p_c x v_c`` are computed from
their definitions; their time derivatives (central differences) equal the applied
force and moment about the origin.  That wrench, moved to the reference point and with
gravity removed, must equal ``M A + C + g``.  The kinetic energy ``0.5 V^T M V`` is
checked against its definition too.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cdpr
from cdpr.robot import pose_arrays
from conftest import robot_cases

CASES = robot_cases(seed=4, count=120)


def lift(robot, x6_partial):
    out = np.zeros(6)
    out[list(robot.motion.wrench_index3d)] = x6_partial
    return out


def state_at(robot, x, V, A, s):
    """p, R (3-D), v, w of the test motion at time s."""
    p, R, _ = pose_arrays(robot, x)
    p3 = np.zeros(3)
    p3[: robot.motion.dim] = p[0]
    R3 = np.eye(3)
    R3[: robot.motion.dim, : robot.motion.dim] = R[0]
    V6, A6 = lift(robot, V), lift(robot, A)
    p_s = p3 + V6[:3] * s + 0.5 * A6[:3] * s**2
    R_s = Rotation.from_rotvec(V6[3:] * s + 0.5 * A6[3:] * s**2).as_matrix() @ R3
    return p_s, R_s, V6[:3] + A6[:3] * s, V6[3:] + A6[3:] * s


def momenta(robot, p, R, v, w):
    c = np.zeros(3)
    c[: robot.motion.dim] = robot.center_of_mass
    rc = R @ c
    pc = p + rc
    vc = v + np.cross(w, rc)
    if robot.motion.rot_dof == 3:
        Ic = robot.inertia
    elif robot.motion.rot_dof == 1:
        Ic = np.diag([0.0, 0.0, robot.inertia[0, 0]])
    else:
        Ic = np.zeros((3, 3))
    Ib = R @ Ic @ R.T
    return robot.mass * vc, Ib @ w + robot.mass * np.cross(pc, vc), pc, rc, Ib


@pytest.mark.parametrize("robot,x", CASES, ids=[f"{r.motion.name}-{i}" for i, (r, _) in enumerate(CASES)])
def test_dynamics_match_momentum_derivatives(robot, x):
    rng = np.random.default_rng(8)
    V = rng.normal(size=robot.dof)
    A = rng.normal(size=robot.dof)
    h = 1e-5
    Lp, Hp, *_ = momenta(robot, *state_at(robot, x, V, A, h))
    Lm, Hm, *_ = momenta(robot, *state_at(robot, x, V, A, -h))
    dL = (Lp - Lm) / (2 * h)
    dH = (Hp - Hm) / (2 * h)
    p, R, v, w = state_at(robot, x, V, A, 0.0)
    g = np.zeros(3)
    g[: robot.motion.dim] = robot.gravity
    _, _, pc, rc, _ = momenta(robot, p, R, v, w)
    f = dL - robot.mass * g  # applied non-gravity force
    tau_p = dH - np.cross(p, f) - np.cross(pc, robot.mass * g)
    expected = np.concatenate([f, tau_p])[list(robot.motion.wrench_index3d)]
    got = cdpr.inverse_dynamics(robot, x, V, A)
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6 * (1 + np.abs(expected).max()))
    # forward dynamics inverts it
    np.testing.assert_allclose(cdpr.forward_dynamics(robot, x, V, got), A, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("robot,x", CASES[:40], ids=[f"{r.motion.name}-{i}" for i, (r, _) in enumerate(CASES[:40])])
def test_mass_matrix_gives_kinetic_energy(robot, x):
    rng = np.random.default_rng(9)
    V = rng.normal(size=robot.dof)
    p, R, v, w = state_at(robot, x, V, np.zeros(robot.dof), 0.0)
    lin, _, _, rc, Ib = momenta(robot, p, R, v, w)
    vc = lin / robot.mass
    T = 0.5 * robot.mass * vc @ vc + 0.5 * w @ Ib @ w
    M = cdpr.mass_matrix(robot, x)
    np.testing.assert_allclose(0.5 * V @ M @ V, T, rtol=1e-12)
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0


def test_batched_dynamics():
    robot, x = CASES[3]
    X = np.array([x, x * 0.5, x * 0.1])
    V = np.ones((3, robot.dof))
    C = cdpr.coriolis(robot, X, V)
    for k in range(3):
        np.testing.assert_allclose(C[k], cdpr.coriolis(robot, X[k], V[k]), rtol=1e-13)
        np.testing.assert_allclose(cdpr.mass_matrix(robot, X)[k], cdpr.mass_matrix(robot, X[k]))


def test_bad_twist_refused(paper_robot):
    with pytest.raises(ValueError, match=r"twist must have shape \(3,\)"):
        cdpr.coriolis(paper_robot, [0.5, 0.5, 0.0], [1.0, 2.0])
