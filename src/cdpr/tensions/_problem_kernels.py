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


#: the least-cost optimum is not unique when the cost's component along the null space is at
#: most this fraction of the cost's norm (rounding level): every alpha of the interval is optimal
TIE_TOL = 1e-12


@njit(cache=True)
def pick_alpha(lo, hi, slope, cost_norm, aref):
    """Minimiser of ``slope * alpha`` over [lo, hi] closest to ``aref``: (alpha, bounded).

    ``cost_norm`` the 2-norm of the cost on tensions (``slope`` is its component along the
    unit null-space direction).  When ``|slope| <= TIE_TOL * cost_norm`` every alpha of the
    interval is optimal (the optimum is not unique) and the one closest to ``aref`` is taken
    (docs/conventions.md, "Continuous tensions"); otherwise the end the cost favours.
    ``bounded`` is False when that end is infinite."""
    if abs(slope) <= TIE_TOL * cost_norm:
        return min(max(aref, lo), hi), True
    a = lo if slope > 0 else hi
    return a, np.isfinite(a)


@njit(cache=True)
def cost_slope(N, cost):
    """(slope, norm) of the cost (n,) on tensions: its derivative along the null-space
    direction ``N[:, 0]`` and its 2-norm (for the tie test of :func:`pick_alpha`)."""
    slope, sq = 0.0, 0.0
    for i in range(N.shape[0]):
        slope += N[i, 0] * cost[i]
        sq += cost[i] * cost[i]
    return slope, np.sqrt(sq)


@njit(cache=True)
def step_limits(tmin, tmax, prev, max_step):
    """The limits (n,) each within ``max_step`` N of the previous tensions ``prev`` (n,):
    ``max(tmin, prev - max_step)`` and ``min(tmax, prev + max_step)`` (the tension-step bound)."""
    n = tmin.shape[0]
    lo, hi = np.empty(n), np.empty(n)
    for i in range(n):
        lo[i] = max(tmin[i], prev[i] - max_step)
        hi[i] = min(tmax[i], prev[i] + max_step)
    return lo, hi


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
