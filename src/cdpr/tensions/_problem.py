"""The tension problem at one pose: structure matrix, particular solution, null space.

``A^T t = w`` is solved as ``t = t_p + N alpha`` (paper eqs. 7-8) with the minimum-norm
particular solution ``t_p = A^T# w`` and an orthonormal basis N of the null space of
``A^T``, both from one SVD.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._geometry import geometry_arrays as _geometry_arrays
from .._linalg import all_finite
from .._model import BOUND_TOL, CERT_LIMITS, CERT_NOT_FINITE, CERT_RESIDUAL, kernel_array, robot_model
from .._spatial import lift_rotations, lift_vectors
from .._stiffness_kernels import derivative_blocks_at
from ..robot import CableRobot, Pose, pose_arrays
from ._problem_kernels import (
    alpha_interval,
    certify,
    is_singular,
    problem_at_coords,
    problem_at_frame,
    step_limits,
    wrench_residual,
)
from ._result import Status, TensionResult

if TYPE_CHECKING:
    from .nullspace import NullSpaceTracker


def check_wrench(robot: CableRobot, wrench: ArrayLike) -> NDArray[np.float64]:
    """A wrench of shape (m,), finite; ``ValueError`` saying what arrived otherwise."""
    w = np.asarray(wrench, dtype=float)
    if w.shape != (robot.dof,):
        raise ValueError(f"wrench must have shape ({robot.dof},) for {robot.motion.name}; got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"wrench contains NaN or infinite values: {w}")
    return w


def check_limits(robot: CableRobot, tmin: ArrayLike | None, tmax: ArrayLike | None) -> tuple[NDArray, NDArray]:
    """Tension limits (n,) each, from the robot unless given; refuses min > max or min < 0."""
    if tmin is None and tmax is None:  # the robot's own, checked when it was built (_robot_validation)
        return robot.tension_min.copy(), robot.tension_max.copy()
    n = robot.n_cables
    lo = robot.tension_min if tmin is None else np.asarray(tmin, dtype=float)
    hi = robot.tension_max if tmax is None else np.asarray(tmax, dtype=float)
    try:
        lo = np.broadcast_to(lo, (n,)).astype(float)
        hi = np.broadcast_to(hi, (n,)).astype(float)
    except ValueError:
        raise ValueError(f"tension limits must be scalars or have shape ({n},); "
                         f"got {np.shape(lo)} and {np.shape(hi)}") from None
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(~np.isfinite(lo)):
        raise ValueError("tension limits contain NaN (or an infinite minimum)")
    if np.any(lo < 0):
        raise ValueError(f"minimum tensions must be >= 0 (cables only pull); got {lo}")
    if np.any(lo > hi):
        i = int(np.argmax(lo > hi))
        raise ValueError(f"tension limits of cable {i}: min {lo[i]} > max {hi[i]}")
    return lo, hi


def check_pose_coords(robot: CableRobot, pose: ArrayLike) -> NDArray[np.float64]:
    """An array-form pose (m,) as the kernels take it (float64, C order, finite);
    ``ValueError`` saying what arrived otherwise (a batch is refused: one pose here)."""
    m = robot.dof
    x = kernel_array(pose)
    if x.shape != (m,):
        if x.ndim == 2 and x.shape[1] == m:
            raise ValueError(f"tension distribution takes one pose; got a batch of {x.shape[0]}")
        raise ValueError(f"a {robot.motion.name} pose array must have shape ({m},); got {x.shape}")
    if not all_finite(x):
        raise ValueError(f"pose contains NaN or infinite values: {x}")
    return x


def check_wrench_fast(robot: CableRobot, wrench: ArrayLike) -> NDArray[np.float64]:
    """:func:`check_wrench` in the kernels' layout, quick when the wrench is fine."""
    w = kernel_array(wrench)
    if w.shape != (robot.dof,) or not all_finite(w):
        w = kernel_array(check_wrench(robot, wrench))
    return w


