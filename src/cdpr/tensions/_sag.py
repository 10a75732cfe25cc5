"""Tension distribution and LBSC with sagging cables (docs/sag.md, "Tension distribution
with sag", "LBSC with sag").

With sag the force a cable exerts on the platform is not along its chord, and its direction
depends on its tension: at a fixed pose cable i pulls with ``f_i(t_i) = t_i u_i(t_i)``
(``t_i`` the tension magnitude at the attachment point; :mod:`._sag_kernels`), and the
wrench ``W(t) = sum_i (f_i, r_i x f_i)`` is no longer linear in t.

**Sequential linearisation.** From the straight-cable answer t_0 (the method on the chords'
structure matrix), repeat: linearise the wrench at the current tensions,
``W(t) ~ W(t_k) + D_k (t - t_k)`` with ``D_k = dW/dt`` (column i: ``(df_i/dt_i, r_i x
df_i/dt_i)``, analytic from the catenary's flexibility; straight cables: their structure
matrix column, exactly), and solve the method's own linear problem (its LP, QP, closed form
...) on a :class:`TensionProblem` with structure matrix ``D_k`` and wrench ``w - W(t_k) + D_k
t_k``; stop when the tension step is below ``STEP_TOL`` relative and the exact wrench meets
the certification tolerance.  Near the answer this is Newton's method on the wrench equation
over the method's active set (quadratic for ``lp``; linear for ``qp``, whose linearised QP
omits the constraint curvature), and a fixed point is a KKT point of the method's problem
with the exact sag wrench (its linearisation at t* is the method's problem at t*).  It is
local: a fixed point, not a certified global optimum.

**LBSC** adds the stiffness linearised in t: ``K(t) ~ K(t_k) + sum_i dK/dt_i (t_i - t_k,i)``
(``dK/dt_i`` of a sagging cable by a central difference of its own stiffness block in its
tension; of a straight cable ``-d a_i/dX``, exact), solved each iteration as the affine LBSC
(exact pencil for r = 1, the conic / barrier LBSC for r >= 2), for at most ``FALLBACK_AFTER``
linearisations; where they do not settle, or keep the bound out of reach, SciPy SLSQP on the
exact equations and bound: the least cost, or the largest ``lambda_min`` that verifies an
``INFEASIBLE`` (:func:`_lbsc_nonlinear`; docs/sag.md, "LBSC with sag").

Every answer is certified on the exact model: the unstrained lengths ``L0(t)`` are solved
per cable, and ``statics.wrench(robot, pose, L0)`` must be the requested wrench to
``1e-8 max(1, |w|) max(1, |U|_F)`` (U the matrix of the cables' actual unit force directions
and their moments, so that ``W(t) = U t``); an ``lbsc`` success must meet its bound in
``statics.stiffness`` at those lengths.  Otherwise the honest status: ``SOLVER_ERROR`` for a
linearisation that did not converge, ``INFEASIBLE`` for a request out of reach (a cable's
weight that needs more tension than its maximum, a wrench or bound the limits cannot meet).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from .._cable_statics import cable_statics
from .._catenary_kernels import CAT_BELOW_MIN, CAT_OK
from .._linalg import sym_eigvals
from .._model import BOUND_TOL, kernel_array, robot_model
from ..robot import CableRobot, Pose
from ._fallback import singular_result
from ._lbsc import _check_sigma, _check_weights, _lbsc_conic, _unreachable_message
from ._lbsc_kernels import lam_min_affine
from ._linear import tension_cost
from ._problem import TensionProblem, build_problem
from ._problem_kernels import factor_structure, interval_is_empty, pick_alpha
from ._result import Status, TensionResult
from ._sag_kernels import sag_forces_at_tensions, sag_limits

__all__ = ["solve_sag", "SAG_LINEAR_METHODS", "MAX_ITERATIONS", "STEP_TOL", "check_sag_ratio"]

#: methods whose linear problem the sequential linearisation repeats
SAG_LINEAR_METHODS = ("pinv", "lp", "closed-form", "improved-closed-form", "qp")
#: most linearisations before the answer is called not converged
MAX_ITERATIONS = 50
#: linearisations before the SLSQP fallback (lp, qp) takes over from a linearisation that cycles
FALLBACK_AFTER = 12
#: successive linearised problems with their answer out of reach that make the request out of reach
OUT_OF_REACH = 3
#: the tension step (relative to max(1 N, |t|_inf)) below which the iteration has converged
STEP_TOL = 1e-10
#: relative margin above a cable's least attainable tension: there ``dL0/dt`` is infinite (the
#: force turns infinitely fast with the tension), so the lower limit is kept this far above it
LEAST_MARGIN = 1e-3
#: relative step of the central difference of a sagging cable's stiffness in its tension
DK_STEP = 1e-5


def check_sag_ratio(value: Any) -> float:
    """``sag_ratio`` (a positive finite number: the largest sag allowed, as a fraction of the
    chord) checked; 0 for None (no sag-derived minimum)."""
    if value is None:
        return 0.0
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"sag_ratio must be a positive number (the largest sag as a fraction of the chord); "
                         f"got {value!r}")
    v = float(value)
    if not (v > 0.0 and np.isfinite(v)):
        raise ValueError(f"sag_ratio must be a positive finite number (the largest sag as a fraction of the "
                         f"chord); got {value!r}")
    return v


class _SagPose:
    """The robot at one pose: its chords' problem, and the sag state at given tensions."""

    def __init__(self, robot: CableRobot, pose: Pose | Any, problem0: TensionProblem) -> None:
        self.robot = robot
        self.pose = pose
        self.model = robot_model(robot)
        self.problem0 = problem0
        self.sag = np.asarray(self.model.sag, dtype=bool)
        self.idx = np.asarray(self.model.idx)
        self.lengths = robot.cable_lengths(pose)

    def limits(self, ratio: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(least tension each cable's weight allows, sag-ratio minimum) (n,) N each."""
        n = self.robot.n_cables
        tleast, tsag = np.zeros(n), np.zeros(n)
        sag_limits(self.model, self.problem0.p, self.problem0.R, ratio, tleast, tsag)
        return tleast, tsag

    def state(self, t: NDArray[np.float64]):
        """At tensions t (n,): (L0 (n,), U (m, n), D (m, n), W (m,), status (n,), tleast (n,)):
        the unstrained lengths, the actual force directions' matrix (``W = U t``), ``dW/dt``,
        the wrench, the ``CAT_*`` statuses and the least tensions where one is below."""
        n = t.shape[0]
        AT0 = self.problem0.AT
        L0 = self.lengths - t / self.robot.cable_stiffness
        F, dF, M, dM = (np.zeros((n, 3)) for _ in range(4))
        status = np.zeros(n, dtype=np.int64)
        tleast = np.full(n, np.nan)
        sag_forces_at_tensions(self.model, self.problem0.p, self.problem0.R, kernel_array(t), L0, F, dF, M, dM,
                               status, tleast)
        F6 = np.hstack([F, M])[:, self.idx].T  # (m, n)
        D6 = np.hstack([dF, dM])[:, self.idx].T
        U = AT0.copy()
        D = AT0.copy()
        s = self.sag
        with np.errstate(invalid="ignore", divide="ignore"):
            U[:, s] = F6[:, s] / t[s]
        D[:, s] = D6[:, s]
        W = AT0[:, ~s] @ t[~s] + F6[:, s].sum(axis=1)
        return L0, U, D, W, status, tleast


def _linearised(base: TensionProblem, D: NDArray, rhs: NDArray, lo: NDArray, hi: NDArray) -> TensionProblem:
    """The tension problem with structure matrix D (m, n) and wrench rhs (m,), limits lo/hi."""
    tp, N, s = factor_structure(kernel_array(D), kernel_array(rhs))
    prev = None if base.previous is None else np.clip(base.previous, lo, hi)
    return dataclasses.replace(base, AT=D, wrench=rhs, particular=tp, null_space=N, singular_values=s, tmin=lo,
                               tmax=hi, previous=prev)


def _below_min_message(robot: CableRobot, i: int, tleast: float, t: float) -> str:
    return (f"infeasible: cable {i} ({robot.cable_names[i]}) cannot pull with {t:.6g} N at this pose: its own weight "
            f"gives at least {tleast:.6g} N at the attachment point")


def solve_sag(robot: CableRobot, pose: Pose | Any, wrench: Any, method: str, solve: Callable[..., TensionResult],
              options: dict[str, Any]) -> TensionResult:
    """``distribute_tensions`` on a robot with sagging cables (see the module doc)."""
    if method == "stiffness-equality":
        raise ValueError("method 'stiffness-equality' is not available for sagging cables: with sag the "
                         "stiffness is not affine in the tensions, so K(t) = K_d is not a linear system; use "
                         "'lbsc' (a lower bound on the stiffness) instead")
    if options.get("beta") is not None:
        raise ValueError("beta weighs null-space coordinates, which move with the tensions when cables sag; "
                         "give the cost on the tensions instead (cost=...)")
    options = dict(options)
    options.pop("beta", None)
    ratio = check_sag_ratio(options.pop("sag_ratio", None))
    tracker = options.pop("tracker", None)
    problem0 = build_problem(robot, pose, wrench, options.pop("tension_min", None), options.pop("tension_max", None),
                             None, options.pop("previous", None), options.pop("max_tension_step", None))
    if problem0.singular:
        return singular_result(problem0, method)
    geo = _SagPose(robot, pose, problem0)
    tleast, tsag = geo.limits(ratio)
    lo = np.maximum(problem0.tmin, np.maximum(tleast * (1.0 + LEAST_MARGIN) + 1e-12, tsag))
    lo = np.where(geo.sag, lo, problem0.tmin)
    hi = problem0.tmax
    raised = geo.sag & (lo > problem0.tmin)
    over = np.flatnonzero(lo > hi)
    if over.size:
        i = int(over[0])
        why = (f"its own weight gives at least {tleast[i]:.6g} N at the attachment point" if tsag[i] <= tleast[i]
               else f"a sag of at most {ratio:g} of the chord needs at least {tsag[i]:.6g} N")
        return _result(problem0, method, None, Status.INFEASIBLE,
                       f"infeasible: cable {i} ({robot.cable_names[i]}) cannot be held within its limits at this "
                       f"pose: {why}, above its maximum {hi[i]:.6g} N", geo, None, 0, {})
    start = dataclasses.replace(problem0, tmin=lo, tmax=hi,
                                previous=None if problem0.previous is None else np.clip(problem0.previous, lo, hi))
    note = _raised_note(robot, raised, tleast, tsag, lo, ratio)
    if method == "lbsc":
        return _solve_sag_lbsc(geo, start, options, tracker, note)
    fallback = None
    if method == "lp":
        c = tension_cost(start, options.get("cost"), None)
        fallback = functools.partial(_slsqp, geo, start, lambda t: (float(c @ t), c))
    elif method == "qp":
        ref = options.get("reference")
        tref = np.zeros(start.n) if ref is None else np.asarray(ref, dtype=float)
        if tref.shape == (start.n,) and np.all(np.isfinite(tref)):
            fallback = functools.partial(_slsqp, geo, start,
                                         lambda t: (float((t - tref) @ (t - tref)), 2.0 * (t - tref)))
    return _iterate(geo, start, method, solve(start, **options), lambda P, t, L0: solve(P, **options), tracker, note,
                    fallback=fallback)


def _raised_note(robot: CableRobot, raised: NDArray, tleast: NDArray, tsag: NDArray, lo: NDArray,
                 ratio: float) -> str:
    if not raised.any():
        return ""
    parts = []
    for i in np.flatnonzero(raised)[:3]:
        what = "sag ratio" if tsag[i] > tleast[i] * (1.0 + LEAST_MARGIN) else "own weight"
        parts.append(f"cable {i}: {lo[i]:.4g} N ({what})")
    more = "" if raised.sum() <= 3 else f", and {int(raised.sum()) - 3} more"
    return f"; minimum tensions raised by the cables' sag ({', '.join(parts)}{more})"


def _iterate(geo: _SagPose, start: TensionProblem, method: str, first: TensionResult,
             linear: Callable[[TensionProblem, NDArray, NDArray], TensionResult], tracker: Any, note: str,
             bound: float | None = None, weights: NDArray | None = None, local: str = "",
             fallback: Callable[[NDArray], NDArray | None] | None = None,
             max_iterations: int | None = None) -> TensionResult:
    """The sequential linearisation from the straight-cable answer ``first`` (module doc):
    ``linear(P, t_k, L0_k)`` solves the method's problem linearised at t_k (P: the wrench
    linearised there).  A full step that does not lower the merit (the exact wrench residual
    relative to the wrench, plus for LBSC the bound's violation relative to the bound) is
    halved (down to 1/64) until it does: near a cable's least tension its force and its
    stiffness change fast with the tension and a full linear step can overshoot.  Where the linearised problems
    keep their answer out of reach (not ``OPTIMAL``) ``OUT_OF_REACH`` times in a row, the
    request is out of reach: that status.  Where the iteration does not settle in
    ``FALLBACK_AFTER`` linearisations (an optimum inside a curved part of the solution set,
    not at a vertex: every linearisation's vertex overshoots it), ``fallback(t)`` (SciPy
    SLSQP on the exact equations, :func:`_slsqp`) finishes from the last tensions.
    ``max_iterations`` (default ``MAX_ITERATIONS``) caps the linearisations; a result that did
    not converge carries the iterate of least merit in ``extra["best_tensions"]``."""
    res = first
    if res.tensions is None:
        return _result(start, method, res, res.status, res.message + note, geo, None, 0, {})
    lo, hi = start.tmin, start.tmax
    w = start.wrench
    t = np.clip(res.tensions, lo, hi)
    history: list[float] = []
    converged = False
    P = start
    state = geo.state(t)
    out_of_reach = 0
    wn = max(1.0, float(np.linalg.norm(w)))
    kmax = MAX_ITERATIONS if max_iterations is None else max_iterations
    best_t, best_phi = t, np.inf

    def merit(tt: NDArray, st: tuple) -> float:
        """The exact wrench residual relative to the wrench, plus (with a bound) the bound's
        violation relative to the bound, in statics.stiffness at the lengths of tt."""
        value = float(np.linalg.norm(st[3] - w)) / wn
        if bound is not None and weights is not None:
            K = cable_statics(geo.robot, geo.pose, st[0], with_stiffness=True).K
            assert K is not None
            S = weights[:, None] * (0.5 * (K + K.T)) * weights[None, :]
            value += max(0.0, bound - float(sym_eigvals(kernel_array(S))[0])) / max(1.0, abs(bound))
        return value

    for k in range(1, kmax + 1):
        L0, U, D, W, st, tl = state
        if np.any(st != CAT_OK):
            return _catenary_failure(geo, start, method, t, st, tl, k)
        P = _linearised(start, D, w - W + D @ t, lo, hi)
        if P.singular:
            sing = singular_result(P, method)
            return _result(P, method, None, Status.SINGULAR, sing.message + " (of the linearised sag structure matrix)",
                           geo, None, k, {})
        res = linear(P, t, L0)
        if res.tensions is None:
            return _result(P, method, res, res.status, res.message + note, geo, None, k, {})
        full = np.clip(res.tensions, lo, hi)
        dt = float(np.max(np.abs(full - t)))
        history.append(dt)
        if dt <= STEP_TOL * max(1.0, float(np.max(np.abs(full)))):
            t = full
            converged = True
            break
        out_of_reach = out_of_reach + 1 if res.status != Status.OPTIMAL else 0
        if out_of_reach >= OUT_OF_REACH:
            t = full
            return _result(P, method, res, res.status, f"{res.message} (sag: at {OUT_OF_REACH} successive "
                           f"linearisations){note}", geo, t, k, {"steps": history}, converged=False, bound=bound,
                           weights=weights)
        if fallback is not None and k >= FALLBACK_AFTER:
            found = fallback(t)
            if found is not None:
                return _result(P, method, res, Status.OPTIMAL, f"optimal (sag: the linearisation did not settle in "
                               f"{k} steps; SciPy SLSQP on the exact sag equations finished from its last tensions, "
                               f"a KKT point, local){note}", geo, np.clip(found, lo, hi), k, {"steps": history},
                               tracker=tracker, bound=bound, weights=weights)
            fallback = None
        lam = 1.0
        new = geo.state(full)
        phi_k = merit(t, state)
        if phi_k < best_phi:
            best_t, best_phi = t, phi_k
        tol = 1e-9
        while lam > 1.0 / 64.0 and phi_k > tol and not (np.all(new[4] == CAT_OK) and
                                                         merit(t + lam * (full - t), new) < phi_k):
            lam *= 0.5
            new = geo.state(t + lam * (full - t))
        t = t + lam * (full - t) if lam < 1.0 else full
        state = new
    extra = {"steps": history}
    if not converged:
        status = Status.SOLVER_ERROR if res.status == Status.OPTIMAL else res.status
        phi = merit(t, state)
        if phi < best_phi:
            best_t, best_phi = t, phi
        msg = (f"not converged: the sag linearisation did not settle in {kmax} iterations (last tension "
               f"step {history[-1]:.3g} N); the last linearised problem: {res.message}")
        out = _result(P, method, res, status, msg + note, geo, t, kmax, extra, converged=False,
                      bound=bound, weights=weights)
        out.extra["best_tensions"] = best_t
        return out
    return _result(P, method, res, res.status, f"{res.message} (sag: {len(history)} linearisations{local}){note}",
                   geo, t, len(history), extra, tracker=tracker, bound=bound, weights=weights)


def _slsqp(geo: _SagPose, start: TensionProblem, objective: Callable[[NDArray], tuple[float, NDArray]],
           t0: NDArray) -> NDArray | None:
    """Minimise ``objective(t) -> (value, gradient)`` over the exact sag wrench equation
    ``W(t) = w`` (Jacobian ``dW/dt`` analytic) within the limits by SciPy's SLSQP from t0,
    then bring the wrench onto the request by Newton steps on the cables off their limits.
    None if SLSQP fails or the Newton polish does not meet 1e-10 of the wrench."""
    from scipy.optimize import minimize

    lo, hi = start.tmin, start.tmax
    w = start.wrench
    cache: dict[bytes, tuple] = {}

    def state(t):
        key = t.tobytes()
        if key not in cache:
            tt = np.clip(t, lo, hi)
            cache.clear()
            cache[key] = geo.state(tt)
        return cache[key]

    def eq(t):
        st = state(t)
        return st[3] - w

    def eq_jac(t):
        return state(t)[2]

    bounds = [(a, b if np.isfinite(b) else None) for a, b in zip(lo, hi)]
    with np.errstate(all="ignore"):
        try:
            out = minimize(lambda t: objective(t)[0], t0, jac=lambda t: objective(t)[1], method="SLSQP", bounds=bounds,
                           constraints=[{"type": "eq", "fun": eq, "jac": eq_jac}],
                           options={"ftol": 1e-14, "maxiter": 500})
        except (ValueError, FloatingPointError):
            return None
    return _polish(geo, start, np.clip(out.x, lo, hi))


def _polish(geo: _SagPose, start: TensionProblem, t: NDArray) -> NDArray | None:
    """Newton steps (least squares) on the exact wrench equation over the cables off their
    limits, from t (n,) within them: the tensions whose wrench meets 1e-10 of the request,
    or None where that is not reached in 20 steps."""
    lo, hi = start.tmin, start.tmax
    w = start.wrench
    span = np.where(np.isfinite(hi), hi - lo, np.abs(t) + 1.0)
    free = (t > lo + 1e-9 * np.maximum(span, 1.0)) & (t < hi - 1e-9 * np.maximum(span, 1.0))
    for _ in range(20):
        L0, U, D, W, st, _ = geo.state(t)
        if np.any(st != CAT_OK):
            return None
        r = w - W
        if np.linalg.norm(r) <= 1e-10 * max(1.0, float(np.linalg.norm(w))):
            return t
        if not free.any():
            return None
        step = np.linalg.lstsq(D[:, free], r, rcond=None)[0]
        t = t.copy()
        t[free] = np.clip(t[free] + step, lo[free], hi[free])
    return None


def _catenary_failure(geo, start, method, t, st, tl, k) -> TensionResult:
    i = int(np.flatnonzero(st != CAT_OK)[0])
    if st[i] == CAT_BELOW_MIN:
        msg = _below_min_message(geo.robot, i, float(tl[i]), float(t[i]))
        return _result(start, method, None, Status.INFEASIBLE, msg, geo, None, k, {})
    return _result(start, method, None, Status.SOLVER_ERROR,
                   f"numerical failure: no catenary of cable {i} ({geo.robot.cable_names[i]}) pulls with {t[i]:.6g} N "
                   "at this pose", geo, None, k, {})


def _result(P: TensionProblem, method: str, res: TensionResult | None, status: Status, message: str, geo: _SagPose,
            t: NDArray | None, iterations: int, extra: dict, *, converged: bool = True, tracker: Any = None,
            bound: float | None = None, weights: NDArray | None = None) -> TensionResult:
    """The sag result, certified on the exact model (module doc)."""
    lam = None if res is None else res.min_eigenvalue
    if t is None:
        if res is not None and res.tensions is not None and res.status != Status.SINGULAR:
            t = np.clip(res.tensions, P.tmin, P.tmax)  # a best effort: certify it all the same
        else:
            return TensionResult(tensions=None, success=False, status=status if status != Status.OPTIMAL
                                 else Status.SOLVER_ERROR, message=message, method=method,
                                 null_space=P.null_space, particular=P.particular, iterations=iterations, extra=extra)
    L0, U, _, _, st, _ = geo.state(t)
    if np.any(st != CAT_OK):
        return TensionResult(tensions=t, success=False, status=Status.SOLVER_ERROR if status == Status.OPTIMAL
                             else status, message=message, method=method, iterations=iterations, extra=extra)
    full = cable_statics(geo.robot, geo.pose, L0, with_stiffness=bound is not None)
    w = geo.problem0.wrench
    res_w = float(np.linalg.norm(full.wrench - w))
    tol = 1e-8 * max(1.0, float(np.linalg.norm(w))) * max(1.0, float(np.linalg.norm(U)))
    if bound is not None:
        assert full.K is not None and weights is not None
        S = weights[:, None] * (0.5 * (full.K + full.K.T)) * weights[None, :]
        lam = float(sym_eigvals(kernel_array(S))[0])
    if status == Status.OPTIMAL:
        if not np.all(np.isfinite(t)) or not P.within_limits(t):
            status, message = Status.SOLVER_ERROR, "numerical failure: the sag tensions are not within the limits"
        elif not res_w <= tol:
            status, message = (Status.SOLVER_ERROR, f"numerical failure: the exact sag wrench misses the request by "
                               f"{res_w:.3g} (tolerance {tol:.3g})" + ("" if converged else "; not converged"))
        elif bound is not None and not (lam is not None and lam >= bound - BOUND_TOL * max(1.0, abs(bound))):
            status, message = (Status.INFEASIBLE, f"the stiffness bound is not met at the sag stiffness: lambda_min "
                               f"{lam:.6g} < sigma_min {bound:.6g}")
    N = P.null_space
    if tracker is not None:
        N = tracker.align(N)
    alpha = N.T @ (t - P.particular) if N.shape[1] else np.zeros(0)
    extra = dict(extra, tension_min=P.tmin.copy())
    return TensionResult(tensions=t, success=status == Status.OPTIMAL, status=status, message=message, method=method,
                         alpha=alpha, null_space=N, particular=P.particular, min_eigenvalue=lam, wrench_residual=res_w,
                         iterations=iterations, extra=extra, unstrained_lengths=L0, forces=full.forces)


# --- LBSC with sag ----------------------------------------------------------------------

def _stiffness_state(geo: _SagPose, t: NDArray, L0: NDArray) -> tuple[NDArray, NDArray]:
    """K(t) (m, m) and dK/dt_i (n, m, m) at tensions t (unstrained lengths L0) at the pose:
    straight cables ``k a a^T - t D_i`` (affine, exact), sagging cables from the catenary's
    stiffness, ``dK/dt_i`` by a central difference in t_i (relative step DK_STEP)."""
    from .._catenary_kernels import sag_wrench_stiffness

    P0 = geo.problem0
    n, m = t.shape[0], P0.m
    s = geo.sag
    Db = P0.derivative_blocks
    k = geo.robot.cable_stiffness
    AT = P0.AT
    K = (AT[:, ~s] * k[~s]) @ AT[:, ~s].T - np.tensordot(t[~s], Db[~s], axes=1)
    G = np.zeros((n, m, m))
    G[~s] = -Db[~s]
    K = K + _sag_block(geo, sag_wrench_stiffness, geo.model, L0)
    h = DK_STEP * np.maximum(t, 1.0)
    Lp, _, _, _, stp, _ = geo.state(t + h)
    Lm, _, _, _, stm, _ = geo.state(np.where(s, t - h, t))
    for i in np.flatnonzero(s):
        one = np.zeros(n, dtype=bool)
        one[i] = True
        mi = geo.model._replace(sag=one)
        if stm[i] != CAT_OK:  # too close to the least tension for a step down: one-sided
            G[i] = (_sag_block(geo, sag_wrench_stiffness, mi, Lp)
                    - _sag_block(geo, sag_wrench_stiffness, mi, L0)) / h[i]
        else:
            G[i] = (_sag_block(geo, sag_wrench_stiffness, mi, Lp)
                    - _sag_block(geo, sag_wrench_stiffness, mi, Lm)) / (2.0 * h[i])
    return K, G


def _sag_block(geo: _SagPose, kernel, model, L0: NDArray) -> NDArray:
    n = L0.shape[0]
    HV = np.full((n, 2), -1.0)
    F3 = np.zeros((n, 3))
    w6 = np.zeros(6)
    K6 = np.zeros((6, 6))
    L = np.where(geo.sag, L0, 1.0)
    kernel(model, geo.problem0.p, geo.problem0.R, kernel_array(L), HV, F3, np.zeros((n, 3)), w6, K6, True)
    return K6[np.ix_(geo.idx, geo.idx)]


def _solve_sag_lbsc(geo: _SagPose, start: TensionProblem, options: dict[str, Any], tracker: Any,
                    note: str) -> TensionResult:
    from ._lbsc import solve_lbsc

    sigma = _check_sigma(options.get("sigma_min"))
    weights = _check_weights(start, options.get("weights"))
    c = tension_cost(start, options.get("cost"), None)
    first = solve_lbsc(start, sigma_min=sigma, weights=weights, cost=c)  # the straight cables' answer
    wab = weights[:, None] * weights[None, :]

    def linear(P: TensionProblem, t: NDArray, L0: NDArray) -> TensionResult:
        K, G = _stiffness_state(geo, t, L0)
        # K(t') ~ K + sum_i G_i (t'_i - t_i) with t' = tp + N alpha
        K0 = K + np.tensordot(P.particular - t, G, axes=1)
        Kk = np.tensordot(P.null_space.T, G, axes=1)  # (r, m, m)
        S0 = wab * 0.5 * (K0 + K0.T)
        Sk = wab[None] * 0.5 * (Kk + np.transpose(Kk, (0, 2, 1)))
        return _linear_lbsc(P, sigma, S0, Sk, c)

    out = _iterate(geo, start, "lbsc", first, linear, tracker, note, bound=sigma, weights=weights,
                   local="; a KKT point of the linearised problem, local", max_iterations=FALLBACK_AFTER)
    if out.success or out.tensions is None:
        return out
    settled = "best_tensions" not in out.extra
    if settled and not (out.status == Status.INFEASIBLE and "stiffness bound" in out.message):
        return out  # out of reach for the wrench (the limits), not for the bound: as lp says it
    return _lbsc_nonlinear(geo, start, out, sigma, weights, c, tracker, note)


def _wrench_tol(geo: _SagPose, t: NDArray) -> float:
    """The certificate's wrench tolerance at tensions t (module doc)."""
    U = geo.state(t)[1]
    return 1e-8 * max(1.0, float(np.linalg.norm(geo.problem0.wrench))) * max(1.0, float(np.linalg.norm(U)))


#: relative margin above sigma_min that the nonlinear LBSC asks of SLSQP, so that the wrench polish after
#: it (a change of the tensions of about 1e-10) keeps the bound
SLSQP_BOUND_MARGIN = 1e-8
#: SLSQP's tolerance on the scaled objective's change (the least cost; the largest lambda_min over
#: max(1, |sigma|), whose maximum is often where eigenvalues meet, not smooth: a looser one), and
#: its most iterations (nonlinear LBSC)
SLSQP_FTOL = 1e-12
SLSQP_FTOL_MAX_LAMBDA = 1e-9
SLSQP_MAXITER = 100


class _BoundState:
    """The exact sag problem's values at tensions t (n,), cached for SciPy: ``(W, D, lam,
    dlam)``, the wrench W (m,), ``D = dW/dt`` (m, n), the eigenvalues lam (m,) ascending of
    ``S = Wt sym(K) Wt`` (``Wt`` the weights, K the sag stiffness at ``L0(t)``) and their
    derivatives in t, dlam (m, n):
    ``d lambda_j / dt_i = v_j^T S_i v_j`` (``S_i`` from ``dK/dt_i`` of :func:`_stiffness_state`),
    exact where ``lambda_j`` is simple; every eigenvalue is a constraint, so that two that cross
    are both held (the smallest alone is not differentiable there)."""

    def __init__(self, geo: _SagPose, start: TensionProblem, weights: NDArray) -> None:
        self.geo = geo
        self.lo, self.hi = start.tmin, start.tmax
        self.wab = weights[:, None] * weights[None, :]
        self.key = b""
        self.value: tuple[NDArray, NDArray, NDArray, NDArray] | None = None
        self.evaluations = 0

    def __call__(self, t: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        tt = np.clip(np.asarray(t, dtype=float), self.lo, self.hi)
        key = tt.tobytes()
        if key != self.key or self.value is None:
            L0, _, D, W, st, _ = self.geo.state(tt)
            if np.any(st != CAT_OK):
                raise FloatingPointError("no catenary at these tensions")
            K, G = _stiffness_state(self.geo, tt, L0)
            S = self.wab * 0.5 * (K + K.T)
            lam, V = np.linalg.eigh(S)
            Si = self.wab[None] * 0.5 * (G + np.transpose(G, (0, 2, 1)))
            dlam = np.einsum("aj,iab,bj->ji", V, Si, V)
            self.key, self.value = key, (W, D, lam, dlam)
            self.evaluations += 1
        return self.value


def _slsqp_lbsc(geo: _SagPose, start: TensionProblem, ev: _BoundState, sigma: float, c: NDArray,
                t0: NDArray) -> NDArray | None:
    """The least cost ``c @ t`` over the exact sag equations by SciPy's SLSQP from t0:
    ``W(t) = w``, every eigenvalue of ``Wt sym(K(t)) Wt`` at least ``sigma (1 + margin)``
    (:class:`_BoundState`), the limits; then the wrench polish (:func:`_polish`). The
    variables are the tensions over ``max(1 N, |t0|_inf)``, the cost over ``|c t0|``, the
    wrench over ``max(1, |w|)``, the eigenvalues over ``max(1, |sigma|)``. None where SLSQP
    does not report convergence or the polish does not meet the wrench; the caller certifies
    the rest."""
    from scipy.optimize import minimize

    lo, hi = start.tmin, start.tmax
    w = start.wrench
    wn = max(1.0, float(np.linalg.norm(w)))
    sn = max(1.0, abs(sigma))
    target = sigma + SLSQP_BOUND_MARGIN * sn
    t0 = np.clip(t0, lo, hi)
    ts = max(1.0, float(np.max(np.abs(t0))))
    cn = max(1e-12, abs(float(c @ t0)))
    bounds = [(a / ts, b / ts if np.isfinite(b) else None) for a, b in zip(lo, hi)]
    cons = [{"type": "eq", "fun": lambda y: (ev(ts * y)[0] - w) / wn, "jac": lambda y: ev(ts * y)[1] * (ts / wn)},
            {"type": "ineq", "fun": lambda y: (ev(ts * y)[2] - target) / sn,
             "jac": lambda y: ev(ts * y)[3] * (ts / sn)}]
    g = c * (ts / cn)
    with np.errstate(all="ignore"):
        try:
            out = minimize(lambda y: float(g @ y), t0 / ts, jac=lambda y: g, method="SLSQP", bounds=bounds,
                           constraints=cons, options={"ftol": SLSQP_FTOL, "maxiter": SLSQP_MAXITER})
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            return None
    if not (out.success and np.all(np.isfinite(out.x))):
        return None
    return _polish(geo, start, np.clip(ts * out.x, lo, hi))


def _slsqp_max_lambda(geo: _SagPose, start: TensionProblem, ev: _BoundState, sigma: float,
                      t0: NDArray) -> NDArray | None:
    """The tensions that maximise ``lambda_min(Wt sym(K(t)) Wt)`` over the exact sag equations
    and the limits by SciPy's SLSQP from t0 (variables (t, s), scaled as in
    :func:`_slsqp_lbsc`: maximise s with every eigenvalue at least s), wrench polished; None
    where SLSQP does not report convergence or the polish fails. s is capped just above
    ``sigma``: beyond, the bound is reachable and more is not needed."""
    from scipy.optimize import minimize

    lo, hi = start.tmin, start.tmax
    n = lo.shape[0]
    w = start.wrench
    wn = max(1.0, float(np.linalg.norm(w)))
    sn = max(1.0, abs(sigma))
    t0 = np.clip(t0, lo, hi)
    ts = max(1.0, float(np.max(np.abs(t0))))
    s0 = float(ev(t0)[2][0]) / sn
    cap = (sigma + 10.0 * SLSQP_BOUND_MARGIN * sn) / sn
    bounds = [(a / ts, b / ts if np.isfinite(b) else None) for a, b in zip(lo, hi)] + [(None, cap)]
    e = np.zeros(n + 1)
    e[n] = 1.0

    def eig_jac(z):
        d = ev(ts * z[:n])[3] * (ts / sn)
        return np.hstack([d, -np.ones((d.shape[0], 1))])

    cons = [{"type": "eq", "fun": lambda z: (ev(ts * z[:n])[0] - w) / wn,
             "jac": lambda z: np.hstack([ev(ts * z[:n])[1] * (ts / wn), np.zeros((w.shape[0], 1))])},
            {"type": "ineq", "fun": lambda z: ev(ts * z[:n])[2] / sn - z[n], "jac": eig_jac}]
    with np.errstate(all="ignore"):
        try:
            out = minimize(lambda z: -z[n], np.r_[t0 / ts, min(s0, cap)], jac=lambda z: -e, method="SLSQP",
                           bounds=bounds, constraints=cons,
                           options={"ftol": SLSQP_FTOL_MAX_LAMBDA, "maxiter": SLSQP_MAXITER})
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            return None
    if not (out.success and np.all(np.isfinite(out.x))):
        return None
    return _polish(geo, start, np.clip(ts * out.x[:n], lo, hi))


def _lbsc_nonlinear(geo: _SagPose, start: TensionProblem, lin: TensionResult, sigma: float, weights: NDArray,
                    c: NDArray, tracker: Any, note: str) -> TensionResult:
    """Where the linearisation did not settle in ``FALLBACK_AFTER`` steps, or settled on the
    bound out of reach: the nonlinear problem by SciPy's SLSQP on the exact equations.

    1. Not settled: the least cost from the iterate of least merit (:func:`_slsqp_lbsc`).
    2. Otherwise (or where 1 fails): the largest ``lambda_min`` from there
       (:func:`_slsqp_max_lambda`). Below the bound: ``INFEASIBLE`` with those tensions, the
       maximiser's ``lambda_min`` certified in the exact stiffness (a local maximum). At or above
       it: the least cost from the maximiser, a point that meets the bound.
    Every success is certified by :func:`_result` as the linearisation's; what is left
    unresolved is ``SOLVER_ERROR``."""
    ev = _BoundState(geo, start, weights)
    settled = "best_tensions" not in lin.extra
    t_best = np.asarray(lin.extra.pop("best_tensions", lin.tensions))
    why = ("the linearisation settled on the bound out of reach" if settled else
           f"the linearisation did not settle in {FALLBACK_AFTER} steps")
    extra = dict(lin.extra)

    def finish(t: NDArray, status: Status, message: str) -> TensionResult:
        out = _result(start, "lbsc", None, status, message + note, geo, t, lin.iterations, dict(extra),
                      tracker=tracker, bound=sigma, weights=weights)
        out.extra["evaluations"] = ev.evaluations
        return out

    tried: list[TensionResult] = []
    if not settled:
        found = _slsqp_lbsc(geo, start, ev, sigma, c, t_best)
        if found is not None:
            out = finish(found, Status.OPTIMAL, f"optimal (sag: {why}; SciPy SLSQP on the exact sag equations and "
                         "stiffness bound finished from its best iterate, a KKT point, local)")
            if out.success:
                return out
            tried.append(out)
    top = _slsqp_max_lambda(geo, start, ev, sigma, t_best)
    if top is None:
        return _unresolved(geo, start, lin, tried, sigma, why, note)
    lam_top = float(ev(top)[2][0])
    if lam_top < sigma - BOUND_TOL * max(1.0, abs(sigma)):
        out = finish(top, Status.INFEASIBLE, "")
        lam = out.min_eigenvalue if out.min_eigenvalue is not None else lam_top
        if out.status == Status.INFEASIBLE and out.wrench_residual is not None and \
                out.wrench_residual <= _wrench_tol(geo, top):
            out.message = (_unreachable_message(sigma, lam) + f" (sag: {why}; SciPy SLSQP maximising lambda_min on "
                           f"the exact sag equations from there: a local maximum){note}")
            return out
        return _unresolved(geo, start, lin, tried, sigma, why, note)
    found = _slsqp_lbsc(geo, start, ev, sigma, c, top)
    if found is not None:
        out = finish(found, Status.OPTIMAL, f"optimal (sag: {why}; SciPy SLSQP on the exact sag equations and "
                     "stiffness bound finished from the tensions of largest lambda_min, which meet the bound: a KKT "
                     "point, local)")
        if out.success:
            return out
        tried.append(out)
    return _unresolved(geo, start, lin, tried, sigma, why, note)


def _unresolved(geo: _SagPose, start: TensionProblem, lin: TensionResult, tried: list[TensionResult], sigma: float,
                why: str, note: str) -> TensionResult:
    """``SOLVER_ERROR``: neither the linearisation nor SLSQP gave a certified answer; except where
    the linearisation settled on the bound out of reach and SLSQP could not confirm it: that
    ``INFEASIBLE``, saying it is the linearisation's alone (as before the fallback)."""
    if not tried and lin.status == Status.INFEASIBLE and lin.min_eigenvalue is not None:
        lin.message = (_unreachable_message(sigma, lin.min_eigenvalue) + " (sag: a local maximiser of the "
                       "linearised problems; SciPy SLSQP maximising lambda_min on the exact equations did not "
                       f"converge to confirm it){note}")
        return lin
    out = tried[-1] if tried else lin
    out.status = Status.SOLVER_ERROR
    out.success = False
    out.message = (f"not converged: {why}, and SciPy SLSQP on the exact sag equations gave neither tensions that "
                   f"meet the bound {sigma:.6g} nor a maximum of lambda_min below it; {lin.message}")
    if note and not out.message.endswith(note):
        out.message += note
    return out


def _linear_lbsc(P: TensionProblem, sigma: float, S0: NDArray, Sk: NDArray, c: NDArray) -> TensionResult:
    """The affine LBSC on the linearised problem: ``lambda_min(S0 + sum alpha_k Sk) >= sigma``
    within the limits at least cost (exact for r <= 1; the conic / barrier LBSC otherwise)."""
    from ._fallback import wrench_infeasible_result
    from ._lbsc import psd_interval

    r = P.r
    m = P.m

    def finish(alpha, status, msg, iters=0):
        if r:
            alpha = P.polish(alpha)
        t = np.clip(P.tension_of(alpha), P.tmin, P.tmax)
        lam = float(lam_min_affine(S0, Sk, alpha)) if r else float(sym_eigvals(kernel_array(S0))[0])
        return P.result("lbsc", t, status, msg, alpha=alpha, iterations=iters, min_eigenvalue=lam, bound=sigma)

    if r == 0:
        if not P.within_limits(P.particular):
            return wrench_infeasible_result(P, "lbsc", " (no redundancy)")
        lam = float(sym_eigvals(kernel_array(S0))[0])
        ok = lam >= sigma - BOUND_TOL * max(1.0, abs(sigma))
        return finish(np.zeros(0), Status.OPTIMAL if ok else Status.INFEASIBLE,
                      "no redundancy: unique tensions" + ("" if ok else
                                                         f"; the stiffness bound is not met (lambda_min {lam:.4g})"))
    if r >= 2:
        return _lbsc_conic(P, sigma, S0, Sk, c, finish)
    a_lo, a_hi = P.alpha_bounds_1d()
    if interval_is_empty(a_lo, a_hi):
        return wrench_infeasible_result(P, "lbsc")
    a_hi = max(a_lo, a_hi)
    b_lo, b_hi = psd_interval(S0 - sigma * np.eye(m), Sk[0])
    lo, hi = max(a_lo, b_lo), min(a_hi, b_hi)
    slope = float(P.null_space[:, 0] @ c)
    if lo <= hi:
        a, bounded = pick_alpha(lo, hi, slope, float(np.linalg.norm(c)), float(P.reference_alpha()[0]))
        if not bounded:
            return P.result("lbsc", None, Status.UNBOUNDED, "unbounded: the cost decreases without limit")
        return finish(np.array([a]), Status.OPTIMAL, "optimal (exact for the linearised problem: tension interval "
                      "and matrix pencil)")
    # the bound is out of reach: the alpha maximising the concave lambda_min (golden section)
    a, b = a_lo, a_hi
    if not (np.isfinite(a) and np.isfinite(b)):
        return P.result("lbsc", None, Status.INFEASIBLE, "infeasible: the stiffness bound is out of reach and the "
                        "tension interval is unbounded")
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = (float(lam_min_affine(S0, Sk, np.array([x]))) for x in (x1, x2))
    for _ in range(200):
        if b - a <= 1e-13 * max(1.0, abs(a), abs(b)):
            break
        if f1 < f2:
            a, x1, f1 = x1, x2, f2
            x2 = a + g * (b - a)
            f2 = float(lam_min_affine(S0, Sk, np.array([x2])))
        else:
            b, x2, f2 = x2, x1, f1
            x1 = b - g * (b - a)
            f1 = float(lam_min_affine(S0, Sk, np.array([x1])))
    alpha = np.array([0.5 * (a + b)])
    res = finish(alpha, Status.INFEASIBLE, "")
    res.message = _unreachable_message(sigma, float(res.min_eigenvalue or np.nan), P)
    return res

