"""Lower-bound stiffness control (LBSC, paper eq. 25 as intended; docs/conventions.md).

``min c^T t`` s.t. ``t_min <= t <= t_max`` and ``lambda_min(W sym(K(alpha)) W) >= sigma``,
with ``t = t_p + N alpha`` and ``K(alpha) = K0 + sum alpha_k Kk`` affine.  The paper prints
"minimise sigma_min(K) - sigma_d", which would drive the stiffness to its bound from
either side; what its text and results mean is "meet the bound at least cost".

* Degree of redundancy 1: ``S(alpha) - sigma I = (S0 - sigma I) + alpha S1`` is PSD on an
  interval of alpha whose ends are real generalised eigenvalues of the pencil
  ``(S0 - sigma I, -S1)``; intersect it with the tension interval and take the cheaper end.
  Exact, no iteration.
* Higher degrees: a linear matrix inequality.  With finite limits and few vertices, a
  compiled log-barrier interior-point method started from the tension polytope's
  vertices (:func:`_lbsc_barrier`); otherwise, or if it does not converge, Clarabel
  (PSD cone).
* Unreachable bound: ``success=False`` and the tensions within the limits that maximise
  ``lambda_min`` (golden section for r = 1, exact to 1e-13 for the concave
  ``lambda_min``; Clarabel otherwise).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .. import _model
from .._linalg import sym_eigvals
from .._model import BOUND_TOL, kernel_array, robot_model
from .._stiffness_kernels import affine_symmetric
from ._backends import clarabel_solve, svec
from ._barrier_kernels import lbsc_barrier
from ._continuity import closest_optimum, limits_phrase, tie_note
from ._direct_kernels import lbsc_1d_batch, lbsc_1d_packed, unpack_1d, unpack_1d_problem
from ._fallback import singular_result, wrench_infeasible_result
from ._lbsc_kernels import lam_min_affine, lbsc_1d, psd_interval_1d
from ._linear import tension_cost, vertex_enumeration_applies
from ._lp_kernels import lp_vertices
from ._problem import TensionProblem
from ._result import Status, TensionResult


def _valid_weights(weights, m: int) -> np.ndarray | None:
    """The weights (m,) as the kernels take them (ones when None), or None if invalid."""
    if weights is None:
        return np.ones(m)
    w = kernel_array(weights)
    if w.shape != (m,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        return None
    return w


def _check_weights(problem: TensionProblem, weights) -> np.ndarray:
    w = _valid_weights(weights, problem.m)
    if w is None:
        raise ValueError(f"weights must be {problem.m} positive finite numbers; got {weights!r}")
    return w


def _check_sigma(sigma_min) -> float:
    if sigma_min is None:
        raise ValueError("method 'lbsc' needs sigma_min (the lower bound on the stiffness eigenvalues, N/m)")
    try:
        sigma = float(sigma_min)
    except (TypeError, ValueError):
        raise ValueError(f"sigma_min must be a finite number (N/m); got {sigma_min!r}") from None
    if isinstance(sigma_min, bool) or not np.isfinite(sigma):
        raise ValueError(f"sigma_min must be a finite number (N/m); got {sigma_min!r}")
    return sigma  # any finite bound: the physical stiffness may be indefinite, a negative bound is a request too


def _sym_pencil(problem: TensionProblem, weights):
    """Symmetric parts of the (weighted) affine stiffness: S0 (m, m), Sk (r, m, m)."""
    return affine_symmetric(problem.AT, robot_model(problem.robot).stiffness, problem.derivative_blocks,
                            problem.particular, problem.null_space, _check_weights(problem, weights))


def _lam_min(S: np.ndarray) -> float:
    return float(sym_eigvals(kernel_array(S))[0])


def psd_interval(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    """The interval ``{alpha : A + alpha B >= 0}`` (A, B symmetric); (inf, -inf) if empty.

    Its ends are real generalised eigenvalues of the pencil ``(A, -B)``.
    """
    scale = max(1.0, float(np.abs(A).max()), float(np.abs(B).max()))
    return psd_interval_1d(kernel_array(A), kernel_array(B), 1e-10 * scale)


LBSC_OPTIMAL_1D = "optimal (exact: tension interval and matrix pencil, degree of redundancy 1)"


def _unreachable_message(sigma: float, lam: float, problem: TensionProblem | None = None) -> str:
    within = "the tension limits" if problem is None else limits_phrase(problem)
    return (f"infeasible: stiffness bound {sigma:.4g} unreachable within {within}; "
            f"returned the tensions that maximise lambda_min ({lam:.4g})")


def _lbsc_1d_outcome(problem: TensionProblem, code: int, a: float, lam: float, sigma: float) -> TensionResult:
    """The result of the r = 1 kernel's outcome ``code`` (one reading for both routes)."""
    if code == _model.SINGULAR:
        return singular_result(problem, "lbsc")
    if code == _model.INFEASIBLE:
        return wrench_infeasible_result(problem, "lbsc")
    if code == _model.UNBOUNDED:
        return problem.result("lbsc", None, Status.UNBOUNDED, "unbounded: the cost decreases without limit")
    alpha = np.array([a])
    t = np.clip(problem.tension_of(alpha), problem.tmin, problem.tmax)
    msg = LBSC_OPTIMAL_1D if code == _model.OPTIMAL else _unreachable_message(sigma, lam, problem)
    return problem.result("lbsc", t, Status.from_code(code), msg, alpha=alpha, min_eigenvalue=float(lam), bound=sigma)


