"""Compiled, batched workspace kernels: one pose per iteration of a ``prange`` loop.

Every kernel takes ``(model, inputs, buffers)`` (docs/architecture.md): ``model`` the
:class:`~cdpr._model.RobotModel`, ``X`` (N, m) array-form poses, outputs (N,) written in
place.  The per-pose pieces reuse the mechanics and tension kernels (cable geometry and
structure matrix, stiffness blocks, the tension problem's SVD factorisation, the exact LBSC
pencil at redundancy 1, the exact LP vertices and the log-barrier LMI method at r >= 2);
what is new here is the geometry of the available wrench set:

* The available wrench set ``Z = {A^T t : t_min <= t <= t_max}`` is a zonotope (a
  Minkowski sum of segments ``[t_min_i, t_max_i] a_i``).  Every facet of a full-dimensional
  zonotope is parallel to m - 1 linearly independent generators, so its normals are the
  generalised cross products of the C(n, m - 1) choices of m - 1 columns of ``A^T``
  (the hyperplane-shifting method, Gouttefarde and Gosselin 2006; Guay et al. 2014).  The
  support of Z along a normal c is ``sum_i max(t_min_i c.a_i, t_max_i c.a_i)``.
* Wrench closure (the columns positively span R^m): for every such normal, columns lie
  strictly on both sides.  If the columns do not positively span, the polar cone has an
  extreme ray, which is orthogonal to m - 1 independent columns and has every column on
  one side; conversely such a normal forbids closure.  Exact, no LP, no SVD.

Pulleys (docs/pulleys.md) are part of the robot model: the cable geometry, structure
matrix and stiffness blocks are the free segments' (from the attachment point to the
anchor, or over a swivelling pulley to its exit point), and so are the segments of the
interference test (:func:`free_segments_into`).  A pose where a cable has no free segment
(the cable geometry's length 0) is outside every condition.

The batched kernels release the GIL (``nogil``): :mod:`.evaluate` runs slices of a chunk
on one thread per core (plain ``njit`` compiles in about a third less time than numba's
``parallel`` and can be called from several threads at once).  Kernels compile on first
use and are cached on disk (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kinematics_kernels import cable_geometry, frame, structure
from .._linalg import solve_small_inplace, vec_min
from .._model import INFEASIBLE, OPTIMAL, PULLEY_INSIDE, PULLEY_OK
from .._pulley_kernels import pulley_cable_point, pulley_exit_point

#: relative size below which a set of m - 1 columns counts as linearly dependent
DEPENDENT_TOL = 1e-10
#: outcome codes of the stiffness kernel
FEASIBLE = OPTIMAL
NOT_FEASIBLE = INFEASIBLE


# --- small pieces ------------------------------------------------------------------------
@njit(cache=True)
def facet_normal(AT, cols, c, work):
    """Unit normal c (m,) of the hyperplane spanned by the columns ``cols`` (m - 1,) of
    AT (m, n): cross products for m = 2, 3, else Gaussian elimination with complete
    pivoting of the (m - 1) x m matrix of the columns (``work`` (m, m) scratch) and back
    substitution.  Returns False when the columns are linearly dependent (a pivot, or the
    normal before scaling, below :data:`DEPENDENT_TOL` of the columns' size)."""
    m = AT.shape[0]
    k = m - 1
    big = 0.0
    for q in range(k):
        for a in range(m):
            big = max(big, abs(AT[a, cols[q]]))
    if big == 0.0:
        return False
    if m == 2:
        c[0], c[1] = AT[1, cols[0]], -AT[0, cols[0]]
    elif m == 3:
        i, j = cols[0], cols[1]
        c[0] = AT[1, i] * AT[2, j] - AT[2, i] * AT[1, j]
        c[1] = AT[2, i] * AT[0, j] - AT[0, i] * AT[2, j]
        c[2] = AT[0, i] * AT[1, j] - AT[1, i] * AT[0, j]
        if c[0] * c[0] + c[1] * c[1] + c[2] * c[2] <= (DEPENDENT_TOL * big * big) ** 2:
            return False
    else:
        perm = np.empty(m, dtype=np.int64)
        for a in range(m):
            perm[a] = a
        for q in range(k):
            for a in range(m):
                work[q, a] = AT[a, cols[q]]
        tol = DEPENDENT_TOL * big
        for step in range(k):
            # complete pivoting: the largest entry of the remaining block
            pr, pc, pv = step, step, -1.0
            for i in range(step, k):
                for j in range(step, m):
                    v = abs(work[i, perm[j]])
                    if v > pv:
                        pr, pc, pv = i, j, v
            if pv <= tol:
                return False
            if pr != step:
                for j in range(m):
                    work[step, j], work[pr, j] = work[pr, j], work[step, j]
            perm[step], perm[pc] = perm[pc], perm[step]
            col = perm[step]
            piv = work[step, col]
            for i in range(step + 1, k):
                f = work[i, col] / piv
                if f != 0.0:
                    for j in range(step, m):
                        work[i, perm[j]] -= f * work[step, perm[j]]
        free = perm[k]
        c[free] = 1.0
        for i in range(k - 1, -1, -1):
            acc = work[i, free]
            for j in range(i + 1, k):
                acc += work[i, perm[j]] * c[perm[j]]
            c[perm[i]] = -acc / work[i, perm[i]]
    norm = 0.0
    for a in range(m):
        norm += c[a] * c[a]
    norm = np.sqrt(norm)
    if not norm > 0.0:
        return False
    for a in range(m):
        c[a] /= norm
    return True


@njit(cache=True)
def structure_at(model, x):
    """(A^T (m, n), shortest cable length m) at an array-form pose x (m,)."""
    p, R = frame(model, x)
    r, u, L = cable_geometry(model, p, R)
    return structure(model, r, u), vec_min(L)


@njit(cache=True)
def gravity_wrench_at(model, R, w):
    """The wrench (m,) the cables must produce to hold the platform against gravity,
    ``[-mass g, -(R c) x mass g]`` restricted to the robot's coordinates (COM offset
    included; the sign of ``distribute_tensions``), written into w."""
    g = model.gravity
    mass = model.mass
    rc = np.zeros(3)
    for a in range(3):
        rc[a] = R[a, 0] * model.com[0] + R[a, 1] * model.com[1] + R[a, 2] * model.com[2]
    w6 = np.empty(6)
    for a in range(3):
        w6[a] = -mass * g[a]
    w6[3] = -mass * (rc[1] * g[2] - rc[2] * g[1])
    w6[4] = -mass * (rc[2] * g[0] - rc[0] * g[2])
    w6[5] = -mass * (rc[0] * g[1] - rc[1] * g[0])
    for a in range(model.idx.shape[0]):
        w[a] = w6[model.idx[a]]


@njit(cache=True)
def closure_at(AT, combos, c, work):
    """Wrench closure of A^T (m, n): rank m and some t > 0 with A^T t = 0 (exact test on
    the normals of the C(n, m - 1) column choices ``combos``; module docstring)."""
    m, n = AT.shape
    scale = 0.0
    for i in range(n):
        s = 0.0
        for a in range(m):
            s += AT[a, i] ** 2
        scale = max(scale, np.sqrt(s))
    tol = 1e-10 * max(scale, 1e-300)
    valid = False
    for q in range(combos.shape[0]):
        if not facet_normal(AT, combos[q], c, work):
            continue
        valid = True
        pos = False
        neg = False
        for i in range(n):
            d = 0.0
            for a in range(m):
                d += c[a] * AT[a, i]
            if d > tol:
                pos = True
            elif d < -tol:
                neg = True
        if not (pos and neg):
            return False
    return valid


@njit(cache=True)
def null_basis(AT, tol):
    """A basis N (n, n - m) of the null space of A^T (m, n) by Gauss-Jordan elimination with
    complete pivoting (not orthonormal: ``N[free_k, k] = 1``); (ok, N), ok False when a
    pivot falls below ``tol`` (rank < m)."""
    m, n = AT.shape
    M = AT.copy()
    pivcol = np.empty(m, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    for step in range(m):
        pr, pc, pv = step, -1, -1.0
        for i in range(step, m):
            for j in range(n):
                if not used[j] and abs(M[i, j]) > pv:
                    pr, pc, pv = i, j, abs(M[i, j])
        if pv <= tol:
            return False, np.zeros((n, n - m))
        if pr != step:
            for j in range(n):
                M[step, j], M[pr, j] = M[pr, j], M[step, j]
        used[pc] = True
        pivcol[step] = pc
        inv = 1.0 / M[step, pc]
        for j in range(n):
            M[step, j] *= inv
        for i in range(m):
            if i != step:
                f = M[i, pc]
                if f != 0.0:
                    for j in range(n):
                        M[i, j] -= f * M[step, j]
    N = np.zeros((n, n - m))
    k = 0
    for f in range(n):
        if used[f]:
            continue
        N[f, k] = 1.0
        for i in range(m):
            N[pivcol[i], k] = -M[i, f]
        k += 1
    return True, N


@njit(cache=True)
def closure_vertex_at(AT, combos_r):
    """Wrench closure of A^T (m, n) through its null space: rank m and ``{alpha : N alpha
    >= 1}`` non-empty (a strictly positive null vector, scaled).  That polyhedron is
    pointed (N has full column rank), so it is non-empty iff one of its vertices exists:
    r = n - m of its rows active, the C(n, r) choices ``combos_r`` (C, r) solved in turn."""
    m, n = AT.shape
    r = n - m
    if r < 1:
        return False
    big = 0.0
    for a in range(m):
        for i in range(n):
            big = max(big, abs(AT[a, i]))
    ok, N = null_basis(AT, 1e-10 * max(big, 1e-300))
    if not ok:
        return False
    G = np.empty((r, r))
    h = np.empty(r)
    for q in range(combos_r.shape[0]):
        for k in range(r):
            row = combos_r[q, k]
            for j in range(r):
                G[k, j] = N[row, j]
            h[k] = 1.0
        if not solve_small_inplace(G, h):
            continue
        good = True
        for i in range(n):
            v = 0.0
            for j in range(r):
                v += N[i, j] * h[j]
            if v < 1.0 - 1e-9:
                good = False
                break
        if good:
            return True
    return False


@njit(cache=True)
def capacity_margin_at(AT, tmin, tmax, W, box, centre, half, stop_below, combos, c, work):
    """Capacity margin: min over the required wrenches and the facets of the zonotope
    ``{A^T t : tmin <= t <= tmax}`` of the signed distance (N, N m; positive inside) from
    the wrench to the facet's hyperplane.

    The required wrenches are the rows of W (k, m) or, with ``box``, the box ``centre +-
    half`` (m,) (its extreme value along c is ``c.centre +- sum |c_a| half_a``).  Stops
    as soon as the margin is below ``stop_below`` (``-inf``: never; a feasibility test
    passes ``-tol``).  ``-inf`` when no m - 1 columns are independent (the zonotope is flat
    in two or more directions); ``+inf`` when no facet bounds it (unbounded limits).
    """
    m, n = AT.shape
    best = np.inf
    valid = False
    for q in range(combos.shape[0]):
        if not facet_normal(AT, combos[q], c, work):
            continue
        valid = True
        hp = 0.0  # support of Z along +c
        hm = 0.0  # support of Z along -c
        for i in range(n):
            d = 0.0
            for a in range(m):
                d += c[a] * AT[a, i]
            if d > 0.0:
                hp += d * tmax[i]
                hm -= d * tmin[i]
            elif d < 0.0:
                hp += d * tmin[i]
                hm -= d * tmax[i]
        if box:
            s0 = 0.0
            spread = 0.0
            for a in range(m):
                s0 += c[a] * centre[a]
                spread += abs(c[a]) * half[a]
            best = min(best, hp - s0 - spread, hm + s0 - spread)
        else:
            for j in range(W.shape[0]):
                s = 0.0
                for a in range(m):
                    s += c[a] * W[j, a]
                best = min(best, hp - s, hm + s)
        if best < stop_below:
            return best
    if not valid:
        return -np.inf
    return best


@njit(cache=True)
def segment_distance(P1, Q1, P2, Q2):
    """Smallest distance (m) between the segments P1-Q1 and P2-Q2 (3,) (Ericson,
    Real-Time Collision Detection, 5.1.9, degenerate segments handled; scalar code)."""
    d10, d11, d12 = Q1[0] - P1[0], Q1[1] - P1[1], Q1[2] - P1[2]
    d20, d21, d22 = Q2[0] - P2[0], Q2[1] - P2[1], Q2[2] - P2[2]
    r0, r1, r2 = P1[0] - P2[0], P1[1] - P2[1], P1[2] - P2[2]
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * r0 + d21 * r1 + d22 * r2
    eps = 1e-300
    if a <= eps and e <= eps:
        return np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if a <= eps:
        s = 0.0
        t = min(1.0, max(0.0, f / e))
    else:
        c = d10 * r0 + d11 * r1 + d12 * r2
        if e <= eps:
            t = 0.0
            s = min(1.0, max(0.0, -c / a))
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            den = a * e - b * b
            s = min(1.0, max(0.0, (b * f - c * e) / den)) if den > 1e-14 * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(1.0, max(0.0, -c / a))
            elif t > 1.0:
                t = 1.0
                s = min(1.0, max(0.0, (b - c) / a))
    v0 = r0 + s * d10 - t * d20
    v1 = r1 + s * d11 - t * d21
    v2 = r2 + s * d12 - t * d22
    return np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)


@njit(cache=True)
def free_segments_into(model, x, B, C):
    """The free cable segments at pose x (m,): the attachment points ``B`` (n, 3) and the
    points ``C`` (n, 3) where the segments end toward the base (the anchor, or over a pulley
    its exit point, :func:`cdpr._pulley_kernels.pulley_exit_point`), m, written in place.
    Returns False when a pulley's cable has no free segment (its attachment point inside
    the wheel or on the swivel axis: a status other than ``PULLEY_OK``)."""
    p, R = frame(model, x)
    anchors, radii = model.anchors, model.pulley_radii
    ok = True
    for i in range(anchors.shape[0]):
        for a in range(3):  # p + (R b_i), as cable_geometry_into forms it (the same status)
            B[i, a] = p[a] + (R[a, 0] * model.attachments[i, 0] + R[a, 1] * model.attachments[i, 1]
                              + R[a, 2] * model.attachments[i, 2])
        if radii[i] > 0.0:
            _, _, e0, e1, e2, _, cb, sb, _, _, _, _, _, code = pulley_cable_point(
                i, anchors, model.pulley_axes, model.pulley_references, radii, model.length_offsets,
                B[i, 0], B[i, 1], B[i, 2])
            if code != PULLEY_OK:
                ok = False
            C[i, 0], C[i, 1], C[i, 2] = pulley_exit_point(i, anchors, model.pulley_axes, radii, e0, e1, e2, cb, sb)
        else:
            for a in range(3):
                C[i, a] = anchors[i, a]
    return ok


@njit(cache=True)
def min_cable_distance_at(model, x, exempt):
    """Smallest distance (m) between two free cable segments (p + R b_i to the anchor a_i,
    or over a pulley to its exit point C_i) at pose x, over the pairs not marked in
    ``exempt`` (n, n) (pairs sharing an anchor or an attachment point); +inf when every
    pair is exempt, -inf when a cable has no free segment (:func:`free_segments_into`)."""
    n = model.anchors.shape[0]
    B = np.empty((n, 3))
    best = np.inf
    if model.has_pulleys:
        C = np.empty((n, 3))
        if not free_segments_into(model, x, B, C):
            return -np.inf
        for i in range(n):
            for j in range(i + 1, n):
                if not exempt[i, j]:
                    best = min(best, segment_distance(B[i], C[i], B[j], C[j]))
        return best
    # point anchors: the segments end at the anchors (free_segments_into's C), read in place
    p, R = frame(model, x)
    for i in range(n):
        for a in range(3):
            B[i, a] = p[a] + (R[a, 0] * model.attachments[i, 0] + R[a, 1] * model.attachments[i, 1]
                              + R[a, 2] * model.attachments[i, 2])
    for i in range(n):
        for j in range(i + 1, n):
            if not exempt[i, j]:
                best = min(best, segment_distance(B[i], model.anchors[i], B[j], model.anchors[j]))
    return best


@njit(cache=True)
def cable_status_at(model, x, out):
    """The status of every cable's geometry at pose x (m,) into out (n,): a pulley's code
    from :func:`cdpr._pulley_kernels.pulley_cable_point` (``PULLEY_OK``, ``PULLEY_ON_AXIS``,
    ``PULLEY_INSIDE``); a point anchor ``PULLEY_INSIDE`` where the attachment point is on
    the anchor (zero length, as :func:`cdpr._kinematics_kernels.cable_geometry_into` has
    it), else ``PULLEY_OK``.  Returns True when every cable is ``PULLEY_OK``."""
    p, R = frame(model, x)
    anchors, radii = model.anchors, model.pulley_radii
    ok = True
    for i in range(anchors.shape[0]):
        b0, b1, b2 = model.attachments[i, 0], model.attachments[i, 1], model.attachments[i, 2]
        r0 = R[0, 0] * b0 + R[0, 1] * b1 + R[0, 2] * b2  # as cable_geometry_into forms them
        r1 = R[1, 0] * b0 + R[1, 1] * b1 + R[1, 2] * b2
        r2 = R[2, 0] * b0 + R[2, 1] * b1 + R[2, 2] * b2
        B0, B1, B2 = p[0] + r0, p[1] + r1, p[2] + r2
        if radii[i] > 0.0:
            code = pulley_cable_point(i, anchors, model.pulley_axes, model.pulley_references, radii,
                                      model.length_offsets, B0, B1, B2)[13]
        else:
            c0, c1, c2 = anchors[i, 0] - p[0] - r0, anchors[i, 1] - p[1] - r1, anchors[i, 2] - p[2] - r2
            code = PULLEY_OK if np.sqrt(c0 * c0 + c1 * c1 + c2 * c2) > 0.0 else PULLEY_INSIDE
        out[i] = code
        if code != PULLEY_OK:
            ok = False
    return ok


# --- batched kernels (nogil: the caller runs slices of a chunk on several threads) --------
@njit(nogil=True, cache=True)
def closure_batch(model, X, vertex, combos, combos_r, out):
    """Wrench closure at each pose X (N, m) into out (N,) bool: with ``vertex`` by the null
    space's vertices (:func:`closure_vertex_at`, ``combos_r`` the r-subsets of the
    cables), else by the facet normals (:func:`closure_at`, ``combos`` the (m-1)-subsets)."""
    m = model.idx.shape[0]
    for k in range(X.shape[0]):
        AT, lmin = structure_at(model, X[k])
        if not (lmin > 0.0):
            out[k] = False
            continue
        if vertex:
            out[k] = closure_vertex_at(AT, combos_r)
        else:
            c = np.empty(m)
            work = np.empty((m, m))
            out[k] = closure_at(AT, combos, c, work)


@njit(nogil=True, cache=True)
def margin_batch(model, X, offsets, box, box_centre, box_half, use_gravity, weights, stop_below, combos, out):
    """Capacity margin (N, N m, weighted by ``weights`` (m,)) at each pose X (N, m) for the
    required wrenches ``offsets`` (k, m) -- or, with ``box``, the box ``box_centre +-
    box_half`` (m,) -- plus the gravity load with ``use_gravity``, into out (N,) float.
    ``stop_below`` as in :func:`capacity_margin_at`."""
    m = model.idx.shape[0]
    k = offsets.shape[0]
    for q in range(X.shape[0]):
        x = X[q]
        p, R = frame(model, x)
        r, u, L = cable_geometry(model, p, R)
        if not (vec_min(L) > 0.0):
            out[q] = -np.inf
            continue
        AT = structure(model, r, u)
        g = np.zeros(m)
        if use_gravity:
            gravity_wrench_at(model, R, g)
        W = np.empty((0 if box else k, m))
        if not box:
            for j in range(k):
                for a in range(m):
                    W[j, a] = (offsets[j, a] + g[a]) * weights[a]
        centre = np.empty(m)
        half = np.empty(m)
        for a in range(m):
            centre[a] = (box_centre[a] + g[a]) * weights[a]
            half[a] = box_half[a] * weights[a]
            for i in range(AT.shape[1]):
                AT[a, i] *= weights[a]
        c = np.empty(m)
        work = np.empty((m, m))
        out[q] = capacity_margin_at(AT, model.tension_min, model.tension_max, W, box, centre, half, stop_below,
                                    combos, c, work)


@njit(nogil=True, cache=True)
def condition_batch(model, X, out):
    """2-norm condition number of J (= of A^T) at each pose X (N, m) into out (N,); inf
    where singular."""
    for q in range(X.shape[0]):
        AT, lmin = structure_at(model, X[q])
        if not (lmin > 0.0):
            out[q] = np.inf
            continue
        s = np.linalg.svd(AT)[1]
        out[q] = s[0] / s[-1] if s[-1] > 0.0 else np.inf


@njit(nogil=True, cache=True)
def distance_batch(model, X, exempt, out):
    """Smallest distance (m) between free cable segments at each pose X (N, m) into out
    (N,) (:func:`min_cable_distance_at`; -inf where a cable has none)."""
    for q in range(X.shape[0]):
        out[q] = min_cable_distance_at(model, X[q], exempt)


@njit(nogil=True, cache=True)
def cable_status_batch(model, X, out):
    """:func:`cable_status_at` at each pose X (N, m) into out (N, n) int64."""
    for q in range(X.shape[0]):
        cable_status_at(model, X[q], out[q])
