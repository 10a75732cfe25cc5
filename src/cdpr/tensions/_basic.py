"""Direct methods: minimum-norm (pinv, eq. 7) and Pott's closed-form force distributions.

Closed form (Pott, Bruckmann, Mikelsons 2009): ``t = t_m + A^T# (w - A^T t_m)`` with the
mean tension ``t_m = (t_min + t_max)/2``.  Improved closed form (Pott 2014): while a
tension breaks a limit, fix the worst cable at that limit, move its wrench to the right
hand side and repeat the closed form on the remaining cables; fail when fewer than m
cables (or a rank-deficient set) remain.
"""

from __future__ import annotations

import numpy as np

from .. import _model
from .._model import finite_tension_max, robot_model
from ._continuity import limits_phrase
from ._direct_kernels import closed_form_batch, closed_form_direct, closed_form_tensions
from ._fallback import singular_result, wrench_infeasible_result
from ._problem import TensionProblem
from ._result import Status, TensionResult


def solve_pinv(problem: TensionProblem) -> TensionResult:
    """Minimum-norm solution ``t = A^T# w``; a failure when it breaks a limit."""
    if problem.singular:
        return singular_result(problem, "pinv")
    t = problem.particular.copy()
    if problem.within_limits(t):
        return problem.result("pinv", t, Status.OPTIMAL, "minimum-norm tensions are within the limits",
                              alpha=np.zeros(problem.r))
    i = int(np.argmax(np.maximum(problem.tmin - t, t - problem.tmax)))
    return problem.result(
        "pinv", t, Status.INFEASIBLE,
        f"minimum-norm tensions break {limits_phrase(problem)} (cable {i}: {t[i]:.4g} N outside "
        f"[{problem.tmin[i]:.4g}, {problem.tmax[i]:.4g}]); use 'lp', 'qp' or a closed form",
        alpha=np.zeros(problem.r))


def _closed_form_step(AT, w, tm):
    pinv = np.linalg.pinv(AT)
    return tm + pinv @ (w - AT @ tm)


def _require_finite_max(problem: TensionProblem, method: str) -> None:
    if not np.all(np.isfinite(problem.tmax)):
        raise ValueError(f"method {method!r} needs finite maximum tensions (it uses the mean of the limits)")


def closed_form_direct_serves(robot, options) -> bool:
    """The compiled one-call route serves the robot's own, finite limits (r >= 1)."""
    return robot.redundancy >= 1 and set(options) <= {"tracker"} and finite_tension_max(robot)


def solve_closed_form_direct(robot, x, w, tracker=None) -> TensionResult | None:
    """The closed form in one compiled call (see :func:`closed_form_direct_serves`); None hands over."""
    model = robot_model(robot)
    code, t, alpha, p, R, AT, tp, N, s, cert, res = closed_form_direct(model, x, w)
    if code == _model.HAND_OVER:
        return None
    if tracker is not None:
        N = tracker.align(N)
    if code == _model.OPTIMAL and cert == _model.CERT_OK:  # certified in the kernel: no second pass
        if tracker is not None:
            alpha = N.T @ (t - tp)  # in the tracker's basis
        return TensionResult(tensions=t, success=True, status=Status.OPTIMAL, message=CLOSED_FORM_OK,
                             method="closed-form", alpha=alpha, null_space=N, particular=tp, wrench_residual=float(res))
    problem = TensionProblem(robot, p, R, w, model.tension_min, model.tension_max, AT, tp, N, s)
    if code == _model.SINGULAR:
        return singular_result(problem, "closed-form")
    return _closed_form_outcome(problem, t, code == _model.OPTIMAL)


CLOSED_FORM_OK = "closed-form tensions within the limits"


def solve_closed_form_batch(robot, X, W, T, lam, res, codes) -> None:
    """:func:`solve_closed_form_direct` over poses X (N, m) and wrenches W (N, m), into the arrays given."""
    closed_form_batch(robot_model(robot), X, W, T, lam, res, codes)


def _closed_form_outcome(problem: TensionProblem, t: np.ndarray, within: bool) -> TensionResult:
    if within:
        return problem.result("closed-form", t, Status.OPTIMAL, CLOSED_FORM_OK)
    return problem.result("closed-form", np.clip(t, problem.tmin, problem.tmax), Status.INFEASIBLE,
                          f"closed-form tensions break {limits_phrase(problem)} (returned clipped to them, "
                          "which does not produce the wrench); try 'improved-closed-form' or 'lp'")


def solve_closed_form(problem: TensionProblem) -> TensionResult:
    """Pott's closed-form force distribution."""
    _require_finite_max(problem, "closed-form")
    if problem.singular:
        return singular_result(problem, "closed-form")
    # t_m + A^T# (w - A^T t_m) = t_p + N N^T t_m: the particular solution plus the mean's null part
    t, _, within = closed_form_tensions(problem.particular, problem.null_space, problem.tmin, problem.tmax)
    return _closed_form_outcome(problem, t, within)


def solve_improved_closed_form(problem: TensionProblem) -> TensionResult:
    """Pott's improved closed form: fix violating cables at their limits and repeat."""
    _require_finite_max(problem, "improved-closed-form")
    if problem.singular:
        return singular_result(problem, "improved-closed-form")
    n, m = problem.n, problem.m
    lo, hi = problem.tmin, problem.tmax
    t = np.empty(n)
    free = np.ones(n, dtype=bool)
    w = problem.wrench.copy()
    fixed = 0
    while True:
        ATf = problem.AT[:, free]
        if free.sum() < m or np.linalg.matrix_rank(ATf) < m:
            return wrench_infeasible_result(problem, "improved-closed-form",
                                            f" (after fixing {fixed} cables at their limits too few remain)")
        tm = 0.5 * (lo[free] + hi[free])
        tf = _closed_form_step(ATf, w, tm)
        span = hi[free] - lo[free]
        viol = np.maximum(lo[free] - tf, tf - hi[free]) / np.where(span > 0, span, 1.0)
        if viol.max() <= 1e-12:
            t[free] = tf
            return problem.result("improved-closed-form", t, Status.OPTIMAL,
                                  f"improved closed form: {fixed} cables fixed at their limits",
                                  iterations=fixed)
        k_local = int(np.argmax(viol))
        k = int(np.flatnonzero(free)[k_local])
        t[k] = lo[k] if tf[k_local] < lo[k] else hi[k]
        w = w - problem.AT[:, k] * t[k]
        free[k] = False
        fixed += 1
