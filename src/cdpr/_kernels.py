"""Compiled single-pose kernels (numba) for the real-time paths: controller and plant.

The batched NumPy functions of :mod:`cdpr.kinematics`, :mod:`cdpr.dynamics` and
:mod:`cdpr.stiffness` are the reference; these kernels compute the same quantities for
one pose with no Python overhead and are tested against them.  Everything is done in
3-D with the robot's coordinates picked out by ``idx`` (see ``MotionPattern.wrench_index3d``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from .robot import CableRobot

MOTION_CODE = {"2T": 0, "1R2T": 1, "3T": 2, "3R3T": 3}


@dataclass(frozen=True)
class LiftedRobot:
    """A robot's data in 3-D arrays, as the kernels take them."""

    code: int
    idx: np.ndarray
    anchors: np.ndarray
    attachments: np.ndarray
    stiffness: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray


def lifted(robot: "CableRobot") -> LiftedRobot:
    """The robot in 3-D kernel form (cached on the robot object)."""
    cached = getattr(robot, "_lifted_cache", None)
    key = (robot.anchors.tobytes(), robot.attachments.tobytes(), robot.cable_stiffness.tobytes(),
           robot.mass, robot.center_of_mass.tobytes(), robot.inertia.tobytes(), robot.gravity.tobytes())
    if cached is not None and cached[0] == key:
        return cached[1]
    from ._spatial import lift_inertia, lift_vectors

    lr = LiftedRobot(
        code=MOTION_CODE[robot.motion.name],
        idx=np.asarray(robot.motion.wrench_index3d, dtype=np.int64),
        anchors=np.ascontiguousarray(lift_vectors(robot.anchors)),
        attachments=np.ascontiguousarray(lift_vectors(robot.attachments)),
        stiffness=np.ascontiguousarray(robot.cable_stiffness, dtype=float),
        mass=float(robot.mass),
        com=np.ascontiguousarray(lift_vectors(robot.center_of_mass)),
        inertia=np.ascontiguousarray(lift_inertia(robot)),
        gravity=np.ascontiguousarray(lift_vectors(robot.gravity)),
    )
    object.__setattr__(robot, "_lifted_cache", (key, lr))
    return lr


@njit(cache=True)
def rotation_from_coords(code, x):
    """3-D rotation matrix of an array-form pose."""
    R = np.eye(3)
    if code == 1:
        c, s = np.cos(x[2]), np.sin(x[2])
        R[0, 0], R[0, 1], R[1, 0], R[1, 1] = c, -s, s, c
    elif code == 3:
        th = x[3:6]
        a = np.sqrt(th[0] ** 2 + th[1] ** 2 + th[2] ** 2)
        K = np.zeros((3, 3))
        K[0, 1], K[0, 2], K[1, 0], K[1, 2], K[2, 0], K[2, 1] = -th[2], th[1], th[2], -th[0], -th[1], th[0]
        if a < 1e-12:
            R = R + K
        else:
            R = R + np.sin(a) / a * K + (1.0 - np.cos(a)) / (a * a) * mat3(K, K)
    return R


@njit(cache=True)
def position_from_coords(code, x):
    p = np.zeros(3)
    if code == 0 or code == 1:
        p[0], p[1] = x[0], x[1]
    else:
        p[0], p[1], p[2] = x[0], x[1], x[2]
    return p


@njit(cache=True)
def skew3(v):
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2], S[1, 0], S[1, 2], S[2, 0], S[2, 1] = -v[2], v[1], v[2], -v[0], -v[1], v[0]
    return S


@njit(cache=True)
def mat3(A, B):
    """A @ B for 3x3 matrices (explicit loops: small, and quick to compile)."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@njit(cache=True)
def mat3_abt(A, B):
    """A @ B.T for 3x3 matrices."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]
    return C


@njit(cache=True)
def mat3vec(A, v):
    """A @ v for a 3x3 matrix and a 3-vector."""
    out = np.empty(3)
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]
    return out


@njit(cache=True)
def cross(a, b):
    """a x b for 3-vectors."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def matvec(A, v):
    """A @ v for a small dense matrix."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            out[i] += A[i, j] * v[j]
    return out


@njit(cache=True)
def cable_geometry(anchors, attachments, p, R):
    """r (n,3) = R b, u (n,3) unit vectors toward the anchors, l (n,) lengths."""
    n = anchors.shape[0]
    r = np.empty((n, 3))
    u = np.empty((n, 3))
    L = np.empty(n)
    for i in range(n):
        for k in range(3):
            r[i, k] = R[k, 0] * attachments[i, 0] + R[k, 1] * attachments[i, 1] + R[k, 2] * attachments[i, 2]
        c0 = anchors[i, 0] - p[0] - r[i, 0]
        c1 = anchors[i, 1] - p[1] - r[i, 1]
        c2 = anchors[i, 2] - p[2] - r[i, 2]
        li = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        L[i] = li
        u[i, 0], u[i, 1], u[i, 2] = c0 / li, c1 / li, c2 / li
    return r, u, L


@njit(cache=True)
def structure(idx, r, u):
    """A^T (m, n): columns (u_i, r_i x u_i) restricted to the robot's coordinates."""
    n = r.shape[0]
    m = idx.shape[0]
    AT = np.empty((m, n))
    for i in range(n):
        col = np.empty(6)
        col[0], col[1], col[2] = u[i, 0], u[i, 1], u[i, 2]
        col[3] = r[i, 1] * u[i, 2] - r[i, 2] * u[i, 1]
        col[4] = r[i, 2] * u[i, 0] - r[i, 0] * u[i, 2]
        col[5] = r[i, 0] * u[i, 1] - r[i, 1] * u[i, 0]
        for a in range(m):
            AT[a, i] = col[idx[a]]
    return AT


@njit(cache=True)
def derivative_blocks(idx, r, u, L):
    """d a_i / dX (n, m, m); see :func:`cdpr.stiffness._derivative_blocks` for the formulas."""
    n = r.shape[0]
    m = idx.shape[0]
    D = np.empty((n, m, m))
    D6 = np.empty((6, 6))
    for i in range(n):
        P = np.eye(3)
        for a in range(3):
            for b in range(3):
                P[a, b] -= u[i, a] * u[i, b]
        Pl = P / L[i]
        Sr = skew3(r[i])
        Su = skew3(u[i])
        PlSr = mat3(Pl, Sr)
        D6[:3, :3] = -Pl
        D6[:3, 3:] = PlSr
        D6[3:, :3] = -mat3(Sr, Pl)
        D6[3:, 3:] = mat3(Su, Sr) + mat3(Sr, PlSr)
        for a in range(m):
            for b in range(m):
                D[i, a, b] = D6[idx[a], idx[b]]
    return D


