"""The cables' forces, wrench and stiffness at a pose for given unstrained lengths, one
interface for every cable model (docs/sag.md, "Statics"): the straight elastic cable (over
pulleys too) and the sagging cable (Irvine's elastic catenary).  Public as
:mod:`cdpr.statics` (``cable_forces``, ``wrench``, ``stiffness``, ``unstrained_lengths``);
this module sits below the tension methods so that they may import it.

* Straight cable i (mass 0): tension ``t_i = k_i max(l_i - L0_i, 0)`` along its free
  segment's unit vector ``u_i`` (a slack cable gives zero), ``l_i`` the robot's cable length
  (pulley wrap and length offset included): the elastic law of docs/conventions.md.
* Sagging cable i (``mass_per_length > 0``): the end force of the elastic catenary from its
  attachment point to its anchor, unstrained length ``L0_i``, weight per metre
  ``mass_per_length |gravity|``, axial rigidity ``CableRobot.axial_rigidity``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._catenary_kernels import (
    CAT_BELOW_MIN,
    CAT_OK,
    CAT_SLACK,
    cable_plane,
    sag_wrench_stiffness,
    solve_unstrained_length,
    up_direction,
)
from ._files import short_repr
from ._model import kernel_array, robot_model
from .kinematics import structure_matrix, unit_vectors
from .robot import CableRobot, Pose, pose_arrays
from .stiffness import stiffness as _straight_stiffness

__all__ = ["cable_forces", "wrench", "stiffness", "unstrained_lengths", "CableStatics", "cable_statics"]


class CableStatics(NamedTuple):
    """Everything at one pose for given unstrained lengths: ``forces`` (n, d) N on the
    platform at the attachment points (base frame); ``tensions`` (n,) N their magnitudes;
    ``wrench`` (m,) in ``structure_matrix``'s coordinates; ``K`` (m, m) ``-d wrench/dX`` (None
    unless asked for); ``end_forces`` (n, 2) N, ``(H, V)`` of each sagging cable (NaN for
    straight ones); ``length_derivatives`` (n, d) N/m, ``d forces_i / d L0_i`` at the pose
    (straight taut: ``-k u``; slack: 0; sagging: from the catenary's flexibility)."""

    forces: NDArray[np.float64]
    tensions: NDArray[np.float64]
    wrench: NDArray[np.float64]
    K: NDArray[np.float64] | None
    end_forces: NDArray[np.float64]
    length_derivatives: NDArray[np.float64]


def _single_pose(robot: CableRobot, pose: Pose | ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if not isinstance(robot, CableRobot):
        raise ValueError(f"robot: expected a cdpr.CableRobot; got {short_repr(robot)}")
    p, R, batched = pose_arrays(robot, pose)
    if batched:
        raise ValueError("pose: cdpr.statics takes one pose, not a batch")
    return p, R


def _lengths(robot: CableRobot, values: ArrayLike, name: str = "unstrained_lengths") -> NDArray[np.float64]:
    try:
        L0 = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {robot.n_cables} numbers (m); got {short_repr(values)}") from None
    if L0.shape != (robot.n_cables,) or not np.all(np.isfinite(L0)):
        raise ValueError(f"{name}: expected {robot.n_cables} finite numbers (m), one per cable; got "
                         f"{short_repr(values)}")
    sag = robot.cable_mass_per_length > 0.0
    bad = np.flatnonzero(sag & ~(L0 > 0.0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{name}[{i}]: a sagging cable ({robot.cable_names[i]}) needs a positive unstrained "
                         f"length; got {L0[i]!r} m")
    return L0


def _lift3(p: NDArray[np.float64], R: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    d = p.shape[-1]
    p3 = np.zeros(3)
    p3[:d] = p[0]
    R3 = np.eye(3)
    R3[:d, :d] = R[0]
    return p3, R3


def cable_statics(robot: CableRobot, pose: Pose | ArrayLike, unstrained_lengths: ArrayLike, *,
                  with_stiffness: bool = False) -> CableStatics:
    """Forces, tensions, wrench (and with ``with_stiffness`` the stiffness) of the cables at
    ``pose`` (one pose) for ``unstrained_lengths`` (n,) m: :class:`CableStatics`.

    A sagging cable whose catenary cannot be solved raises ``ValueError`` naming it."""
    p, R = _single_pose(robot, pose)
    L0 = _lengths(robot, unstrained_lengths)
    n, d = robot.n_cables, robot.motion.dim
    sag = robot.cable_mass_per_length > 0.0
    straight = ~sag
    x = pose
    L = robot.cable_lengths(x)
    t = np.where(straight, robot.cable_stiffness * np.maximum(L - L0, 0.0), 0.0)
    AT = structure_matrix(robot, x)
    w = AT @ t
    u = unit_vectors(robot, x)
    forces = t[:, None] * u
    dforces = np.where((straight & (L > L0))[:, None], -robot.cable_stiffness[:, None] * u, 0.0)
    K = None
    if with_stiffness:
        taut = straight & (L > L0)
        J = -AT.T
        K = J.T @ (J * (robot.cable_stiffness * taut)[:, None]) + _straight_stiffness(robot, x, t).tension
    HV = np.full((n, 2), np.nan)
    if np.any(sag):
        model = robot_model(robot)
        p3, R3 = _lift3(p, R)
        F3 = np.zeros((n, 3))
        dF3 = np.zeros((n, 3))
        w6 = np.zeros(6)
        K6 = np.zeros((6, 6))
        HV[sag] = -1.0  # cold start
        status = _sag_status(model, p3, R3, kernel_array(L0), HV, F3, dF3, w6, K6, with_stiffness)
        if status != CAT_OK:
            failed = np.flatnonzero(sag & ~np.isfinite(HV[:, 0]))
            bad = int(failed[0]) if failed.size else int(np.flatnonzero(sag)[0])
            raise ValueError(f"cable {bad} ({robot.cable_names[bad]}): the catenary could not be solved at this pose "
                             f"(unstrained length {L0[bad]:g} m)")
        idx = model.idx
        w = w + w6[idx]
        forces[sag] = F3[sag, :d]
        dforces[sag] = dF3[sag, :d]
        t = np.where(sag, np.linalg.norm(F3, axis=1), t)
        if K is not None:
            K = K + K6[np.ix_(idx, idx)]
    HV[straight] = np.nan
    return CableStatics(forces, t, w, K, HV, dforces)


def _sag_status(model, p3, R3, L0, HV, F3, dF3, w6, K6, with_stiffness: bool) -> int:
    st = sag_wrench_stiffness(model, p3, R3, L0, HV, F3, dF3, w6, K6, with_stiffness)
    return CAT_OK if st in (CAT_OK, CAT_SLACK) else int(st)


def cable_forces(robot: CableRobot, pose: Pose | ArrayLike, unstrained_lengths: ArrayLike) -> NDArray[np.float64]:
    """(n, d) N: the force each cable exerts on the platform at its attachment point, base
    frame, at ``pose`` for ``unstrained_lengths`` (n,) m.  A slack straight cable gives zero;
    a sagging cable its catenary's end force (never slack: it hangs)."""
    return cable_statics(robot, pose, unstrained_lengths).forces


def wrench(robot: CableRobot, pose: Pose | ArrayLike, unstrained_lengths: ArrayLike) -> NDArray[np.float64]:
    """(m,): the cables' wrench on the platform, force and moment about the reference point
    (base frame), in ``structure_matrix``'s coordinates.  For straight cables exactly
    ``structure_matrix(pose) @ t`` with ``t = k max(l - L0, 0)``."""
    return cable_statics(robot, pose, unstrained_lengths).wrench


def stiffness(robot: CableRobot, pose: Pose | ArrayLike, unstrained_lengths: ArrayLike) -> NDArray[np.float64]:
    """(m, m): ``K = -d wrench / dX`` at fixed unstrained lengths, X the coordinates
    ``jacobian`` uses (docs/conventions.md).  Straight cables: ``J^T K_l J + K_t(t)`` over
    the taut ones (``cdpr.stiffness``'s); sagging cables: from the catenary's flexibility in
    its plane and the plane's rotation about the vertical (docs/sag.md)."""
    K = cable_statics(robot, pose, unstrained_lengths, with_stiffness=True).K
    assert K is not None
    return K


def unstrained_lengths(robot: CableRobot, pose: Pose | ArrayLike, tensions: ArrayLike, *,
                       at_least: bool = False) -> NDArray[np.float64]:
    """(n,) m: the unstrained lengths whose cables pull on the platform with ``tensions``
    (n,) N (magnitudes, >= 0) at their attachment points.  Straight cable: ``l - t / k``;
    sagging cable: the taut-branch catenary length (:func:`cdpr.catenary.unstrained_length`).
    A tension a sagging cable cannot give there (below the least its weight allows) raises
    ``ValueError`` naming the cable and that least tension; with ``at_least`` that cable gets
    the length of its least tension instead (to 1e-9 of it)."""
    p, R = _single_pose(robot, pose)
    try:
        t = np.array(tensions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"tensions: expected {robot.n_cables} numbers (N); got {short_repr(tensions)}") from None
    if t.shape != (robot.n_cables,) or not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise ValueError(f"tensions: expected {robot.n_cables} finite numbers >= 0 (N), one per cable; got "
                         f"{short_repr(tensions)}")
    L = robot.cable_lengths(pose)
    out = L - t / robot.cable_stiffness
    sag = robot.cable_mass_per_length > 0.0
    if not np.any(sag):
        return out
    model = robot_model(robot)
    p3, R3 = _lift3(p, R)
    up = up_direction(model)
    for i in np.flatnonzero(sag):
        B = p3 + R3 @ model.attachments[i]
        lh, h, _ = cable_plane(model.anchors[i], B, up)
        L0, _, _, st, tmin = solve_unstrained_length(lh, h, float(t[i]), float(model.cable_weights[i]),
                                                     float(model.cable_ea[i]))
        if st == CAT_BELOW_MIN and at_least:
            L0, _, _, st, _ = solve_unstrained_length(lh, h, float(tmin) * (1.0 + 1e-9), float(model.cable_weights[i]),
                                                      float(model.cable_ea[i]))
        if st == CAT_BELOW_MIN:
            raise ValueError(f"tensions[{i}]: cable {i} ({robot.cable_names[i]}) cannot pull with {t[i]:g} N at this "
                             f"pose: its own weight gives at least {tmin:.6g} N at the attachment point")
        if st != CAT_OK:
            raise ValueError(f"tensions[{i}]: no unstrained length found for cable {i} ({robot.cable_names[i]}) "
                             f"at {t[i]:g} N")
        out[i] = L0
    return out
