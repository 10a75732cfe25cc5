"""Cable geometry on arrays: the definitions under ``robot`` and ``kinematics`` (below both).

Cable i runs from the platform point ``B_i = p + R b_i`` to the base anchor ``a_i``, or,
over a swivelling exit pulley (docs/pulleys.md), to the exit point ``C_i`` on the pulley's
wheel and around the wheel to the anchor; ``u_i`` points from the platform along the free
segment (toward the anchor, or toward ``C_i``); the structure matrix ``A^T`` has columns
``[u_i, (R b_i) x u_i]`` (paper eq. 6, ``S``) in both cases, and each length includes the
cable's ``length_offset`` (winch to anchor).  These functions take the frames as arrays
(``p`` (N, d), ``R`` (N, d, d), from :func:`cdpr.robot.pose_arrays`) so that
:class:`~cdpr.CableRobot`'s methods and :mod:`cdpr.kinematics` share them without importing
each other.  Imports nothing of ``cdpr`` but the motion patterns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ._model import PULLEY_OK
from .motion import MotionPattern
from .pulleys import STATUS_TEXT, cable_paths, path_lengths, robot_pulleys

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

    @property
    def has_pulleys(self) -> bool: ...

    @property
    def length_offsets(self) -> NDArray[np.float64]: ...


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
    ``vectors`` (N, n, d): the free segments, from the attachment point to the anchor
    (``a_i - p - R b_i``) or to the pulley's exit point, m.  ``lengths`` (N, n), m: the
    whole cables (free segment, the wrap around a pulley, ``length_offsets``).
    ``units`` (N, n, d): unit vectors along the free segments (toward the anchors).
    ``free_lengths`` (N, n), m: the free segments' lengths ``|vectors|``.
    """

    r: NDArray[np.float64]
    vectors: NDArray[np.float64]
    lengths: NDArray[np.float64]
    units: NDArray[np.float64]
    free_lengths: NDArray[np.float64]


def _refuse(status: NDArray[np.int64]) -> None:
    """``ValueError`` at the first pose and cable whose pulley geometry is not regular."""
    k, i = (int(j) for j in np.argwhere(status != PULLEY_OK)[0])
    where = f"pose {k}, cable {i}" if status.shape[0] > 1 else f"cable {i}"
    raise ValueError(f"no cable geometry at this pose ({where}): {STATUS_TEXT[int(status[k, i])]}")


def geometry_arrays(robot: Cables, p: NDArray, R: NDArray) -> CableGeometry:
    """Cable geometry at the frames p (N, d), R (N, d, d); ``ValueError`` at a zero-length
    cable, and at an attachment point on a pulley's swivel axis or inside its wheel."""
    r = np.einsum("kij,nj->kni", R, robot.attachments)
    if robot.has_pulleys:
        B = p[:, None, :] + r
        lengths, u, free, status = cable_paths(robot.anchors, robot_pulleys(robot), B)
        if np.any(status != PULLEY_OK):
            _refuse(status)
        return CableGeometry(r, u * free[..., None], lengths, u, free)
    c = robot.anchors[None, :, :] - p[:, None, :] - r
    free = np.sqrt(np.einsum("kni,kni->kn", c, c))
    if np.any(free <= 1e-12):
        raise ValueError("a cable has zero length at this pose (attachment on its anchor)")
    u = c / free[..., None]
    offsets = robot.length_offsets
    return CableGeometry(r, c, free + offsets if np.any(offsets) else free, u, free)


def lengths_arrays(robot: Cables, p: NDArray, R: NDArray) -> NDArray[np.float64]:
    """Cable lengths (N, n), m, at the frames p (N, d), R (N, d, d) (over the pulleys, with
    the length offsets; ``ValueError`` where a pulley has no geometry, as
    :func:`geometry_arrays`)."""
    r = np.einsum("kij,nj->kni", R, robot.attachments)
    if robot.has_pulleys:  # the lengths alone: no unit vectors
        lengths, status = path_lengths(robot.anchors, robot_pulleys(robot), p[:, None, :] + r)
        if np.any(status != PULLEY_OK):
            _refuse(status)
        return lengths
    c = robot.anchors[None, :, :] - p[:, None, :] - r
    lengths = np.sqrt(np.einsum("kni,kni->kn", c, c))
    offsets = robot.length_offsets
    return lengths + offsets if np.any(offsets) else lengths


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
