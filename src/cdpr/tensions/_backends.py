"""Thin private wrappers around the numerical solvers (HiGHS, Clarabel, SciPy).

Kept in one place so every method shares the same status mapping.
"""

from __future__ import annotations

import functools
import threading
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.optimize import lsq_linear

from ._result import Status

_local = threading.local()


@functools.lru_cache(maxsize=1)
def _quiet_highs_class() -> type:
    """``highspy.Highs`` silenced from construction on, through its own options only.

    HiGHS writes its banner from C at the first call other than ``setOptionValue``, and
    ``highspy.Highs.__init__`` makes one (its ``enableCallbacks`` calls ``setCallback``):
    the options ``output_flag`` and ``log_to_console`` are therefore set on the C++ object
    just before that call.  Nothing touches the process's file descriptors (redirecting
    descriptor 1 races between threads and can silence stdout for good).
    """
    import highspy

    class QuietHighs(highspy.Highs):
        def enableCallbacks(self) -> None:  # called by highspy.Highs.__init__ before anything prints
            _silence(self)
            super().enableCallbacks()

    return QuietHighs


def _silence(h: Any) -> None:
    h.setOptionValue("output_flag", False)
    h.setOptionValue("log_to_console", False)


def _highs():
    """This thread's HiGHS instance (one per thread: an instance is not shared between threads)."""
    h = getattr(_local, "highs", None)
    if h is None:
        h = _quiet_highs_class()()
        _silence(h)  # also where a highspy version no longer calls enableCallbacks from __init__
        _local.highs = h
    return h


def highs_lp(
    c: NDArray, A: NDArray, row_lo: NDArray, row_hi: NDArray, col_lo: NDArray, col_hi: NDArray
) -> tuple[Status, NDArray | None, int, str]:
    """``min c^T x`` s.t. ``row_lo <= A x <= row_hi``, ``col_lo <= x <= col_hi`` (HiGHS, dense A)."""
    import highspy

    h = _highs()
    nrow, ncol = A.shape
    lp = highspy.HighsLp()
    lp.num_col_ = ncol
    lp.num_row_ = nrow
    lp.col_cost_ = np.asarray(c, dtype=float)
    lp.col_lower_ = np.asarray(col_lo, dtype=float)
    lp.col_upper_ = np.asarray(col_hi, dtype=float)
    lp.row_lower_ = np.asarray(row_lo, dtype=float)
    lp.row_upper_ = np.asarray(row_hi, dtype=float)
    Acsc = sp.csc_matrix(A)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = Acsc.indptr
    lp.a_matrix_.index_ = Acsc.indices
    lp.a_matrix_.value_ = Acsc.data
    lp.a_matrix_.num_col_ = ncol
    lp.a_matrix_.num_row_ = nrow
    h.clearSolver()
    h.passModel(lp)
    h.run()
    ms = h.getModelStatus()
    info = h.getInfo()
    iters = int(info.simplex_iteration_count)
    M = highspy.HighsModelStatus
    if ms == M.kOptimal:
        return Status.OPTIMAL, np.array(h.getSolution().col_value), iters, "optimal"
    if ms == M.kInfeasible:
        return Status.INFEASIBLE, None, iters, "infeasible"
    if ms in (M.kUnbounded, M.kUnboundedOrInfeasible):
        return Status.UNBOUNDED, None, iters, h.modelStatusToString(ms)
    return Status.SOLVER_ERROR, None, iters, h.modelStatusToString(ms)


def svec(S: NDArray) -> NDArray:
    """Scaled upper-triangle vectorisation (column-major, off-diagonals times sqrt 2), Clarabel's."""
    m = S.shape[-1]
    iu = np.triu_indices(m)
    # column-major upper triangle: order by column, then row
    order = np.lexsort((iu[0], iu[1]))
    rows, cols = iu[0][order], iu[1][order]
    scale = np.where(rows == cols, 1.0, np.sqrt(2.0))
    return S[..., rows, cols] * scale


def clarabel_solve(P, q, A, b, cones, *, tol: float = 1e-9):
    """Run Clarabel; returns (Status, x or None, iterations, message)."""
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = tol
    settings.tol_gap_rel = tol
    settings.tol_feas = tol
    solver = clarabel.DefaultSolver(sp.csc_matrix(P), np.asarray(q, float), sp.csc_matrix(A),
                                    np.asarray(b, float), cones, settings)
    sol = solver.solve()
    st = sol.status
    S = clarabel.SolverStatus
    name = str(st)
    if st in (S.Solved, S.AlmostSolved):
        return Status.OPTIMAL, np.array(sol.x), int(sol.iterations), name
    if st in (S.PrimalInfeasible, S.AlmostPrimalInfeasible):
        return Status.INFEASIBLE, None, int(sol.iterations), name
    if st in (S.DualInfeasible, S.AlmostDualInfeasible):
        return Status.UNBOUNDED, None, int(sol.iterations), name
    return Status.SOLVER_ERROR, None, int(sol.iterations), name


def closest_within_limits(AT: NDArray, w: NDArray, lo: NDArray, hi: NDArray) -> NDArray:
    """Tensions within the limits minimising ``|A^T t - w|`` (bounded least squares).

    Cables whose limits are equal are fixed there (the solver needs ``lo < hi``); a wrench
    too large to square in double precision still gives tensions within the limits."""
    t = np.array(lo, dtype=float)
    free = np.asarray(hi) > np.asarray(lo)
    if free.any():
        rhs = w - AT[:, ~free] @ t[~free]
        with np.errstate(over="ignore", invalid="ignore"):
            res = lsq_linear(AT[:, free], rhs, bounds=(lo[free], hi[free]), method="bvls", tol=1e-12)
        x = res.x if np.all(np.isfinite(res.x)) else 0.5 * (lo[free] + np.minimum(hi[free], lo[free] + 1.0))
        t[free] = np.clip(x, lo[free], hi[free])
    return t
