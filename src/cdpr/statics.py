"""Static equilibrium at a pose: whether and how the cables hold the platform's weight.

At rest the dynamics ``M Xdd + C + g(X) = A^T t + w_ext`` (paper eqs. 2-3) reduce to
``A^T t = w`` with ``w = g(X) - w_ext``: the wrench the cables must produce (the gravity
load of :func:`cdpr.gravity_term`, COM offset included, less any external wrench on the
platform).  :func:`static_equilibrium` answers a designer's first questions about a pose
from the pieces that already answer them one by one:

* the least-cost tensions within the limits that hold the load (``distribute_tensions``,
  ``method="lp"`` by default: ``min sum t`` s.t. ``A^T t = w``, ``t_min <= t <= t_max``,
  eqs. 9-10) and, given a bound ``sigma_min``, LBSC's (``cdpr.lbsc``: the least cost with
  ``lambda_min(sym K) >= sigma_min``);
* the physical stiffness ``K = -dw/dX`` at those tensions (``cdpr.stiffness``, paper eqs.
  16-18 with the physical sign) and the eigenvalues of ``sym(K)``;
* wrench feasibility and the capacity margin of the load (the workspace's
  ``wrench-feasible`` condition and ``capacity-margin`` metric, Guay et al. 2014: the
  smallest signed distance, N and N m, from ``w`` to a facet of the available wrench set
  ``{A^T t : t within the limits}``, positive inside);
* wrench closure (``cdpr.wrench_closure``): a suspended robot is not wrench-closure, and
  this is what it needs instead.

The cables' statics at given unstrained lengths, one interface for every cable model (the
straight elastic cable, over pulleys too, and the sagging elastic catenary; docs/sag.md):
:func:`cable_forces` (n, d), :func:`wrench` (m,), :func:`stiffness` (m, m) ``-d wrench/dX``
and :func:`unstrained_lengths` (n,) for given tension magnitudes (from
:mod:`cdpr._cable_statics`, which the tension methods may import); the forward statics,
:func:`resting_pose`: where given unstrained lengths hold the platform at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._cable_statics import CableStatics, cable_forces, cable_statics, stiffness, unstrained_lengths, wrench
from ._files import short_repr
from ._forward_statics import RestingPose, resting_pose
from .dynamics import gravity_term
from .kinematics import WrenchClosureResult, structure_matrix, wrench_closure
from .robot import CableRobot, Pose, pose_arrays, pose_coordinates
from .stiffness import StiffnessResult
from .stiffness import stiffness as _tension_stiffness
from .tensions import METHODS, Status, TensionResult, distribute_tensions, lbsc

__all__ = ["EquilibriumReport", "HoldingTensions", "static_equilibrium", "EQUILIBRIUM_METHODS",
           "cable_forces", "wrench", "stiffness", "unstrained_lengths", "cable_statics", "CableStatics",
           "resting_pose", "RestingPose"]

#: tension methods that take no option beyond the limits and so can hold a load on their own
EQUILIBRIUM_METHODS = ("lp", "qp", "closed-form", "improved-closed-form", "pinv")


@dataclass(frozen=True)
class HoldingTensions:
    """One set of tensions asked to hold the load at the pose, and what they give.

    ``label`` says which (e.g. ``"least-cost (lp)"``); ``result`` the
    :class:`~cdpr.TensionResult`; ``stiffness`` the :class:`~cdpr.StiffnessResult` at
    ``result.tensions`` (None where the result has no tensions); ``residual`` the wrench
    residual ``|A^T t - w|`` (N, N m; None without tensions); ``tie_break`` how the tensions
    were chosen among equally cheap ones where the optimum is not unique (at a symmetric
    pose the cost ``sum t`` is flat along the null space: the least-norm tensions of the
    optimal set, docs/conventions.md "Continuous tensions"), empty where the optimum is
    unique or the method has a single answer.
    """

    label: str
    result: TensionResult
    stiffness: StiffnessResult | None
    residual: float | None
    tie_break: str = ""

    @property
    def success(self) -> bool:
        return bool(self.result.success)

    @property
    def status(self) -> Status:
        return self.result.status

    @property
    def message(self) -> str:
        return self.result.message

    @property
    def tensions(self) -> NDArray[np.float64] | None:
        """(n,) N, or None."""
        return self.result.tensions

    @property
    def stiffness_matrix(self) -> NDArray[np.float64] | None:
        """K (m, m), physical sign; None without tensions."""
        return None if self.stiffness is None else self.stiffness.K

    @property
    def eigenvalues(self) -> NDArray[np.float64] | None:
        """Ascending eigenvalues of ``sym(K)`` (m,), N/m (and N m/rad); None without tensions."""
        return None if self.stiffness is None else self.stiffness.eigenvalues


@dataclass(frozen=True)
class EquilibriumReport:
    """The static equilibrium of a robot at one pose (see :func:`static_equilibrium`).

    * ``robot_name``, ``motion`` (name), ``pose`` (m,) array form, ``wrench`` (m,) the wrench
      ``A^T t`` must equal (N, N m), ``gravity`` whether the robot has gravity;
    * ``least_cost`` (:class:`HoldingTensions`, by ``method``) and ``lbsc`` (the same for
      LBSC at ``sigma_min``; None without a bound);
    * ``feasible``: the workspace's ``wrench-feasible`` condition at the pose (some t within
      the limits has ``A^T t = w``), decided independently of the tension method;
    * ``capacity_margin`` (N, N m; positive inside, None where it is not computed, with the
      reason in ``capacity_margin_note``);
    * ``closure`` the :class:`~cdpr.kinematics.WrenchClosureResult` at the pose;
    * ``external_wrench`` (m,) the wrench applied to the platform (zeros without one).

    ``success`` is True when the least-cost tensions hold the load and, with a bound, LBSC
    meets it; ``status`` and ``message`` say what failed first otherwise, by its cause: a load
    out of the cables' reach, cables that cannot balance each other where there is no load to
    hold (not wrench-closure: tensions at or above their minima pull the platform one way), a
    singular pose, a method that misses tensions the limits allow (``feasible`` True), or
    LBSC's bound out of reach.  ``tensions``,
    ``stiffness_matrix`` and ``eigenvalues`` are those of the least-cost tensions.
    ``str(report)`` (= :meth:`summary`) is what ``cdpr info`` prints.
    """

    robot_name: str
    motion: str
    pose: NDArray[np.float64]
    wrench: NDArray[np.float64]
    gravity: bool
    method: str
    least_cost: HoldingTensions
    lbsc: HoldingTensions | None
    sigma_min: float | None
    feasible: bool
    capacity_margin: float | None
    capacity_margin_note: str
    closure: WrenchClosureResult
    external_wrench: NDArray[np.float64] | None = None
    #: the robot has cables with mass: the tensions are the magnitudes at the attachments, the
    #: residual and stiffness the catenary's at the tensions' unstrained lengths (docs/sag.md)
    sagging_cables: bool = False

    @property
    def zero_load(self) -> bool:
        """True when the cables must produce no wrench (no gravity, no external wrench):
        they only have to balance each other."""
        return not np.any(self.wrench != 0.0)

    @property
    def success(self) -> bool:
        return self.least_cost.success and (self.lbsc is None or self.lbsc.success)

    @property
    def status(self) -> Status:
        if not self.least_cost.success or self.lbsc is None:
            return self.least_cost.status
        return self.lbsc.status

    @property
    def message(self) -> str:
        if not self.least_cost.success:
            return self._failure()
        held = ("the cables balance each other (no load: zero wrench)" if self.zero_load
                else "the pose holds the load")
        if self.lbsc is None:
            return f"{held} ({self.least_cost.label}){_tie(self.least_cost)}"
        if self.lbsc.success:
            return f"{held}, and LBSC meets lambda_min >= {self.sigma_min:g}"  # ties: on the tension lines
        return f"{held}, but LBSC cannot meet lambda_min >= {self.sigma_min:g}: {self.lbsc.message}"

    def _failure(self) -> str:
        """Why the least-cost tensions do not hold the load: the cause, then the method's words."""
        h = self.least_cost
        unit = "N" if self.motion in ("2T", "3T") else "N, N m"
        if h.status == Status.SINGULAR:
            return ("the cables cannot act in every direction at this pose (the structure matrix is "
                    f"rank-deficient): {h.message}")
        if h.status not in (Status.INFEASIBLE, Status.OPTIMAL):
            return f"the tension method ({self.method}) gave no answer: {h.message}"
        if self.feasible:
            could = "balance each other" if self.zero_load else "hold the load"
            return (f"the {self.method} tensions break the tension limits, although tensions within them {could} "
                    f"here (wrench-feasible; method lp finds them): {h.message}")
        if self.zero_load:
            # lp's best effort is the tensions within the limits closest to the wrench: its residual
            # is the least net wrench the cables can pull with (another method's is not)
            pull = (f" with a net wrench of at least {h.residual:.3g} {unit}"
                    if self.method == "lp" and h.residual is not None else "")
            why = ("not wrench-closure" if not self.closure.closure
                   else "their tension limits are too narrow for the wrench-closure pose")
            return (f"the cables cannot balance each other at this pose: with every tension at or above its "
                    f"minimum they pull the platform{pull} ({why}); no load to hold")
        return f"the cables cannot hold the load at this pose: {h.message}"

    @property
    def tensions(self) -> NDArray[np.float64] | None:
        """The least-cost tensions (n,) N, or None."""
        return self.least_cost.tensions

    @property
    def stiffness_matrix(self) -> NDArray[np.float64] | None:
        """K (m, m) at the least-cost tensions, or None."""
        return self.least_cost.stiffness_matrix

    @property
    def eigenvalues(self) -> NDArray[np.float64] | None:
        """Eigenvalues of ``sym(K)`` (m,) at the least-cost tensions, or None."""
        return self.least_cost.eigenvalues

    def summary(self) -> str:
        """A few lines for a person (what ``cdpr info`` prints)."""
        point = self.motion in ("2T", "3T")
        k_unit = "N/m" if point else "N/m, N m/rad"
        w_unit = "N" if point else "N, N m"
        external = self.external_wrench is not None and bool(np.any(self.external_wrench != 0.0))
        if self.gravity:
            load = "gravity load less the external wrench" if external else "gravity load"
        else:
            load = "no gravity: minus the external wrench" if external else "no gravity: zero wrench"
        held = "balanced" if self.zero_load else "held"
        lines = [
            f"equilibrium:  {held if self.least_cost.success else 'NOT ' + held} -- {self.message}",
            f"  wrench the cables must produce ({load}): {_vec(self.wrench)} {w_unit}",
            f"  wrench-feasible: {'yes' if self.feasible else 'no'}; capacity margin: "
            + (f"{self.capacity_margin:.4g} {w_unit} ({'inside' if self.capacity_margin >= 0 else 'outside'} "
               f"the available wrench set)" if self.capacity_margin is not None else self.capacity_margin_note),
        ]
        for h in (self.least_cost, self.lbsc):
            if h is None:
                continue
            if h.tensions is None:
                lines.append(f"  {h.label}: no tensions ({h.message})")
                continue
            ok = "" if h.success else f" [{h.status.name}: the best effort, see above]"
            lines.append(f"  {h.label} tensions: {_vec(h.tensions)} N (sum {float(np.sum(h.tensions)):.4g} N, "
                         f"residual {h.residual:.2g}{_tie(h)}){ok}")
            if h.result.unstrained_lengths is not None:
                lines.append(f"  {h.label} unstrained lengths: {_vec(h.result.unstrained_lengths)} m")
            lines.append(f"  {h.label} stiffness: eigenvalues of sym(K) {_vec(h.eigenvalues)} ({k_unit})")
        if self.sagging_cables:
            lines.append("  sagging cables (elastic catenaries, docs/sag.md): the tensions are at the attachments, the "
                         "residual and the stiffness K = -dw/dX the catenary's at the unstrained lengths; wrench "
                         "closure is the chords'")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