@njit(cache=True)
def pose_data(code, idx, anchors, attachments, x):
    """(AT, D, L, u) at one array-form pose."""
    p = position_from_coords(code, x)
    R = rotation_from_coords(code, x)
    r, u, L = cable_geometry(anchors, attachments, p, R)
    return structure(idx, r, u), derivative_blocks(idx, r, u, L), L, u


@njit(cache=True)
def pose_structure(code, idx, anchors, attachments, x):
    """(AT, L) at one array-form pose."""
    p = position_from_coords(code, x)
    R = rotation_from_coords(code, x)
    r, u, L = cable_geometry(anchors, attachments, p, R)
    return structure(idx, r, u), L


@njit(cache=True)
def dynamics_terms(idx, mass, com, inertia, gravity, R, twist6):
    """M (m, m) and the bias C + g (m,) at one pose (R 3x3, twist in 3-D form)."""
    rc = mat3vec(R, com)
    Ib = mat3_abt(mat3(R, inertia), R)
    S = skew3(rc)
    M6 = np.zeros((6, 6))
    for a in range(3):
        M6[a, a] = mass
    M6[:3, 3:] = -mass * S
    M6[3:, :3] = mass * S
    M6[3:, 3:] = Ib - mass * mat3(S, S)
    w = twist6[3:].copy()
    wr = cross(w, rc)
    wwr = cross(w, wr)
    bias6 = np.empty(6)
    Iw = mat3vec(Ib, w)
    bias6[:3] = mass * wwr - mass * gravity
    bias6[3:] = cross(w, Iw) + mass * cross(rc, wwr) - mass * cross(rc, gravity)
    m = idx.shape[0]
    M = np.empty((m, m))
    bias = np.empty(m)
    for a in range(m):
        bias[a] = bias6[idx[a]]
        for b in range(m):
            M[a, b] = M6[idx[a], idx[b]]
    return M, bias


@njit(cache=True)
def factor_structure(AT, w, rank_tol):
    """SVD of A^T: minimum-norm particular solution, null-space basis, singular values."""
    m, n = AT.shape
    U, s, Vt = np.linalg.svd(AT)
    tp = np.zeros(n)
    cut = rank_tol * max(s[0], 1e-300)
    for k in range(m):
        if s[k] <= cut:  # rank-deficient: the pseudo-inverse drops these directions
            continue
        ck = 0.0
        for j in range(m):
            ck += U[j, k] * w[j]
        ck /= s[k]
        for i in range(n):
            tp[i] += Vt[k, i] * ck
    N = np.ascontiguousarray(Vt[m:].T)
    return tp, N, s


@njit(cache=True)
def problem_from_coords(code, idx, anchors, attachments, x, w, rank_tol):
    """Everything the tension methods need at an array-form pose, in one call."""
    p = position_from_coords(code, x)
    R = rotation_from_coords(code, x)
    r, u, L = cable_geometry(anchors, attachments, p, R)
    AT = structure(idx, r, u)
    tp, N, s = factor_structure(AT, w, rank_tol)
    return p, R, AT, tp, N, s, L.min()


@njit(cache=True)
def all_finite(x):
    for v in x.ravel():
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def alpha_interval(tp, Nv, tmin, tmax):
    """For one null-space direction Nv: the alpha interval keeping tp + alpha Nv within limits.

    Returns (lo, hi); lo > hi when empty.
    """
    lo, hi = -np.inf, np.inf
    for i in range(tp.shape[0]):
        a, b = tmin[i] - tp[i], tmax[i] - tp[i]
        if Nv[i] > 1e-14:
            lo = max(lo, a / Nv[i])
            hi = min(hi, b / Nv[i])
        elif Nv[i] < -1e-14:
            lo = max(lo, b / Nv[i])
            hi = min(hi, a / Nv[i])
        elif a > 1e-9 or b < -1e-9:
            return np.inf, -np.inf
    return lo, hi


@njit(cache=True)
def affine_symmetric(AT, k, D, tp, N, weights):
    """Symmetric parts of the weighted affine stiffness: S0 (m, m), Sk (r, m, m)."""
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
def sym_eigvals3(S):
    """Ascending eigenvalues of a symmetric 3x3 matrix in closed form (Smith 1961)."""
    p1 = S[0, 1] ** 2 + S[0, 2] ** 2 + S[1, 2] ** 2
    q = (S[0, 0] + S[1, 1] + S[2, 2]) / 3.0
    out = np.empty(3)
    d0, d1, d2 = S[0, 0] - q, S[1, 1] - q, S[2, 2] - q
    p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1
    if p2 <= 1e-300 or p1 <= 1e-30 * p2:
        a, b, c = S[0, 0], S[1, 1], S[2, 2]
        if a > b:
            a, b = b, a
        if b > c:
            b, c = c, b
        if a > b:
            a, b = b, a
        out[0], out[1], out[2] = a, b, c
        return out
    p = np.sqrt(p2 / 6.0)
    b00, b11, b22 = d0 / p, d1 / p, d2 / p
    b01, b02, b12 = S[0, 1] / p, S[0, 2] / p, S[1, 2] / p
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    r = min(1.0, max(-1.0, r))
    phi = np.arccos(r) / 3.0
    e_hi = q + 2.0 * p * np.cos(phi)
    e_lo = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    out[0], out[1], out[2] = e_lo, 3.0 * q - e_lo - e_hi, e_hi
    return out


@njit(cache=True)
def lam_min(S):
    """Smallest eigenvalue of a symmetric matrix (closed form for 3x3)."""
    if S.shape[0] == 3:
        return sym_eigvals3(S)[0]
    return np.linalg.eigvalsh(S)[0]


@njit(cache=True)
def _det3(M):
    return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
            - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
            + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))