def lbsc_direct_serves(robot, options) -> bool:
    """The compiled one-call route serves degree of redundancy 1 with the robot's limits,
    no ``beta`` and valid ``sigma_min``, ``weights``, ``cost`` (anything else, bad input
    included, takes the general path, which says what is wrong)."""
    if robot.redundancy != 1 or not options.keys() <= _DIRECT_OPTIONS:
        return False
    sigma = options.get("sigma_min")
    if type(sigma) is not float:  # the common case needs no conversion; bool, str, None... are refused below
        try:
            sigma = float(sigma)
        except (TypeError, ValueError):
            return False
        if isinstance(options.get("sigma_min"), bool):
            return False
    if not math.isfinite(sigma):
        return False
    weights = options.get("weights")
    if weights is not None and _valid_weights(weights, robot.dof) is None:
        return False
    cost = options.get("cost")
    return cost is None or (np.shape(cost) == (robot.n_cables,) and bool(np.all(np.isfinite(cost))))


_DIRECT_OPTIONS = frozenset({"sigma_min", "weights", "cost", "tracker"})


def solve_lbsc_direct(robot, x, w, sigma_min=None, weights=None, cost=None, tracker=None) -> TensionResult | None:
    """The r = 1 LBSC in one compiled call (see :func:`lbsc_direct_serves`); None hands over."""
    model = robot_model(robot)
    sigma = float(sigma_min)
    n, m = model.anchors.shape[0], model.idx.shape[0]
    c = _ones(n) if cost is None else kernel_array(cost)
    code, a, lam, cert, res, packed = lbsc_1d_packed(model, x, w, _ones(m) if weights is None else
                                                     _valid_weights(weights, m), sigma, c)
    if code == _model.HAND_OVER:
        return None
    t, tp, N, alpha = unpack_1d(packed, n)
    if tracker is not None:
        N, a = tracker.align_1d(N, a)
        alpha[0] = a
    if code == _model.OPTIMAL and cert == _model.CERT_OK and lam >= sigma - BOUND_TOL * max(1.0, abs(sigma)):
        # the common case, certified in the kernel: the result without a second pass
        return TensionResult(tensions=t, success=True, status=Status.OPTIMAL, message=LBSC_OPTIMAL_1D, method="lbsc",
                             alpha=alpha, null_space=N, particular=tp, min_eigenvalue=lam, wrench_residual=res)
    p, R, AT, s = unpack_1d_problem(packed, n, m)
    problem = TensionProblem(robot, p, R, w, model.tension_min, model.tension_max, AT, tp, N, s)
    return _lbsc_1d_outcome(problem, code, a, lam, sigma)