def _tie(h: HoldingTensions) -> str:
    return f"; {h.tie_break}" if h.tie_break else ""


def _vec(a: ArrayLike | None) -> str:
    return "-" if a is None else np.array2string(np.asarray(a, dtype=float), precision=4)


def _hold(robot: CableRobot, pose: NDArray[np.float64], w: NDArray[np.float64], label: str,
          result: TensionResult, tie_breaks: bool) -> HoldingTensions:
    """The tensions of ``result`` with their stiffness, residual and (for the least-cost
    methods, ``tie_breaks``) how a tie between equal optima was broken.  On a robot with
    sagging cables the residual and the stiffness are the catenary's, at the result's
    unstrained lengths (:func:`wrench`, :func:`stiffness`; the split of K into elastic and
    tension parts is not defined there: NaN), and no tie-break is measured."""
    t = result.tensions
    if t is None:
        return HoldingTensions(label, result, None, None)
    if robot.has_sag:
        L0 = result.unstrained_lengths
        if L0 is None or not np.all(np.isfinite(L0)):
            return HoldingTensions(label, result, None, None)
        K = stiffness(robot, pose, L0)
        undefined = np.full_like(K, np.nan)
        return HoldingTensions(label, result, StiffnessResult(K, undefined, undefined),
                               float(np.linalg.norm(wrench(robot, pose, L0) - w)))
    residual = float(np.linalg.norm(structure_matrix(robot, pose) @ t - w))
    tie = _tie_break(robot, pose, w, result) if tie_breaks and result.success else ""
    return HoldingTensions(label, result, _tension_stiffness(robot, pose, t), residual, tie)


