"""Least 2-norm tensions within limits: ``min |t - t_ref|^2`` s.t. ``A^T t = w`` and limits.

With ``t = t_p + N alpha`` and ``N^T t_p = 0`` the objective is ``|alpha - N^T t_ref|^2``
plus a constant, so for degree of redundancy 1 the optimum is the projection of
``N^T t_ref`` onto the feasible alpha interval (exact).  Otherwise Clarabel solves the QP.
"""

from __future__ import annotations

import numpy as np

from ._backends import clarabel_solve
from ._fallback import singular_result, wrench_infeasible_result
from ._problem import TensionProblem
from ._problem_kernels import interval_is_empty
from ._result import Status, TensionResult


def solve_qp(problem: TensionProblem, reference=None) -> TensionResult:
    """Least-squares tensions (closest to ``reference``, default 0) within the limits."""
    if problem.singular:
        return singular_result(problem, "qp")
    n, r = problem.n, problem.r
    tref = np.zeros(n) if reference is None else np.asarray(reference, dtype=float)
    if tref.shape != (n,) or not np.all(np.isfinite(tref)):
        raise ValueError(f"reference must have shape ({n},) with finite entries; got {tref.shape}")
    target = problem.null_space.T @ (tref - problem.particular)
    if r == 0:
        t = problem.particular
        if problem.within_limits(t):
            return problem.result("qp", t.copy(), Status.OPTIMAL, "unique tensions (no redundancy) within the limits")
        return wrench_infeasible_result(problem, "qp")
    if r == 1:
        lo, hi = problem.alpha_bounds_1d()
        if interval_is_empty(lo, hi):
            return wrench_infeasible_result(problem, "qp")
        alpha = np.array([min(max(target[0], lo), max(lo, hi))])
        t = np.clip(problem.tension_of(alpha), problem.tmin, problem.tmax)
        return problem.result("qp", t, Status.OPTIMAL, "optimal (exact, degree of redundancy 1)", alpha=alpha)
    import clarabel

    Nn = problem.null_space
    fin = np.isfinite(problem.tmax)
    A = np.vstack([Nn[fin], -Nn])
    b = np.concatenate([(problem.tmax - problem.particular)[fin], problem.particular - problem.tmin])
    status, x, iters, msg = clarabel_solve(np.eye(r), -target, A, b, [clarabel.NonnegativeConeT(len(b))])
    if status == Status.OPTIMAL:
        x = problem.polish(x)
        t = np.clip(problem.tension_of(x), problem.tmin, problem.tmax)
        return problem.result("qp", t, status, f"optimal (Clarabel, {iters} iterations)", alpha=x, iterations=iters)
    if status == Status.INFEASIBLE:
        return wrench_infeasible_result(problem, "qp")
    return problem.result("qp", None, status, f"Clarabel: {msg}", iterations=iters)