@functools.lru_cache(maxsize=16)
def _ones(size: int) -> np.ndarray:
    """A vector of ones (size,) for the kernels' default cost and weights (made once; the
    kernels only read it, and it is never handed to a caller)."""
    return np.ones(size)


def solve_lbsc_batch(robot, X, W, T, lam, res, codes, sigma_min=None, weights=None, cost=None) -> None:
    """:func:`solve_lbsc_direct` over poses X (N, m) and wrenches W (N, m), into the arrays given."""
    c = _ones(robot.n_cables) if cost is None else kernel_array(cost)
    lbsc_1d_batch(robot_model(robot), X, W, _valid_weights(weights, robot.dof), float(sigma_min), c, T, lam, res,
                  codes)


def solve_lbsc(problem: TensionProblem, sigma_min=None, weights=None, cost=None, beta=None) -> TensionResult:
    """Least-cost tensions within limits whose stiffness has ``lambda_min >= sigma_min``."""
    method = "lbsc"
    sigma = _check_sigma(sigma_min)
    if problem.singular:
        return singular_result(problem, method)
    c = tension_cost(problem, cost, beta)
    r = problem.r

    def finish(alpha, status, msg, iters=0):
        if r:
            alpha = problem.polish(alpha)
        t = np.clip(problem.tension_of(alpha), problem.tmin, problem.tmax)
        lam = float(lam_min_affine(S0, Sk, alpha)) if r else _lam_min(S0)
        return problem.result(method, t, status, msg, alpha=alpha, iterations=iters, min_eigenvalue=lam, bound=sigma)

    if r != 1:
        S0, Sk = _sym_pencil(problem, weights)
    if r == 0:
        t = problem.particular
        if not problem.within_limits(t):
            return wrench_infeasible_result(problem, method, " (no redundancy)")
        lam = _lam_min(S0)
        ok = lam >= sigma - 1e-9 * max(1.0, sigma)
        why = "" if ok else f"; stiffness bound not met (lambda_min {lam:.4g} < {sigma:.4g})"
        return finish(np.zeros(0), Status.OPTIMAL if ok else Status.INFEASIBLE, "no redundancy: unique tensions" + why)
    if r == 1:
        code, a, lam = lbsc_1d(problem.AT, problem.derivative_blocks, robot_model(problem.robot).stiffness,
                               problem.particular, problem.null_space, problem.tmin, problem.tmax,
                               _check_weights(problem, weights), sigma, float(problem.null_space[:, 0] @ c),
                               float(np.linalg.norm(c)), float(problem.reference_alpha()[0]))
        return _lbsc_1d_outcome(problem, code, a, lam, sigma)
    return _lbsc_conic(problem, sigma, S0, Sk, c, finish)


