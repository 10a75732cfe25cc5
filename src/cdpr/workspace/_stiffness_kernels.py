"""Compiled stiffness-feasibility of a pose, and its batches (see :mod:`._kernels` for the layout).

Whether ``lambda_min(sym K) >= sigma`` can be met within the tension limits at a pose, the
least tension cost that meets it (``lbsc-cost``) and the largest reachable smallest
eigenvalue (``max-min-eigenvalue``): at redundancy 0 or 1 from the exact matrix pencil of
the LBSC kernels, at redundancy 2 and more by their log-barrier method.
"""

from __future__ import annotations

import numpy as np
from numba import njit, typeof

from .._address import VEC, AddressCalls
from .._kinematics_kernels import cable_geometry, frame, structure
from .._linalg import lam_min, vec_min, vec_sum
from .._model import BOUND_UNREACHABLE, HAND_OVER, INFEASIBLE, OPTIMAL
from .._stiffness_kernels import affine_symmetric, derivative_blocks
from ..tensions._barrier_kernels import lbsc_barrier
from ..tensions._lbsc_kernels import finite_interval, lbsc_1d, maximise_lam_1d
from ..tensions._problem_kernels import alpha_interval, factor_structure, interval_is_empty, is_singular
from ._kernels import FEASIBLE, NOT_FEASIBLE, gravity_wrench_at


@njit(cache=True)
def max_lam_barrier(S0, Sk, tp, N, tmin, tmax):
    """max lambda_min(S0 + sum a_k Sk) over the tension polytope (r >= 2, finite limits).

    The LBSC interior-point kernel (``lbsc_barrier``) is asked for a bound just above an
    upper bound U of the maximum, so its phase I runs to optimality and returns the
    maximiser: with N orthonormal, ``|alpha| = |t - tp| <= R`` on the polytope, and
    ``lambda_min(S) <= S_aa <= S0_aa + R |(Sk_aa)_k|`` for every a.  Returns (code,
    lambda): OPTIMAL, INFEASIBLE (empty polytope) or HAND_OVER (no convergence).
    """
    n, r = N.shape
    m = S0.shape[0]
    R2 = 0.0
    for i in range(n):
        R2 += max((tmax[i] - tp[i]) ** 2, (tp[i] - tmin[i]) ** 2)
    R = np.sqrt(R2)
    U = np.inf
    for a in range(m):
        s = 0.0
        for k in range(r):
            s += Sk[k, a, a] ** 2
        U = min(U, S0[a, a] + R * np.sqrt(s))
    sigma = U + max(1.0, abs(U)) * 1e-3
    code, alpha, lam, steps = lbsc_barrier(S0, Sk, tp, N, tmin, tmax, np.ones(n), sigma)
    if code == INFEASIBLE:
        return INFEASIBLE, np.nan
    if code == BOUND_UNREACHABLE:
        return OPTIMAL, lam
    return HAND_OVER, np.nan


@njit(cache=True)
def stiffness_problem_at(model, x, offset, use_gravity):
    """(ok, AT, D, tp, N) of the tension problem at pose x for the required wrench (offset
    plus, with ``use_gravity``, the gravity load); ok False at a singular pose."""
    m = model.idx.shape[0]
    p, R = frame(model, x)
    r_, u, L = cable_geometry(model, p, R)
    AT = structure(model, r_, u)
    if not (vec_min(L) > 0.0):
        return False, AT, np.zeros((0, m, m)), np.zeros(0), np.zeros((0, 0))
    w = np.zeros(m)
    if use_gravity:
        gravity_wrench_at(model, R, w)
    for a in range(m):
        w[a] += offset[a]
    tp, N, s = factor_structure(AT, w)
    if is_singular(s):
        return False, AT, np.zeros((0, m, m)), tp, N
    return True, AT, derivative_blocks(model, p, r_, u, L), tp, N


