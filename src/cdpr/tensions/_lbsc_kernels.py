"""Compiled LBSC at degree of redundancy 1 (docs/conventions.md: the LBSC reading of eq. 25).

``S(alpha) - sigma I = (S0 - sigma I) + alpha S1`` is positive semidefinite on an interval
of alpha whose ends are real generalised eigenvalues of the matrix pencil; intersected
with the tension interval, the cheaper end is the optimum.  When the bound is out of
reach, the concave ``lambda_min`` is maximised over the tension interval.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._linalg import (
    abs_max,
    add_scaled,
    det3,
    lam_min,
    minus_identity,
    pencil_at,
    solve_columns,
    sort_small,
    sym_eigvals,
)
from .._model import BOUND_UNREACHABLE, INFEASIBLE, OPTIMAL, UNBOUNDED
from .._stiffness_kernels import affine_symmetric
from ._problem_kernels import alpha_interval, interval_is_empty, pick_alpha


@njit(cache=True)
def _mixeddet3(A, B):
    """Sum of det(A with column j taken from B) over j: the alpha coefficient of det(A + alpha B)."""
    total = 0.0
    M = np.empty((3, 3))
    for j in range(3):
        for i in range(3):
            for q in range(3):
                M[i, q] = B[i, q] if q == j else A[i, q]
        total += det3(M)
    return total


@njit(cache=True)
def pencil_roots3(A, B):
    """Real roots of det(A + alpha B) for 3x3 matrices (the pencil's real eigenvalues).

    The determinant is the cubic det(A) + c1 alpha + c2 alpha^2 + det(B) alpha^3; its real
    roots come from the trigonometric or Cardano formula (both branches near a double
    root) and are polished by Newton's method on the cubic.
    """
    c0, c1, c2, c3 = det3(A), _mixeddet3(A, B), _mixeddet3(B, A), det3(B)
    big = max(abs(c0), abs(c1), abs(c2), abs(c3))
    out = np.empty(6)
    k = 0
    if big == 0.0:
        return out[:0]
    if abs(c3) > 1e-13 * big:
        b, c, d = c2 / c3, c1 / c3, c0 / c3
        p = c - b * b / 3.0
        q = 2.0 * b ** 3 / 27.0 - b * c / 3.0 + d
        disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
        shift = -b / 3.0
        near = abs(disc) <= 1e-10 * max((q / 2.0) ** 2, abs(p / 3.0) ** 3, 1e-300)
        if disc > 0.0 or near:
            sd = np.sqrt(max(disc, 0.0))
            u = np.cbrt(-q / 2.0 + sd)
            v = np.cbrt(-q / 2.0 - sd)
            out[k] = u + v + shift
            k += 1
            if near:
                out[k] = -0.5 * (u + v) + shift
                k += 1
        if disc <= 0.0 or near:
            if p < 0.0:
                m2 = 2.0 * np.sqrt(-p / 3.0)
                arg = min(1.0, max(-1.0, 3.0 * q / (p * m2)))
                th = np.arccos(arg) / 3.0
                for j in range(3):
                    out[k] = m2 * np.cos(th - 2.0 * np.pi * j / 3.0) + shift
                    k += 1
            else:
                out[k] = shift
                k += 1
    elif abs(c2) > 1e-13 * big:
        disc = c1 * c1 - 4.0 * c2 * c0
        if disc >= 0.0:
            sq = np.sqrt(disc)
            qq = -0.5 * (c1 + (sq if c1 >= 0.0 else -sq))
            out[k] = qq / c2
            k += 1
            if qq != 0.0:
                out[k] = c0 / qq
                k += 1
    elif abs(c1) > 1e-13 * big:
        out[k] = -c0 / c1
        k += 1
    for j in range(k):  # Newton polish on the cubic
        x = out[j]
        for _ in range(3):
            f = ((c3 * x + c2) * x + c1) * x + c0
            df = (3.0 * c3 * x + 2.0 * c2) * x + c1
            if df == 0.0:
                break
            x -= f / df
        out[j] = x
    return out[:k]


@njit(cache=True)
def _interval_from_candidates(A, B, cand, tol):
    """The PSD interval of A + alpha B given candidate ends (sorted inside); see psd_interval_1d."""
    if cand.shape[0] == 0:
        if lam_min(A) >= -tol:
            return -np.inf, np.inf
        return np.inf, -np.inf
    c = sort_small(cand)
    k = c.shape[0]
    pad = 1.0 + abs_max(c)
    first, last = -1, -1
    for j in range(k + 1):
        if j == 0:
            probe = c[0] - pad
        elif j == k:
            probe = c[k - 1] + pad
        else:
            probe = 0.5 * (c[j - 1] + c[j])
        if lam_min(pencil_at(A, B, probe)) >= -tol:
            if first < 0:
                first = j
            last = j
    if first < 0:
        for j in range(k):
            if lam_min(pencil_at(A, B, c[j])) >= -tol:
                return c[j], c[j]
        return np.inf, -np.inf
    lo = -np.inf if first == 0 else c[first - 1]
    hi = np.inf if last == k else c[last]
    return lo, hi


@njit(cache=True)
def _interval_by_bisection(A, B, tol, scale):
    """The PSD interval of A + alpha B for a singular pencil (det(A + alpha B) = 0 for
    every alpha): lambda_min is concave in alpha, so its maximiser on a wide bracket is
    inside the interval when the interval is not empty, and bisection finds each end (an
    end still inside at the bracket's edge, 1e6 (1 + scale) away, is infinite).  Membership
    allows for the rounding of lambda_min at large alpha: ``>= -(tol + 1e-13 |alpha| scale)``."""
    R = 1e6 * (1.0 + scale)
    best, fbest = maximise_lam_1d(A, B, -R, R)
    if fbest < -(tol + 1e-13 * abs(best) * scale):
        return np.inf, -np.inf
    ends = np.empty(2)
    for side in range(2):
        edge = -R if side == 0 else R
        if lam_min(pencil_at(A, B, edge)) >= -(tol + 1e-13 * R * scale):
            ends[side] = -np.inf if side == 0 else np.inf
            continue
        inside, outside = best, edge
        for _ in range(200):
            mid = 0.5 * (inside + outside)
            if mid == inside or mid == outside:
                break
            if lam_min(pencil_at(A, B, mid)) >= -(tol + 1e-13 * abs(mid) * scale):
                inside = mid
            else:
                outside = mid
        ends[side] = inside
    return ends[0], ends[1]


@njit(cache=True)
def psd_interval_1d(A, B, tol):
    """{alpha : A + alpha B >= -tol I} for symmetric A, B: (lo, hi), lo > hi when empty.

    The ends are where ``det(A + alpha B) = 0``, the pencil's real generalised
    eigenvalues: for 3x3 the real roots of the determinant's cubic (checked: an end must
    make lambda_min vanish, else the general route is taken); otherwise, with a shift mu
    at which ``A + mu B`` is invertible, ``alpha = mu - 1/nu`` for the non-zero
    eigenvalues nu of ``(A + mu B)^-1 B``.  The feasible set is an interval (lambda_min
    is concave in alpha); probes between consecutive candidates find it.  A singular
    pencil (no shift makes ``A + mu B`` invertible: a null vector common to A and B) has
    no such ends: bisection finds them (:func:`_interval_by_bisection`).
    """
    m = A.shape[0]
    scale = max(1.0, abs_max(A), abs_max(B))
    mu = 0.0
    regular = False
    for trial in range(8):
        least = np.inf
        for e in sym_eigvals(pencil_at(A, B, mu)):
            least = min(least, abs(e))
        if least > 1e-10 * scale:
            regular = True
            break
        mu = 0.37 * (trial + 1) * scale / max(abs_max(B), 1e-300)
    if not regular:  # A + mu B singular at every shift tried: a singular pencil, its ends are no eigenvalues
        return _interval_by_bisection(A, B, tol, scale)
    if m == 3:
        lo, hi = _interval_from_candidates(A, B, pencil_roots3(A, B), tol)
        ok = True
        for e in (lo, hi):
            if np.isfinite(e) and abs(lam_min(pencil_at(A, B, e))) > 1e-8 * scale * (1.0 + abs(e)):
                ok = False
        if ok:
            return lo, hi
    ok, X = solve_columns(pencil_at(A, B, mu), B)
    if not ok:
        return _interval_by_bisection(A, B, tol, scale)
    nu = np.linalg.eigvals(X.astype(np.complex128))
    cand = np.empty(m)
    k = 0
    for v in nu:
        if abs(v) > 1e-13 and abs(v.imag) <= 1e-9 * max(1.0, abs(v)):
            cand[k] = mu - 1.0 / v.real
            k += 1
    return _interval_from_candidates(A, B, cand[:k], tol)


@njit(cache=True)
def maximise_lam_1d(S0, S1, lo, hi):
    """Maximiser of the concave lambda_min(S0 + a S1) on [lo, hi] (golden section)."""
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    a, b = lo, hi
    c = b - g * (b - a)
    d = a + g * (b - a)
    fc, fd = lam_min(pencil_at(S0, S1, c)), lam_min(pencil_at(S0, S1, d))
    tol = 1e-13 * max(1.0, abs(lo), abs(hi))
    for _ in range(200):
        if b - a <= tol:
            break
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = lam_min(pencil_at(S0, S1, c))
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = lam_min(pencil_at(S0, S1, d))
    best = 0.5 * (a + b)
    fbest = lam_min(pencil_at(S0, S1, best))
    for e in (lo, hi):
        fe = lam_min(pencil_at(S0, S1, e))
        if fe > fbest:
            best, fbest = e, fe
    return best, fbest


@njit(cache=True)
def lbsc_1d(AT, D, k, tp, N, tmin, tmax, weights, sigma, slope, cost_norm, aref):
    """LBSC for degree of redundancy 1, end to end (exact: tension interval and matrix pencil).

    ``AT`` (m, n), ``D`` (n, m, m) the derivative blocks, ``k`` (n,) N/m, ``tp`` (n,),
    ``N`` (n, 1), limits (n,) N, ``weights`` (m,), ``sigma`` the bound, ``slope`` the cost's
    derivative along N, ``cost_norm`` the cost's 2-norm and ``aref`` the alpha of the
    tie-break's reference (:func:`~._problem_kernels.pick_alpha`: where the cost is flat
    along N, the feasible alpha closest to ``aref``).  Returns (code, alpha, lambda_min): ``OPTIMAL``;
    ``BOUND_UNREACHABLE`` (alpha maximises lambda_min within the limits); ``INFEASIBLE``
    (the wrench is out of reach); ``UNBOUNDED``.
    """
    lo_t, hi_t = alpha_interval(tp, N[:, 0], tmin, tmax)
    if interval_is_empty(lo_t, hi_t):
        return INFEASIBLE, 0.0, np.nan
    hi_t = max(lo_t, hi_t)
    S0, Sk = affine_symmetric(AT, k, D, tp, N, weights)
    S1 = Sk[0]
    a_lp, ok = pick_alpha(lo_t, hi_t, slope, cost_norm, aref)
    if ok:
        lam = lam_min(pencil_at(S0, S1, a_lp))
        if lam >= sigma:
            return OPTIMAL, a_lp, lam
    A = minus_identity(S0, sigma)
    scale = max(1.0, abs_max(A), abs_max(S1))
    lo_k, hi_k = psd_interval_1d(A, S1, 1e-10 * scale)
    lo, hi = max(lo_t, lo_k), min(hi_t, hi_k)
    if not interval_is_empty(lo, hi):
        hi = max(lo, hi)
        a, ok = pick_alpha(lo, hi, slope, cost_norm, aref)
        if not ok:
            return UNBOUNDED, 0.0, np.nan
        return OPTIMAL, a, lam_min(pencil_at(S0, S1, a))
    lo_t, hi_t = finite_interval(lo_t, hi_t)
    a, lam = maximise_lam_1d(S0, S1, lo_t, hi_t)
    return BOUND_UNREACHABLE, a, lam


@njit(cache=True)
def finite_interval(lo, hi):
    """A finite stand-in for an unbounded interval of alpha (for the maximiser of
    lambda_min): an infinite end is put 1e6 (1 + |finite end|) from the other end."""
    if np.isfinite(lo) and np.isfinite(hi):
        return lo, hi
    ref = 0.0
    if np.isfinite(lo):
        ref = abs(lo)
    if np.isfinite(hi):
        ref = max(ref, abs(hi))
    span = 1e6 * (1.0 + ref)
    if not np.isfinite(lo) and not np.isfinite(hi):
        return -span, span
    if not np.isfinite(lo):
        return hi - span, hi
    return lo, lo + span


@njit(cache=True)
def lam_min_affine(S0, Sk, a):
    """lambda_min(S0 + sum_k a_k Sk[k])."""
    S = S0.copy()
    for k in range(Sk.shape[0]):
        add_scaled(S, a[k], Sk[k])
    return lam_min(S)
