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
cables' elasticity pulls the platform back to the reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .. import _kernels
from ..robot import CableRobot
from ..tensions import METHODS, NullSpaceTracker, Status, distribute_tensions
from .trajectories import Trajectory

__all__ = ["MeasuredState", "Command", "FeedbackLinearizationController", "pose_error", "WINCH_MODES"]

WINCH_MODES = ("force", "length")


@dataclass(frozen=True)
class MeasuredState:
    """What the controller receives: pose (array form, m) and twist (m) of the platform."""

    pose: NDArray[np.float64]
    twist: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", np.ascontiguousarray(self.pose, dtype=float))
        object.__setattr__(self, "twist", np.ascontiguousarray(self.twist, dtype=float))


@dataclass(frozen=True)
class Command:
    """What the controller sends: tensions (n,) N and, in ``length`` mode, rest lengths (n,) m."""

    tensions: NDArray[np.float64]
    rest_lengths: NDArray[np.float64] | None
    mode: str


def pose_error(motion_name: str, reference: NDArray, pose: NDArray) -> NDArray[np.float64]:
    """``e = X_d - X`` with rotations as the rotation vector of ``R_d R^T`` (base frame)."""
    e = reference - pose
    if motion_name == "1R2T":
        e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
    elif motion_name == "3R3T":
        Rd = Rotation.from_rotvec(reference[3:])
        R = Rotation.from_rotvec(pose[3:])
        e[3:] = (Rd * R.inv()).as_rotvec()
    return e


def _gains(name: str, value: ArrayLike, m: int) -> NDArray[np.float64]:
    g = np.asarray(value, dtype=float)
    g = np.broadcast_to(g, (m,)).copy() if g.ndim == 0 or g.shape == (m,) else None
    if g is None or not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ValueError(f"{name} must be a non-negative number or {m} of them; got {value!r}")
    return g


@dataclass
class StepLog:
    """Per-step record kept by the controller."""

    status: list[int] = field(default_factory=list)
    messages: dict[int, str] = field(default_factory=dict)
    lam_min: list[float] = field(default_factory=list)
    lam_max: list[float] = field(default_factory=list)


