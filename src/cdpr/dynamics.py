"""Platform dynamics by Newton-Euler (paper eqs. 2-3), centre of mass off the reference point.

``M(X) Xdd + C(X, Xd) + g(X) = A^T t + w_ext`` with the twist ``Xd = (v, omega)``
(v the velocity of the reference point p, omega in the base frame), the wrench about
p in the base frame, and with ``r_c = R c`` the centre-of-mass offset in the base frame:

* ``M = [[m I, -m [r_c]x], [m [r_c]x, I_p]]``, ``I_p = R I_c R^T - m [r_c]x [r_c]x``
* ``C = [m w x (w x r_c), w x (R I_c R^T) w + m r_c x (w x (w x r_c))]``
* ``g = [-m g_vec, -m r_c x g_vec]``

Planar and point-mass robots use the rows and columns of their coordinates.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._spatial import lift_inertia, lift_rotations, lift_twist, lift_vectors, select, skew
from .kinematics import cross3
from .robot import CableRobot, Pose, pose_arrays

__all__ = ["mass_matrix", "coriolis", "gravity_term", "inverse_dynamics", "forward_dynamics"]


def _check_vec(name: str, x: ArrayLike, m: int, N: int) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.shape not in ((m,), (N, m)):
        raise ValueError(f"{name} must have shape ({m},) or ({N}, {m}); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return np.broadcast_to(a, (N, m))


def _frames(robot: CableRobot, pose: Pose | ArrayLike):
    p, R, batched = pose_arrays(robot, pose)
    R3 = lift_rotations(R)
    rc = np.einsum("kij,j->ki", R3, lift_vectors(robot.center_of_mass))
    Ic = lift_inertia(robot)
    Ib = R3 @ Ic @ np.swapaxes(R3, -1, -2)
    return p, R3, rc, Ib, batched


def _out(x: NDArray, batched: bool) -> NDArray:
    return x if batched else x[0]


def mass_matrix(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Inertia matrix ``M(X)`` (m, m) or (N, m, m), kg and kg m^2."""
    p, R3, rc, Ib, batched = _frames(robot, pose)
    N = p.shape[0]
    m = robot.mass
    S = skew(rc)
    M6 = np.zeros((N, 6, 6))
    M6[:, :3, :3] = m * np.eye(3)
    M6[:, :3, 3:] = -m * S
    M6[:, 3:, :3] = m * S
    M6[:, 3:, 3:] = Ib - m * S @ S
    idx = select(robot)
    return _out(M6[:, idx[:, None], idx[None, :]], batched)


def coriolis(robot: CableRobot, pose: Pose | ArrayLike, twist: ArrayLike) -> NDArray[np.float64]:
    """Coriolis/centrifugal wrench ``C(X, Xd)`` (m,) or (N, m), N and N m."""
    p, R3, rc, Ib, batched = _frames(robot, pose)
    V = lift_twist(robot, _check_vec("twist", twist, robot.dof, p.shape[0]))
    w = V[:, 3:]
    wwr = cross3(w, cross3(w, rc))
    C6 = np.concatenate(
        [robot.mass * wwr, cross3(w, np.einsum("kij,kj->ki", Ib, w)) + robot.mass * cross3(rc, wwr)],
        axis=-1,
    )
    return _out(C6[:, select(robot)], batched)


def gravity_term(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Gravity term ``g(X)`` of the left-hand side (m,) or (N, m): ``[-m g, -m r_c x g]``."""
    p, R3, rc, Ib, batched = _frames(robot, pose)
    g = np.broadcast_to(lift_vectors(robot.gravity), rc.shape)
    G6 = np.concatenate([-robot.mass * g, -robot.mass * cross3(rc, g)], axis=-1)
    return _out(G6[:, select(robot)], batched)


def _terms(robot: CableRobot, pose, twist, name: str, vector: ArrayLike):
    """M, C + g and a checked (N, m) vector argument, with the batched flag."""
    M = mass_matrix(robot, pose)
    bias = coriolis(robot, pose, twist) + gravity_term(robot, pose)
    batched = bias.ndim == 2
    v = _check_vec(name, vector, robot.dof, bias.shape[0] if batched else 1)
    return M, bias, v, batched


def inverse_dynamics(
    robot: CableRobot, pose: Pose | ArrayLike, twist: ArrayLike, acceleration: ArrayLike
) -> NDArray[np.float64]:
    """Wrench about p needed for an acceleration: ``M Xdd + C + g`` (m,) or (N, m)."""
    M, bias, a, batched = _terms(robot, pose, twist, "acceleration", acceleration)
    if batched:
        return np.einsum("kij,kj->ki", M, a) + bias
    return M @ a[0] + bias


def forward_dynamics(
    robot: CableRobot, pose: Pose | ArrayLike, twist: ArrayLike, wrench: ArrayLike
) -> NDArray[np.float64]:
    """Acceleration ``Xdd = M^-1 (w - C - g)`` for the total applied wrench ``w`` (cables + external)."""
    M, bias, w, batched = _terms(robot, pose, twist, "wrench", wrench)
    if batched:
        return np.linalg.solve(M, (w - bias)[..., None])[..., 0]
    return np.linalg.solve(M, w[0] - bias)