def _tie_break(robot: CableRobot, x: NDArray[np.float64], w: NDArray[np.float64], result: TensionResult) -> str:
    """How the least-cost tensions (``min sum t``) were chosen where the optimum is not unique.

    At degree of redundancy 1 the optimum is not unique when the cost is flat along the null
    space (the test of the methods' own tie-break, ``pick_alpha``) and the tension interval is
    more than a point: then every tension set of the interval costs the same and the methods
    return the least-norm one (docs/conventions.md, "Continuous tensions").  At higher degrees
    the method's message says so where its vertex enumeration found a second optimum; after
    HiGHS (which always takes the optimum closest to the least-norm tensions, and says nothing
    of others) the optimal set is measured: :func:`_optimal_set_is_a_point`."""
    note = "optimum not unique: the least-norm tensions of the optimal set"
    if "optimum not unique" in result.message:
        return note
    if "HiGHS" in result.message and result.tensions is not None:
        return "" if _optimal_set_is_a_point(robot, x, w, result.tensions) else note
    if robot.redundancy != 1:
        return ""
    from .tensions._problem import build_problem
    from .tensions._problem_kernels import cost_slope, pick_alpha

    problem = build_problem(robot, x, w)
    if problem.singular or problem.r != 1:
        return ""
    lo, hi = problem.alpha_bounds_1d()
    slope, norm = cost_slope(problem.null_space, np.ones(robot.n_cables))
    flat = pick_alpha(lo, hi, slope, norm, lo)[0] != pick_alpha(lo, hi, slope, norm, hi)[0]
    return "optimum not unique (sum t flat along the null space): the least-norm tensions of the optimal set" \
        if flat else ""