@njit(cache=True)
def stiffness_low_at(model, x, offset, use_gravity, weights, sigma, want_feasible, want_max):
    """Stiffness-feasibility at one pose, degree of redundancy 0 or 1: (code, cost, max
    lambda_min, max code).

    The required wrench is ``offset`` (m,) plus, with ``use_gravity``, the gravity load.
    ``code``: FEASIBLE (tensions within the limits meet the wrench and lambda_min(W sym(K)
    W) >= sigma) or NOT_FEASIBLE; ``cost`` the least sum of tensions (N) meeting sigma (NaN
    unless feasible); ``max lambda_min`` the largest lambda_min within the limits (NaN
    where no tensions meet the wrench), ``max code`` OPTIMAL.  Redundancy 0: the unique
    tensions; 1: the exact pencil interval (``lbsc_1d``) and golden section on the concave
    lambda_min.
    """
    n = model.anchors.shape[0]
    ok, AT, D, tp, N = stiffness_problem_at(model, x, offset, use_gravity)
    if not ok:
        return NOT_FEASIBLE, np.nan, np.nan, OPTIMAL
    tmin, tmax = model.tension_min, model.tension_max
    code = NOT_FEASIBLE
    cost = np.nan
    lam_best = np.nan
    if N.shape[1] == 0:
        inside = True
        for i in range(n):
            tol = 1e-9 * max(1.0, abs(tp[i]))
            if tp[i] < tmin[i] - tol or tp[i] > tmax[i] + tol:
                inside = False
        if inside:
            S0, Sk = affine_symmetric(AT, model.stiffness, D, tp, N, weights)
            lam = lam_min(S0)
            lam_best = lam
            if lam >= sigma:
                code = FEASIBLE
                cost = vec_sum(tp)
        return code, cost, lam_best, OPTIMAL
    slope = vec_sum(N[:, 0])
    if want_feasible:
        # the cost is the sum of tensions (norm sqrt n); ties do not change the least cost
        kc, a, lam = lbsc_1d(AT, D, model.stiffness, tp, N, tmin, tmax, weights, sigma, slope, np.sqrt(n), 0.0)
        if kc == OPTIMAL:
            code = FEASIBLE
            cost = vec_sum(tp) + a * slope
        elif kc == BOUND_UNREACHABLE:
            lam_best = lam
    if want_max:
        lo, hi = alpha_interval(tp, N[:, 0], tmin, tmax)
        if not interval_is_empty(lo, hi):
            hi = max(lo, hi)
            lo, hi = finite_interval(lo, hi)
            S0, Sk = affine_symmetric(AT, model.stiffness, D, tp, N, weights)
            lam_best = maximise_lam_1d(S0, Sk[0], lo, hi)[1]
    return code, cost, lam_best, OPTIMAL


@njit(cache=True)
def stiffness_high_at(model, x, offset, use_gravity, weights, sigma, want_feasible, want_max):
    """:func:`stiffness_low_at` for degree of redundancy >= 2: with finite limits exact LP
    vertices and the log-barrier LMI method (``lbsc_barrier``, :func:`max_lam_barrier`);
    ``code`` and ``max code`` are HAND_OVER where the general path must decide (unbounded
    limits, no convergence)."""
    n = model.anchors.shape[0]
    ok, AT, D, tp, N = stiffness_problem_at(model, x, offset, use_gravity)
    if not ok:
        return NOT_FEASIBLE, np.nan, np.nan, OPTIMAL
    tmin, tmax = model.tension_min, model.tension_max
    for i in range(n):
        if not np.isfinite(tmax[i]):
            return HAND_OVER, np.nan, np.nan, HAND_OVER
    rr = N.shape[1]
    code = NOT_FEASIBLE
    cost = np.nan
    lam_best = np.nan
    max_code = OPTIMAL
    S0, Sk = affine_symmetric(AT, model.stiffness, D, tp, N, weights)
    if want_feasible:
        kc, alpha, lam, steps = lbsc_barrier(S0, Sk, tp, N, tmin, tmax, np.ones(n), sigma)
        if kc == OPTIMAL:
            code = FEASIBLE
            cost = 0.0
            for i in range(n):
                ti = tp[i]
                for k in range(rr):
                    ti += N[i, k] * alpha[k]
                cost += ti
        elif kc == HAND_OVER:
            code = HAND_OVER
    if want_max:
        mc, lam_best = max_lam_barrier(S0, Sk, tp, N, tmin, tmax)
        if mc == HAND_OVER:
            max_code = HAND_OVER
    return code, cost, lam_best, max_code


def _stiffness_batch(at, model, X, offset, use_gravity, weights, sigma, want_feasible, want_max,
                     code, cost, lam, max_code):
    """``at`` (:func:`stiffness_low_at` or :func:`stiffness_high_at`, passed by address) at
    each pose X (N, m), into code (N,) int8, cost (N,), lam (N,) and max_code (N,) int8."""
    for q in range(X.shape[0]):
        c, co, la, mc = at(model, X[q], offset, use_gravity, weights, sigma, want_feasible, want_max)
        code[q] = c
        cost[q] = co
        lam[q] = la
        max_code[q] = mc


def _at_types(model, X, *rest):
    """The argument types of the per-pose kernel inside the batch."""
    return (typeof(model), VEC, *(typeof(a) for a in rest[:6]))


#: :func:`stiffness_low_at` (redundancy 0 or 1) at each pose: ``stiffness_low_batch(model,
#: X, offset, use_gravity, weights, sigma, want_feasible, want_max, code, cost, lam, max_code)``
stiffness_low_batch = AddressCalls(_stiffness_batch, (stiffness_low_at, _at_types), nogil=True)
#: :func:`stiffness_high_at` (redundancy >= 2) at each pose, arguments as
#: :data:`stiffness_low_batch` (kept apart so that a robot of redundancy 1 never compiles
#: the interior-point method)
stiffness_high_batch = AddressCalls(_stiffness_batch, (stiffness_high_at, _at_types), nogil=True)
