"""Small dense linear algebra for the compiled kernels (numba, no LAPACK, no package imports).

Explicit loops over matrices of a few rows: quick to compile, no allocation beyond the
result, and the same answer whatever BLAS is installed.  Every kernel module of the
package builds on these; this module imports nothing of ``cdpr``.

What the kernels do not use, because of its compile time (measured at numba's level 1,
first use in a process; see docs/architecture.md "Compile time"): assignment of an array
into a slice (``M[:3, 3:] = S``: its shape check formats an error message, about 2 s),
``np.sort`` (0.9 s), ``np.abs(A).max()`` (0.4 s), ``x.min()`` (0.4 s), ``np.linalg.solve`` (2 s) and array
expressions (``A + a * B``, ``P / L``: a broadcasting loop each, about 0.3 s a function);
the loops below (:func:`copy_block`, :func:`copy_segment`, :func:`sort_small`,
:func:`abs_max`, :func:`solve_columns`, :func:`pencil_at`, :func:`add_scaled`,
:func:`minus_identity`, :func:`vec_axpy`, :func:`sym_part`, :func:`vec_min`, :func:`vec_sum`) do the same,
with the same floating-point operations in the same order.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def copy_block(dst, r0, c0, src):
    """``dst[r0:r0 + a, c0:c0 + b] = src`` for src (a, b), without the slice's shape check."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[r0 + i, c0 + j] = src[i, j]


@njit(cache=True)
def copy_segment(dst, i0, src):
    """``dst[i0:i0 + k] = src`` for src (k,), without the slice's shape check."""
    for i in range(src.shape[0]):
        dst[i0 + i] = src[i]


@njit(cache=True)
def sort_small(x):
    """Ascending copy of a short vector (insertion sort: a few entries)."""
    out = x.copy()
    for i in range(1, out.shape[0]):
        v = out[i]
        j = i - 1
        while j >= 0 and out[j] > v:
            out[j + 1] = out[j]
            j -= 1
        out[j + 1] = v
    return out


@njit(cache=True)
def abs_max(A):
    """Largest absolute entry of an array (0 for an empty one)."""
    best = 0.0
    for v in A.ravel():
        if abs(v) > best:
            best = abs(v)
    return best


@njit(cache=True)
def pencil_at(A, B, a):
    """A + a B, a new matrix (A, B of one shape, a a number)."""
    r, c = A.shape
    out = np.empty((r, c))
    for i in range(r):
        for j in range(c):
            out[i, j] = A[i, j] + a * B[i, j]
    return out


@njit(cache=True)
def add_scaled(F, a, M):
    """F += a M in place (F, M of one shape, a a number)."""
    r, c = F.shape
    for i in range(r):
        for j in range(c):
            F[i, j] += a * M[i, j]


@njit(cache=True)
def minus_identity(S, s):
    """S - s I, a new matrix (S square, s a number)."""
    out = S.copy()
    for i in range(S.shape[0]):
        out[i, i] = S[i, i] - s
    return out


@njit(cache=True)
def vec_axpy(x, a, d):
    """x + a d, a new vector (x, d (k,), a a number)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = x[i] + a * d[i]
    return out


@njit(cache=True)
def sym_part(K):
    """0.5 (K + K^T), a new matrix (K square)."""
    m = K.shape[0]
    out = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            out[i, j] = 0.5 * (K[i, j] + K[j, i])
    return out


@njit(cache=True)
def vec_min(x):
    """The least entry of x (k,), NaN if any entry is NaN (as ``x.min()``); inf when empty."""
    best = np.inf
    for i in range(x.shape[0]):
        v = x[i]
        if np.isnan(v):
            return v
        if v < best:
            best = v
    return best


@njit(cache=True)
def vec_sum(x):
    """x[0] + x[1] + ... in order (as numba's ``x.sum()``)."""
    total = 0.0
    for i in range(x.shape[0]):
        total += x[i]
    return total


@njit(cache=True)
def skew3(v):
    """The skew-symmetric matrix [v]x of a 3-vector."""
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
def all_finite(x):
    """True when every entry of the array is finite."""
    for v in x.ravel():
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def det3(M):
    """Determinant of a 3x3 matrix."""
    return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
            - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
            + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))


