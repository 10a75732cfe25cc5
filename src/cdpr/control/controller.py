"""Task-space feedback-linearisation tracking control (paper eqs. 4-5).

With the error ``e = X_d - X`` (rotations: the rotation vector of ``R_d R^T``) the
commanded acceleration is ``a = Xdd_d + Kd (Xd_d - Xd) + Kp e`` and the wrench the cables
must produce is ``w = M(X) a + C(X, Xd) + g(X)`` (our dynamics convention), so that the
closed loop obeys ``e'' + Kd e' + Kp e = 0``.  The paper prints eq. (4) with ``- Kp e -
Kd e'``, which with its own ``e = X_d - X`` would give an unstable loop; the signs here
are the ones its eq. (5) needs.

The wrench is turned into tensions by any method of :func:`cdpr.distribute_tensions`
(LBSC included), with a :class:`~cdpr.tensions.NullSpaceTracker` carried between steps.
Winch modes: ``force`` commands the tensions (ideal tension sources, the paper's
assumption); ``length`` commands rest lengths ``l0_i = l_i(X_d) - t_i / k_i`` so that the
cables' elasticity pulls the platform back to the reference; ``torque`` commands each winch
motor's torque (docs/winches.md)::

    tau_i = (r_i / G_i) t_i + J_i alpha_i + b_i omega_i + tau_c,i tanh(omega_i / omega_s,i)
    omega_i = -(G_i / r_i) l_i',  alpha_i = -(G_i / r_i) l_i''

the torque that holds the tension t_i plus the feed-forward of the drum's inertia and of
its friction at the motor speed and acceleration that follow the cable's length along the
commanded motion: the measured twist and the commanded acceleration ``a`` of eq. (5)
(the rest length's rates ``l0' = l' - t'/k`` taken as the length's: the tension-rate term
is left out).  The rates are central differences along the motion
(:func:`~cdpr.control._step_kernels.winch_torques`, one kernel for both loops).

Sagging cables (a robot with ``has_sag``, docs/sag.md, "The controller with sag"): the
tensions come from the sag-aware :func:`cdpr.distribute_tensions` at the measured pose (the
tension magnitudes at the attachment points, whose catenary forces make the wrench); in
``length`` mode the rest lengths commanded are the unstrained lengths whose cables pull with
those tensions at the reference pose, :func:`cdpr.statics.unstrained_lengths` (``l - t/k``
on straight cables; a tension below the least a cable's weight allows there gets the length
of that least tension); in ``torque`` mode the holding torque carries each sagging cable's
tension at its anchor (the cable's weight between the two ends).  The logged stiffness
eigenvalues are those of :func:`cdpr.statics.stiffness` at the measured pose and the
tension method's unstrained lengths.  Such a robot never takes the compiled step (its
kernels assume straight cables): ``compiled`` is False.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._cable_statics import cable_statics
from .._cable_statics import stiffness as sag_stiffness
from .._cable_statics import unstrained_lengths as sag_unstrained_lengths
from .._dynamics_kernels import task_dynamics
from .._kinematics_kernels import cable_lengths_at
from .._model import MOTION_CODES, OPTIMAL, kernel_array, robot_model
from .._stiffness_kernels import stiffness_extremes_at
from ..messages import WINCH_MODES, Command, MeasuredState, check_winch_mode
from ..robot import CableRobot
from ..tensions import METHODS, NullSpaceTracker, Status, distribute_tensions
from . import _step_kernels
from ._step_kernels import StepParams, control_step_1d
from .cable_loss import CableLoss
from .trajectories import Trajectory

__all__ = ["MeasuredState", "Command", "FeedbackLinearizationController", "StepLog", "pose_error", "pose_errors",
           "WINCH_MODES"]

def pose_error(motion: str, reference: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
    """``e = X_d - X`` (m,) with angles wrapped (1R2T) and rotations as the rotation vector
    of ``R_d R^T`` (3R3T, base frame); ``motion`` the pattern's name."""
    return _step_kernels.pose_error(MOTION_CODES[str(motion)], kernel_array(reference), kernel_array(pose))


def pose_errors(motion: str, references: ArrayLike, poses: ArrayLike) -> NDArray[np.float64]:
    """:func:`pose_error` row by row for (k, m) references and poses, in one compiled call."""
    return _step_kernels.pose_errors(MOTION_CODES[str(motion)], kernel_array(references, 2), kernel_array(poses, 2))


