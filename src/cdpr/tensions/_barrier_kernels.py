"""Compiled LBSC for degree of redundancy r >= 2: a log-barrier interior-point method.

The linear matrix inequality ``S0 + sum_k alpha_k Sk - sigma I >= 0`` with the tension
limits as linear inequalities, started from the tension polytope's vertices (exact
enumeration, :mod:`._lp_kernels`).  Used for finite limits and few vertices; Clarabel
takes over when this hands over.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._linalg import (
    abs_max,
    add_scaled,
    chol_inverse,
    cholesky,
    copy_block,
    copy_segment,
    minus_identity,
    solve_small,
    vec_axpy,
)
from .._model import BOUND_UNREACHABLE, HAND_OVER, INFEASIBLE, OPTIMAL, SOLVER_ERROR
from ._lbsc_kernels import lam_min_affine
from ._lp_kernels import lp_vertices


@njit(cache=True)
def _barrier_value(F0, Fj, G, h, z):
    """Log barrier of {z : G z < h, F0 + sum z_j Fj > 0} at z: (ok, value); ok False outside."""
    val = 0.0
    for i in range(G.shape[0]):
        s = h[i]
        for j in range(z.shape[0]):
            s -= G[i, j] * z[j]
        if not s > 0.0:
            return False, np.inf
        val -= np.log(s)
    F = F0.copy()
    for j in range(z.shape[0]):
        add_scaled(F, z[j], Fj[j])
    ok, L = cholesky(F)
    if not ok:
        return False, np.inf
    for a in range(F0.shape[0]):
        val -= 2.0 * np.log(L[a, a])
    return True, val


@njit(cache=True)
def _barrier(F0, Fj, G, h, z):
    """Log barrier of {z : G z < h, F0 + sum z_j Fj > 0}: (ok, value, gradient, Hessian).

    (Two functions, value only and with derivatives, rather than a flag: a literal flag
    would compile this twice.)"""
    d = z.shape[0]
    m = F0.shape[0]
    g = np.zeros(d)
    H = np.zeros((d, d))
    val = 0.0
    for i in range(G.shape[0]):
        s = h[i]
        for j in range(d):
            s -= G[i, j] * z[j]
        if not s > 0.0:
            return False, np.inf, g, H
        val -= np.log(s)
        for j in range(d):
            g[j] += G[i, j] / s
            for k in range(d):
                H[j, k] += G[i, j] * G[i, k] / (s * s)
    F = F0.copy()
    for j in range(d):
        add_scaled(F, z[j], Fj[j])
    ok, L = cholesky(F)
    if not ok:
        return False, np.inf, g, H
    for a in range(m):
        val -= 2.0 * np.log(L[a, a])
    Finv = chol_inverse(L)
    B = np.zeros((d, m, m))
    for j in range(d):
        for a in range(m):
            for b in range(m):
                acc = 0.0
                for q in range(m):
                    acc += Finv[a, q] * Fj[j, q, b]
                B[j, a, b] = acc
        tr = 0.0
        for a in range(m):
            tr += B[j, a, a]
        g[j] -= tr
    for j in range(d):
        for k in range(j, d):
            tr = 0.0
            for a in range(m):
                for b in range(m):
                    tr += B[j, a, b] * B[k, b, a]
            H[j, k] += tr
            if k != j:
                H[k, j] += tr
    return True, val, g, H


#: Newton steps allowed to centre for one t (a first centring far from the path may take ~100)
CENTRING_STEPS = 200


@njit(cache=True)
def barrier_lmi(c, F0, Fj, G, h, z0, gap_tol, stop_above, gap0):
    """Minimise ``c^T z`` s.t. ``G z <= h`` and ``F0 + sum z_j Fj >= 0`` by a log-barrier
    interior-point method (Newton centring, t *= 20), from a strictly feasible ``z0``.

    Stops when the duality gap bound ``nu / t`` is below ``gap_tol`` (nu = rows + m), or as
    soon as the last coordinate ``z[-1] > stop_above`` (``np.inf``: never) after a Newton step.
    ``gap0`` estimates the initial suboptimality (it sets the first t = nu / gap0).  The gap
    bound is claimed only at a centred point (Newton decrement^2 / 2 <= 1e-8, or <= 1e-6 where
    rounding stops the line search); a line search that stalls farther from the central path
    is ``SOLVER_ERROR`` (the caller hands over to the conic solver).  Returns (status, z,
    Newton steps): ``OPTIMAL`` converged (or stopped), ``INFEASIBLE`` the start is not
    strictly feasible, ``SOLVER_ERROR`` no convergence.
    """
    d = z0.shape[0]
    z = z0.copy()
    ok, val = _barrier_value(F0, Fj, G, h, z)
    if not ok:
        return INFEASIBLE, z, 0
    nu = G.shape[0] + F0.shape[0]
    t = nu / max(gap0, 1e-300)
    steps = 0
    for outer in range(60):
        stalled = False
        centred = False  # the gap bound nu / t holds only on the central path
        for it in range(CENTRING_STEPS):
            ok, val, g, H = _barrier(F0, Fj, G, h, z)
            grad = np.empty(d)
            rhs = np.empty(d)
            for j in range(d):
                grad[j] = t * c[j] + g[j]
                rhs[j] = -grad[j]
            okc, dz = solve_small(H, rhs)
            steps += 1
            if not okc:
                stalled = True
                break
            dec = 0.0
            for j in range(d):
                dec -= grad[j] * dz[j]
            if dec * 0.5 <= 1e-8:
                centred = True
                break
            cdz = c @ dz
            a = 1.0
            accepted = False
            for ls in range(30):
                zn = vec_axpy(z, a, dz)
                okn, vn = _barrier_value(F0, Fj, G, h, zn)
                # the change of t c^T z + barrier, without forming the (large) values themselves
                if okn and t * a * cdz + (vn - val) <= -0.25 * a * dec:
                    accepted = True
                    break
                a *= 0.5
            if not accepted:
                # no decrease measurable in floating point: centred as well as it can be if
                # the decrement is already small, a real stall otherwise
                stalled = dec * 0.5 > 1e-6
                centred = not stalled
                break
            z = zn
            if z[d - 1] > stop_above:
                return OPTIMAL, z, steps
        if z[d - 1] > stop_above:
            return OPTIMAL, z, steps
        if stalled:
            return SOLVER_ERROR, z, steps
        if centred and nu / t < gap_tol:
            return OPTIMAL, z, steps
        # predictor: follow the central path's tangent dz/dt = -H^-1 c toward the next t
        t_new = 20.0 * t
        ok, val, g, H = _barrier(F0, Fj, G, h, z)
        rhs = np.empty(d)
        for j in range(d):
            rhs[j] = -c[j]
        okc, dzdt = solve_small(H, rhs)
        if okc:
            a = 0.5 * (t_new - t)
            for ls in range(20):
                zn = vec_axpy(z, a, dzdt)
                okn, vn = _barrier_value(F0, Fj, G, h, zn)
                if okn:
                    z = zn
                    break
                a *= 0.5
        t = t_new
    return SOLVER_ERROR, z, steps


@njit(cache=True)
def lbsc_barrier(S0, Sk, tp, N, tmin, tmax, cost, sigma):
    """LBSC for r >= 2 with finite limits, end to end (see ``tensions._lbsc._lbsc_barrier``).

    ``S0`` (m, m), ``Sk`` (r, m, m) the symmetric affine stiffness; ``tp`` (n,), ``N``
    (n, r), limits (n,) N, ``cost`` (n,), ``sigma`` the bound.  Returns (code, alpha,
    lambda_min, Newton steps): ``OPTIMAL`` (0 steps: the bound holds at the least-cost
    vertex), ``BOUND_UNREACHABLE`` (alpha maximises lambda_min), ``INFEASIBLE`` (the wrench
    is out of reach) or ``HAND_OVER`` (the conic solver must finish).
    """
    n, r = N.shape
    m = S0.shape[0]
    found, a_lp, centre, _ = lp_vertices(tp, N, tmin, tmax, cost)
    if not found:
        return INFEASIBLE, a_lp, np.nan, 0
    lam_lp = lam_min_affine(S0, Sk, a_lp)
    if lam_lp >= sigma:
        return OPTIMAL, a_lp, lam_lp, 0
    G = np.empty((2 * n, r))
    h = np.empty(2 * n)
    for i in range(n):
        for k in range(r):
            G[i, k] = N[i, k]
            G[n + i, k] = -N[i, k]
        h[i] = tmax[i] - tp[i]
        h[n + i] = tp[i] - tmin[i]
    scale = max(1.0, abs(sigma), abs_max(S0))
    # phase I: z = (alpha, lambda), minimise -lambda, stop once lambda > sigma
    G1 = np.zeros((2 * n, r + 1))
    copy_block(G1, 0, 0, G)
    F1 = np.empty((r + 1, m, m))
    for k in range(r):
        copy_block(F1[k], 0, 0, Sk[k])
    for i in range(m):
        for j in range(m):
            F1[r, i, j] = -1.0 if i == j else 0.0
    z0 = np.empty(r + 1)
    copy_segment(z0, 0, centre)
    z0[r] = lam_min_affine(S0, Sk, centre) - 1e-3 * scale
    c1 = np.zeros(r + 1)
    c1[r] = -1.0
    margin = 1e-7 * scale
    st, z, it1 = barrier_lmi(c1, S0, F1, G1, h, z0, 1e-11 * scale, sigma + margin,
                             max(abs(sigma - z0[r]), 1e-6 * scale))
    if st != OPTIMAL:
        return HAND_OVER, a_lp, np.nan, it1
    alpha0 = z[:r].copy()
    lam_best = lam_min_affine(S0, Sk, alpha0)
    if z[r] <= sigma + margin:
        if lam_best < sigma - 1e-9 * scale:
            return BOUND_UNREACHABLE, alpha0, lam_best, it1
        return HAND_OVER, alpha0, lam_best, it1  # the feasible set is (nearly) a point
    q = np.zeros(r)
    cost0 = 0.0
    for i in range(n):
        ti = tp[i]
        for k in range(r):
            q[k] += N[i, k] * cost[i]
            ti += N[i, k] * alpha0[k]
        cost0 += cost[i] * ti
    # the least-cost vertex bounds the optimum from below; start t well past that bound
    gap0 = 0.0
    for k in range(r):
        gap0 += q[k] * (alpha0[k] - a_lp[k])
    gap0 = max(gap0 / 1e4, 1e-9 * max(1.0, abs(cost0)))
    # equilibrate the LMI (D^-1/2 F D^-1/2, D its diagonal at the start): the same set and
    # barrier up to a constant, better conditioned in floating point near the optimum
    F0 = minus_identity(S0, sigma)
    sc = np.empty(m)
    for a in range(m):
        dd = F0[a, a]
        for k in range(r):
            dd += alpha0[k] * Sk[k, a, a]
        sc[a] = 1.0 / np.sqrt(max(dd, 1e-300))
    F0s = np.empty((m, m))
    Sks = np.empty((r, m, m))
    for a in range(m):
        for b in range(m):
            F0s[a, b] = F0[a, b] * sc[a] * sc[b]
            for k in range(r):
                Sks[k, a, b] = Sk[k, a, b] * sc[a] * sc[b]
    st, al, it2 = barrier_lmi(q, F0s, Sks, G, h, alpha0, 1e-8 * max(1.0, abs(cost0)), np.inf, gap0)
    if st != OPTIMAL:
        return HAND_OVER, alpha0, np.nan, it1 + it2
    return OPTIMAL, al, lam_min_affine(S0, Sk, al), it1 + it2