@njit(cache=True)
def sym_eigvals3(S):
    """Ascending eigenvalues of a symmetric 3x3 matrix in closed form (Smith 1961).

    The trigonometric form loses accuracy when two eigenvalues nearly coincide (the arccos
    argument near +-1); there the Jacobi method takes over, so the result is accurate to
    about 1e-13 of the largest eigenvalue in every case (tested against LAPACK).
    """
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
    if abs(r) > 1.0 - 1e-6:
        return sym_eigvals_jacobi(S)
    phi = np.arccos(r) / 3.0
    e_hi = q + 2.0 * p * np.cos(phi)
    e_lo = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    out[0], out[1], out[2] = e_lo, 3.0 * q - e_lo - e_hi, e_hi
    return out


@njit(cache=True)
def sym_eigvals_jacobi(S):
    """Ascending eigenvalues of a small symmetric matrix by cyclic Jacobi rotations.

    Each rotation zeroes one off-diagonal entry; sweeps repeat until the off-diagonal part
    is below 1e-15 of the Frobenius norm (quadratic convergence: a few sweeps for m <= 6).
    Accurate to the rounding of the entries, as LAPACK's ``syevd`` but without it.
    """
    m = S.shape[0]
    A = S.copy()
    norm = 0.0
    for i in range(m):
        for j in range(m):
            norm += A[i, j] * A[i, j]
    tol = 1e-30 * max(norm, 1e-300)
    for _sweep in range(50):
        off = 0.0
        for i in range(m):
            for j in range(i + 1, m):
                off += A[i, j] * A[i, j]
        if off <= tol:
            break
        for p in range(m - 1):
            for q in range(p + 1, m):
                apq = A[p, q]
                if apq == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):
                    akp, akq = A[k, p], A[k, q]
                    A[k, p] = c * akp - s * akq
                    A[k, q] = s * akp + c * akq
                for k in range(m):
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k] = c * apk - s * aqk
                    A[q, k] = s * apk + c * aqk
    out = np.empty(m)
    for i in range(m):
        out[i] = A[i, i]
    return sort_small(out)


@njit(cache=True)
def sym_eigvals(S):
    """Ascending eigenvalues of a small symmetric matrix (closed form for 3x3, else Jacobi)."""
    if S.shape[0] == 3:
        return sym_eigvals3(S)
    return sym_eigvals_jacobi(S)


@njit(cache=True)
def lam_min(S):
    """Smallest eigenvalue of a small symmetric matrix."""
    return sym_eigvals(S)[0]


@njit(cache=True)
def sym_eig_extremes(K):
    """(lambda_min, lambda_max) of sym(K)."""
    ev = sym_eigvals(sym_part(K))
    return ev[0], ev[-1]


@njit(cache=True)
def solve_small_inplace(A, b):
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
def solve_small(G, h):
    """Gaussian elimination with partial pivoting for a small square system; (ok, x)."""
    A = G.copy()
    x = h.copy()
    ok = solve_small_inplace(A, x)
    return ok, x


@njit(cache=True)
def solve_columns(A, B):
    """(ok, X) with A X = B for a small square A and B (r, k), column by column by
    :func:`solve_small_inplace`; ok False where a pivot is below 1e-12 of A's largest entry."""
    r, k = B.shape
    X = np.empty((r, k))
    col = np.empty(r)
    for j in range(k):
        W = A.copy()
        for i in range(r):
            col[i] = B[i, j]
        if not solve_small_inplace(W, col):
            return False, X
        for i in range(r):
            X[i, j] = col[i]
    return True, X


@njit(cache=True)
def cholesky(A):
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
def chol_inverse(L):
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
def chol_solve(A, b):
    """Solve A x = b for a small symmetric positive definite A (m x m), in place of b
    (b becomes NaN if A is not positive definite, which the integrator reports)."""
    m = A.shape[0]
    ok, L = cholesky(A)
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
