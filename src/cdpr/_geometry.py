"""Cable geometry on arrays: the definitions under ``robot`` and ``kinematics`` (below both).

Cable i runs from the platform point ``p + R b_i`` to the base anchor ``a_i``; ``u_i`` points
from the platform toward the anchor; the structure matrix ``A^T`` has columns
``[u_i, (R b_i) x u_i]`` (paper eq. 6, ``S``).  These functions take the frames as arrays
(``p`` (N, d), ``R`` (N, d, d), from :func:`cdpr.robot.pose_arrays`) so that
:class:`~cdpr.CableRobot`'s methods and :mod:`cdpr.kinematics` share them without importing
each other.  Imports nothing of ``cdpr`` but the motion patterns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from .motion import MotionPattern

__all__ = ["Cables", "cross2", "cross3", "CableGeometry", "geometry_arrays", "lengths_arrays",
           "structure_from_geometry"]


class Cables(Protocol):
    """What the geometry reads of a robot (a :class:`cdpr.CableRobot` is one; named by its
    parts so that this module stays below ``robot``)."""

    @property
    def anchors(self) -> NDArray[np.float64]: ...

    @property
    def attachments(self) -> NDArray[np.float64]: ...

    @property
    def motion(self) -> MotionPattern: ...


def cross2(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Planar cross product ``a_x b_y - a_y b_x`` over the last axis."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def cross3(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Spatial cross product over the last axis (faster than ``np.cross`` for small batches)."""
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


@dataclass(frozen=True)
class CableGeometry:
    """Cable geometry at a batch of N poses (n cables, d dimensions).

    ``r`` (N, n, d): attachment offsets ``R b_i`` in the base frame, m.
    ``vectors`` (N, n, d): ``a_i - p - R b_i``, m.  ``lengths`` (N, n), m.
    ``units`` (N, n, d): unit vectors toward the anchors.
    """

    r: NDArray[np.float64]
    vectors: NDArray[np.float64]
    lengths: NDArray[np.float64]
    units: NDArray[np.float64]


def geometry_arrays(robot: Cables, p: NDArray, R: NDArray) -> CableGeometry:
    """Cable geometry at the frames p (N, d), R (N, d, d); ``ValueError`` at a zero-length cable."""
    r = np.einsum("kij,nj->kni", R, robot.attachments)
    c = robot.anchors[None, :, :] - p[:, None, :] - r
    lengths = np.sqrt(np.einsum("kni,kni->kn", c, c))
    if np.any(lengths <= 1e-12):
        raise ValueError("a cable has zero length at this pose (attachment on its anchor)")
    u = c / lengths[..., None]
    return CableGeometry(r, c, lengths, u)


def lengths_arrays(robot: Cables, p: NDArray, R: NDArray) -> NDArray[np.float64]:
    """Cable lengths (N, n), m, at the frames p (N, d), R (N, d, d)."""
    r = np.einsum("kij,nj->kni", R, robot.attachments)
    c = robot.anchors[None, :, :] - p[:, None, :] - r
    return np.sqrt(np.einsum("kni,kni->kn", c, c))


def structure_from_geometry(robot: Cables, g: CableGeometry) -> NDArray[np.float64]:
    """Structure matrix ``A^T`` (N, m, n) from a :class:`CableGeometry`."""
    mp = robot.motion
    u = g.units
    if mp.is_point:
        cols = u
    elif mp.dim == 2:
        cols = np.concatenate([u, cross2(g.r, u)[..., None]], axis=-1)
    else:
        cols = np.concatenate([u, cross3(g.r, u)], axis=-1)
    return np.swapaxes(cols, -1, -2)
