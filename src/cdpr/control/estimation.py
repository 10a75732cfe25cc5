"""The controller's state estimate from encoder counts (docs/sensing.md).

:class:`EncoderEstimator` turns what the controller receives under encoder sensing
(:class:`~cdpr.sensing.EncoderSensing`: the quantised count of every winch, and optionally a
pose measurement) into the :class:`~cdpr.messages.MeasuredState` the controller steps from:
the pose by forward kinematics on the controller's own robot model (pulleys where the model
has them), one compiled call per control period from the last estimate; the twist by a
low-pass of the finite difference; a failed forward kinematics keeps the last pose moved on by
the twist and is counted.  The work is done by the kernel
:func:`cdpr.control._estimation_kernels.estimate_step`, which the fused loop calls too.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._kinematics_kernels import cable_lengths_at
from .._model import kernel_array, robot_model
from ..messages import MeasuredState
from ..robot import CableRobot
from ..sensing import EncoderSensing
from ._estimation_kernels import EstimatorParams, EstimatorState, estimate_step, move_pose

__all__ = ["EncoderEstimator", "FK_TOLERANCE", "calibration_lengths", "calibration_rest_lengths",
           "stretch_time_constant", "STRETCH_MARGIN"]

#: how many times the loop's critical time constant the tension estimate's low-pass gets
#: (:func:`stretch_time_constant`)
STRETCH_MARGIN = 2.5


def stretch_time_constant(robot: CableRobot, kd: ArrayLike) -> float:
    """s: the time constant of the low-pass of the commanded tensions whose stretch the
    estimator adds to the drums' rest lengths (torque winches, docs/sensing.md):
    :data:`STRETCH_MARGIN` ``m max(Kd) / min(k)``.

    Why: an estimate off by ``dx`` changes the commanded tensions by about ``m Kd dx'`` (the
    derivative gain acting on the estimated twist), whose stretch ``dt / k`` moves the next
    estimate again; through a low-pass of time constant ``tau`` the loop's gain at high
    frequency is ``m Kd / (k tau)``, so ``tau`` must exceed ``m Kd / k`` (0.02 s on the
    paper's robot: measured unstable at 0.01 s, at the limit at 0.02 s, stable from 0.05 s)."""
    k = float(np.min(robot.cable_stiffness))
    return STRETCH_MARGIN * float(robot.mass) * float(np.max(np.asarray(kd, dtype=float))) / k

#: m: the length residual the forward kinematics iterates to (it stops earlier only at the
#: least-squares pose of lengths no pose has exactly, e.g. quantised ones of a redundant robot)
FK_TOLERANCE = 1e-12


def calibration_rest_lengths(robot: CableRobot, sensing: EncoderSensing, what: str = "robot") -> NDArray[np.float64]:
    """The rest lengths (n,) m of ``robot``'s cables at the calibration pose with each cable at its
    minimum tension, ``l(x_cal) - t_min / k``: where a torque winch's drum encoder reads 0 (the
    homing holds the cables at their minimum tension, as the plants' reset does; docs/sensing.md)."""
    return calibration_lengths(robot, sensing, what) - robot.tension_min / robot.cable_stiffness


def calibration_lengths(robot: CableRobot, sensing: EncoderSensing, what: str = "robot") -> NDArray[np.float64]:
    """The cable lengths (n,) m of ``robot`` at the sensing's calibration pose (its home pose
    when none is given): where every encoder reads 0.  ``ValueError`` when a cable has no
    geometry there (``what`` names the robot in the message)."""
    x = robot.home() if sensing.calibration_pose is None else np.asarray(sensing.calibration_pose, dtype=float)
    if x.shape != (robot.dof,) or not np.all(np.isfinite(x)):
        raise ValueError(f"a {robot.motion.name} pose of {robot.dof} finite numbers is "
                         f"needed; got {x!r}")
    L = cable_lengths_at(robot_model(robot), kernel_array(x))
    if not np.all(L > 0):
        raise ValueError(f"the calibration pose {x.tolist()}: cable {int(np.argmin(L > 0))} of the {what} "
                         f"{robot.name!r} has no geometry there (length 0): no calibration")
    return L


class EncoderEstimator:
    """``state = estimator.estimate(counts, measurement)``: see the module docstring.

    ``robot`` the controller's model; ``sensing`` the encoders; ``control_period`` s;
    ``winch_mode`` the winches': in ``torque`` mode the encoders count the drums, i.e. the cable
    paid out (the rest length), and with ``stretch_correction`` (default) the lengths the
    forward kinematics takes are the rest lengths from the counts plus the stretch ``t / k`` of
    the controller's tension estimate (:meth:`estimate`'s ``tensions``; docs/sensing.md);
    without it (or in the other modes) the counts are taken as changes of the geometric length
    (an inextensible cable); ``tension_time_constant`` s the low-pass of the commanded tensions
    the stretch is taken of (0: the last command itself; :func:`stretch_time_constant` gives a
    stable one).  The first estimate starts from the calibration pose (the controller knows where it was
    homed, not where the platform starts) with zero twist.  :attr:`codes` (one per step:
    0 when the pose was taken, else the forward kinematics' status), :attr:`failures`,
    :attr:`iterations` (Levenberg-Marquardt iterations, all steps) record the run.
    """

    def __init__(self, robot: CableRobot, sensing: EncoderSensing, control_period: float,
                 winch_mode: str = "force", stretch_correction: bool = True,
                 tension_time_constant: float = 0.0) -> None:
        if not control_period > 0:
            raise ValueError(f"control_period must be positive; got {control_period}")
        self.robot = robot
        self.sensing = sensing
        self.control_period = float(control_period)
        self.model = robot_model(robot)
        meas = sensing.pose_measurement
        every, latency = meas.steps(control_period) if meas is not None else (0, 0)
        self.measurement_every, self.latency_steps = every, latency
        self.winch_mode = winch_mode
        #: s: the low-pass of the commanded tensions whose stretch is added (0: the last command)
        self.tension_time_constant = float(tension_time_constant)
        #: whether the lengths add the stretch of the tension estimate (torque winches' drum counts)
        self.stretch = winch_mode == "torque" and bool(stretch_correction)
        home = (calibration_rest_lengths if self.stretch else calibration_lengths)(robot, sensing, "controller's robot")
        self.params = EstimatorParams(
            kernel_array(home), float(sensing.length_resolution),
            sensing.velocity_filter.coefficient(control_period), self.control_period, FK_TOLERANCE,
            int(sensing.max_iterations), float(sensing.max_residual), float(meas.gain) if meas else 0.0, latency,
            self.stretch, 1.0 - float(np.exp(-self.control_period / tension_time_constant))
            if tension_time_constant > 0 else 1.0)
        self.codes: list[int] = []
        self.state = self._fresh_state()

    @classmethod
    def for_controller(cls, controller: Any, sensing: EncoderSensing, control_period: float, *,
                       stretch_correction: bool = True,
                       tension_time_constant: float | None = None) -> EncoderEstimator:
        """The estimator a controller (a :class:`~cdpr.control.FeedbackLinearizationController`)
        steps from, on its robot and winch mode, as :func:`~cdpr.sim.simulate` and the realtime
        controller client both make it: under ``torque`` winches the counts are the drums' and
        the lengths add the stretch of the commanded tensions low-passed with
        ``tension_time_constant`` s (default :func:`stretch_time_constant` of the controller's
        robot and ``kd``; ``ValueError`` unless a number >= 0)."""
        tau = (stretch_time_constant(controller.robot, controller.kd) if tension_time_constant is None
               else float(tension_time_constant))
        if not (np.isfinite(tau) and tau >= 0):
            raise ValueError(f"tension_time_constant must be a number of s >= 0; got {tension_time_constant!r}")
        return cls(controller.robot, sensing, control_period, controller.winch_mode, stretch_correction, tau)

    def _fresh_state(self) -> EstimatorState:
        m = self.robot.dof
        x0 = self.robot.home() if self.sensing.calibration_pose is None else self.sensing.calibration_pose
        x0 = kernel_array(np.asarray(x0, dtype=float))
        return EstimatorState(x0.copy(), np.zeros(m), x0.copy(), np.zeros(m), np.zeros((self.latency_steps + 1, m)),
                              np.zeros(3, dtype=np.int64), self.model.tension_min.copy())

    def reset(self) -> None:
        """Back to the calibration pose, at rest, nothing recorded."""
        self.state = self._fresh_state()
        self.codes = []

    @property
    def failures(self) -> int:
        """The steps whose forward kinematics failed (the pose was propagated)."""
        return int(self.state.counters[1])

    @property
    def iterations(self) -> int:
        """Levenberg-Marquardt iterations over all steps."""
        return int(self.state.counters[2])

    def estimate(self, counts: ArrayLike, measurement: ArrayLike | None = None, periods: int = 1,
                 tensions: ArrayLike | None = None) -> MeasuredState:
        """The estimate of one control period from the encoder ``counts`` (n,) (integers) and,
        when one arrives this period, a pose ``measurement`` (m,) array form (taken
        :attr:`latency_steps` periods ago).

        ``tensions`` (n,) N: the controller's estimate of the cables' tensions now (the last
        commanded ones), read where the counts are of the cable paid out (:attr:`stretch`); None
        (or a value that is not finite): the minimum tension, where the homing held the cables.

        ``periods``: control periods since the previous estimate (1; more when the counts of
        the periods between never came, as across processes when a datagram is lost): the
        twist is then the difference over ``periods T`` (its low-pass weight for that time),
        a failed step moves on by ``periods T``, and the periods between are kept as the last
        pose moved on by the twist (for a later measurement's innovation)."""
        p = int(periods)
        if p < 1:
            raise ValueError(f"periods must be a positive whole number; got {periods!r}")
        raw = np.asarray(counts)
        if raw.shape != (self.robot.n_cables,):
            raise ValueError(f"counts: expected {self.robot.n_cables} encoder counts; got shape {raw.shape}")
        if raw.dtype.kind not in "iu" and not (raw.dtype.kind == "f" and np.all(np.isfinite(raw))
                                               and np.all(raw == np.round(raw)) and np.all(np.abs(raw) < 2**62)):
            raise ValueError(f"counts: expected whole numbers of encoder counts; got {raw!r}")
        c = np.ascontiguousarray(raw, dtype=np.int64)
        z = np.zeros(self.robot.dof) if measurement is None else kernel_array(measurement)
        params = self.params
        st = self.state
        if p > 1 and st.counters[0] > 0:
            H, T = st.history.shape[0], self.control_period
            for i in range(1, p):  # the periods without counts: dead reckoning, for the history only
                st.history[(st.counters[0] + i - 1) % H] = move_pose(self.model.motion, st.fk_pose, st.twist * (i * T))
            st.counters[0] += p - 1
            params = params._replace(period=p * T, alpha=self.sensing.velocity_filter.coefficient(p * T))
        tens = self.model.tension_min if tensions is None else kernel_array(tensions)
        if tens.shape != (self.robot.n_cables,):
            raise ValueError(f"tensions: expected {self.robot.n_cables} numbers (N); got shape {tens.shape}")
        code, _ = estimate_step(self.model, params, st, c, measurement is not None, z, tens)
        self.codes.append(int(code))
        return MeasuredState(self.state.pose.copy(), self.state.twist.copy())
