"""Linear programmes: tension optimisation (paper eqs. 9-10) and stiffness equality (22-24).

``lp``: ``min c^T t`` s.t. ``A^T t = w``, ``t_min <= t <= t_max`` (c defaults to ones: the
sum of tensions; the paper's ``beta^T alpha`` objective is ``c = N beta``).  For degree
of redundancy 0 or 1 the optimum is found exactly (an end of the feasible alpha
interval); for small degrees with finite limits by exact enumeration of the vertices of
the alpha polytope (compiled); otherwise HiGHS solves it.

``stiffness-equality``: the tensions must also give ``K(alpha) = K_d`` (all m x m
entries).  The equality is linear in alpha; its solution set is found by least squares
and an SVD, then the limits and the objective are handled over that set.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _model
from .._model import kernel_array, robot_model
from ._backends import highs_lp
from ._continuity import closest_optimum, tie_note
from ._direct_kernels import lp_1d_batch, lp_1d_direct
from ._fallback import singular_result, wrench_infeasible_result
from ._lp_kernels import lp_vertices
from ._problem import TensionProblem
from ._problem_kernels import interval_is_empty, pick_alpha
from ._result import Status, TensionResult


def tension_cost(problem: TensionProblem, cost=None, beta=None) -> np.ndarray:
    """Objective on tensions (n,) from ``cost`` (on t) or ``beta`` (on alpha, the paper's)."""
    if cost is not None and beta is not None:
        raise ValueError("give either 'cost' (weights on tensions) or 'beta' (weights on alpha), not both")
    if beta is not None:
        b = np.asarray(beta, dtype=float)
        if b.shape != (problem.r,) or not np.all(np.isfinite(b)):
            raise ValueError(f"beta must have shape ({problem.r},) (one weight per null-space direction); "
                             f"got {b.shape}")
        return problem.null_space @ b
    if cost is None:
        return np.ones(problem.n)
    c = np.asarray(cost, dtype=float)
    if c.shape != (problem.n,) or not np.all(np.isfinite(c)):
        raise ValueError(f"cost must have shape ({problem.n},) with finite entries; got {c.shape}")
    return c


VERTEX_LIMIT = 5000


def vertex_enumeration_applies(problem: TensionProblem) -> bool:
    """Exact vertex enumeration is used for bounded tensions and at most VERTEX_LIMIT vertices."""
    return bool(np.all(np.isfinite(problem.tmax))) and math.comb(2 * problem.n, problem.r) <= VERTEX_LIMIT


def solve_lp(problem: TensionProblem, cost=None, beta=None) -> TensionResult:
    """Tension optimisation: the least-cost tensions within the limits."""
    if problem.singular:
        return singular_result(problem, "lp")
    c = tension_cost(problem, cost, beta)
    if problem.r == 0:
        t = problem.particular
        if problem.within_limits(t):
            return problem.result("lp", t.copy(), Status.OPTIMAL, "unique tensions (no redundancy) within the limits")
        return wrench_infeasible_result(problem, "lp", " (no redundancy: the unique tensions break them)")
    if problem.r == 1:
        lo, hi = problem.alpha_bounds_1d()
        if interval_is_empty(lo, hi):
            return wrench_infeasible_result(problem, "lp")
        hi = max(lo, hi)
        a, bounded = pick_alpha(lo, hi, float(problem.null_space[:, 0] @ c), float(np.linalg.norm(c)),
                                float(problem.reference_alpha()[0]))
        if not bounded:
            return problem.result("lp", None, Status.UNBOUNDED, "unbounded: the cost decreases without limit")
        alpha = np.array([a])
        t = np.clip(problem.tension_of(alpha), problem.tmin, problem.tmax)
        return problem.result("lp", t, Status.OPTIMAL, LP_OPTIMAL_1D, alpha=alpha)
    if vertex_enumeration_applies(problem):
        found, alpha, _, tied = lp_vertices(problem.particular, problem.null_space, problem.tmin, problem.tmax,
                                            kernel_array(c))
        if not found:
            return wrench_infeasible_result(problem, "lp")
        msg = f"optimal (exact vertex enumeration, degree of redundancy {problem.r})"
        if tied:  # a face of optima: the one closest to the reference (tie-break, _continuity)
            closest = closest_optimum(problem, c, alpha)
            if closest is not None:
                alpha, msg = closest, msg + tie_note(problem)
        t = np.clip(problem.tension_of(alpha), problem.tmin, problem.tmax)
        return problem.result("lp", t, Status.OPTIMAL, msg, alpha=alpha)
    status, x, iters, msg = highs_lp(c, problem.AT, problem.wrench, problem.wrench, problem.tmin, problem.tmax)
    if status == Status.OPTIMAL and x is not None:
        # HiGHS says nothing of other optima: the second stage takes the one closest to the reference
        closest = closest_optimum(problem, c, problem.alpha_of(x))
        if closest is not None:
            x = np.clip(problem.tension_of(closest), problem.tmin, problem.tmax)
        return problem.result("lp", x, status, f"optimal (HiGHS, {iters} iterations; the optimum closest to the "
                              f"{'previous' if problem.previous is not None else 'least-norm'} tensions)",
                              iterations=iters)
    if status == Status.INFEASIBLE:
        return wrench_infeasible_result(problem, "lp")
    return problem.result("lp", None, status, f"HiGHS: {msg}", iterations=iters)


LP_OPTIMAL_1D = "optimal (exact, degree of redundancy 1)"


def _valid_cost(robot, cost) -> np.ndarray | None:
    if cost is None:
        return np.ones(robot.n_cables)
    if np.shape(cost) != (robot.n_cables,) or not np.all(np.isfinite(cost)):
        return None
    return kernel_array(cost)


def lp_direct_serves(robot, options) -> bool:
    """The compiled one-call route serves degree of redundancy 1 with the robot's limits and
    a valid ``cost`` (no ``beta``; anything else takes the general path, which checks it)."""
    return (robot.redundancy == 1 and set(options) <= {"cost", "tracker"}
            and _valid_cost(robot, options.get("cost")) is not None)


def solve_lp_direct(robot, x, w, cost=None, tracker=None) -> TensionResult | None:
    """The r = 1 least-cost tensions in one compiled call (see :func:`lp_direct_serves`); None hands over."""
    model = robot_model(robot)
    c = _valid_cost(robot, cost)
    code, a, t, p, R, AT, tp, N, s, cert, res = lp_1d_direct(model, x, w, c)
    if code == _model.HAND_OVER:
        return None
    if tracker is not None:
        N, a = tracker.align_1d(N, a)
    if code == _model.OPTIMAL and cert == _model.CERT_OK:  # certified in the kernel
        return TensionResult(tensions=t, success=True, status=Status.OPTIMAL, message=LP_OPTIMAL_1D, method="lp",
                             alpha=np.array([a]), null_space=N, particular=tp, wrench_residual=float(res))
    problem = TensionProblem(robot, p, R, w, model.tension_min, model.tension_max, AT, tp, N, s)
    if code == _model.SINGULAR:
        return singular_result(problem, "lp")
    if code == _model.INFEASIBLE:
        return wrench_infeasible_result(problem, "lp")
    if code == _model.UNBOUNDED:
        return problem.result("lp", None, Status.UNBOUNDED, "unbounded: the cost decreases without limit")
    return problem.result("lp", t, Status.OPTIMAL, LP_OPTIMAL_1D, alpha=np.array([a]))


def solve_lp_batch(robot, X, W, T, lam, res, codes, cost=None) -> None:
    """:func:`solve_lp_direct` over poses X (N, m) and wrenches W (N, m), into the arrays given."""
    lp_1d_batch(robot_model(robot), X, W, _valid_cost(robot, cost), T, lam, res, codes)


def solve_stiffness_equality(problem: TensionProblem, desired_stiffness=None, cost=None, beta=None,
                             tol: float = 1e-6) -> TensionResult:
    """Tensions within limits with ``K(alpha) = K_d`` (paper eqs. 22-24), least cost."""
    method = "stiffness-equality"
    if desired_stiffness is None:
        raise ValueError("method 'stiffness-equality' needs desired_stiffness (an m x m matrix)")
    Kd = np.asarray(desired_stiffness, dtype=float)
    m = problem.m
    if Kd.shape != (m, m) or not np.all(np.isfinite(Kd)):
        raise ValueError(f"desired_stiffness must be a finite ({m}, {m}) matrix; got shape {Kd.shape}")
    if problem.singular:
        return singular_result(problem, method)
    c = tension_cost(problem, cost, beta)
    K0, Kk = problem.affine_stiffness()
    G = Kk.reshape(problem.r, m * m).T  # (m*m, r)
    rhs = (Kd - K0).reshape(-1)
    scale = max(1.0, float(np.abs(Kd).max()), float(np.abs(K0).max()))
    if problem.r == 0:
        return _stiffness_equality_unique(problem, Kd, K0, tol * scale)
    if problem.r:
        a_ls, *_ = np.linalg.lstsq(G, rhs, rcond=None)
    else:
        a_ls = np.zeros(0)
    resid = float(np.abs(G @ a_ls - rhs).max()) if rhs.size else 0.0
    if resid > tol * scale:
        return problem.result(method, None, Status.INFEASIBLE,
                              f"infeasible: no tensions give the desired stiffness (the closest differs by "
                              f"{resid:.3g} in some entry; {problem.r} free parameter(s) against {m * m} entries)")
    # the solution set alpha = a_ls + Z gamma
    if problem.r:
        _, s, Vt = np.linalg.svd(G)
        rank = int(np.sum(s > 1e-10 * max(s[0], 1e-300)))
        Z = Vt[rank:].T
    else:
        Z = np.zeros((0, 0))
    t0 = problem.tension_of(a_ls) if problem.r else problem.particular
    if Z.shape[1] == 0:
        if problem.within_limits(t0):
            return problem.result(method, t0, Status.OPTIMAL,
                                  "the desired stiffness fixes the tensions; within the limits")
        return problem.result(method, np.clip(t0, problem.tmin, problem.tmax), Status.INFEASIBLE,
                              "infeasible: the tensions that give the desired stiffness break the limits "
                              "(returned clipped, which meets neither)")
    B = problem.null_space @ Z
    status, g, iters, msg = highs_lp(B.T @ c, B, problem.tmin - t0, problem.tmax - t0,
                                     np.full(Z.shape[1], -np.inf), np.full(Z.shape[1], np.inf))
    if status == Status.OPTIMAL:
        t = t0 + B @ g
        return problem.result(method, t, status, "optimal: desired stiffness met within the limits", iterations=iters)
    if status == Status.INFEASIBLE:
        return problem.result(method, None, status,
                              "infeasible: the desired stiffness needs tensions outside the limits")
    return problem.result(method, None, status, f"HiGHS: {msg}", iterations=iters)


def _stiffness_equality_unique(problem: TensionProblem, Kd: np.ndarray, K0: np.ndarray, tol: float) -> TensionResult:
    """Stiffness equality with no redundancy (n = m): the unique tensions ``t_p`` decide.

    Outside the limits the wrench itself is out of reach (the closest wrench within them, as
    ``lp`` gives); within them, ``OPTIMAL`` if ``K(t_p)`` is ``K_d`` to ``tol`` in every entry,
    else ``INFEASIBLE`` with the unique tensions (they hold the wrench, not the stiffness)."""
    method = "stiffness-equality"
    t = problem.particular.copy()
    if not problem.within_limits(t):
        return wrench_infeasible_result(problem, method, " (no redundancy: the unique tensions break them)")
    diff = float(np.abs(K0 - Kd).max())
    if diff > tol:
        return problem.result(method, t, Status.INFEASIBLE,
                              f"infeasible: no redundancy, and the unique tensions give a stiffness that differs "
                              f"from the desired one by {diff:.3g} in some entry (tolerance {tol:.3g})")
    return problem.result(method, t, Status.OPTIMAL,
                          "no redundancy: the unique tensions within the limits give the desired stiffness")