def check_tension_step(value: object) -> float | None:
    """The tension-step bound: None, or a positive number (N per control period; inf is none)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not value > 0:
        raise ValueError(f"max_tension_step must be a positive number (N per control period); got {value!r}")
    return None if np.isinf(value) else float(value)


def _gains(name: str, value: ArrayLike, m: int) -> NDArray[np.float64]:
    g = np.asarray(value, dtype=float)
    if not (g.ndim == 0 or g.shape == (m,)) or not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError(f"{name} must be a non-negative number or {m} of them; got {value!r}")
    return np.broadcast_to(g, (m,)).copy()


@dataclass
class StepLog:
    """Per-step record kept by the controller: status codes, messages of the steps that
    failed (by step index), and the extreme eigenvalues of sym(K) at the commanded tensions."""

    status: list[int] = field(default_factory=list)
    messages: dict[int, str] = field(default_factory=dict)
    lam_min: list[float] = field(default_factory=list)
    lam_max: list[float] = field(default_factory=list)
    #: the steps whose commanded tensions do not produce the wrench the controller asked for
    #: (to 1e-6 of it): the controller failed there; an unmet stiffness bound alone is not that
    wrench_missed: list[int] = field(default_factory=list)

    def record(self, status: int, lam_min: float, lam_max: float, message: str | None = None,
               wrench_met: bool = True) -> None:
        """Append one step."""
        if message is not None:
            self.messages[len(self.status)] = message
        if not wrench_met:
            self.wrench_missed.append(len(self.status))
        self.status.append(int(status))
        self.lam_min.append(float(lam_min))
        self.lam_max.append(float(lam_max))

    def extend(self, status: ArrayLike, lam_min: ArrayLike, lam_max: ArrayLike) -> None:
        """Append steps that succeeded in a compiled run (no messages)."""
        self.status.extend(int(v) for v in np.asarray(status))
        self.lam_min.extend(float(v) for v in np.asarray(lam_min))
        self.lam_max.extend(float(v) for v in np.asarray(lam_max))


class FeedbackLinearizationController:
    """``command = controller.step(t, measured_state)``; see the module docstring.

    Parameters: ``robot``; ``trajectory``; ``kp``, ``kd`` (1/s^2, 1/s; scalars or one per
    coordinate); ``tension_method`` and ``tension_options`` (e.g. ``{"sigma_min": 50}``
    for ``lbsc``); ``winch_mode`` ``force`` | ``length``; ``compensate`` (gravity and
    Coriolis compensation, default True); ``max_tension_step`` (N per control period, optional):
    every commanded tension stays within it of the previous command (docs/conventions.md,
    "Continuous tensions").  After the first step the controller passes its previous command
    to the tension method (``previous=``), so that where the optimum is not unique the one
    closest to it is taken; a step the bound makes infeasible commands the tensions within the
    bound closest to the wrench and is counted as a failure (its message says so).

    Compiled step: when the registry says the method has a compiled step serving this
    robot and these options (``lp`` and ``lbsc`` at degree of redundancy 1) and
    compensation is on, :meth:`step` runs it in one call (``compiled`` says whether it
    does); any step it cannot finish is redone on the general path.  A robot with sagging
    cables (``robot.has_sag``) never takes it (see the module docstring).
    """

    def __init__(self, robot: CableRobot, trajectory: Trajectory, kp: ArrayLike, kd: ArrayLike, *,
                 tension_method: str = "lp", tension_options: Mapping[str, Any] | None = None,
                 winch_mode: str = "force", compensate: bool = True,
                 max_tension_step: float | None = None) -> None:
        if tension_method not in METHODS:
            raise ValueError(f"unknown tension method {tension_method!r}; known: {', '.join(METHODS)}")
        check_winch_mode(winch_mode)
        if winch_mode == "torque" and not robot.has_winches:
            i = int(np.flatnonzero(~(robot.winches[:, 0] > 0.0))[0])
            raise ValueError(f"torque winch mode needs a winch on every cable; robot {robot.name!r} cable {i} "
                             f"({robot.cable_names[i]!r}) has none (docs/winches.md)")
        if trajectory.motion.name != robot.motion.name:
            raise ValueError(f"trajectory is {trajectory.motion.name} but the robot is {robot.motion.name}")
        self.robot = robot
        self.trajectory = trajectory
        m = robot.dof
        self.kp = _gains("kp", kp, m)
        self.kd = _gains("kd", kd, m)
        self.tension_method = tension_method
        self.tension_options = dict(tension_options or {})
        for key in ("previous", "max_tension_step"):
            if key in self.tension_options:
                raise ValueError(f"tension option {key!r} is the controller's own (it passes its previous command; "
                                 "give max_tension_step to the controller)")
        self.winch_mode = winch_mode
        self.compensate = compensate
        self.max_tension_step = check_tension_step(max_tension_step)
        self.previous_tensions: NDArray[np.float64] | None = None  # the last command (None before the first)
        self.tracker = NullSpaceTracker()
        self.log = StepLog()
        self.last_reference: NDArray[np.float64] | None = None
        step = METHODS[tension_method].compiled_step
        # the compiled step's kernels (and the fused loop's) assume straight cables: never for sag
        self._compiled_serves = bool(compensate and step is not None and not robot.has_sag
                                     and step.serves(robot, self.tension_options))
        self.compiled = self._compiled_serves
        self.loss: CableLoss | None = None  # failed cables, once told of one (lose_cable)
        self._params: StepParams | None = None
        self._last = robot.tension_min.copy()  # the safe command before any solution
        self._first_basis = np.ones((robot.n_cables, 1))  # the sign reference before any basis

    def step_params(self) -> StepParams:
        """The constants of the compiled step (``compiled`` must be True)."""
        if not self.compiled:
            raise ValueError(f"tension method {self.tension_method!r} with options {sorted(self.tension_options)} "
                             "has no compiled step for this robot")
        if self._params is None:
            n, m = self.robot.n_cables, self.robot.dof
            opts = self.tension_options
            cost = np.ones(n) if opts.get("cost") is None else kernel_array(opts["cost"])
            weights = np.ones(m) if opts.get("weights") is None else kernel_array(opts["weights"])
            if cost.shape != (n,) or weights.shape != (m,):
                raise ValueError(f"cost must have shape ({n},) and weights ({m},); got {cost.shape}, {weights.shape}")
            step = METHODS[self.tension_method].compiled_step
            assert step is not None  # self.compiled says so
            self._params = StepParams(self.kp, self.kd, step.code, float(opts.get("sigma_min", 0.0)), weights, cost,
                                      np.inf if self.max_tension_step is None else self.max_tension_step)
        return self._params

    def reset(self) -> None:
        """Forget the past (null-space basis, log, last command, failed cables)."""
        self.tracker.reset()
        self.log = StepLog()
        self.previous_tensions = None
        self.loss = None
        self.compiled = self._compiled_serves

    def lose_cable(self, cable: int, kind: str, held: float) -> None:
        """From now on ``cable`` is broken (``cable_break``) or its winch holds ``held``
        (``winch_lock``: a tension N in force mode, a rest length m in length mode): the
        wrench is redistributed over the cables still commanded (see :mod:`.cable_loss`)."""
        if self.loss is None:
            self.loss = CableLoss(self.robot, self.winch_mode)
        self.loss.add(cable, kind, held)
        self.compiled = False
        self.tracker.reset()
        self._first_basis = np.ones((self.robot.n_cables, 1))  # the sign reference before any basis

    def _continuity(self, cables: NDArray[np.intp] | None) -> dict[str, Any]:
        """The options ``previous`` and ``max_tension_step`` for the tension method (of the
        ``cables`` still commanded, all when None); none before the first command."""
        if self.previous_tensions is None:
            return {}
        prev = self.previous_tensions if cables is None else self.previous_tensions[cables]
        out: dict[str, Any] = {"previous": prev}
        if self.max_tension_step is not None:
            out["max_tension_step"] = self.max_tension_step
        return out

    def wrench(self, t: float, state: MeasuredState, reference=None) -> tuple[NDArray, NDArray]:
        """The task-space wrench (m,) the cables must produce, and the reference pose."""
        xd, vd, ad = self.trajectory.evaluate(t) if reference is None else reference
        x, v = state.pose, state.twist
        e = pose_error(self.robot.motion, xd, x)
        a = ad + self.kd * (vd - v) + self.kp * e
        M, bias = task_dynamics(robot_model(self.robot), x, v)
        if not self.compensate:
            bias = bias * 0.0
        return M @ a + bias, xd

    def _compiled_step(self, state: MeasuredState, xd, vd, ad):
        prev = self.tracker.last(self._first_basis)
        last = np.full(self.robot.n_cables, np.nan) if self.previous_tensions is None else self.previous_tensions
        code, tens, N, lo, hi, lengths = control_step_1d(robot_model(self.robot), self.step_params(), state.pose,
                                                         state.twist, xd, vd, ad, prev, last)
        if code != OPTIMAL:
            return None
        self.tracker.accept(N)
        return tens, lo, hi, lengths

    def step(self, t: float, state: MeasuredState, *, compiled: bool | None = None) -> Command:
        """One control step at time t (s) from the measured state.

        ``compiled``: None uses the compiled step where it serves; False forces the general
        path, without compiled one-call routes (the fused loop hands over the steps the
        compiled step could not finish: no further kernel is compiled for them).
        """
        ref = self.trajectory.evaluate(t)
        xd = ref[0]
        self.last_reference = xd
        if self.loss is not None:
            return self._step_after_loss(t, state, ref, self.loss)
        use = self.compiled if compiled is None else (compiled and self.compiled)
        done = self._compiled_step(state, *ref) if use else None
        model = robot_model(self.robot)
        lengths = None  # the cables' lengths at the reference pose, when the compiled step gave them
        if done is not None:
            tens, lo, hi, lengths = done
            self.log.record(Status.OPTIMAL, lo, hi)
        else:
            w, _ = self.wrench(t, state, ref)
            res = distribute_tensions(self.robot, state.pose, w, method=self.tension_method,
                                      direct=compiled is not False, tracker=self.tracker,
                                      **self._continuity(None), **self.tension_options)
            tens = res.tensions if res.tensions is not None else self._last
            tens = kernel_array(np.clip(tens, model.tension_min, model.tension_max))
            if self.robot.has_sag:
                lo, hi = self._sag_stiffness_extremes(state.pose, tens, res.unstrained_lengths
                                                      if res.success else None)
            else:
                lo, hi = stiffness_extremes_at(model, state.pose, tens)
            met = res.success or (res.tensions is not None and res.wrench_residual is not None
                                  and res.wrench_residual <= 1e-6 * max(1.0, float(np.linalg.norm(w))))
            self.log.record(res.status, lo, hi, None if res.success else res.message, wrench_met=met)
        self._last = tens
        self.previous_tensions = tens
        rest = None
        if self.robot.has_sag:
            return self._sag_command(state, ref, tens)
        if self.winch_mode == "length":
            rest = (cable_lengths_at(model, xd) if lengths is None else lengths) - tens / model.stiffness
        if self.winch_mode == "torque":
            return Command(tens, None, "torque", self.motor_torques(state, ref, tens))
        return Command(tens, rest, self.winch_mode)

    def _sag_stiffness_extremes(self, pose: NDArray, tensions: NDArray,
                                unstrained: NDArray | None) -> tuple[float, float]:
        """Sagging cables: the extreme eigenvalues of sym(K) of :func:`cdpr.statics.stiffness` at
        ``pose`` and the unstrained lengths (the tension method's, else those of ``tensions``
        there); NaN where the catenaries cannot be solved."""
        try:
            L0 = (sag_unstrained_lengths(self.robot, pose, tensions, at_least=True) if unstrained is None
                  else unstrained)
            K = sag_stiffness(self.robot, pose, L0)
        except ValueError:
            return np.nan, np.nan
        lam = np.linalg.eigvalsh(0.5 * (K + K.T))
        return float(lam[0]), float(lam[-1])

    def sag_rest_lengths(self, reference_pose: ArrayLike, tensions: ArrayLike) -> NDArray[np.float64]:
        """The rest lengths (n,) m commanded in ``length`` mode on a robot with sagging cables:
        the unstrained lengths whose cables pull with ``tensions`` (n,) N at their attachment
        points at ``reference_pose`` (:func:`cdpr.statics.unstrained_lengths`; a tension below
        the least a cable's weight allows there: the length of that least tension)."""
        return sag_unstrained_lengths(self.robot, kernel_array(reference_pose), kernel_array(tensions), at_least=True)

    def _sag_command(self, state: MeasuredState, ref, tens: NDArray) -> Command:
        """The command of a robot with sagging cables (module docstring)."""
        xd = ref[0]
        if self.winch_mode == "length":
            return Command(tens, self.sag_rest_lengths(xd, tens), "length")
        if self.winch_mode == "torque":
            return Command(tens, None, "torque", self.motor_torques(state, ref, self.anchor_tensions(xd, tens)))
        return Command(tens, None, self.winch_mode)

    def anchor_tensions(self, pose: ArrayLike, tensions: ArrayLike) -> NDArray[np.float64]:
        """The tensions (n,) N at the anchors (the winch's end) of cables pulling with ``tensions``
        (n,) N at their attachments at ``pose``: a sagging cable's ``sqrt(H^2 + (V + W)^2)``
        (W = w L0 its weight, docs/sag.md), a straight cable's its tension."""
        t = kernel_array(tensions)
        L0 = self.sag_rest_lengths(pose, t)
        HV = cable_statics(self.robot, kernel_array(pose), L0).end_forces
        out = t.copy()
        sag = self.robot.cable_mass_per_length > 0.0
        W = robot_model(self.robot).cable_weights * L0
        out[sag] = np.hypot(HV[sag, 0], HV[sag, 1] + W[sag])
        return out

    def motor_torques(self, state: MeasuredState, reference, tensions: ArrayLike) -> NDArray[np.float64]:
        """Torque mode: the motor torques (n,) N m for the cable ``tensions`` (n,) N at the
        measured ``state`` and the ``reference`` (pose, twist, acceleration): the torque that
        holds them plus the feed-forward of the winches' inertia and friction (module
        docstring; :func:`~cdpr.control._step_kernels.winch_torques`)."""
        xd, vd, ad = reference
        return _step_kernels.winch_torques(robot_model(self.robot), self.kp, self.kd, state.pose, state.twist,
                                           kernel_array(xd), kernel_array(vd), kernel_array(ad),
                                           kernel_array(tensions))

    def _step_after_loss(self, t: float, state: MeasuredState, ref, loss: CableLoss) -> Command:
        """:meth:`step` once cables have failed: the commanded cables produce the wrench less
        the locked cables' (see :mod:`.cable_loss`)."""
        model = robot_model(self.robot)
        w, xd = self.wrench(t, state, ref)
        tens = loss.failed_tensions(state.pose)
        sub = loss.commanded_robot
        message: str | None
        if sub is None:
            tens[loss.commanded] = self.robot.tension_min[loss.commanded]
            status, message, met = Status.INFEASIBLE, (
                f"{loss.describe()}: {len(loss.commanded)} commanded cables remain, fewer than the "
                f"{self.robot.dof} degrees of freedom: they cannot hold the platform"), False
        else:
            w_rest = loss.remaining_wrench(state.pose, w, tens)
            res = distribute_tensions(sub, state.pose, w_rest, method=self.tension_method, tracker=self.tracker,
                                      **self._continuity(loss.commanded), **loss.options(self.tension_options))
            mine = res.tensions if res.tensions is not None else self._last[loss.commanded]
            tens[loss.commanded] = np.clip(mine, sub.tension_min, sub.tension_max)
            met = res.success or (res.tensions is not None and res.wrench_residual is not None
                                  and res.wrench_residual <= 1e-6 * max(1.0, float(np.linalg.norm(w))))
            status = res.status
            message = None if res.success else f"{loss.describe()}: {res.message}"
        attached = loss.attached_robot
        lo, hi = ((np.nan, np.nan) if attached is None else
                  stiffness_extremes_at(robot_model(attached), state.pose, kernel_array(tens[loss.attached])))
        self.log.record(status, lo, hi, message, wrench_met=met)
        tens = kernel_array(tens)
        self._last = tens
        self.previous_tensions = tens
        rest = None
        if self.winch_mode == "length":
            if self.robot.has_sag:  # the failed cables' entries are replaced below
                safe = np.where(np.isin(np.arange(len(tens)), list(loss.failed)), self.robot.tension_min, tens)
                rest = self.sag_rest_lengths(xd, safe)
            else:
                rest = cable_lengths_at(model, xd) - tens / model.stiffness
            for i, (kind, held) in loss.failed.items():
                rest[i] = held if kind == "winch_lock" else np.inf
        if self.winch_mode == "torque":
            held_at_winch = tens
            if self.robot.has_sag:  # a sagging cable's winch holds its anchor tension (failed cables: replaced)
                safe = np.where(np.isin(np.arange(len(tens)), list(loss.failed)), self.robot.tension_min, tens)
                held_at_winch = self.anchor_tensions(xd, safe)
            torques = self.motor_torques(state, ref, held_at_winch)
            for i, (kind, held) in loss.failed.items():
                torques[i] = held if kind == "winch_lock" else 0.0
            return Command(tens, None, "torque", torques)
        return Command(tens, rest, self.winch_mode)
