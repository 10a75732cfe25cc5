"""Compiled cable kinematics at one pose: frames, cable geometry, structure matrix.

The batched NumPy functions of :mod:`cdpr.kinematics` are the definition; these kernels
compute the same quantities for one pose with no Python overhead, on a
:class:`~cdpr._model.RobotModel` (3-D form), and ``tests/test_kernels.py`` binds them to it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import add_scaled, mat3
from ._model import MOTION_1R2T, MOTION_2T, MOTION_3R3T, PULLEY_OK
from ._pulley_kernels import pulley_cable_point


@njit(cache=True)
def rotation_from_coords(motion, x):
    """3-D rotation matrix (3, 3) of an array-form pose x (m,) (3R3T: rotation vector)."""
    R = np.zeros((3, 3))
    R[0, 0] = R[1, 1] = R[2, 2] = 1.0
    if motion == MOTION_1R2T:
        c, s = np.cos(x[2]), np.sin(x[2])
        R[0, 0], R[0, 1], R[1, 0], R[1, 1] = c, -s, s, c
    elif motion == MOTION_3R3T:
        # Rodrigues: R = I + sin(a)/a K + (1 - cos a)/a^2 K^2, K the cross-product matrix of theta
        t0, t1, t2 = x[3], x[4], x[5]
        K = np.zeros((3, 3))
        K[0, 1], K[0, 2], K[1, 0], K[1, 2], K[2, 0], K[2, 1] = -t2, t1, t2, -t0, -t1, t0
        a = np.sqrt(t0 ** 2 + t1 ** 2 + t2 ** 2)
        if a < 1e-12:
            add_scaled(R, 1.0, K)
        else:
            KK = mat3(K, K)
            f, g = np.sin(a) / a, (1.0 - np.cos(a)) / (a * a)
            for i in range(3):
                for j in range(3):
                    R[i, j] = R[i, j] + f * K[i, j] + g * KK[i, j]
    return R


@njit(cache=True)
def position_from_coords(motion, x):
    """Reference point (3,) m of an array-form pose (planar: z = 0)."""
    p = np.zeros(3)
    if motion == MOTION_2T or motion == MOTION_1R2T:
        p[0], p[1] = x[0], x[1]
    else:
        p[0], p[1], p[2] = x[0], x[1], x[2]
    return p


@njit(cache=True)
def quat_rotation_into(qw, qx, qy, qz, R):
    """Rotation matrix of a unit quaternion (w, x, y, z), written into R (3, 3)."""
    R[0, 0] = 1 - 2 * (qy * qy + qz * qz)
    R[0, 1] = 2 * (qx * qy - qz * qw)
    R[0, 2] = 2 * (qx * qz + qy * qw)
    R[1, 0] = 2 * (qx * qy + qz * qw)
    R[1, 1] = 1 - 2 * (qx * qx + qz * qz)
    R[1, 2] = 2 * (qy * qz - qx * qw)
    R[2, 0] = 2 * (qx * qz - qy * qw)
    R[2, 1] = 2 * (qy * qz + qx * qw)
    R[2, 2] = 1 - 2 * (qx * qx + qy * qy)


@njit(cache=True)
def rotation_log(R):
    """Rotation vector (3,) rad of a rotation matrix (the inverse of Rodrigues' formula)."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    ang = np.arccos(c)
    v0, v1, v2 = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    out = np.empty(3)
    if ang < 1e-7:
        out[0], out[1], out[2] = 0.5 * v0, 0.5 * v1, 0.5 * v2
        return out
    if np.pi - ang < 1e-6:
        # near pi: axis from the largest diagonal of (R + I) / 2
        k = 0
        for j in range(1, 3):
            if 0.5 * (R[j, j] + 1.0) > 0.5 * (R[k, k] + 1.0):
                k = j
        d = np.sqrt(max(0.5 * (R[k, k] + 1.0), 1e-300))
        e0, e1, e2 = (1.0 if k == 0 else 0.0), (1.0 if k == 1 else 0.0), (1.0 if k == 2 else 0.0)  # column k of I
        a0, a1, a2 = 0.5 * (R[0, k] + e0) / d, 0.5 * (R[1, k] + e1) / d, 0.5 * (R[2, k] + e2) / d
        if a0 * v0 + a1 * v1 + a2 * v2 < 0:
            a0, a1, a2 = -a0, -a1, -a2
        norm = np.sqrt(a0 ** 2 + a1 ** 2 + a2 ** 2)
        out[0], out[1], out[2] = ang * a0 / norm, ang * a1 / norm, ang * a2 / norm
        return out
    f = ang / (2.0 * np.sin(ang))
    out[0], out[1], out[2] = f * v0, f * v1, f * v2
    return out


@njit(cache=True)
def cable_geometry_into(model, p, R, r, u, L):
    """Cable geometry at the frame (p (3,), R (3, 3)) written into r (n, 3) = R b_i, u (n, 3)
    unit vectors along the free segments (toward the anchors or the pulleys' exit points) and
    L (n,) lengths, m, the length offsets included.  A cable with no geometry (zero free
    length; an attachment point inside a pulley's wheel or on its swivel axis) gets L = 0
    and a NaN unit vector (callers test L).  Pulleys: :func:`cdpr._pulley_kernels.pulley_cable_point`."""
    anchors, attachments = model.anchors, model.attachments
    radii, offsets = model.pulley_radii, model.length_offsets
    for i in range(anchors.shape[0]):
        for k in range(3):
            r[i, k] = R[k, 0] * attachments[i, 0] + R[k, 1] * attachments[i, 1] + R[k, 2] * attachments[i, 2]
        if radii[i] > 0.0:
            _, _, _, _, _, _, _, _, _, li, u0, u1, u2, code = pulley_cable_point(
                i, anchors, model.pulley_axes, model.pulley_references, radii, offsets, p[0] + r[i, 0],
                p[1] + r[i, 1], p[2] + r[i, 2])
            if code == PULLEY_OK:
                L[i] = li
                u[i, 0], u[i, 1], u[i, 2] = u0, u1, u2
            else:
                L[i] = 0.0
                u[i, 0], u[i, 1], u[i, 2] = np.nan, np.nan, np.nan
            continue
        c0 = anchors[i, 0] - p[0] - r[i, 0]
        c1 = anchors[i, 1] - p[1] - r[i, 1]
        c2 = anchors[i, 2] - p[2] - r[i, 2]
        li = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        inv = 1.0 / li if li > 0.0 else np.nan
        L[i] = li + offsets[i] if li > 0.0 else 0.0
        u[i, 0], u[i, 1], u[i, 2] = c0 * inv, c1 * inv, c2 * inv


@njit(cache=True)
def cable_geometry(model, p, R):
    """(r (n, 3), u (n, 3), L (n,)) at the frame (p, R); see :func:`cable_geometry_into`."""
    n = model.anchors.shape[0]
    r = np.empty((n, 3))
    u = np.empty((n, 3))
    L = np.empty(n)
    cable_geometry_into(model, p, R, r, u, L)
    return r, u, L


@njit(cache=True)
def structure(model, r, u):
    """A^T (m, n): columns (u_i, r_i x u_i) restricted to the robot's coordinates (eq. 6)."""
    idx = model.idx
    n = r.shape[0]
    m = idx.shape[0]
    AT = np.empty((m, n))
    col = np.empty(6)
    for i in range(n):
        col[0], col[1], col[2] = u[i, 0], u[i, 1], u[i, 2]
        col[3] = r[i, 1] * u[i, 2] - r[i, 2] * u[i, 1]
        col[4] = r[i, 2] * u[i, 0] - r[i, 0] * u[i, 2]
        col[5] = r[i, 0] * u[i, 1] - r[i, 1] * u[i, 0]
        for a in range(m):
            AT[a, i] = col[idx[a]]
    return AT


@njit(cache=True)
def frame(model, x):
    """(p (3,), R (3, 3)) of an array-form pose x (m,)."""
    return position_from_coords(model.motion, x), rotation_from_coords(model.motion, x)


@njit(cache=True)
def cable_lengths_at(model, x):
    """Cable lengths (n,) m at an array-form pose x (m,)."""
    p, R = frame(model, x)
    return cable_geometry(model, p, R)[2]