@njit(cache=True)
def _mixed_det3(A, B):
    """Sum of det(A with column j taken from B) over j: the alpha coefficient of det(A + alpha B)."""
    total = 0.0
    M = np.empty((3, 3))
    for j in range(3):
        M[:, :] = A
        M[:, j] = B[:, j]
        total += _det3(M)
    return total


@njit(cache=True)
def pencil_roots3(A, B):
    """Real roots of det(A + alpha B) for 3x3 matrices (the pencil's real eigenvalues).

    The determinant is the cubic det(A) + c1 alpha + c2 alpha^2 + det(B) alpha^3; its real
    roots come from the trigonometric or Cardano formula (both branches near a double
    root) and are polished by Newton's method on the cubic.
    """
    c0, c1, c2, c3 = _det3(A), _mixed_det3(A, B), _mixed_det3(B, A), _det3(B)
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
    c = np.sort(cand)
    k = c.shape[0]
    pad = 1.0 + np.abs(c).max()
    first, last = -1, -1
    for j in range(k + 1):
        if j == 0:
            probe = c[0] - pad
        elif j == k:
            probe = c[k - 1] + pad
        else:
            probe = 0.5 * (c[j - 1] + c[j])
        if lam_min(A + probe * B) >= -tol:
            if first < 0:
                first = j
            last = j
    if first < 0:
        for j in range(k):
            if lam_min(A + c[j] * B) >= -tol:
                return c[j], c[j]
        return np.inf, -np.inf
    lo = -np.inf if first == 0 else c[first - 1]
    hi = np.inf if last == k else c[last]
    return lo, hi


@njit(cache=True)
def psd_interval_1d(A, B, tol):
    """{alpha : A + alpha B >= -tol I} for symmetric A, B: (lo, hi), lo > hi when empty.

    The ends are where ``det(A + alpha B) = 0``, the pencil's real generalised
    eigenvalues: for 3x3 the real roots of the determinant's cubic (checked: an end must
    make lambda_min vanish, else the general route is taken); otherwise, with a shift mu
    at which ``A + mu B`` is invertible, ``alpha = mu - 1/nu`` for the non-zero
    eigenvalues nu of ``(A + mu B)^-1 B``.  The feasible set is an interval (lambda_min
    is concave in alpha); probes between consecutive candidates find it.
    """
    m = A.shape[0]
    scale = max(1.0, np.abs(A).max(), np.abs(B).max())
    if m == 3:
        lo, hi = _interval_from_candidates(A, B, pencil_roots3(A, B), tol)
        ok = True
        for e in (lo, hi):
            if np.isfinite(e) and abs(lam_min(A + e * B)) > 1e-8 * scale * (1.0 + abs(e)):
                ok = False
        if ok:
            return lo, hi
    mu = 0.0
    for trial in range(8):
        M = A + mu * B
        if np.abs(np.linalg.eigvalsh(M)).min() > 1e-10 * scale:
            break
        mu = 0.37 * (trial + 1) * scale / max(np.abs(B).max(), 1e-300)
    nu = np.linalg.eigvals(np.linalg.solve(A + mu * B, B).astype(np.complex128))
    cand = []
    for v in nu:
        if abs(v) > 1e-13 and abs(v.imag) <= 1e-9 * max(1.0, abs(v)):
            cand.append(mu - 1.0 / v.real)
    arr = np.empty(len(cand))
    for j in range(len(cand)):
        arr[j] = cand[j]
    return _interval_from_candidates(A, B, arr, tol)


@njit(cache=True)
def maximise_lam_1d(S0, S1, lo, hi):
    """Maximiser of the concave lambda_min(S0 + a S1) on [lo, hi] (golden section)."""
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    a, b = lo, hi
    c = b - g * (b - a)
    d = a + g * (b - a)
    fc, fd = lam_min(S0 + c * S1), lam_min(S0 + d * S1)
    tol = 1e-13 * max(1.0, abs(lo), abs(hi))
    for _ in range(200):
        if b - a <= tol:
            break
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = lam_min(S0 + c * S1)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = lam_min(S0 + d * S1)
    best = 0.5 * (a + b)
    fbest = lam_min(S0 + best * S1)
    for e in (lo, hi):
        fe = lam_min(S0 + e * S1)
        if fe > fbest:
            best, fbest = e, fe
    return best, fbest


@njit(cache=True)
def _pick(lo, hi, slope):
    if abs(slope) <= 1e-14:
        if np.isfinite(lo):
            return lo, True
        return (hi if np.isfinite(hi) else 0.0), True
    a = lo if slope > 0 else hi
    return a, np.isfinite(a)


@njit(cache=True)
def lbsc_1d(AT, D, k, tp, N, tmin, tmax, weights, sigma, slope):
    """LBSC for degree of redundancy 1, end to end.

    Returns (code, alpha, lambda_min): code 0 optimal, 1 bound unreachable (alpha
    maximises lambda_min within the limits), 2 wrench infeasible, 3 unbounded.
    """
    lo_t, hi_t = alpha_interval(tp, N[:, 0], tmin, tmax)
    if lo_t > hi_t + 1e-12 * max(1.0, abs(lo_t), abs(hi_t)):
        return 2, 0.0, np.nan
    hi_t = max(lo_t, hi_t)
    S0, Sk = affine_symmetric(AT, k, D, tp, N, weights)
    S1 = Sk[0]
    a_lp, ok = _pick(lo_t, hi_t, slope)
    if ok:
        lam = lam_min(S0 + a_lp * S1)
        if lam >= sigma:
            return 0, a_lp, lam
    m = S0.shape[0]
    A = S0 - sigma * np.eye(m)
    scale = max(1.0, np.abs(A).max(), np.abs(S1).max())
    lo_k, hi_k = psd_interval_1d(A, S1, 1e-10 * scale)
    lo, hi = max(lo_t, lo_k), min(hi_t, hi_k)
    if lo <= hi + 1e-12 * max(1.0, abs(lo), abs(hi)):
        hi = max(lo, hi)
        a, ok = _pick(lo, hi, slope)
        if not ok:
            return 3, 0.0, np.nan
        return 0, a, lam_min(S0 + a * S1)
    if not (np.isfinite(lo_t) and np.isfinite(hi_t)):
        ref = 0.0
        if np.isfinite(lo_t):
            ref = abs(lo_t)
        if np.isfinite(hi_t):
            ref = max(ref, abs(hi_t))
        span = 1e6 * (1.0 + ref)
        if not np.isfinite(lo_t) and not np.isfinite(hi_t):
            lo_t, hi_t = -span, span
        elif not np.isfinite(lo_t):
            lo_t = hi_t - span
        else:
            hi_t = lo_t + span
    a, lam = maximise_lam_1d(S0, S1, lo_t, hi_t)
    return 1, a, lam


