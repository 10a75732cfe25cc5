"""Redundancy resolution: tension distribution, stiffness equality and LBSC (paper III-IV).

One entry point, :func:`distribute_tensions`, in the manner of ``scipy.optimize``: a
registry of methods behind ``method=``, one result type (:class:`TensionResult`) and
one status vocabulary (:class:`Status`).

========================  ==============================================================
method                    problem
========================  ==============================================================
``pinv``                  minimum-norm ``A^T# w`` (eq. 7); fails when it breaks a limit
``lp``                    ``min c^T t`` within limits (eqs. 9-10); exact for r <= 1, HiGHS
``closed-form``           Pott's closed form around the mean tension
``improved-closed-form``  Pott's improved closed form (fix violators, repeat)
``qp``                    ``min |t - t_ref|^2`` within limits; exact for r <= 1, Clarabel
``stiffness-equality``    ``K(alpha) = K_d`` within limits, least cost (eqs. 22-24)
``lbsc``                  ``lambda_min(sym K) >= sigma_min`` within limits, least cost
========================  ==============================================================

Options common to all methods: ``tension_min``, ``tension_max`` (default: the robot's),
``tracker`` (a :class:`NullSpaceTracker` keeping N continuous along a trajectory).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from numpy.typing import ArrayLike

from ..robot import CableRobot, Pose
from ._basic import closed_form_direct, solve_closed_form, solve_improved_closed_form, solve_pinv
from ._lbsc import lbsc_1d_direct, psd_interval, solve_lbsc
from ._linear import solve_lp, solve_stiffness_equality
from ._problem import TensionProblem, build_problem
from ._quadratic import solve_qp
from ._result import Status, TensionResult
from .nullspace import NullSpaceTracker, null_space_basis

__all__ = [
    "METHODS", "Method", "NullSpaceTracker", "Status", "TensionProblem", "TensionResult",
    "distribute_tensions", "lbsc", "null_space_basis", "psd_interval", "register_method",
]


@dataclass(frozen=True)
class Method:
    """A registered tension method: its solver and the options it accepts."""

    name: str
    solve: Callable[..., TensionResult]
    options: tuple[str, ...]
    summary: str


METHODS: dict[str, Method] = {}


def register_method(name: str, solve: Callable[..., TensionResult], options: tuple[str, ...], summary: str) -> None:
    """Add a method to the registry (``solve(problem, **options) -> TensionResult``)."""
    METHODS[name] = Method(name, solve, options, summary)


register_method("pinv", solve_pinv, (), "minimum-norm solution (eq. 7)")
register_method("lp", solve_lp, ("cost", "beta"), "least-cost tensions within limits (eqs. 9-10)")
register_method("closed-form", solve_closed_form, (), "Pott's closed-form force distribution")
register_method("improved-closed-form", solve_improved_closed_form, (), "Pott's improved closed form")
register_method("qp", solve_qp, ("reference",), "least 2-norm tensions within limits")
register_method("stiffness-equality", solve_stiffness_equality, ("desired_stiffness", "cost", "beta", "tol"),
                "desired full stiffness matrix within limits (eqs. 22-24)")
register_method("lbsc", solve_lbsc, ("sigma_min", "weights", "cost", "beta"),
                "lower-bound stiffness control: lambda_min(sym K) >= sigma_min at least cost")

_COMMON = ("tension_min", "tension_max", "tracker")


def distribute_tensions(
    robot: CableRobot,
    pose: Pose | ArrayLike,
    wrench: ArrayLike,
    method: str = "lp",
    **options: Any,
) -> TensionResult:
    """Cable tensions producing ``wrench`` (m,) at ``pose``, by ``method`` (see module doc).

    Returns a :class:`TensionResult`; an infeasible request gives ``success=False`` and a
    message (never tensions outside the limits where a best effort exists), a singular
    pose gives ``status=Status.SINGULAR``.  Unknown methods or options raise ``ValueError``.
    """
    if method not in METHODS:
        raise ValueError(f"unknown tension method {method!r}; known methods: {', '.join(METHODS)}")
    spec = METHODS[method]
    unknown = sorted(set(options) - set(spec.options) - set(_COMMON))
    if unknown:
        allowed = ", ".join(spec.options + _COMMON)
        raise ValueError(f"unknown option {unknown[0]!r} for method {method!r} (accepted: {allowed})")
    # compiled one-call routes for the common real-time requests (None: take the general path)
    fast = None
    if method == "lbsc" and robot.redundancy == 1:
        fast = lbsc_1d_direct(robot, pose, wrench, **options)
    elif method == "closed-form" and robot.redundancy >= 1:
        fast = closed_form_direct(robot, pose, wrench, **options)
    if fast is not None:
        return fast
    problem = build_problem(robot, pose, wrench, options.pop("tension_min", None),
                            options.pop("tension_max", None), options.pop("tracker", None))
    return spec.solve(problem, **options)


def lbsc(
    robot: CableRobot,
    pose: Pose | ArrayLike,
    wrench: ArrayLike,
    sigma_min: float,
    **options: Any,
) -> TensionResult:
    """Lower-bound stiffness control: ``distribute_tensions(..., method="lbsc", sigma_min=...)``.

    Options: ``weights`` (m,) for mixed units (see :func:`cdpr.rotation_weights`; default
    none, as in the paper), ``cost`` or ``beta``, ``tension_min``, ``tension_max``, ``tracker``.
    """
    return distribute_tensions(robot, pose, wrench, method="lbsc", sigma_min=sigma_min, **options)
