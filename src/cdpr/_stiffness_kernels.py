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


@njit(cache=True)
def derivative_blocks(model, r, u, L):
    """d a_i / dX (n, m, m) from the cable geometry; see :func:`cdpr.stiffness._derivative_blocks`
    for the formulas (the definition these are tested against)."""
    idx = model.idx
    n = r.shape[0]
    m = idx.shape[0]
    D = np.empty((n, m, m))
    D6 = np.empty((6, 6))
    for i in range(n):
        Pl = np.empty((3, 3))  # (I - u u^T) / L
        for a in range(3):
            for b in range(3):
                Pl[a, b] = ((1.0 if a == b else 0.0) - u[i, a] * u[i, b]) / L[i]
        Sr = skew3(r[i])
        Su = skew3(u[i])
        PlSr = mat3(Pl, Sr)
        SrPl, SuSr, SrPlSr = mat3(Sr, Pl), mat3(Su, Sr), mat3(Sr, PlSr)
        for a in range(3):
            for b in range(3):
                D6[a, b] = -Pl[a, b]
                D6[a, 3 + b] = PlSr[a, b]
                D6[3 + a, b] = -SrPl[a, b]
                D6[3 + a, 3 + b] = SuSr[a, b] + SrPlSr[a, b]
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
    return derivative_blocks(model, r, u, L)


@njit(cache=True)
def stiffness_extremes_at(model, x, t):
    """(lambda_min, lambda_max) of sym(K) at an array-form pose x (m,) and tensions t (n,) N."""
    p, R = frame(model, x)
    r, u, L = cable_geometry(model, p, R)
    K = stiffness_matrix(structure(model, r, u), derivative_blocks(model, r, u, L), model.stiffness, t)
    return sym_eig_extremes(K)
