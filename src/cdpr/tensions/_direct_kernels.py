"""Compiled one-call routes: a whole tension request from an array-form pose in one call.

Each takes the :class:`~cdpr._model.RobotModel` (the robot's own limits), the pose and the
wrench, builds the tension problem (:mod:`._problem_kernels`) and solves it with the same
kernel the general path uses, returning the problem's arrays too so that the Python face
can report any outcome without computing anything again.  ``HAND_OVER`` means the request
is not one these routes decide (NaN or infinite input, a cable of zero length): the
general path validates it and says what is wrong.

The batch kernels run a route over poses ``X`` (N, m) and wrenches ``W`` (N, m) in one
compiled loop, writing tensions, smallest eigenvalues, residuals and a code per pose:
``OPTIMAL`` where the route's answer is certified (``certify``, and the LBSC bound), else
``HAND_OVER`` (the general path redoes that pose and gives its status and message).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._linalg import all_finite
from .._model import BOUND_TOL, CERT_NOT_FINITE, CERT_OK, HAND_OVER, INFEASIBLE, OPTIMAL, SINGULAR, UNBOUNDED
from .._stiffness_kernels import derivative_blocks_at
from ._lbsc_kernels import lbsc_1d
from ._problem_kernels import (
    alpha_interval,
    certify,
    cost_slope,
    interval_is_empty,
    is_singular,
    pick_alpha,
    problem_at_coords,
)


@njit(cache=True)
def closed_form_tensions(tp, N, tmin, tmax):
    """Pott's closed form ``t = t_p + N alpha`` with ``alpha = N^T t_m`` (r,), ``t_m`` the
    mean of the limits: (t (n,), alpha, whether t is within the limits (1e-9 relative))."""
    n, r = N.shape
    coef = np.zeros(r)
    for k in range(r):
        for i in range(n):
            coef[k] += N[i, k] * 0.5 * (tmin[i] + tmax[i])
    t = np.empty(n)
    scale = 1.0
    for i in range(n):
        t[i] = tp[i]
        for k in range(r):
            t[i] += N[i, k] * coef[k]
        scale = max(scale, abs(t[i]))
    within = True
    for i in range(n):
        if t[i] < tmin[i] - 1e-9 * scale or t[i] > tmax[i] + 1e-9 * scale:
            within = False
    return t, coef, within


@njit(cache=True)
def _usable(model, x, w):
    """(ok, p, R, AT, tp, N, s, code): the problem at x, or the code saying why not."""
    if not (all_finite(x) and all_finite(w)):
        m, n = model.idx.shape[0], model.anchors.shape[0]
        z = np.zeros(n)
        return False, np.zeros(3), np.eye(3), np.zeros((m, n)), z, np.zeros((n, n - m)), np.zeros(m), HAND_OVER
    p, R, AT, tp, N, s, lmin = problem_at_coords(model, x, w)
    if not lmin > 1e-12:
        return False, p, R, AT, tp, N, s, HAND_OVER
    if is_singular(s):
        return False, p, R, AT, tp, N, s, SINGULAR
    return True, p, R, AT, tp, N, s, OPTIMAL


@njit(cache=True)
def lbsc_1d_direct(model, x, w, weights, sigma, cost):
    """LBSC at degree of redundancy 1 from an array-form pose x (m,), wrench w (m,).

    Returns (code, alpha, lambda_min, tensions (n,), p, R, AT, tp, N, s, cert, residual);
    ``code`` as :func:`~._lbsc_kernels.lbsc_1d`, or ``SINGULAR`` / ``HAND_OVER`` (see the
    module); ``cert`` and ``residual`` from :func:`~._problem_kernels.certify` of the tensions.
    """
    ok, p, R, AT, tp, N, s, code = _usable(model, x, w)
    n = model.anchors.shape[0]
    t = np.zeros(n)
    if not ok:
        return code, 0.0, np.nan, t, p, R, AT, tp, N, s, CERT_NOT_FINITE, np.inf
    D = derivative_blocks_at(model, p, R)
    slope, cost_norm = cost_slope(N, cost)
    code, a, lam = lbsc_1d(AT, D, model.stiffness, tp, N, model.tension_min, model.tension_max,
                           weights, sigma, slope, cost_norm, 0.0)
    for i in range(n):
        t[i] = min(max(tp[i] + a * N[i, 0], model.tension_min[i]), model.tension_max[i])
    cert, res, _ = certify(AT, t, w, model.tension_min, model.tension_max)
    return code, a, lam, t, p, R, AT, tp, N, s, cert, res


@njit(cache=True)
def closed_form_direct(model, x, w):
    """Pott's closed form from an array-form pose x (m,), wrench w (m,).

    Returns (code, tensions (n,), alpha (r,), p, R, AT, tp, N, s, cert, residual):
    ``OPTIMAL`` within the limits, ``INFEASIBLE`` outside them, or ``SINGULAR`` /
    ``HAND_OVER`` (see the module); ``cert`` and ``residual`` from
    :func:`~._problem_kernels.certify`.
    """
    ok, p, R, AT, tp, N, s, code = _usable(model, x, w)
    if not ok:
        n = model.anchors.shape[0]
        return code, np.zeros(n), np.zeros(N.shape[1]), p, R, AT, tp, N, s, CERT_NOT_FINITE, np.inf
    t, alpha, within = closed_form_tensions(tp, N, model.tension_min, model.tension_max)
    cert, res, _ = certify(AT, t, w, model.tension_min, model.tension_max)
    return (OPTIMAL if within else INFEASIBLE), t, alpha, p, R, AT, tp, N, s, cert, res


@njit(cache=True)
def lp_1d_direct(model, x, w, cost):
    """Least-cost tensions at degree of redundancy 1 from an array-form pose x (m,), wrench w (m,).

    Returns (code, alpha, tensions (n,), p, R, AT, tp, N, s, cert, residual): ``OPTIMAL``,
    ``INFEASIBLE`` (no alpha keeps the tensions within the limits), ``UNBOUNDED``, or
    ``SINGULAR`` / ``HAND_OVER`` (see the module).
    """
    ok, p, R, AT, tp, N, s, code = _usable(model, x, w)
    n = model.anchors.shape[0]
    t = np.zeros(n)
    if not ok:
        return code, 0.0, t, p, R, AT, tp, N, s, CERT_NOT_FINITE, np.inf
    lo, hi = alpha_interval(tp, N[:, 0], model.tension_min, model.tension_max)
    if interval_is_empty(lo, hi):
        return INFEASIBLE, 0.0, t, p, R, AT, tp, N, s, CERT_NOT_FINITE, np.inf
    slope, cost_norm = cost_slope(N, cost)
    a, bounded = pick_alpha(lo, max(lo, hi), slope, cost_norm, 0.0)  # ties: the least-norm optimum
    if not bounded:
        return UNBOUNDED, 0.0, t, p, R, AT, tp, N, s, CERT_NOT_FINITE, np.inf
    for i in range(n):
        t[i] = min(max(tp[i] + a * N[i, 0], model.tension_min[i]), model.tension_max[i])
    cert, res, _ = certify(AT, t, w, model.tension_min, model.tension_max)
    return OPTIMAL, a, t, p, R, AT, tp, N, s, cert, res


@njit(cache=True)
def lp_1d_batch(model, X, W, cost, T, lam, res, codes):
    """:func:`lp_1d_direct` over poses X (N, m) and wrenches W (N, m) (see the module)."""
    for k in range(X.shape[0]):
        code, a, t, p, R, AT, tp, N, s, cert, r = lp_1d_direct(model, X[k], W[k], cost)
        codes[k] = OPTIMAL if code == OPTIMAL and cert == CERT_OK else HAND_OVER
        T[k] = t
        lam[k] = np.nan
        res[k] = r


@njit(cache=True)
def lbsc_1d_batch(model, X, W, weights, sigma, cost, T, lam, res, codes):
    """:func:`lbsc_1d_direct` over poses X (N, m) and wrenches W (N, m) (see the module)."""
    for k in range(X.shape[0]):
        code, a, lk, t, p, R, AT, tp, N, s, cert, r = lbsc_1d_direct(model, X[k], W[k], weights, sigma, cost)
        good = code == OPTIMAL and cert == CERT_OK and lk >= sigma - BOUND_TOL * max(1.0, abs(sigma))
        codes[k] = OPTIMAL if good else HAND_OVER
        T[k] = t
        lam[k] = lk
        res[k] = r


@njit(cache=True)
def closed_form_batch(model, X, W, T, lam, res, codes):
    """:func:`closed_form_direct` over poses X (N, m) and wrenches W (N, m) (see the module)."""
    for k in range(X.shape[0]):
        code, t, alpha, p, R, AT, tp, N, s, cert, r = closed_form_direct(model, X[k], W[k])
        codes[k] = OPTIMAL if code == OPTIMAL and cert == CERT_OK else HAND_OVER
        T[k] = t
        lam[k] = np.nan
        res[k] = r


@njit(cache=True)
def lbsc_1d_packed(model, x, w, weights, sigma, cost):
    """:func:`lbsc_1d_direct` with its arrays packed into one: (code, alpha, lambda_min, cert,
    residual, packed).  Python boxes one array instead of seven (about 1.3 us each), and
    :func:`unpack_1d` and :func:`unpack_1d_problem` view the parts: ``packed`` is
    ``[t (n), tp (n), N (n), alpha (1), p (3), R (9), AT (m n), s (m)]``, R and AT in C order."""
    code, a, lam, t, p, R, AT, tp, N, s, cert, res = lbsc_1d_direct(model, x, w, weights, sigma, cost)
    n, m = t.shape[0], AT.shape[0]
    out = np.empty(3 * n + 13 + m * n + m)
    for i in range(n):
        out[i] = t[i]
        out[n + i] = tp[i]
        out[2 * n + i] = N[i, 0]
    k = 3 * n
    out[k] = a
    for i in range(3):
        out[k + 1 + i] = p[i]
        for j in range(3):
            out[k + 4 + 3 * i + j] = R[i, j]
    k += 13
    for i in range(m):
        for j in range(n):
            out[k + i * n + j] = AT[i, j]
        out[k + m * n + i] = s[i]
    return code, a, lam, cert, res, out


def unpack_1d(packed: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Views (t (n,), tp (n,), N (n, 1), alpha (1,)) of :func:`lbsc_1d_packed`'s ``packed``
    array (no copies): what a certified result carries."""
    return packed[:n], packed[n:2 * n], packed[2 * n:3 * n].reshape(n, 1), packed[3 * n:3 * n + 1]


def unpack_1d_problem(packed: np.ndarray, n: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Views (p (3,), R (3, 3), AT (m, n), s (m,)) of :func:`lbsc_1d_packed`'s ``packed``
    array (no copies): the rest of the problem, for the outcomes that need it."""
    k = 3 * n + 13
    return (packed[3 * n + 1:3 * n + 4], packed[3 * n + 4:k].reshape(3, 3), packed[k:k + m * n].reshape(m, n),
            packed[k + m * n:])