def _lbsc_barrier(problem: TensionProblem, sigma: float, S0, Sk, c) -> TensionResult | None:
    """LBSC for r >= 2 by the compiled interior-point method; None hands over to Clarabel.

    1. The least-cost vertex of the tension polytope (exact enumeration): if it meets the
       bound it is the answer.
    2. Phase I from the vertices' centroid: maximise lambda over (alpha, lambda) with
       ``S(alpha) - lambda I >= 0`` within the limits, stopping once lambda > sigma.  If the
       maximum stays below sigma the bound is unreachable: return that maximiser.
    3. From there, minimise the cost with ``S(alpha) - sigma I >= 0`` (duality gap below
       1e-8 of the tension cost).
    """
    code, alpha, lam, steps = lbsc_barrier(S0, Sk, problem.particular, problem.null_space,
                                           problem.tmin, problem.tmax, kernel_array(c), sigma)
    if code == _model.INFEASIBLE:
        return wrench_infeasible_result(problem, "lbsc")
    if code == _model.HAND_OVER:
        return None
    t = np.clip(problem.tension_of(alpha), problem.tmin, problem.tmax)
    if code == _model.BOUND_UNREACHABLE:
        return problem.result("lbsc", t, Status.INFEASIBLE, _unreachable_message(sigma, lam, problem), alpha=alpha,
                              min_eigenvalue=float(lam), iterations=steps)
    msg = ("optimal (bound inactive at the least-cost tensions)" if steps == 0 else
           f"optimal (compiled interior-point method, {steps} Newton steps)")
    if steps == 0 and lp_vertices(problem.particular, problem.null_space, problem.tmin, problem.tmax,
                                  kernel_array(c))[3]:
        # a face of least-cost vertices: the optimum closest to the reference within the bound
        sv_k = np.array([svec(S) for S in Sk]).T
        closest = closest_optimum(problem, c, alpha, (-sv_k, svec(S0) - sigma * svec(np.eye(problem.m))))
        if closest is not None:
            alpha, msg = closest, msg + tie_note(problem)
            t = np.clip(problem.tension_of(alpha), problem.tmin, problem.tmax)
            lam = float(lam_min_affine(S0, Sk, alpha))
    return problem.result("lbsc", t, Status.OPTIMAL, msg, alpha=alpha, min_eigenvalue=float(lam), iterations=steps,
                          bound=sigma)


def _lbsc_conic(problem, sigma, S0, Sk, c, finish) -> TensionResult:
    import clarabel

    m, r = problem.m, problem.r
    if vertex_enumeration_applies(problem):
        done = _lbsc_barrier(problem, sigma, S0, Sk, c)
        if done is not None:
            return done
    Nn = problem.null_space
    fin = np.isfinite(problem.tmax)
    A_lim = np.vstack([Nn[fin], -Nn])
    b_lim = np.concatenate([(problem.tmax - problem.particular)[fin], problem.particular - problem.tmin])
    sv_k = np.array([svec(S) for S in Sk]).T  # (m(m+1)/2, r)
    sv_I = svec(np.eye(m))
    cones = [clarabel.NonnegativeConeT(len(b_lim)), clarabel.PSDTriangleConeT(m)]
    q = Nn.T @ c
    A = np.vstack([A_lim, -sv_k])
    b = np.concatenate([b_lim, svec(S0) - sigma * sv_I])
    status, x, iters, msg = clarabel_solve(np.zeros((r, r)), q, A, b, cones)
    if status == Status.OPTIMAL:
        return finish(x, status, f"optimal (Clarabel LMI, {iters} iterations)", iters)
    if status == Status.UNBOUNDED:
        return problem.result("lbsc", None, status, "unbounded: the cost decreases without limit")
    if status != Status.INFEASIBLE:
        return problem.result("lbsc", None, status, f"Clarabel: {msg}", iterations=iters)
    # is the wrench itself out of reach, or only the bound?
    st2, x2, it2, _ = clarabel_solve(np.zeros((r + 1, r + 1)), np.r_[np.zeros(r), -1.0],
                                     np.vstack([np.hstack([A_lim, np.zeros((len(b_lim), 1))]),
                                                np.hstack([-sv_k, sv_I[:, None]])]),
                                     np.concatenate([b_lim, svec(S0)]), cones)
    if st2 == Status.INFEASIBLE:
        return wrench_infeasible_result(problem, "lbsc")
    if st2 != Status.OPTIMAL:
        return problem.result("lbsc", None, Status.SOLVER_ERROR, "Clarabel could not maximise lambda_min",
                              iterations=iters + it2)
    res = finish(x2[:r], Status.INFEASIBLE, "", iters + it2)
    res.message = _unreachable_message(sigma, res.min_eigenvalue, problem)
    return res
