"""Compiled pieces of the tension problem at one pose (paper eqs. 7-8).

``A^T t = w`` is solved as ``t = t_p + N alpha``: the minimum-norm particular solution and
an orthonormal null-space basis from one SVD; then, for one null-space direction, the
interval of alpha that keeps every tension within its limits.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kinematics_kernels import cable_geometry, frame, structure
from .._linalg import vec_min
from .._model import CERT_LIMITS, CERT_NOT_FINITE, CERT_OK, CERT_RESIDUAL, RANK_TOL


@njit(cache=True)
def factor_structure(AT, w):
    """SVD of A^T (m, n): minimum-norm particular solution tp (n,), null-space basis N
    (n, n - m), singular values s (m,) (directions below RANK_TOL * s[0] are dropped)."""
    m, n = AT.shape
    U, s, Vt = np.linalg.svd(AT)
    tp = np.zeros(n)
    cut = RANK_TOL * max(s[0], 1e-300)
    for k in range(m):
        if s[k] <= cut:  # rank-deficient: the pseudo-inverse drops these directions
            continue
        ck = 0.0
        for j in range(m):
            ck += U[j, k] * w[j]
        ck /= s[k]
        for i in range(n):
            tp[i] += Vt[k, i] * ck
    N = np.empty((n, n - m))  # the last n - m rows of Vt, as columns
    for i in range(n):
        for k in range(n - m):
            N[i, k] = Vt[m + k, i]
    return tp, N, s


@njit(cache=True)
def is_singular(s):
    """True when the singular values s (m,) say the structure matrix is rank-deficient."""
    return s[s.shape[0] - 1] <= RANK_TOL * max(s[0], 1e-300)


@njit(cache=True)
def problem_at_frame(model, p, R, w):
    """(AT, tp, N, s, shortest cable length) at the frame (p (3,), R (3, 3)) for wrench w (m,).

    A cable of zero length has no direction: then nothing is factored (tp, N, s zero) and
    the caller, seeing the length, says so."""
    r, u, L = cable_geometry(model, p, R)
    AT = structure(model, r, u)
    lmin = vec_min(L)
    if not lmin > 1e-12:
        m, n = AT.shape
        return AT, np.zeros(n), np.zeros((n, n - m)), np.zeros(m), lmin
    tp, N, s = factor_structure(AT, w)
    return AT, tp, N, s, lmin


@njit(cache=True)
def problem_at_coords(model, x, w):
    """(p, R, AT, tp, N, s, shortest cable length) at an array-form pose x (m,)."""
    p, R = frame(model, x)
    AT, tp, N, s, lmin = problem_at_frame(model, p, R, w)
    return p, R, AT, tp, N, s, lmin


@njit(cache=True)
def alpha_interval(tp, Nv, tmin, tmax):
    """For one null-space direction Nv (n,): the interval (lo, hi) of alpha keeping
    ``tp + alpha Nv`` within [tmin, tmax]; empty (see :func:`interval_is_empty`) when no
    alpha does (also when a cable that Nv does not move is out of its limits)."""
    lo, hi = -np.inf, np.inf
    for i in range(tp.shape[0]):
        a, b = tmin[i] - tp[i], tmax[i] - tp[i]
        if Nv[i] > 1e-14:
            lo = max(lo, a / Nv[i])
            hi = min(hi, b / Nv[i])
        elif Nv[i] < -1e-14:
            lo = max(lo, b / Nv[i])
            hi = min(hi, a / Nv[i])
        elif a > 1e-9 * max(1.0, abs(tmin[i])) or b < -1e-9 * max(1.0, abs(tmax[i])):
            return np.inf, -np.inf
    return lo, hi


@njit(cache=True)
def interval_is_empty(lo, hi):
    """True when [lo, hi] is empty, allowing rounding (1e-12 relative) for finite ends.

    An interval with an infinite end and lo > hi (e.g. (inf, -inf)) is empty; a NaN end
    makes it empty too (nothing is known to be feasible)."""
    if not (lo <= hi):
        if np.isfinite(lo) and np.isfinite(hi):
            return lo - hi > 1e-12 * max(1.0, abs(lo), abs(hi))
        return True
    return False


@njit(cache=True)
def pick_alpha(lo, hi, slope):
    """Minimiser of ``slope * alpha`` over [lo, hi]: (alpha, bounded).  A zero slope takes
    the lower end (or the upper, or 0 when both are infinite); ``bounded`` is False when
    the minimum is at an infinite end."""
    if abs(slope) <= 1e-14:
        if np.isfinite(lo):
            return lo, True
        return (hi if np.isfinite(hi) else 0.0), True
    a = lo if slope > 0 else hi
    return a, np.isfinite(a)


@njit(cache=True)
def certify(AT, t, w, tmin, tmax):
    """Whether tensions t (n,) answer ``A^T t = w`` within the limits: (code, residual, tolerance).

    ``code``: ``CERT_OK``; ``CERT_NOT_FINITE`` (a NaN or infinite tension);
    ``CERT_LIMITS`` (a tension outside its limits by more than 1e-9 of the limit, or of
    1 N); ``CERT_RESIDUAL`` (``|A^T t - w|`` above 1e-8 max(1, |w|) max(1, |A^T|_F): relative
    to the wrench and the structure matrix, never to the tensions, so that tensions too
    large for double precision to balance the wrench are not passed).
    """
    m, n = AT.shape
    for i in range(n):
        if not np.isfinite(t[i]):
            return CERT_NOT_FINITE, np.inf, 0.0
    for i in range(n):
        if t[i] < tmin[i] - 1e-9 * max(1.0, abs(tmin[i])):
            return CERT_LIMITS, wrench_residual(AT, t, w), 0.0
        if np.isfinite(tmax[i]) and t[i] > tmax[i] + 1e-9 * max(1.0, abs(tmax[i])):
            return CERT_LIMITS, wrench_residual(AT, t, w), 0.0
    wn, an = 0.0, 0.0
    for j in range(m):
        wn += w[j] * w[j]
        for i in range(n):
            an += AT[j, i] * AT[j, i]
    tol = 1e-8 * max(1.0, np.sqrt(wn)) * max(1.0, np.sqrt(an))
    res = wrench_residual(AT, t, w)
    if not res <= tol:
        return CERT_RESIDUAL, res, tol
    return CERT_OK, res, tol


@njit(cache=True)
def wrench_residual(AT, t, w):
    """|A^T t - w| (N, N m)."""
    m, n = AT.shape
    resid = 0.0
    for j in range(m):
        e = -w[j]
        for i in range(n):
            e += AT[j, i] * t[i]
        resid += e * e
    return np.sqrt(resid)