def _optimal_set_is_a_point(robot: CableRobot, x: NDArray[np.float64], w: NDArray[np.float64],
                            t: NDArray[np.float64]) -> bool:
    """Whether the least-cost optimal set ``{t' : A^T t' = w, limits, sum t' <= sum t}`` is one
    point: the range of every tension over it (2 n linear programs, HiGHS; the cost held to
    1e-9 of it, as the methods' second stage does) is at most 1e-3 of the largest tension.
    A face of optima spans far more; a pose a little off a symmetry plane, where the cost is
    nearly flat, opens only a sliver (about 1e-9 of the cost over the cost's slope) that counts
    as one point."""
    from scipy.optimize import linprog

    AT = structure_matrix(robot, x)
    n = robot.n_cables
    bounds = list(zip(robot.tension_min, [None if not np.isfinite(v) else v for v in robot.tension_max]))
    cap = float(np.sum(t)) * (1.0 + 1e-9)
    scale = 1e-3 * max(1.0, float(np.max(np.abs(t))))
    for i in range(n):
        ends = []
        for sign in (1.0, -1.0):
            c = np.zeros(n)
            c[i] = sign
            res = linprog(c, A_ub=np.ones((1, n)), b_ub=[cap], A_eq=AT, b_eq=w, bounds=bounds, method="highs")
            if res.status != 0:
                return True  # not measured: name no tie
            ends.append(float(res.x[i]))
        if ends[1] - ends[0] > scale:
            return False
    return True


def _feasibility(robot: CableRobot, x: NDArray[np.float64],
                 external: NDArray[np.float64]) -> tuple[bool, float | None, str]:
    """(wrench-feasible, capacity margin or None, why no margin) from the workspace's condition
    and metric at the array-form pose x, for the load ``g(X) - external``."""
    from . import workspace as ws
    from .workspace.conditions import MAX_COMBINATIONS, make_spec

    cond = ws.WrenchFeasible(wrenches=-external[None, :], gravity=True)
    try:
        make_spec(robot, [cond], ["capacity-margin"])
    except ValueError as exc:  # too many facets to enumerate: the condition alone (its LP fallback)
        res = ws.evaluate(robot, x[None, :], [cond])
        note = (f"not computed ({robot.n_cables} cables give more facets than MAX_COMBINATIONS = "
                f"{MAX_COMBINATIONS})" if "MAX_COMBINATIONS" in str(exc) else f"not computed ({exc})")
        return bool(res.masks["wrench-feasible"][0]), None, note
    res = ws.evaluate(robot, x[None, :], [cond], metrics=["capacity-margin"])
    margin = float(res.metrics["capacity-margin"][0])
    return bool(res.masks["wrench-feasible"][0]), margin, ""


