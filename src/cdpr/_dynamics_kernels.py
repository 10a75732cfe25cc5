"""Compiled platform dynamics at one pose (paper eqs. 2-3, Newton-Euler, COM off the reference point).

:mod:`cdpr.dynamics` (batched NumPy, tested against momentum differences) is the
definition; ``tests/test_kernels.py`` binds these kernels to it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._kinematics_kernels import rotation_from_coords
from ._linalg import cross, mat3, mat3_abt, mat3vec, skew3
from ._model import MOTION_1R2T, MOTION_2T, MOTION_3R3T, MOTION_3T


@njit(cache=True)
def dynamics_terms_into(model, R, twist6, M, bias):
    """M (m, m) and the bias C + g (m,) at one pose (R (3, 3), twist6 (6,) in 3-D form),
    written into M and bias (the general Newton-Euler form, every motion pattern)."""
    idx, mass, com, inertia, gravity = model.idx, model.mass, model.com, model.inertia, model.gravity
    rc = mat3vec(R, com)
    Ib = mat3_abt(mat3(R, inertia), R)
    S = skew3(rc)
    M6 = np.zeros((6, 6))
    for a in range(3):
        M6[a, a] = mass
    SS = mat3(S, S)
    for a in range(3):
        for b in range(3):
            M6[a, 3 + b] = -mass * S[a, b]
            M6[3 + a, b] = mass * S[a, b]
            M6[3 + a, 3 + b] = Ib[a, b] - mass * SS[a, b]
    w = twist6[3:].copy()
    wr = cross(w, rc)
    wwr = cross(w, wr)
    bias6 = np.empty(6)
    Iw = mat3vec(Ib, w)
    wIw, rwwr, rg = cross(w, Iw), cross(rc, wwr), cross(rc, gravity)
    for a in range(3):
        bias6[a] = mass * wwr[a] - mass * gravity[a]
        bias6[3 + a] = wIw[a] + mass * rwwr[a] - mass * rg[a]
    m = idx.shape[0]
    for a in range(m):
        bias[a] = bias6[idx[a]]
        for b in range(m):
            M[a, b] = M6[idx[a], idx[b]]


@njit(cache=True)
def dynamics_terms(model, R, twist6):
    """M (m, m) and the bias C + g (m,) at one pose (R (3, 3), twist6 (6,) in 3-D form)."""
    m = model.idx.shape[0]
    M = np.empty((m, m))
    bias = np.empty(m)
    dynamics_terms_into(model, R, twist6, M, bias)
    return M, bias


@njit(cache=True)
def dynamics_into(model, R, tw, M, bias):
    """M and bias (C + g) into preallocated arrays; closed forms for 2T, 1R2T and 3T."""
    if model.motion == MOTION_3R3T:
        dynamics_terms_into(model, R, tw, M, bias)
    else:
        closed_dynamics_into(model.motion, model.mass, model.com, model.inertia, model.gravity, R, tw, M, bias)


@njit(cache=True)
def closed_dynamics_into(motion, mass, com, inertia, gravity, R, tw, M, bias):
    """The closed forms of :func:`dynamics_into` for 2T, 1R2T and 3T (``motion`` a code).

    Separate from the general form so that a caller's inner loop can call it without the
    general form's allocations in the same function (which cost every call, measured:
    about 0.2 us, a quarter of an RK4 stage)."""
    if motion == MOTION_2T or motion == MOTION_3T:
        d = 2 if motion == MOTION_2T else 3
        for a in range(d):
            for b in range(d):
                M[a, b] = mass if a == b else 0.0
            bias[a] = -mass * gravity[a]
        return
    if motion == MOTION_1R2T:
        rx = R[0, 0] * com[0] + R[0, 1] * com[1]
        ry = R[1, 0] * com[0] + R[1, 1] * com[1]
        w = tw[5]
        M[0, 0], M[0, 1], M[0, 2] = mass, 0.0, -mass * ry
        M[1, 0], M[1, 1], M[1, 2] = 0.0, mass, mass * rx
        M[2, 0], M[2, 1], M[2, 2] = -mass * ry, mass * rx, inertia[2, 2] + mass * (rx * rx + ry * ry)
        bias[0] = -mass * w * w * rx - mass * gravity[0]
        bias[1] = -mass * w * w * ry - mass * gravity[1]
        bias[2] = -mass * (rx * gravity[1] - ry * gravity[0])


@njit(cache=True)
def task_dynamics(model, x, v):
    """M (m, m) and the bias C + g (m,) at an array-form pose x (m,) and twist v (m,)."""
    R = rotation_from_coords(model.motion, x)
    tw = np.zeros(6)
    for j in range(model.idx.shape[0]):
        tw[model.idx[j]] = v[j]
    return dynamics_terms(model, R, tw)
