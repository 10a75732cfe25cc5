"""Private helpers: embed planar and point-mass robots in 3-D so one derivation serves all."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .robot import CableRobot


def skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Skew-symmetric matrices ``[v]x`` (..., 3, 3) of vectors (..., 3)."""
    z = np.zeros_like(v[..., 0])
    return np.stack(
        [
            np.stack([z, -v[..., 2], v[..., 1]], -1),
            np.stack([v[..., 2], z, -v[..., 0]], -1),
            np.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )


def lift_vectors(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Planar vectors (..., 2) -> spatial (..., 3) with z = 0; spatial ones unchanged."""
    if x.shape[-1] == 3:
        return x
    return np.concatenate([x, np.zeros(x.shape[:-1] + (1,))], axis=-1)


def lift_rotations(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Planar rotations (..., 2, 2) -> spatial (..., 3, 3) about z; spatial ones unchanged."""
    if R.shape[-1] == 3:
        return R
    out = np.zeros(R.shape[:-2] + (3, 3))
    out[..., :2, :2] = R
    out[..., 2, 2] = 1.0
    return out


def lift_inertia(robot: CableRobot) -> NDArray[np.float64]:
    """Inertia about the centre of mass as a 3x3 platform-frame matrix.

    Planar bodies get ``diag(1, 1, Izz)``: with the angular velocity along z the
    in-plane entries never enter the planar equations.  Point masses get zeros.
    """
    mp = robot.motion
    if mp.rot_dof == 3:
        return robot.inertia
    if mp.rot_dof == 1:
        return np.diag([1.0, 1.0, float(robot.inertia[0, 0])])
    return np.zeros((3, 3))


def select(robot: CableRobot) -> NDArray[np.intp]:
    """Indices of the robot's coordinates within a spatial ``(v, omega)`` 6-vector."""
    return np.asarray(robot.motion.wrench_index3d)


def lift_twist(robot: CableRobot, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Robot-coordinate vectors (N, m) -> spatial 6-vectors (N, 6) with zeros elsewhere."""
    out = np.zeros(x.shape[:-1] + (6,))
    out[..., select(robot)] = x
    return out
