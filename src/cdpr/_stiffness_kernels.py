"""Compiled Cartesian stiffness at one pose (physical sign ``K = -dw/dX``, docs/conventions.md).

The batched functions of :mod:`cdpr.stiffness` are the definition (themselves tested
against finite differences of the elastic wrench); ``tests/test_kernels.py`` binds these
to them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._kinematics_kernels import cable_geometry, frame, structure
from ._linalg import mat3, skew3, sym_eig_extremes
from ._pulley_kernels import pulley_cable_point, pulley_unit_derivative


@njit(cache=True)
def unit_derivative_into(model, i, p, r, u, L, DB):
    """du_i/dB_i (3, 3) of cable i, 1/m, written into DB, from the geometry of
    :func:`cdpr._kinematics_kernels.cable_geometry_into` at the frame position p: a point
    anchor ``-(I - u u^T) / l`` (l the free length), a pulley the wheel's form
    (:func:`cdpr._pulley_kernels.pulley_unit_derivative`)."""
    r_i = model.pulley_radii[i]
    if r_i > 0.0:
        h, rho, e0, e1, e2, free, cb, sb, _, _, u0, u1, u2, code = pulley_cable_point(
            i, model.anchors, model.pulley_axes, model.pulley_references, model.pulley_radii, model.length_offsets,
            p[0] + r[i, 0], p[1] + r[i, 1], p[2] + r[i, 2])
        a = model.pulley_axes
        pulley_unit_derivative(r_i, h, rho, e0, e1, e2, free, cb, sb, u0, u1, u2, code, a[i, 0], a[i, 1], a[i, 2], DB)
        return
    free = L[i] - model.length_offsets[i]
    for a in range(3):
        for b in range(3):
            DB[a, b] = (u[i, a] * u[i, b] - (1.0 if a == b else 0.0)) / free


@njit(cache=True)
def derivative_blocks(model, p, r, u, L):
    """d a_i / dX (n, m, m) from the cable geometry at the frame position p; see
    :func:`cdpr.stiffness._derivative_blocks` for the formulas (the definition these are
    tested against): with ``D_B = du/dB`` (:func:`unit_derivative_into`), ``du/dp = D_B``,
    ``du/dtheta = -D_B [r]x``, ``d(r x u)/dp = [r]x D_B``, ``d(r x u)/dtheta = [u]x [r]x -
    [r]x D_B [r]x``."""
    idx = model.idx
    n = r.shape[0]
    m = idx.shape[0]
    D = np.empty((n, m, m))
    D6 = np.empty((6, 6))
    DB = np.empty((3, 3))
    for i in range(n):
        unit_derivative_into(model, i, p, r, u, L, DB)
        Sr = skew3(r[i])
        Su = skew3(u[i])
        DBSr = mat3(DB, Sr)
        SrDB, SuSr, SrDBSr = mat3(Sr, DB), mat3(Su, Sr), mat3(Sr, DBSr)
        for a in range(3):
            for b in range(3):
                D6[a, b] = DB[a, b]
                D6[a, 3 + b] = -DBSr[a, b]
                D6[3 + a, b] = SrDB[a, b]
                D6[3 + a, 3 + b] = SuSr[a, b] - SrDBSr[a, b]
        for a in range(m):
            for b in range(m):
                D[i, a, b] = D6[idx[a], idx[b]]
    return D


@njit(cache=True)
def stiffness_matrix(AT, D, k, t):
    """K = A^T diag(k) A - sum_i t_i D_i (m, m) at one pose (physical sign, paper eqs. 16-18)."""
    m, n = AT.shape
    K = np.zeros((m, m))
    for i in range(n):
        for a in range(m):
            for b in range(m):
                K[a, b] += k[i] * AT[a, i] * AT[b, i] - t[i] * D[i, a, b]
    return K


@njit(cache=True)
def affine_symmetric(AT, k, D, tp, N, weights):
    """Symmetric parts of the weighted affine stiffness ``W sym(K(alpha)) W`` for tensions
    ``t = tp + N alpha`` (paper eqs. 20-21): S0 (m, m), Sk (r, m, m)."""
    m, n = AT.shape
    r = N.shape[1]
    K0 = np.zeros((m, m))
    Kk = np.zeros((r, m, m))
    for i in range(n):
        for a in range(m):
            for b in range(m):
                K0[a, b] += k[i] * AT[a, i] * AT[b, i] - tp[i] * D[i, a, b]
                for j in range(r):
                    Kk[j, a, b] -= N[i, j] * D[i, a, b]
    S0 = np.empty((m, m))
    Sk = np.empty((r, m, m))
    for a in range(m):
        for b in range(m):
            wab = weights[a] * weights[b]
            S0[a, b] = 0.5 * wab * (K0[a, b] + K0[b, a])
            for j in range(r):
                Sk[j, a, b] = 0.5 * wab * (Kk[j, a, b] + Kk[j, b, a])
    return S0, Sk


@njit(cache=True)
def derivative_blocks_at(model, p, R):
    """d a_i / dX (n, m, m) at the frame (p (3,), R (3, 3))."""
    r, u, L = cable_geometry(model, p, R)
    return derivative_blocks(model, p, r, u, L)


@njit(cache=True)
def stiffness_extremes_at(model, x, t):
    """(lambda_min, lambda_max) of sym(K) at an array-form pose x (m,) and tensions t (n,) N."""
    p, R = frame(model, x)
    r, u, L = cable_geometry(model, p, R)
    K = stiffness_matrix(structure(model, r, u), derivative_blocks(model, p, r, u, L), model.stiffness, t)
    return sym_eig_extremes(K)
