"""Best-effort answers for requests that cannot be met, shared by every method."""

from __future__ import annotations

from ._backends import closest_within_limits
from ._continuity import step_bound_note
from ._problem import TensionProblem
from ._result import Status, TensionResult


def singular_result(problem: TensionProblem, method: str) -> TensionResult:
    """A rank-deficient structure matrix: a reported failure, no tensions."""
    s = problem.singular_values
    return problem.result(method, None, Status.SINGULAR,
                          f"singular pose: structure matrix rank < {problem.m} "
                          f"(smallest singular value {s[-1]:.3g}, largest {s[0]:.3g})")


def wrench_infeasible_result(problem: TensionProblem, method: str, why: str = "") -> TensionResult:
    """The wrench cannot be produced within the limits: the closest wrench that can."""
    t = closest_within_limits(problem.AT, problem.wrench, problem.tmin, problem.tmax)
    res = problem.residual(t)
    bound = step_bound_note(problem)
    within = "the limits and the step bound" if bound else "the limits"
    msg = (f"infeasible: the wrench cannot be produced with tensions within the limits{bound}{why}; "
           f"returned the tensions within {within} closest to it (wrench error {res:.3g})")
    return problem.result(method, t, Status.INFEASIBLE, msg)
