"""Continuous tensions: the tie-break between equal optima and the tension-step bound.

A linear objective (``lp``, ``lbsc``, ``stiffness-equality``) can have a face of optima, not
one point: at a symmetric pose the cost is flat along the null space.  The tie-break takes
the optimum closest (2-norm) to a reference: the previous tensions where they are given
(``previous=``), else the least-norm tensions (the optimum closest to ``A^T# w``).  At degree
of redundancy 1 this is exact (:func:`~._problem_kernels.pick_alpha`); at higher degrees a
second stage (:func:`closest_optimum`) minimises ``|alpha - alpha_ref|^2`` over the tension
polytope with the cost held at the optimum to a tolerance (Clarabel).

The tension-step bound ``max_tension_step`` d (N) narrows the limits to within d of the
previous tensions (:func:`~._problem_kernels.step_limits`), so every method keeps
``|t_i - t_prev,i| <= d``; a request it makes infeasible says so
(:func:`step_bound_note`).  See docs/conventions.md, "Continuous tensions".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._backends import clarabel_solve, closest_within_limits
from ._problem import TensionProblem
from ._result import Status

#: the second stage keeps the cost within this fraction of max(1, |optimal cost|) of the optimum
OPTIMUM_TOL = 1e-9


def closest_optimum(problem: TensionProblem, c: NDArray[np.float64], alpha_opt: NDArray[np.float64],
                    lmi: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> NDArray[np.float64] | None:
    """The optimum closest to the reference (:meth:`TensionProblem.reference_alpha`), r >= 2.

    ``min |alpha - alpha_ref|^2`` s.t. ``t_min <= t_p + N alpha <= t_max`` and
    ``c^T (t_p + N alpha) <= c^T t* + tol`` with ``t* = t_p + N alpha_opt`` an optimum and
    ``tol = OPTIMUM_TOL max(1, |c^T t*|)``; ``lmi`` (G, h) adds the PSD constraint
    ``h - G alpha`` in Clarabel's scaled-triangle form (LBSC's stiffness bound).  Returns
    alpha (r,) polished onto the limits it touches, or None when Clarabel does not solve it
    (the caller keeps ``alpha_opt``).
    """
    import clarabel


    Nn, tp = problem.null_space, problem.particular
    q = Nn.T @ c
    opt = float(c @ problem.tension_of(alpha_opt))
    tol = OPTIMUM_TOL * max(1.0, abs(opt))
    fin = np.isfinite(problem.tmax)
    A = np.vstack([Nn[fin], -Nn, q[None, :]])
    b = np.concatenate([(problem.tmax - tp)[fin], tp - problem.tmin, [opt + tol - float(c @ tp)]])
    cones = [clarabel.NonnegativeConeT(len(b))]
    if lmi is not None:
        A = np.vstack([A, lmi[0]])
        b = np.concatenate([b, lmi[1]])
        cones.append(clarabel.PSDTriangleConeT(int(round((np.sqrt(8 * len(lmi[1]) + 1) - 1) / 2))))
    r = problem.r
    status, x, _, _ = clarabel_solve(np.eye(r), -problem.reference_alpha(), A, b, cones)
    if status != Status.OPTIMAL or x is None or not np.all(np.isfinite(x)):
        return None
    return problem.polish(x)


def tie_note(problem: TensionProblem) -> str:
    """How a tie was broken, for a result's message."""
    return ("; optimum not unique: the one closest to the previous tensions" if problem.previous is not None
            else "; optimum not unique: the least-norm one")


def limits_phrase(problem: TensionProblem) -> str:
    """'the tension limits', with the step bound where one narrows them (for messages)."""
    if problem.max_step is None:
        return "the tension limits"
    return f"the tension limits and within max_tension_step = {problem.max_step:.6g} N of the previous tensions"


def step_bound_note(problem: TensionProblem) -> str:
    """For an infeasible request under a tension-step bound: whether the bound is what makes it
    infeasible (the limits alone reach the wrench) or the wrench is out of reach anyway; ''
    without a bound."""
    if problem.max_step is None or problem.base_limits is None:
        return ""
    lo, hi = problem.base_limits
    t = closest_within_limits(problem.AT, problem.wrench, lo, hi)
    reach = problem.residual(t) <= 1e-8 * max(1.0, float(np.linalg.norm(problem.wrench)))
    d = problem.max_step
    if reach:
        return (f" and within max_tension_step = {d:.6g} N of the previous tensions (the limits alone reach the "
                "wrench: the step bound makes it infeasible)")
    return f" (nor within max_tension_step = {d:.6g} N of the previous tensions)"