@njit(cache=True)
def stiffness_matrix(AT, D, k, t):
    """K = A^T diag(k) A - sum_i t_i D_i at one pose (physical sign)."""
    m, n = AT.shape
    K = np.zeros((m, m))
    for i in range(n):
        for a in range(m):
            for b in range(m):
                K[a, b] += k[i] * AT[a, i] * AT[b, i] - t[i] * D[i, a, b]
    return K


@njit(cache=True)
def sym_eig_extremes(K):
    """(lambda_min, lambda_max) of sym(K)."""
    Ks = 0.5 * (K + K.T)
    if K.shape[0] == 3:
        ev = sym_eigvals3(Ks)
    else:
        ev = np.linalg.eigvalsh(Ks)
    return ev[0], ev[-1]


@njit(cache=True)
def quat_rotation_into(qw, qx, qy, qz, R):
    """Rotation matrix of a unit quaternion (w, x, y, z), written into R (3, 3)."""
    R[0, 0] = 1 - 2 * (qy * qy + qz * qz)
    R[0, 1] = 2 * (qx * qy - qz * qw)
    R[0, 2] = 2 * (qx * qz + qy * qw)
    R[1, 0] = 2 * (qx * qy + qz * qw)
    R[1, 1] = 1 - 2 * (qx * qx + qz * qz)
    R[1, 2] = 2 * (qy * qz - qx * qw)
    R[2, 0] = 2 * (qx * qz - qy * qw)
    R[2, 1] = 2 * (qy * qz + qx * qw)
    R[2, 2] = 1 - 2 * (qx * qx + qy * qy)


@njit(cache=True)
def _unpack_state(code, y, R, tw):
    """Reference point (p0, p1, p2) of a plant state; rotation and 3-D twist into R and tw."""
    for a in range(3):
        for b in range(3):
            R[a, b] = 1.0 if a == b else 0.0
    for j in range(6):
        tw[j] = 0.0
    if code == 0:
        tw[0], tw[1] = y[2], y[3]
        return y[0], y[1], 0.0
    if code == 1:
        c, s = np.cos(y[2]), np.sin(y[2])
        R[0, 0], R[0, 1], R[1, 0], R[1, 1] = c, -s, s, c
        tw[0], tw[1], tw[5] = y[3], y[4], y[5]
        return y[0], y[1], 0.0
    if code == 2:
        tw[0], tw[1], tw[2] = y[3], y[4], y[5]
        return y[0], y[1], y[2]
    quat_rotation_into(y[3], y[4], y[5], y[6], R)
    for j in range(6):
        tw[j] = y[7 + j]
    return y[0], y[1], y[2]


@njit(cache=True)
def _state_pose(code, y):
    """p (3,), R (3, 3), twist6 (6,) from a plant state vector."""
    R = np.empty((3, 3))
    tw = np.empty(6)
    p0, p1, p2 = _unpack_state(code, y, R, tw)
    return np.array([p0, p1, p2]), R, tw


@njit(cache=True)
def plant_tensions(mode, k, L, command):
    """Cable tensions: force mode the (non-negative) command; length mode k (l - l0)^+."""
    n = L.shape[0]
    t = np.empty(n)
    for i in range(n):
        if mode == 0:
            t[i] = max(command[i], 0.0)
        else:
            t[i] = k[i] * max(L[i] - command[i], 0.0)
    return t


@njit(cache=True)
def state_lengths(code, anchors, attachments, y):
    p, R, tw = _state_pose(code, y)
    r, u, L = cable_geometry(anchors, attachments, p, R)
    return L


