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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._kinematics_kernels import cable_lengths_at
from .._model import kernel_array, robot_model
from ..messages import MeasuredState
from ..robot import CableRobot
from ..sensing import EncoderSensing
from ._estimation_kernels import EstimatorParams, EstimatorState, estimate_step, move_pose

__all__ = ["EncoderEstimator", "FK_TOLERANCE", "calibration_lengths"]

#: m: the length residual the forward kinematics iterates to (it stops earlier only at the
#: least-squares pose of lengths no pose has exactly, e.g. quantised ones of a redundant robot)
FK_TOLERANCE = 1e-12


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

    ``robot`` the controller's model; ``sensing`` the encoders; ``control_period`` s.  The
    first estimate starts from the calibration pose (the controller knows where it was
    homed, not where the platform starts) with zero twist.  :attr:`codes` (one per step:
    0 when the pose was taken, else the forward kinematics' status), :attr:`failures`,
    :attr:`iterations` (Levenberg-Marquardt iterations, all steps) record the run.
    """

    def __init__(self, robot: CableRobot, sensing: EncoderSensing, control_period: float) -> None:
        if not control_period > 0:
            raise ValueError(f"control_period must be positive; got {control_period}")
        self.robot = robot
        self.sensing = sensing
        self.control_period = float(control_period)
        self.model = robot_model(robot)
        meas = sensing.pose_measurement
        every, latency = meas.steps(control_period) if meas is not None else (0, 0)
        self.measurement_every, self.latency_steps = every, latency
        self.params = EstimatorParams(
            kernel_array(calibration_lengths(robot, sensing, "controller's robot")), float(sensing.length_resolution),
            sensing.velocity_filter.coefficient(control_period), self.control_period, FK_TOLERANCE,
            int(sensing.max_iterations), float(sensing.max_residual), float(meas.gain) if meas else 0.0, latency)
        self.codes: list[int] = []
        self.state = self._fresh_state()

    def _fresh_state(self) -> EstimatorState:
        m = self.robot.dof
        x0 = self.robot.home() if self.sensing.calibration_pose is None else self.sensing.calibration_pose
        x0 = kernel_array(np.asarray(x0, dtype=float))
        return EstimatorState(x0.copy(), np.zeros(m), x0.copy(), np.zeros(m), np.zeros((self.latency_steps + 1, m)),
                              np.zeros(3, dtype=np.int64))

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

    def estimate(self, counts: ArrayLike, measurement: ArrayLike | None = None, periods: int = 1) -> MeasuredState:
        """The estimate of one control period from the encoder ``counts`` (n,) (integers) and,
        when one arrives this period, a pose ``measurement`` (m,) array form (taken
        :attr:`latency_steps` periods ago).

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
        code, _ = estimate_step(self.model, params, st, c, measurement is not None, z)
        self.codes.append(int(code))
        return MeasuredState(self.state.pose.copy(), self.state.twist.copy())
