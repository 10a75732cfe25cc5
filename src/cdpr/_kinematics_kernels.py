"""Compiled cable kinematics at one pose: frames, cable geometry, structure matrix.

The batched NumPy functions of :mod:`cdpr.kinematics` are the definition; these kernels
compute the same quantities for one pose with no Python overhead, on a
:class:`~cdpr._model.RobotModel` (3-D form), and ``tests/test_kernels.py`` binds them to it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._linalg import add_scaled, chol_solve, mat3
from ._model import (
    INFEASIBLE,
    MOTION_1R2T,
    MOTION_2T,
    MOTION_3R3T,
    MOTION_3T,
    OPTIMAL,
    PULLEY_OK,
    SINGULAR,
    SOLVER_ERROR,
)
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


@njit(cache=True)
def _compose_rotation(motion, R, d0, d1, d2, out):
    """out = expm(skew(dtheta)) R (3R3T, dtheta = (d0, d1, d2) in the base frame; 1R2T: the
    rotation by d2 about z; the point patterns: R)."""
    if motion == MOTION_3R3T:
        t = np.zeros(6)
        t[3], t[4], t[5] = d0, d1, d2
        E = rotation_from_coords(MOTION_3R3T, t)
    elif motion == MOTION_1R2T:
        t = np.zeros(3)
        t[2] = d2
        E = rotation_from_coords(MOTION_1R2T, t)
    else:
        for i in range(3):
            for j in range(3):
                out[i, j] = R[i, j]
        return
    P = mat3(E, R)
    for i in range(3):
        for j in range(3):
            out[i, j] = P[i, j]


@njit(cache=True)
def _length_residual(model, lengths, p, R, r, u, L, f):
    """f = l(p, R) - lengths (n,) and its sum of squares; NaN when a cable has no geometry."""
    cable_geometry_into(model, p, R, r, u, L)
    s = 0.0
    for i in range(L.shape[0]):
        if not L[i] > 0.0:
            return np.nan
        f[i] = L[i] - lengths[i]
        s += f[i] * f[i]
    return s


@njit(cache=True)
def forward_kinematics_at(model, lengths, x0, tol, max_iter):
    """The pose whose cable lengths are ``lengths`` (n,) m, from the guess x0 (m,) (array
    form): Levenberg-Marquardt on the length residual with the analytic Jacobian
    ``J = -(A^T)^T`` (pulleys included), moving in the local coordinates of docs/conventions.md
    (``p + dp``, ``expm(skew(dtheta)) R``).

    Returns ``(x (m,), status, iterations, residual (n,) m)``: status ``OPTIMAL`` when the
    largest residual is at most ``tol`` (m); ``INFEASIBLE`` when the iteration stops (the
    step below 1e-15 m / rad, or no step lowers the residual) above it: no pose has these
    lengths (the least-squares pose is returned); ``SINGULAR`` when the guess has a cable
    without geometry or the normal matrix is singular there; ``SOLVER_ERROR`` after
    ``max_iter`` iterations.  The damping starts at 1e-3 of the normal matrix's mean
    diagonal, is divided by 3 on a step that lowers the residual and multiplied by 4 on one
    that does not.
    """
    motion = model.motion
    idx = model.idx
    m = idx.shape[0]
    n = lengths.shape[0]
    d = 2 if (motion == MOTION_2T or motion == MOTION_1R2T) else 3
    p = position_from_coords(motion, x0)
    R = rotation_from_coords(motion, x0)
    r, u, L, f = np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n)
    pt, Rt, ft = np.empty(3), np.empty((3, 3)), np.empty(n)
    G, H, g, dx = np.empty((m, m)), np.empty((m, m)), np.empty(m), np.empty(m)
    cost = _length_residual(model, lengths, p, R, r, u, L, f)
    status = SOLVER_ERROR
    it = 0
    mu = -1.0
    if not np.isfinite(cost):
        status = SINGULAR
    while status == SOLVER_ERROR and it < max_iter:
        worst = 0.0
        for i in range(n):
            worst = max(worst, abs(f[i]))
        if worst <= tol:
            status = OPTIMAL
            break
        it += 1
        AT = structure(model, r, u)  # J = -AT^T: J^T J = AT AT^T, J^T f = -AT f
        trace = 0.0
        for a in range(m):
            g[a] = 0.0
            for i in range(n):
                g[a] += AT[a, i] * f[i]
            for b in range(m):
                s = 0.0
                for i in range(n):
                    s += AT[a, i] * AT[b, i]
                G[a, b] = s
            trace += G[a, a]
        if not trace > 0.0:
            status = SINGULAR
            break
        if mu < 0.0:
            mu = 1e-3 * trace / m
        improved = False
        while not improved:
            for a in range(m):
                dx[a] = g[a]  # the step solves (J^T J + mu I) dx = -J^T f = AT f
            for a in range(m):
                for b in range(m):
                    H[a, b] = G[a, b]
                H[a, a] += mu
            chol_solve(H, dx)
            if not np.isfinite(dx[0]):
                status = SINGULAR
                break
            step = 0.0
            for a in range(m):
                step = max(step, abs(dx[a]))
            full = np.zeros(6)
            for a in range(m):
                full[idx[a]] = dx[a]
            for k in range(3):
                pt[k] = p[k] + (full[k] if k < d else 0.0)
            _compose_rotation(motion, R, full[3], full[4], full[5], Rt)
            trial = _length_residual(model, lengths, pt, Rt, r, u, L, ft)
            if np.isfinite(trial) and trial < cost:
                improved = True
                cost = trial
                for k in range(3):
                    p[k] = pt[k]
                    for j in range(3):
                        R[k, j] = Rt[k, j]
                for i in range(n):
                    f[i] = ft[i]
                mu = mu / 3.0
                if step < 1e-15:  # converged: to the lengths, or to the least-squares pose
                    status = INFEASIBLE
            else:
                mu = mu * 4.0
            if not improved and (step < 1e-15 or mu > 1e30):
                _length_residual(model, lengths, p, R, r, u, L, f)  # the accepted pose's geometry
                status = INFEASIBLE
                break
    worst = 0.0
    for i in range(n):
        worst = max(worst, abs(f[i]))
    if status != SINGULAR and worst <= tol:
        status = OPTIMAL
    x = np.empty(m)
    if motion == MOTION_2T:
        x[0], x[1] = p[0], p[1]
    elif motion == MOTION_1R2T:
        x[0], x[1], x[2] = p[0], p[1], np.arctan2(R[1, 0], R[0, 0])
    elif motion == MOTION_3T:
        x[0], x[1], x[2] = p[0], p[1], p[2]
    else:
        w = rotation_log(R)
        x[0], x[1], x[2], x[3], x[4], x[5] = p[0], p[1], p[2], w[0], w[1], w[2]
    res = np.empty(n)
    for i in range(n):
        res[i] = f[i] if status != SINGULAR else np.nan
    return x, status, it, res