@dataclass
class TensionProblem:
    """Everything a method needs at one pose; built once per call."""

    robot: CableRobot
    p: NDArray[np.float64]  # (3,) reference point, lifted to 3-D
    R: NDArray[np.float64]  # (3, 3) rotation, lifted to 3-D
    wrench: NDArray[np.float64]
    tmin: NDArray[np.float64]
    tmax: NDArray[np.float64]
    AT: NDArray[np.float64]
    particular: NDArray[np.float64]
    null_space: NDArray[np.float64]
    singular_values: NDArray[np.float64]
    #: the previous tensions (n,) N, within the limits: the tie-break's reference (None: the
    #: least-norm optimum) and the centre of the tension-step bound
    previous: NDArray[np.float64] | None = None
    #: the tension-step bound N (``tmin``/``tmax`` are then the limits within it of ``previous``)
    max_step: float | None = None
    #: the tension limits before the step bound narrowed them (with ``max_step`` only)
    base_limits: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    @property
    def n(self) -> int:
        return self.AT.shape[1]

    @property
    def m(self) -> int:
        return self.AT.shape[0]

    @property
    def r(self) -> int:
        return self.null_space.shape[1]

    @property
    def singular(self) -> bool:
        return bool(is_singular(self.singular_values))

    def tension_of(self, alpha: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.particular + self.null_space @ alpha

    def alpha_of(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.null_space.T @ (t - self.particular)

    def reference_alpha(self) -> NDArray[np.float64]:
        """The alpha (r,) of the tie-break's reference: the previous tensions' (projected on
        the null space), or 0 without them (the least-norm tensions, ``N^T t_p = 0``)."""
        if self.previous is None:
            return np.zeros(self.r)
        return self.alpha_of(self.previous)

    def polish(self, alpha: NDArray[np.float64], tol: float = 1e-6) -> NDArray[np.float64]:
        """Move an interior-point alpha onto the limits it (nearly) touches, wrench kept exact.

        Tensions within ``tol`` (relative) of a limit, or past it, are put exactly on it
        by the least change of alpha; ``t = t_p + N alpha`` keeps ``A^T t = w``.
        """
        t = self.tension_of(alpha)
        span = np.where(np.isfinite(self.tmax), self.tmax - self.tmin, np.abs(t) + 1.0)
        eps = tol * np.maximum(span, 1.0)
        low, high = t < self.tmin + eps, t > self.tmax - eps
        act = low | high
        if not act.any():
            return alpha
        target = np.where(low, self.tmin, self.tmax)[act]
        Na = self.null_space[act]
        step = np.linalg.lstsq(Na, target - t[act], rcond=None)[0]
        new = alpha + step
        return new if self.within_limits(self.tension_of(new), 1e-12) else alpha

    def residual(self, t: NDArray[np.float64]) -> float:
        return float(wrench_residual(self.AT, kernel_array(t), self.wrench))

    def within_limits(self, t: NDArray[np.float64], tol: float = 1e-9) -> bool:
        scale = tol * max(1.0, float(np.max(np.abs(t))))
        return bool(np.all(t >= self.tmin - scale) and np.all(t <= self.tmax + scale))

    def alpha_bounds_1d(self) -> tuple[float, float]:
        """For r = 1: the interval of alpha with every tension within its limits (lo > hi if empty)."""
        return alpha_interval(self.particular, kernel_array(self.null_space[:, 0]), self.tmin, self.tmax)

    @cached_property
    def derivative_blocks(self) -> NDArray[np.float64]:
        """``d a_i / dX`` (n, m, m) for the stiffness methods."""
        return derivative_blocks_at(robot_model(self.robot), self.p, self.R)

    def affine_stiffness(self, cable_stiffness: NDArray | None = None) -> tuple[NDArray, NDArray]:
        """``K0`` (m, m) and ``Kk`` (r, m, m): ``K(alpha) = K0 + sum alpha_k Kk``."""
        k = self.robot.cable_stiffness if cable_stiffness is None else cable_stiffness
        D = self.derivative_blocks
        K0 = (self.AT * k) @ self.AT.T - np.tensordot(self.particular, D, axes=1)
        Kk = -np.tensordot(self.null_space.T, D, axes=1)
        return K0, Kk

    def result(self, method: str, t: NDArray | None, status: Status, message: str, *,
               alpha: NDArray | None = None, iterations: int = 0, bound: float | None = None,
               **extra) -> TensionResult:
        """The method's answer as a result, certified: a claimed ``OPTIMAL`` stands only if
        :func:`certified` passes it (``bound``: the LBSC bound the ``min_eigenvalue`` must meet)."""
        min_eig = extra.pop("min_eigenvalue", None)
        res = None
        if t is not None:
            status, message, res = certified(self, t, status, message, min_eig, bound)
        if alpha is None and t is not None and self.r:
            alpha = self.alpha_of(t)
        return TensionResult(
            tensions=t, success=status == Status.OPTIMAL, status=status, message=message, method=method,
            alpha=alpha, null_space=self.null_space, particular=self.particular,
            min_eigenvalue=min_eig, wrench_residual=res, iterations=iterations, extra=extra,
        )


def certified(problem: TensionProblem, t: NDArray, status: Status, message: str, min_eig: float | None = None,
              bound: float | None = None) -> tuple[Status, str, float]:
    """(status, message, wrench residual) of tensions ``t`` a method returns with ``status``.

    One rule for every method (docs/conventions.md, "When a result is a success"): an
    ``OPTIMAL`` answer stands only if the tensions are finite, within the limits and
    produce the wrench to a tolerance relative to the wrench and the structure matrix
    (:func:`~._problem_kernels.certify`), and, with a ``bound``, ``min_eig`` meets it to
    ``BOUND_TOL``; otherwise the honest status: ``SINGULAR`` when the residual comes from a
    near rank-deficient structure matrix (condition number above 1e8), ``SOLVER_ERROR`` for
    numbers double precision cannot balance, ``INFEASIBLE`` for a bound not met.
    """
    code, res, tol = certify(problem.AT, kernel_array(t), problem.wrench, problem.tmin, problem.tmax)
    res = float(res)
    if status != Status.OPTIMAL:
        return status, message, res
    if code == CERT_NOT_FINITE:
        return (Status.SOLVER_ERROR, "numerical failure: the tensions are not finite (the request is too large "
                "for double precision)", res)
    if code == CERT_LIMITS:
        return (Status.SOLVER_ERROR, "numerical failure: the solver's tensions break the limits "
                f"({_worst_violation(problem, t)})", res)
    if code == CERT_RESIDUAL:
        sv = problem.singular_values
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
        if cond > 1e8:
            return (Status.SINGULAR, f"near-singular pose: the tensions leave a wrench residual of {res:.3g} "
                    f"(tolerance {tol:.3g}; structure matrix condition number {cond:.3g})", res)
        return (Status.SOLVER_ERROR, f"numerical failure: wrench residual {res:.3g} above the tolerance {tol:.3g} "
                f"(tensions up to {float(np.max(np.abs(t))):.3g} N are too large for double precision to "
                "balance this wrench)", res)
    lam = np.nan if min_eig is None else float(min_eig)
    if bound is not None and not lam >= bound - BOUND_TOL * max(1.0, abs(bound)):
        return (Status.INFEASIBLE, f"the stiffness bound is not met: lambda_min {lam:.6g} < sigma_min {bound:.6g}",
                res)
    return status, message, res


def _worst_violation(problem: TensionProblem, t: NDArray) -> str:
    over = np.maximum(problem.tmin - t, np.where(np.isfinite(problem.tmax), t - problem.tmax, -np.inf))
    i = int(np.argmax(over))
    return f"cable {i}: {t[i]:.6g} N outside [{problem.tmin[i]:.6g}, {problem.tmax[i]:.6g}]"


def build_problem(
    robot: CableRobot,
    pose: Pose | ArrayLike,
    wrench: ArrayLike,
    tension_min: ArrayLike | None = None,
    tension_max: ArrayLike | None = None,
    tracker: "NullSpaceTracker | None" = None,
    previous: ArrayLike | None = None,
    max_tension_step: float | None = None,
) -> TensionProblem:
    """Validate the inputs and factor the structure matrix at one pose.

    ``previous`` (n,) N: the previous tensions (clipped to the limits), the tie-break's
    reference; ``max_tension_step`` N: keep every tension within it of ``previous`` (the
    limits are narrowed to ``[max(t_min, t_prev - d), min(t_max, t_prev + d)]``).
    """
    model = robot_model(robot)
    w = check_wrench_fast(robot, wrench)
    if isinstance(pose, Pose):
        p, R, batched = pose_arrays(robot, pose)
        if batched and p.shape[0] != 1:
            raise ValueError(f"tension distribution takes one pose; got a batch of {p.shape[0]}")
        p3, R3 = kernel_array(lift_vectors(p[0])), kernel_array(lift_rotations(R[0]))
        AT, tp, N, s, lmin = problem_at_frame(model, p3, R3, w)
    else:
        p3, R3, AT, tp, N, s, lmin = problem_at_coords(model, check_pose_coords(robot, pose), w)
    if not lmin > 1e-12:
        if robot.has_pulleys:  # the geometry names the cable and what is wrong
            _geometry_arrays(robot, *pose_arrays(robot, pose)[:2])
        raise ValueError("a cable has zero length at this pose (attachment on its anchor)")
    if tension_min is None and tension_max is None:
        lo, hi = model.tension_min, model.tension_max
    else:
        lo, hi = check_limits(robot, tension_min, tension_max)
    if tracker is not None:
        N = tracker.align(N)
    prev, step = check_continuity(robot, previous, max_tension_step)
    if prev is None:
        return TensionProblem(robot, p3, R3, w, lo, hi, AT, tp, N, s)
    prev = np.clip(prev, lo, hi)
    if step is None:
        return TensionProblem(robot, p3, R3, w, lo, hi, AT, tp, N, s, prev)
    slo, shi = step_limits(lo, hi, prev, step)
    return TensionProblem(robot, p3, R3, w, slo, shi, AT, tp, N, s, prev, step, (lo, hi))


def check_continuity(robot: CableRobot, previous: ArrayLike | None,
                     max_tension_step: float | None) -> tuple[NDArray[np.float64] | None, float | None]:
    """``previous`` (n,) finite N and ``max_tension_step`` (a positive number, N; it needs
    ``previous``), checked; ``ValueError`` saying what is wrong."""
    prev = None
    if previous is not None:
        prev = np.asarray(previous, dtype=float)
        if prev.shape != (robot.n_cables,) or not np.all(np.isfinite(prev)):
            raise ValueError(f"previous must be {robot.n_cables} finite tensions (N); got shape {prev.shape}")
    if max_tension_step is None:
        return prev, None
    if isinstance(max_tension_step, bool) or not isinstance(max_tension_step, (int, float, np.floating,
                                                                                np.integer)):
        raise ValueError(f"max_tension_step must be a positive number (N per step); got {max_tension_step!r}")
    step = float(max_tension_step)
    if not step > 0 or np.isnan(step):
        raise ValueError(f"max_tension_step must be a positive number (N per step); got {max_tension_step!r}")
    if prev is None:
        raise ValueError("max_tension_step bounds the change from the previous tensions: give previous too")
    return prev, (None if np.isinf(step) else step)