class FeedbackLinearizationController:
    """``command = controller.step(t, measured_state)``; see the module docstring.

    Parameters: ``robot``; ``trajectory``; ``kp``, ``kd`` (1/s^2, 1/s; scalars or one per
    coordinate); ``tension_method`` and ``tension_options`` (e.g. ``{"sigma_min": 50}``
    for ``lbsc``); ``winch_mode`` ``force`` | ``length``; ``compensate`` (gravity and
    Coriolis compensation, default True).
    """

    def __init__(self, robot: CableRobot, trajectory: Trajectory, kp: ArrayLike, kd: ArrayLike, *,
                 tension_method: str = "lp", tension_options: dict[str, Any] | None = None,
                 winch_mode: str = "force", compensate: bool = True) -> None:
        if tension_method not in METHODS:
            raise ValueError(f"unknown tension method {tension_method!r}; known: {', '.join(METHODS)}")
        if winch_mode not in WINCH_MODES:
            raise ValueError(f"winch_mode must be one of {WINCH_MODES}; got {winch_mode!r}")
        if trajectory.motion.name != robot.motion.name:
            raise ValueError(f"trajectory is {trajectory.motion.name} but the robot is {robot.motion.name}")
        self.robot = robot
        self.trajectory = trajectory
        m = robot.dof
        self.kp = _gains("kp", kp, m)
        self.kd = _gains("kd", kd, m)
        self.tension_method = tension_method
        self.tension_options = dict(tension_options or {})
        self.winch_mode = winch_mode
        self.compensate = compensate
        self.tracker = NullSpaceTracker()
        self.log = StepLog()
        self.last_reference: NDArray[np.float64] | None = None
        self.fast = self._fast_path_eligible()
        self._fast_args: tuple | None = None
        self._ones_basis = np.ones((robot.n_cables, 1))
        self._last = robot.tension_min.copy()  # the safe command before any solution
        self._lr = _kernels.lifted(robot)

    def _fast_path_eligible(self) -> bool:
        """The compiled step serves lp and lbsc at degree of redundancy 1 with plain options
        (and gravity and Coriolis compensation on, which it always applies)."""
        opts = set(self.tension_options)
        if self.robot.redundancy != 1 or self.tension_method not in ("lp", "lbsc") or not self.compensate:
            return False
        allowed = {"cost"} | ({"sigma_min", "weights"} if self.tension_method == "lbsc" else set())
        return opts <= allowed

    def fast_arguments(self) -> tuple:
        """The constant arguments of the compiled step: (method code, sigma, weights, cost)."""
        if self._fast_args is None:
            n, m = self.robot.n_cables, self.robot.dof
            opts = self.tension_options
            cost = np.ones(n) if opts.get("cost") is None else np.asarray(opts["cost"], dtype=float)
            weights = np.ones(m) if opts.get("weights") is None else np.asarray(opts["weights"], dtype=float)
            self._fast_args = (0 if self.tension_method == "lp" else 1, float(opts.get("sigma_min", 0.0)),
                               weights, cost)
        return self._fast_args

    def _fast_step(self, t: float, state: MeasuredState, xd, vd, ad):
        lr = self._lr
        method, sigma, weights, cost = self.fast_arguments()
        prev = self.tracker.previous if self.tracker.previous is not None else self._ones_basis
        code, tens, N, lo, hi = _kernels.control_step_1d(
            lr.code, lr.idx, lr.anchors, lr.attachments, lr.stiffness, lr.mass, lr.com, lr.inertia,
            lr.gravity, state.pose, state.twist, xd, vd, ad, self.kp, self.kd, self.robot.tension_min,
            self.robot.tension_max, method, sigma, weights, cost, prev, 1e-9)
        if code != 0:
            return None
        self.tracker.previous = N
        return tens, lo, hi

    def reset(self) -> None:
        """Forget the past (null-space basis, log, last command)."""
        self.tracker.reset()
        self.log = StepLog()

    def wrench(self, t: float, state: MeasuredState, reference=None) -> tuple[NDArray, NDArray]:
        """The task-space wrench (m,) the cables must produce, and the reference pose."""
        lr = self._lr
        xd, vd, ad = self.trajectory.evaluate(t) if reference is None else reference
        x, v = state.pose, state.twist
        e = pose_error(self.robot.motion.name, xd, x)
        a = ad + self.kd * (vd - v) + self.kp * e
        R = _kernels.rotation_from_coords(lr.code, x)
        tw = np.zeros(6)
        tw[lr.idx] = v
        M, bias = _kernels.dynamics_terms(lr.idx, lr.mass, lr.com, lr.inertia, lr.gravity, R, tw)
        if not self.compensate:
            bias = bias * 0.0
        return M @ a + bias, xd

    def step(self, t: float, state: MeasuredState) -> Command:
        """One control step at time t (s) from the measured state."""
        ref = self.trajectory.evaluate(t)
        xd = ref[0]
        self.last_reference = xd
        fast = self._fast_step(t, state, *ref) if self.fast else None
        lr = self._lr
        if fast is not None:
            tens, lo, hi = fast
            self.log.status.append(int(Status.OPTIMAL))
        else:
            w, _ = self.wrench(t, state, ref)
            res = distribute_tensions(self.robot, state.pose, w, method=self.tension_method,
                                      tracker=self.tracker, **self.tension_options)
            k = len(self.log.status)
            self.log.status.append(int(res.status))
            if res.success:
                tens = res.tensions
            else:
                self.log.messages[k] = res.message
                tens = res.tensions if res.tensions is not None else self._last
            tens = np.clip(tens, self.robot.tension_min, self.robot.tension_max)
            AT, D, _, _ = _kernels.pose_data(lr.code, lr.idx, lr.anchors, lr.attachments, state.pose)
            lo, hi = _kernels.sym_eig_extremes(_kernels.stiffness_matrix(AT, D, lr.stiffness, tens))
        self._last = tens
        self.log.lam_min.append(float(lo))
        self.log.lam_max.append(float(hi))
        rest = None
        if self.winch_mode == "length":
            _, Ld = _kernels.pose_structure(lr.code, lr.idx, lr.anchors, lr.attachments, xd)
            rest = Ld - tens / self.robot.cable_stiffness
        return Command(tens, rest, self.winch_mode)
