"""Solver fallback for wrench closure and wrench feasibility: one HiGHS LP per pose.

Used where the exact enumerations of :mod:`._kernels` would take more than
:data:`~cdpr.workspace.conditions.MAX_COMBINATIONS` column choices (robots with many
cables).  A Python loop over the poses of a chunk (a fallback, not a kernel); each pose
takes the structure matrix and the gravity load from the same compiled code as the exact
path, so the two answer the same question about the same numbers.

* Closure: rank m (singular values, ``s_min > 1e-10 s_max``) and ``max s`` s.t.
  ``A^T t = 0``, ``sum t = 1``, ``t >= s``, ``t >= 0`` positive (``> CLOSURE_TOL``): a
  strictly positive null vector exists.
* Feasibility: for each vertex w of the required set, ``max s`` s.t. ``A^T t = w``,
  ``t_min + s <= t <= t_max - s`` (``s <= 1``) at least ``-tol``: w is ``A^T t`` for some t
  within the limits.  Stops at the first vertex out of reach.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._kinematics_kernels import frame
from ..tensions._backends import highs_lp
from ..tensions._result import Status
from . import _kernels as K

#: a closure margin (share of the unit tension sum on the smallest cable) above this counts
CLOSURE_TOL = 1e-9
#: relative size of the smallest singular value below which A^T counts as rank-deficient
RANK_TOL = 1e-10


def closure_lp(AT: NDArray[np.float64]) -> bool:
    """Wrench closure of A^T (m, n) by one LP (module docstring)."""
    m, n = AT.shape
    if n <= m:
        return False
    sv = np.linalg.svd(AT, compute_uv=False)
    if not sv[-1] > RANK_TOL * sv[0]:
        return False
    # variables (t (n,), s); rows: A^T t = 0, sum t = 1, t_i - s >= 0
    A = np.zeros((m + 1 + n, n + 1))
    A[:m, :n] = AT
    A[m, :n] = 1.0
    A[m + 1:, :n] = np.eye(n)
    A[m + 1:, n] = -1.0
    lo = np.zeros(m + 1 + n)
    lo[m] = 1.0
    hi = np.r_[np.zeros(m), 1.0, np.full(n, np.inf)]
    c = np.zeros(n + 1)
    c[n] = -1.0
    status, z, _, _ = highs_lp(c, A, lo, hi, np.r_[np.zeros(n), -1.0], np.r_[np.full(n, np.inf), 1.0])
    return status == Status.OPTIMAL and z is not None and float(z[n]) > CLOSURE_TOL


def feasible_lp(AT: NDArray[np.float64], tmin: NDArray[np.float64], tmax: NDArray[np.float64],
                W: NDArray[np.float64], tol: float) -> bool:
    """Every row w of W (k, m) is ``A^T t`` for some ``tmin <= t <= tmax`` (one LP per row,
    module docstring); ``tol`` the slack (N) below zero still accepted."""
    m, n = AT.shape
    # variables (t (n,), s); rows: A^T t = w, t_i - s >= tmin_i, t_i + s <= tmax_i
    A = np.zeros((m + 2 * n, n + 1))
    A[:m, :n] = AT
    A[m:m + n, :n] = np.eye(n)
    A[m:m + n, n] = -1.0
    A[m + n:, :n] = np.eye(n)
    A[m + n:, n] = 1.0
    lo = np.r_[np.zeros(m), tmin, np.full(n, -np.inf)]
    hi = np.r_[np.zeros(m), np.full(n, np.inf), tmax]
    c = np.zeros(n + 1)
    c[n] = -1.0
    col_lo = np.full(n + 1, -np.inf)
    col_hi = np.r_[np.full(n, np.inf), 1.0]
    for w in W:
        lo[:m] = w
        hi[:m] = w
        status, z, _, _ = highs_lp(c, A, lo, hi, col_lo, col_hi)
        if status != Status.OPTIMAL or z is None or not float(z[n]) >= -tol:
            return False
    return True


def closure_lp_batch(model: Any, X: NDArray[np.float64], out: NDArray[np.bool_]) -> None:
    """Wrench closure at each pose X (N, m) into out (N,) bool, one LP per pose."""
    for k in range(X.shape[0]):
        AT, lmin = K.structure_at(model, X[k])
        out[k] = bool(lmin > 0.0) and closure_lp(AT)


def feasible_lp_batch(model: Any, X: NDArray[np.float64], offsets: NDArray[np.float64], use_gravity: bool,
                      tol: float, out: NDArray[np.bool_]) -> None:
    """Wrench feasibility at each pose X (N, m) of the required wrenches ``offsets`` (k, m)
    plus, with ``use_gravity``, the gravity load, into out (N,) bool; one LP per pose and
    vertex."""
    m = offsets.shape[1]
    for k in range(X.shape[0]):
        AT, lmin = K.structure_at(model, X[k])
        if not lmin > 0.0:
            out[k] = False
            continue
        g = np.zeros(m)
        if use_gravity:
            K.gravity_wrench_at(model, frame(model, X[k])[1], g)
        out[k] = feasible_lp(AT, model.tension_min, model.tension_max, offsets + g, tol)