@njit(cache=True)
def rotation_log(R):
    """Rotation vector of a rotation matrix (the inverse of Rodrigues' formula)."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    ang = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if ang < 1e-7:
        return 0.5 * v
    if np.pi - ang < 1e-6:
        # near pi: axis from the largest diagonal of (R + I) / 2
        B = 0.5 * (R + np.eye(3))
        k = 0
        for j in range(1, 3):
            if B[j, j] > B[k, k]:
                k = j
        axis = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
        if axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2] < 0:
            axis = -axis
        return ang * axis / np.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    return ang / (2.0 * np.sin(ang)) * v


@njit(cache=True)
def pose_error_kernel(code, xd, x):
    """e = X_d - X, angles wrapped (1R2T), rotations as rotvec(R_d R^T) (3R3T)."""
    e = xd - x
    if code == 1:
        e[2] = (e[2] + np.pi) % (2.0 * np.pi) - np.pi
    elif code == 3:
        Rd = rotation_from_coords(code, xd)
        R = rotation_from_coords(code, x)
        e[3:6] = rotation_log(mat3_abt(Rd, R))
    return e


@njit(cache=True)
def control_step_1d(code, idx, anchors, attachments, k, mass, com, inertia, gravity, x, v, xd, vd, ad,
                    kp, kd, tmin, tmax, method, sigma, weights, cost, prevN, rank_tol):
    """One feedback-linearisation step with an r = 1 tension method (0 lp, 1 lbsc), compiled.

    Returns (code, tensions, N, lam_min, lam_max); code 0 means optimal, anything else
    asks the caller to redo the step on the general path (for its message and fallback).
    """
    m = idx.shape[0]
    e = pose_error_kernel(code, xd, x)
    a = ad + kd * (vd - v) + kp * e
    R = rotation_from_coords(code, x)
    tw = np.zeros(6)
    for j in range(m):
        tw[idx[j]] = v[j]
    M, bias = dynamics_terms(idx, mass, com, inertia, gravity, R, tw)
    w = matvec(M, a) + bias
    p = position_from_coords(code, x)
    r, u, L = cable_geometry(anchors, attachments, p, R)
    AT = structure(idx, r, u)
    tp, N, s = factor_structure(AT, w, rank_tol)
    n = tp.shape[0]
    t = np.zeros(n)
    if s[m - 1] <= rank_tol * max(s[0], 1e-300) or L.min() <= 1e-12:
        return 2, t, N, 0.0, 0.0
    dot, slope = 0.0, 0.0
    for i in range(N.shape[0]):
        dot += prevN[i, 0] * N[i, 0]
    if dot < 0:
        N = -N
    for i in range(N.shape[0]):
        slope += N[i, 0] * cost[i]
    D = derivative_blocks(idx, r, u, L)
    if method == 0:
        lo, hi = alpha_interval(tp, N[:, 0], tmin, tmax)
        if lo > hi + 1e-12 * max(1.0, abs(lo), abs(hi)):
            return 1, t, N, 0.0, 0.0
        hi = max(lo, hi)
        al, ok = _pick(lo, hi, slope)
        if not ok:
            return 3, t, N, 0.0, 0.0
        res = 0
    else:
        res, al, lam = lbsc_1d(AT, D, k, tp, N, tmin, tmax, weights, sigma, slope)
        if res != 0:
            return res, t, N, 0.0, 0.0
    for i in range(n):
        t[i] = min(max(tp[i] + al * N[i, 0], tmin[i]), tmax[i])
    lo_e, hi_e = sym_eig_extremes(stiffness_matrix(AT, D, k, t))
    return 0, t, N, lo_e, hi_e


@njit(cache=True)
def _chol_solve(A, b, m):
    """Solve A x = b for a small symmetric positive definite A (m x m), in place of b
    (b becomes NaN if A is not positive definite, which the integrator reports)."""
    ok, L = _cholesky(A)
    if not ok:
        b[:] = np.nan
        return
    for i in range(m):
        s = b[i]
        for q in range(i):
            s -= L[i, q] * b[q]
        b[i] = s / L[i, i]
    for i in range(m - 1, -1, -1):
        s = b[i]
        for q in range(i + 1, m):
            s -= L[q, i] * b[q]
        b[i] = s / L[i, i]


@njit(cache=True)
def _dynamics_into(code, idx, mass, com, inertia, gravity, R, tw, M, bias):
    """M and bias (C + g) into preallocated arrays; closed forms for 2T, 1R2T and 3T."""
    if code == 0 or code == 2:
        d = 2 if code == 0 else 3
        for a in range(d):
            for b in range(d):
                M[a, b] = mass if a == b else 0.0
            bias[a] = -mass * gravity[a]
        return
    if code == 1:
        rx = R[0, 0] * com[0] + R[0, 1] * com[1]
        ry = R[1, 0] * com[0] + R[1, 1] * com[1]
        w = tw[5]
        M[0, 0], M[0, 1], M[0, 2] = mass, 0.0, -mass * ry
        M[1, 0], M[1, 1], M[1, 2] = 0.0, mass, mass * rx
        M[2, 0], M[2, 1], M[2, 2] = -mass * ry, mass * rx, inertia[2, 2] + mass * (rx * rx + ry * ry)
        bias[0] = -mass * w * w * rx - mass * gravity[0]
        bias[1] = -mass * w * w * ry - mass * gravity[1]
        bias[2] = -mass * (rx * gravity[1] - ry * gravity[0])
        return
    Mf, bf = dynamics_terms(idx, mass, com, inertia, gravity, R, tw)
    M[:, :] = Mf
    bias[:] = bf


@njit(cache=True)
def plant_rhs(code, idx, anchors, attachments, k, mass, com, inertia, gravity, mode, command, wext, y, dy,
                   R, tw, w6, M, acc):
    """Time derivative of the plant state under cable tensions and an external wrench.

    Writes into ``dy``; ``R`` (3, 3), ``tw`` (6,), ``w6`` (6,), ``M`` (m, m), ``acc`` (m,)
    are work arrays (no allocation in the integrator's inner loop).
    """
    m = idx.shape[0]
    p0, p1, p2 = _unpack_state(code, y, R, tw)
    for j in range(6):
        w6[j] = 0.0
    for i in range(anchors.shape[0]):
        b0, b1, b2 = attachments[i, 0], attachments[i, 1], attachments[i, 2]
        r0 = R[0, 0] * b0 + R[0, 1] * b1 + R[0, 2] * b2
        r1 = R[1, 0] * b0 + R[1, 1] * b1 + R[1, 2] * b2
        r2 = R[2, 0] * b0 + R[2, 1] * b1 + R[2, 2] * b2
        c0 = anchors[i, 0] - p0 - r0
        c1 = anchors[i, 1] - p1 - r1
        c2 = anchors[i, 2] - p2 - r2
        li = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        if mode == 0:
            ti = max(command[i], 0.0)
        else:
            ti = k[i] * max(li - command[i], 0.0)
        f = ti / li
        u0, u1, u2 = c0 * f, c1 * f, c2 * f
        w6[0] += u0
        w6[1] += u1
        w6[2] += u2
        w6[3] += r1 * u2 - r2 * u1
        w6[4] += r2 * u0 - r0 * u2
        w6[5] += r0 * u1 - r1 * u0
    _dynamics_into(code, idx, mass, com, inertia, gravity, R, tw, M, acc)
    for j in range(m):
        acc[j] = w6[idx[j]] + wext[j] - acc[j]
    _chol_solve(M, acc, m)
    if code == 3:
        dy[0], dy[1], dy[2] = tw[0], tw[1], tw[2]
        w0, w1, w2 = tw[3], tw[4], tw[5]
        qw, qx, qy, qz = y[3], y[4], y[5], y[6]
        dy[3] = 0.5 * (-w0 * qx - w1 * qy - w2 * qz)
        dy[4] = 0.5 * (w0 * qw + w1 * qz - w2 * qy)
        dy[5] = 0.5 * (-w0 * qz + w1 * qw + w2 * qx)
        dy[6] = 0.5 * (w0 * qy - w1 * qx + w2 * qw)
        for j in range(6):
            dy[7 + j] = acc[j]
    else:
        for j in range(m):
            dy[j] = y[m + j]
            dy[m + j] = acc[j]


@njit(cache=True)
def rk4_integrate(code, idx, anchors, attachments, k, mass, com, inertia, gravity, mode, command,
                       wext_stages, y0, h):
    """:func:`rk4_integrate` on :func:`plant_rhs_lean` with preallocated stages."""
    y = y0.copy()
    nY = y.shape[0]
    m = idx.shape[0]
    k1 = np.empty(nY)
    k2 = np.empty(nY)
    k3 = np.empty(nY)
    k4 = np.empty(nY)
    tmp = np.empty(nY)
    R = np.empty((3, 3))
    tw = np.empty(6)
    w6 = np.empty(6)
    M = np.empty((m, m))
    acc = np.empty(m)
    for s in range(wext_stages.shape[0]):
        plant_rhs(code, idx, anchors, attachments, k, mass, com, inertia, gravity, mode, command,
                       wext_stages[s, 0], y, k1, R, tw, w6, M, acc)
        for j in range(nY):
            tmp[j] = y[j] + 0.5 * h * k1[j]
        plant_rhs(code, idx, anchors, attachments, k, mass, com, inertia, gravity, mode, command,
                       wext_stages[s, 1], tmp, k2, R, tw, w6, M, acc)
        for j in range(nY):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        plant_rhs(code, idx, anchors, attachments, k, mass, com, inertia, gravity, mode, command,
                       wext_stages[s, 1], tmp, k3, R, tw, w6, M, acc)
        for j in range(nY):
            tmp[j] = y[j] + h * k3[j]
        plant_rhs(code, idx, anchors, attachments, k, mass, com, inertia, gravity, mode, command,
                       wext_stages[s, 2], tmp, k4, R, tw, w6, M, acc)
        finite = True
        for j in range(nY):
            y[j] += (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not np.isfinite(y[j]):
                finite = False
        if code == 3:
            nq = np.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2 + y[6] ** 2)
            for j in range(3, 7):
                y[j] /= nq
        if not finite:
            return y
    return y


@njit(cache=True)
def com_wrench(code, idx, qpos, com, w):
    """A wrench about the reference point, (m,) in robot coordinates, as MuJoCo's
    ``xfrc_applied`` (6,): the same force and the moment about the centre of mass,
    ``tau_c = tau_p - r_c x F`` with ``r_c = R c`` (``qpos`` in MuJoCo's layout)."""
    R = np.eye(3)
    if code == 1:
        c, s = np.cos(qpos[2]), np.sin(qpos[2])
        R[0, 0], R[0, 1], R[1, 0], R[1, 1] = c, -s, s, c
    elif code == 3:
        quat_rotation_into(qpos[3], qpos[4], qpos[5], qpos[6], R)
    rc = mat3vec(R, com)
    out = np.zeros(6)
    for j in range(idx.shape[0]):
        out[idx[j]] = w[j]
    F = out[:3].copy()
    out[3] -= rc[1] * F[2] - rc[2] * F[1]
    out[4] -= rc[2] * F[0] - rc[0] * F[2]
    out[5] -= rc[0] * F[1] - rc[1] * F[0]
    return out


@njit(cache=True)
def state_coords(code, y):
    """Array-form pose and twist from a plant state vector."""
    if code == 3:
        p, R, tw = _state_pose(code, y)
        x = np.empty(6)
        x[:3] = y[:3]
        x[3:] = rotation_log(R)
        return x, y[7:13].copy()
    m = y.shape[0] // 2
    return y[:m].copy(), y[m:].copy()


@njit(cache=True)
def closed_loop_1d(code, idx, anchors, attachments, k, mass, com, inertia, gravity, kp, kd, tmin, tmax,
                   method, sigma, weights, cost, prevN, rank_tol, mode, h, max_len,
                   y0, k0, k1, refs, wext, poses, twists, commanded, actual, lam_lo, lam_hi, cmd0):
    """Controller (r = 1 fast path) and own plant in one compiled loop, control steps k0 .. k1-1.

    ``refs`` (steps, 3, m): reference pose, twist, acceleration per control step; ``wext``
    (steps, substeps, 3, m): disturbance at the RK stages.  Fills the log arrays in place.
    Returns (next step, state, null-space basis, last plant command, reason): reason 0 done,
    1 the tension step needs the general path at ``next step``, 2 NaN state, 3 a cable
    longer than ``max_len``.
    """
    y = y0.copy()
    N = prevN.copy()
    cmd = cmd0.copy()
    n = anchors.shape[0]
    for s in range(k0, k1):
        x, v = state_coords(code, y)
        poses[s] = x
        twists[s] = v
        L = state_lengths(code, anchors, attachments, y)
        actual[s] = plant_tensions(mode, k, L, cmd)
        res, t, Nn, lo, hi = control_step_1d(code, idx, anchors, attachments, k, mass, com, inertia, gravity,
                                             x, v, refs[s, 0], refs[s, 1], refs[s, 2], kp, kd, tmin, tmax,
                                             method, sigma, weights, cost, N, rank_tol)
        if res != 0:
            return s, y, N, cmd, 1
        N = Nn
        commanded[s] = t
        lam_lo[s] = lo
        lam_hi[s] = hi
        if mode == 0:
            cmd = t.copy()
        else:
            _, Ld = pose_structure(code, idx, anchors, attachments, refs[s, 0])
            for i in range(n):
                cmd[i] = Ld[i] - t[i] / k[i]
        y = rk4_integrate(code, idx, anchors, attachments, k, mass, com, inertia, gravity, mode, cmd,
                          wext[s], y, h)
        if not np.all(np.isfinite(y)):
            return s + 1, y, N, cmd, 2
        if state_lengths(code, anchors, attachments, y).max() > max_len:
            return s + 1, y, N, cmd, 3
    return k1, y, N, cmd, 0


@njit(cache=True)
def _solve_small_inplace(A, b):
    """Gaussian elimination with partial pivoting on A, b in place (b becomes x); ok flag."""
    r = A.shape[0]
    scale = 0.0
    for i in range(r):
        for j in range(r):
            scale = max(scale, abs(A[i, j]))
    scale = max(scale, 1e-300)
    for c in range(r):
        piv = c
        for i in range(c + 1, r):
            if abs(A[i, c]) > abs(A[piv, c]):
                piv = i
        if abs(A[piv, c]) <= 1e-12 * scale:
            return False
        if piv != c:
            for j in range(r):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            b[c], b[piv] = b[piv], b[c]
        for i in range(c + 1, r):
            f = A[i, c] / A[c, c]
            for j in range(c, r):
                A[i, j] -= f * A[c, j]
            b[i] -= f * b[c]
    for i in range(r - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, r):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]
    return True


@njit(cache=True)
def _solve_small(G, h):
    """Gaussian elimination with partial pivoting for a small square system; (ok, x)."""
    A = G.copy()
    x = h.copy()
    ok = _solve_small_inplace(A, x)
    return ok, x


@njit(cache=True)
def lp_vertices(tp, N, tmin, tmax, cost):
    """Exact LP ``min cost^T (tp + N a)`` s.t. ``tmin <= tp + N a <= tmax`` by vertex enumeration.

    For a bounded polytope (finite ``tmax``) in few dimensions r: every vertex lies on r
    active limits; all C(2n, r) choices are solved and checked.  Returns (found, alpha,
    centroid): the optimal vertex and the mean of all vertices (an interior point when the
    polytope is full-dimensional, used to start the LBSC interior-point method).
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
        if _solve_small_inplace(G, a):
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
                if obj < best:
                    best = obj
                    best_a[:] = a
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
    return found, best_a, centroid


@njit(cache=True)
def _cholesky(A):
    """(ok, L) with A = L L^T for a small symmetric matrix; ok False if not positive definite."""
    m = A.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        s = A[j, j]
        for q in range(j):
            s -= L[j, q] * L[j, q]
        if not s > 0.0:
            return False, L
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, m):
            s = A[i, j]
            for q in range(j):
                s -= L[i, q] * L[j, q]
            L[i, j] = s / L[j, j]
    return True, L


@njit(cache=True)
def _chol_inverse(L):
    """(L L^T)^-1 from a Cholesky factor."""
    m = L.shape[0]
    Linv = np.zeros((m, m))
    for j in range(m):
        Linv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, m):
            s = 0.0
            for q in range(j, i):
                s -= L[i, q] * Linv[q, j]
            Linv[i, j] = s / L[i, i]
    out = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            s = 0.0
            for q in range(max(i, j), m):
                s += Linv[q, i] * Linv[q, j]
            out[i, j] = s
    return out


@njit(cache=True)
def _barrier(F0, Fj, G, h, z, want_derivatives):
    """Log barrier of {z : G z < h, F0 + sum z_j Fj > 0}: (ok, value, gradient, Hessian)."""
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
        if want_derivatives:
            for j in range(d):
                g[j] += G[i, j] / s
                for k in range(d):
                    H[j, k] += G[i, j] * G[i, k] / (s * s)
    F = F0.copy()
    for j in range(d):
        F += z[j] * Fj[j]
    ok, L = _cholesky(F)
    if not ok:
        return False, np.inf, g, H
    for a in range(m):
        val -= 2.0 * np.log(L[a, a])
    if want_derivatives:
        Finv = _chol_inverse(L)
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


@njit(cache=True)
def barrier_lmi(c, F0, Fj, G, h, z0, gap_tol, stop_index, stop_above, gap0):
    """Minimise ``c^T z`` s.t. ``G z <= h`` and ``F0 + sum z_j Fj >= 0`` by a log-barrier
    interior-point method (Newton centring, t *= 20), from a strictly feasible ``z0``.

    Stops when the duality gap bound ``nu / t`` is below ``gap_tol`` (nu = rows + m), or,
    when ``stop_index >= 0``, as soon as ``z[stop_index] > stop_above`` after a centring.
    ``gap0`` estimates the initial suboptimality (it sets the first t = nu / gap0).  When
    rounding stalls the line search before ``gap_tol``, a gap below 10 ``gap_tol`` is
    accepted.  Returns (status, z, Newton steps): 0 converged (or stopped), 1 start
    infeasible, 2 no convergence.
    """
    d = z0.shape[0]
    z = z0.copy()
    ok, val, g, H = _barrier(F0, Fj, G, h, z, False)
    if not ok:
        return 1, z, 0
    nu = G.shape[0] + F0.shape[0]
    t = nu / max(gap0, 1e-300)
    steps = 0
    for outer in range(60):
        stalled = False
        for it in range(50):
            ok, val, g, H = _barrier(F0, Fj, G, h, z, True)
            grad = t * c + g
            okc, dz = _solve_small(H, -grad)
            steps += 1
            if not okc:
                stalled = True
                break
            dec = 0.0
            for j in range(d):
                dec -= grad[j] * dz[j]
            if dec * 0.5 <= 1e-8:
                break
            cdz = c @ dz
            a = 1.0
            accepted = False
            for ls in range(30):
                zn = z + a * dz
                okn, vn, gn, Hn = _barrier(F0, Fj, G, h, zn, False)
                # the change of t c^T z + barrier, without forming the (large) values themselves
                if okn and t * a * cdz + (vn - val) <= -0.25 * a * dec:
                    accepted = True
                    break
                a *= 0.5
            if not accepted:
                # no decrease measurable in floating point: centred as well as it can be if
                # the decrement is already small, a real stall otherwise
                stalled = dec * 0.5 > 1e-6
                break
            z = zn
            if stop_index >= 0 and z[stop_index] > stop_above:
                return 0, z, steps
        if stop_index >= 0 and z[stop_index] > stop_above:
            return 0, z, steps
        if nu / t < gap_tol:
            return 0, z, steps
        if stalled:
            return (0 if nu / t < 10.0 * gap_tol else 2), z, steps
        # predictor: follow the central path's tangent dz/dt = -H^-1 c toward the next t
        t_new = 20.0 * t
        ok, val, g, H = _barrier(F0, Fj, G, h, z, True)
        okc, dzdt = _solve_small(H, -c)
        if okc:
            a = 0.5 * (t_new - t)
            for ls in range(20):
                zn = z + a * dzdt
                okn, vn, gn, Hn = _barrier(F0, Fj, G, h, zn, False)
                if okn:
                    z = zn
                    break
                a *= 0.5
        t = t_new
    return 2, z, steps


@njit(cache=True)
def lbsc_1d_from_coords(code, idx, anchors, attachments, k, x, w, tmin, tmax, weights, sigma, cost, rank_tol):
    """LBSC at degree of redundancy 1 from an array-form pose, in one call.

    Returns (res, alpha, lambda_min, tensions, wrench residual, p, R, AT, tp, N, s) with
    ``res`` as in :func:`lbsc_1d`, or -1 when nothing was solved (singular pose, a cable of
    zero length, NaN or infinite input).
    """
    n = anchors.shape[0]
    t = np.zeros(n)
    if not (all_finite(x) and all_finite(w)):
        m = idx.shape[0]
        return -1, 0.0, np.nan, t, np.nan, np.zeros(3), np.eye(3), np.zeros((m, n)), t, np.zeros((n, 1)), np.zeros(m)
    p, R, AT, tp, N, s, lmin = problem_from_coords(code, idx, anchors, attachments, x, w, rank_tol)
    m = AT.shape[0]
    if s[m - 1] <= rank_tol * max(s[0], 1e-300) or lmin <= 1e-12:
        return -1, 0.0, np.nan, t, np.nan, p, R, AT, tp, N, s
    r, u, L = cable_geometry(anchors, attachments, p, R)
    D = derivative_blocks(idx, r, u, L)
    slope = 0.0
    for i in range(n):
        slope += N[i, 0] * cost[i]
    res, a, lam = lbsc_1d(AT, D, k, tp, N, tmin, tmax, weights, sigma, slope)
    for i in range(n):
        t[i] = min(max(tp[i] + a * N[i, 0], tmin[i]), tmax[i])
    resid = 0.0
    for j in range(m):
        e = -w[j]
        for i in range(n):
            e += AT[j, i] * t[i]
        resid += e * e
    return res, a, lam, t, np.sqrt(resid), p, R, AT, tp, N, s


@njit(cache=True)
def closed_form_from_coords(code, idx, anchors, attachments, x, w, tmin, tmax, rank_tol):
    """Pott's closed form ``t = t_p + N N^T t_m`` from an array-form pose, in one call.

    Returns (res, tensions, residual, AT, tp, N): res 0 within the limits, 1 outside them,
    -1 nothing solved (singular pose, zero-length cable, NaN or infinite input).
    """
    n = anchors.shape[0]
    m = idx.shape[0]
    t = np.zeros(n)
    if not (all_finite(x) and all_finite(w)):
        return -1, t, np.nan, np.zeros((m, n)), t, np.zeros((n, n - m))
    p, R, AT, tp, N, s, lmin = problem_from_coords(code, idx, anchors, attachments, x, w, rank_tol)
    if s[m - 1] <= rank_tol * max(s[0], 1e-300) or lmin <= 1e-12:
        return -1, t, np.nan, AT, tp, N
    r = N.shape[1]
    coef = np.zeros(r)
    for k in range(r):
        for i in range(n):
            coef[k] += N[i, k] * 0.5 * (tmin[i] + tmax[i])
    res = 0
    scale = 1.0
    for i in range(n):
        t[i] = tp[i]
        for k in range(r):
            t[i] += N[i, k] * coef[k]
        scale = max(scale, abs(t[i]))
    for i in range(n):
        if t[i] < tmin[i] - 1e-9 * scale or t[i] > tmax[i] + 1e-9 * scale:
            res = 1
    resid = 0.0
    for j in range(m):
        e = -w[j]
        for i in range(n):
            e += AT[j, i] * t[i]
        resid += e * e
    return res, t, np.sqrt(resid), AT, tp, N


@njit(cache=True)
def lam_min_affine(S0, Sk, a):
    """lambda_min(S0 + sum_k a_k Sk[k])."""
    S = S0.copy()
    for k in range(Sk.shape[0]):
        S += a[k] * Sk[k]
    return lam_min(S)


@njit(cache=True)
def lbsc_barrier(S0, Sk, tp, N, tmin, tmax, cost, sigma):
    """LBSC for r >= 2 with finite limits, end to end (see ``tensions._lbsc._lbsc_barrier``).

    Returns (code, alpha, lambda_min, Newton steps): 0 optimal with the bound inactive at
    the least-cost vertex, 1 optimal (interior point), 2 bound unreachable (alpha
    maximises lambda_min), 3 the wrench is out of reach, -1 hand over to the conic solver.
    """
    n, r = N.shape
    m = S0.shape[0]
    found, a_lp, centre = lp_vertices(tp, N, tmin, tmax, cost)
    if not found:
        return 3, a_lp, np.nan, 0
    lam_lp = lam_min_affine(S0, Sk, a_lp)
    if lam_lp >= sigma:
        return 0, a_lp, lam_lp, 0
    G = np.empty((2 * n, r))
    h = np.empty(2 * n)
    for i in range(n):
        for k in range(r):
            G[i, k] = N[i, k]
            G[n + i, k] = -N[i, k]
        h[i] = tmax[i] - tp[i]
        h[n + i] = tp[i] - tmin[i]
    scale = max(1.0, abs(sigma), np.abs(S0).max())
    # phase I: z = (alpha, lambda), minimise -lambda, stop once lambda > sigma
    G1 = np.zeros((2 * n, r + 1))
    G1[:, :r] = G
    F1 = np.empty((r + 1, m, m))
    F1[:r] = Sk
    F1[r] = -np.eye(m)
    z0 = np.empty(r + 1)
    z0[:r] = centre
    z0[r] = lam_min_affine(S0, Sk, centre) - 1e-3 * scale
    c1 = np.zeros(r + 1)
    c1[r] = -1.0
    margin = 1e-7 * scale
    st, z, it1 = barrier_lmi(c1, S0, F1, G1, h, z0, 1e-11 * scale, r, sigma + margin,
                             max(abs(sigma - z0[r]), 1e-6 * scale))
    if st != 0:
        return -1, a_lp, np.nan, it1
    alpha0 = z[:r].copy()
    lam_best = lam_min_affine(S0, Sk, alpha0)
    if z[r] <= sigma + margin:
        if lam_best < sigma - 1e-9 * scale:
            return 2, alpha0, lam_best, it1
        return -1, alpha0, lam_best, it1  # the feasible set is (nearly) a point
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
    F0 = S0 - sigma * np.eye(m)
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
    st, al, it2 = barrier_lmi(q, F0s, Sks, G, h, alpha0, 1e-8 * max(1.0, abs(cost0)), -1, 0.0, gap0)
    if st != 0:
        return -1, alpha0, np.nan, it1 + it2
    return 1, al, lam_min_affine(S0, Sk, al), it1 + it2
