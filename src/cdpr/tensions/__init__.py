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
``tracker`` (a :class:`NullSpaceTracker` keeping N continuous along a trajectory),
``previous`` (n,) N (the previous tensions: where the optimum is not unique, the one closest
to them is returned; without them the least-norm optimum), ``max_tension_step`` N (keep
every tension within it of ``previous``; see :mod:`._continuity`) and ``sag_ratio`` (for
sagging cables: raise each cable's minimum tension to the least whose sag, the catenary's
largest distance from its chord, is at most ``sag_ratio`` times the chord; no effect on a
robot without cable mass).

Sagging cables.  On a robot with massive cables (``robot.has_sag``) every method but
``stiffness-equality`` (refused: the stiffness is not affine in the tensions) runs by
sequential linearisation of the exact sag wrench from the straight-cable answer
(:mod:`._sag`; docs/sag.md, "Tension distribution with sag"); ``tensions`` are the tension
magnitudes at the attachment points and the result also carries ``unstrained_lengths`` and
``forces``.  The compiled routes serve massless robots only.

Compiled routes.  A method may register a *direct route* (:class:`DirectRoute`: the whole
request from an array-form pose in one compiled call, for the requests its ``serves``
accepts) and a *compiled step* (:class:`CompiledStep`: the tension step the controller's
compiled step and the fused co-simulation loop run).  :func:`distribute_tensions` and the
controller ask the registry, never a type test; every route gives the same answer as the
general path (tested).
"""

from __future__ import annotations

from typing import Any, Callable

from numpy.typing import ArrayLike

from .._model import TENSION_STEP_LBSC, TENSION_STEP_LP
from ..robot import CableRobot, Pose
from ._basic import (
    CLOSED_FORM_OK,
    closed_form_direct_serves,
    solve_closed_form,
    solve_closed_form_batch,
    solve_closed_form_direct,
    solve_improved_closed_form,
    solve_pinv,
)
from ._batch import TensionBatchResult, distribute_batch, is_batch
from ._lbsc import LBSC_OPTIMAL_1D, lbsc_direct_serves, psd_interval, solve_lbsc, solve_lbsc_batch, solve_lbsc_direct
from ._linear import (
    LP_OPTIMAL_1D,
    lp_direct_serves,
    solve_lp,
    solve_lp_batch,
    solve_lp_direct,
    solve_stiffness_equality,
)
from ._method import CompiledStep, DirectRoute, Method
from ._problem import TensionProblem, build_problem, check_pose_coords, check_wrench_fast
from ._quadratic import solve_qp
from ._result import Status, TensionResult
from ._sag import check_sag_ratio, solve_sag
from .nullspace import NullSpaceTracker, null_space_basis

__all__ = [
    "METHODS", "CompiledStep", "DirectRoute", "Method", "NullSpaceTracker", "Status", "TensionBatchResult",
    "TensionProblem", "TensionResult",
    "distribute_tensions", "lbsc", "null_space_basis", "psd_interval", "register_method",
]


METHODS: dict[str, Method] = {}
_COMMON = ("tension_min", "tension_max", "tracker", "previous", "max_tension_step", "sag_ratio")
_ACCEPTED: dict[str, frozenset[str]] = {}  # each method's options and the common ones (checked on every call)


def register_method(name: str, solve: Callable[..., TensionResult], options: tuple[str, ...], summary: str, *,
                    direct: DirectRoute | None = None, compiled_step: CompiledStep | None = None) -> None:
    """Add a method to the registry (``solve(problem, **options) -> TensionResult``)."""
    METHODS[name] = Method(name, solve, options, summary, direct, compiled_step)
    _ACCEPTED[name] = frozenset(options + _COMMON)


register_method("pinv", solve_pinv, (), "minimum-norm solution (eq. 7)")
register_method("lp", solve_lp, ("cost", "beta"), "least-cost tensions within limits (eqs. 9-10)",
                direct=DirectRoute(lp_direct_serves, solve_lp_direct, solve_lp_batch, LP_OPTIMAL_1D),
                compiled_step=CompiledStep(TENSION_STEP_LP, frozenset({"cost"})))
register_method("closed-form", solve_closed_form, (), "Pott's closed-form force distribution",
                direct=DirectRoute(closed_form_direct_serves, solve_closed_form_direct, solve_closed_form_batch,
                                   CLOSED_FORM_OK))
register_method("improved-closed-form", solve_improved_closed_form, (), "Pott's improved closed form")
register_method("qp", solve_qp, ("reference",), "least 2-norm tensions within limits")
register_method("stiffness-equality", solve_stiffness_equality, ("desired_stiffness", "cost", "beta", "tol"),
                "desired full stiffness matrix within limits (eqs. 22-24)")
register_method("lbsc", solve_lbsc, ("sigma_min", "weights", "cost", "beta"),
                "lower-bound stiffness control: lambda_min(sym K) >= sigma_min at least cost",
                direct=DirectRoute(lbsc_direct_serves, solve_lbsc_direct, solve_lbsc_batch, LBSC_OPTIMAL_1D),
                compiled_step=CompiledStep(TENSION_STEP_LBSC, frozenset({"cost", "sigma_min", "weights"})))


def distribute_tensions(
    robot: CableRobot,
    pose: Pose | ArrayLike,
    wrench: ArrayLike,
    method: str = "lp",
    *,
    direct: bool = True,
    **options: Any,
) -> Any:
    """Cable tensions producing ``wrench`` (m,) at ``pose``, by ``method`` (see module doc).

    ``direct``: take the method's compiled one-call route where the registry says it
    serves the request (an array-form pose); False forces the general path (same answer).

    Returns a :class:`TensionResult`; an infeasible request gives ``success=False`` and a
    message (never tensions outside the limits where a best effort exists), a singular
    pose gives ``status=Status.SINGULAR``.  Unknown methods or options raise ``ValueError``.

    A batch of poses (array form ``(N, m)``, or a :class:`Pose` with ``(N, d)`` positions)
    with one wrench ``(m,)`` or one per pose ``(N, m)`` gives a :class:`TensionBatchResult`
    (arrays over the poses; each pose decided as it would be alone, in one compiled loop
    where the method's route serves the request).
    """
    if method not in METHODS:
        raise ValueError(f"unknown tension method {method!r}; known methods: {', '.join(METHODS)}")
    spec = METHODS[method]
    if options and not options.keys() <= _ACCEPTED[method]:
        unknown = sorted(set(options) - _ACCEPTED[method])
        allowed = ", ".join(spec.options + _COMMON)
        raise ValueError(f"unknown option {unknown[0]!r} for method {method!r} (accepted: {allowed})")
    if is_batch(robot, pose):
        return distribute_batch(robot, pose, wrench, spec, direct and not robot.has_sag, options,
                                lambda x, w: distribute_tensions(robot, x, w, method, direct=direct, **options))
    if robot.has_sag:
        return solve_sag(robot, pose, wrench, method, spec.solve, options)
    if "sag_ratio" in options:  # no cable sags: checked, and without effect
        options = dict(options)
        check_sag_ratio(options.pop("sag_ratio"))
    route = spec.direct
    if direct and route is not None and not isinstance(pose, Pose) and route.serves(robot, options):
        done = route.solve(robot, check_pose_coords(robot, pose), check_wrench_fast(robot, wrench), **options)
        if done is not None:
            return done
    problem = build_problem(robot, pose, wrench, options.pop("tension_min", None),
                            options.pop("tension_max", None), options.pop("tracker", None),
                            options.pop("previous", None), options.pop("max_tension_step", None))
    return spec.solve(problem, **options)


def lbsc(
    robot: CableRobot,
    pose: Pose | ArrayLike,
    wrench: ArrayLike,
    sigma_min: float,
    **options: Any,
) -> Any:
    """Lower-bound stiffness control: ``distribute_tensions(..., method="lbsc", sigma_min=...)``
    (a batch of poses gives a :class:`TensionBatchResult`).

    Options: ``weights`` (m,) for mixed units (see :func:`cdpr.rotation_weights`; default
    none, as in the paper), ``cost`` or ``beta``, ``tension_min``, ``tension_max``, ``tracker``,
    ``previous``, ``max_tension_step``.
    """
    return distribute_tensions(robot, pose, wrench, method="lbsc", sigma_min=sigma_min, **options)