def static_equilibrium(
    robot: CableRobot,
    pose: Pose | ArrayLike | None = None,
    *,
    sigma_min: float | None = None,
    method: str = "lp",
    external_wrench: ArrayLike | None = None,
) -> EquilibriumReport:
    """The static equilibrium of ``robot`` at ``pose`` (default its home pose).

    The cables must produce ``w = g(X) - w_ext`` (m,), N and N m: the gravity load
    (:func:`cdpr.gravity_term`) less ``external_wrench`` (m,), a wrench applied to the
    platform at rest (default none).  Computed at the pose, from the existing pieces:

    * ``method`` (default ``"lp"``, the least-cost tensions ``min sum t`` within the limits,
      eqs. 9-10; any of :data:`EQUILIBRIUM_METHODS`): the tensions that hold ``w``;
    * with ``sigma_min`` (N/m, N m/rad): LBSC's tensions, the least cost meeting
      ``lambda_min(sym K) >= sigma_min`` (``cdpr.lbsc``);
    * at each: the stiffness ``K = -dw/dX`` (``cdpr.stiffness``), its ``sym(K)``
      eigenvalues, the residual ``|A^T t - w|``;
    * ``feasible`` (the workspace's ``wrench-feasible``) and the capacity margin of ``w``;
    * wrench closure.

    An infeasible pose is a report with ``success=False`` and ``feasible=False``, not an
    exception.  Bad arguments (a pose that does not fit the motion pattern or puts the
    platform on an anchor, an unknown method, a bad bound) raise ``ValueError``.
    """
    if not isinstance(robot, CableRobot):
        raise ValueError(f"robot: expected a cdpr.CableRobot; got {short_repr(robot)}")
    if method not in EQUILIBRIUM_METHODS:
        known = ", ".join(EQUILIBRIUM_METHODS)
        extra = " (LBSC: give sigma_min)" if method == "lbsc" else ""
        if method not in METHODS:
            raise ValueError(f"method: unknown tension method {short_repr(method)}; known here: {known}")
        raise ValueError(f"method: {method!r} needs options of its own; equilibrium methods: {known}{extra}")
    if sigma_min is not None:
        if isinstance(sigma_min, bool) or not isinstance(sigma_min, (int, float, np.integer, np.floating)) \
                or not np.isfinite(sigma_min):
            raise ValueError(f"sigma_min: expected a finite stiffness bound (N/m); got {short_repr(sigma_min)}")
        sigma_min = float(sigma_min)
    p, R, batched = pose_arrays(robot, robot.home() if pose is None else pose)
    if batched:
        raise ValueError("pose: static_equilibrium takes one pose, not a batch")
    x = pose_coordinates(robot.motion, p, R)[0]
    m = robot.dof
    if external_wrench is None:
        external = np.zeros(m)
    else:
        try:
            external = np.array(external_wrench, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"external_wrench: expected {m} numbers; got {short_repr(external_wrench)}") from None
        if external.shape != (m,) or not np.all(np.isfinite(external)):
            raise ValueError(f"external_wrench: expected {m} finite numbers (N, N m); "
                             f"got {short_repr(external_wrench)}")
    if np.any(robot.cable_lengths(x) <= 0.0):
        raise ValueError(f"pose {short_repr(x.tolist())}: a cable has zero length (the platform point is on "
                         "its anchor)")
    w = np.asarray(gravity_term(robot, x), dtype=np.float64) - external + 0.0  # + 0.0: no -0 printed
    least = _hold(robot, x, w, f"least-cost ({method})" if method == "lp" else method,
                  distribute_tensions(robot, x, w, method=method), tie_breaks=method == "lp")
    held_lbsc = None
    if sigma_min is not None:
        held_lbsc = _hold(robot, x, w, f"LBSC (lambda_min >= {sigma_min:g})", lbsc(robot, x, w, sigma_min),
                          tie_breaks=True)
    feasible, margin, note = _feasibility(robot, x, external)
    return EquilibriumReport(
        robot_name=robot.name, motion=robot.motion.name, pose=x, wrench=w,
        gravity=bool(np.any(np.asarray(robot.gravity) != 0.0)), method=method, least_cost=least, lbsc=held_lbsc,
        sigma_min=sigma_min, feasible=feasible, capacity_margin=margin, capacity_margin_note=note,
        closure=wrench_closure(robot, x), external_wrench=external, sagging_cables=robot.has_sag,
    )
