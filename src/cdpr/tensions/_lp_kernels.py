"""Compiled exact LP over the tension polytope by vertex enumeration (small redundancy).

``min c^T (t_p + N alpha)`` s.t. ``t_min <= t_p + N alpha <= t_max``: with finite upper
limits the alpha polytope is bounded and its optimum is a vertex, where r of the 2n
limits are active.  All C(2n, r) choices are solved and checked (paper eqs. 9-10).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._linalg import copy_segment, solve_small_inplace


@njit(cache=True)
def lp_vertices(tp, N, tmin, tmax, cost):
    """Exact LP ``min cost^T (tp + N a)`` s.t. ``tmin <= tp + N a <= tmax`` by vertex enumeration.

    For a bounded polytope (finite ``tmax``) in few dimensions r: every vertex lies on r
    active limits; all C(2n, r) choices are solved and checked.  Returns (found, alpha,
    centroid, tied): the optimal vertex, the mean of all vertices (an interior point when the
    polytope is full-dimensional, used to start the LBSC interior-point method), and whether
    another vertex, apart from the optimal one by more than the tolerance, has the optimal cost
    to 1e-9 of the cost's scale (the optimum is then a face, not unique: see the tie-break of
    :func:`cdpr.tensions._linear.solve_lp`).
    """
    n, r = N.shape
    q = np.zeros(r)
    for i in range(n):
        for k in range(r):
            q[k] += N[i, k] * cost[i]
    scale = 1.0
    for i in range(n):
        scale = max(scale, abs(tmin[i]), abs(tmax[i]), abs(tp[i]))
    tol = 1e-9 * scale
    cost_scale = 0.0
    for i in range(n):
        cost_scale += abs(cost[i])
    obj_tol = 1e-9 * max(1.0, cost_scale * scale)
    tied = False
    idx = np.arange(r)
    best = np.inf
    best_a = np.zeros(r)
    found = False
    centroid = np.zeros(r)
    count = 0
    G = np.empty((r, r))
    h = np.empty(r)
    M = 2 * n
    while True:
        for k in range(r):
            j = idx[k]
            row = j if j < n else j - n
            for c in range(r):
                G[k, c] = N[row, c]
            h[k] = (tmin[row] if j < n else tmax[row]) - tp[row]
        a = h
        if solve_small_inplace(G, a):
            feasible = True
            for i in range(n):
                ti = tp[i]
                for c in range(r):
                    ti += N[i, c] * a[c]
                if ti < tmin[i] - tol or ti > tmax[i] + tol:
                    feasible = False
                    break
            if feasible:
                centroid += a
                count += 1
                obj = 0.0
                for c in range(r):
                    obj += q[c] * a[c]
                if found and abs(obj - best) <= obj_tol:
                    apart = 0.0
                    for c in range(r):
                        apart = max(apart, abs(a[c] - best_a[c]))
                    if apart > tol:  # a second optimal vertex (not the same point found again)
                        tied = True
                if obj < best - obj_tol or (not found):
                    tied = False
                if obj < best:
                    best = obj
                    copy_segment(best_a, 0, a)
                    found = True
        # next combination of r indices out of M
        k = r - 1
        while k >= 0 and idx[k] == M - r + k:
            k -= 1
        if k < 0:
            break
        idx[k] += 1
        for j in range(k + 1, r):
            idx[j] = idx[j - 1] + 1
    if count:
        centroid /= count
    return found, best_a, centroid, tied
