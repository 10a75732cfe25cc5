"""Plants: the project's own rigid-body integrator with elastic, pull-only cables.

A plant holds the platform state and advances it over one control period under a held
command (zero-order hold) and an external disturbance, with its own step size.  It
exchanges only what a real system would: :meth:`Plant.state` (measured pose and twist)
out, a :class:`~cdpr.control.Command` in.

Cable model.  ``force`` mode: each winch is an ideal tension source, ``t_i = max(c_i, 0)``
(the paper's eq. 3 assumption).  ``length`` mode: the winch holds a rest length ``l0_i``
and the cable is a pull-only spring, ``t_i = k_i max(l_i - l0_i, 0)``: a slack cable
pushes nothing and contributes no stiffness.  ``torque`` mode: the command is each winch
motor's torque; the motor angles and speeds are states of the plant, the drum's rotation
pays the cable out or in, and the cable is the pull-only spring of ``length`` mode with the
rest length the drum gives (docs/winches.md; the robot's every cable needs a winch).

Sagging cables (``mass_per_length > 0``, docs/sag.md), in ``length`` and ``torque`` mode: the
rest length is the cable's unstrained length and the cable a quasi-static elastic catenary,
its end force solved in compiled code at every stage from the current geometry, warm-started
from the previous solve; the cable's own inertia is neglected; the winch (torque mode) carries
the tension at the anchor.  ``force`` mode is refused for them.

Integrator.  Classical Runge-Kutta, order 4, fixed step (``step`` s), with the
disturbance evaluated at the stage times; for ``3R3T`` the orientation is a unit
quaternion (renormalised each step) and angular velocity is in the base frame.  Step
halving is checked in the tests (the error falls by about 2^4).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .._cable_statics import unstrained_lengths
from .._files import short_repr
from .._model import kernel_array, robot_model
from ..messages import Command, MeasuredState, check_winch_mode, winch_code
from ..robot import CableRobot
from . import _plant_kernels
from .disturbance import Disturbance, NoDisturbance

__all__ = ["Plant", "OwnPlant", "PlantDiverged"]


class PlantDiverged(RuntimeError):
    """The plant's state became NaN or physically impossible; the message says which."""


class Plant(ABC):
    """Common interface of the plants (what the runner uses, and nothing else).

    ``robot``; ``winch_mode``; ``step`` the integration step s; ``time`` s;
    ``max_cable_length`` m, the longest cable that is physically possible here (a longer
    one means the platform has escaped and the run stops).
    """

    robot: CableRobot
    winch_mode: str
    step: float
    time: float
    max_cable_length: float

    @abstractmethod
    def reset(self, pose: ArrayLike, twist: ArrayLike | None = None, time: float = 0.0) -> None:
        """Place the platform at ``pose`` (array form) with ``twist`` (default rest)."""

    @abstractmethod
    def state(self) -> MeasuredState:
        """Current pose (array form) and twist."""

    @abstractmethod
    def advance(self, duration: float, command: Command) -> None:
        """Integrate ``duration`` s under the held command; raises :class:`PlantDiverged`."""

    @abstractmethod
    def cable_tensions(self) -> NDArray[np.float64]:
        """Actual cable tensions (n,) N at the current state under the last command."""

    #: the length-mode command that leaves a cable slack (a rest length beyond reach)
    slack_rest_length: float = np.inf

    @property
    def failed_cables(self) -> dict[int, tuple[str, float]]:
        """Cables that broke or whose winch locked: index -> (kind, command value kept)."""
        if not hasattr(self, "_failed"):
            self._failed: dict[int, tuple[str, float]] = {}
        return self._failed

    def fail_cable(self, cable: int, kind: str) -> float:
        """From now on ``cable`` is broken (``cable_break``: no tension) or its winch is locked
        (``winch_lock``: it keeps the command it holds now); returns that held command value
        (a tension N in ``force`` mode, a rest length m in ``length`` mode).  See :mod:`.events`."""
        held = float(self._held_value(cable))
        self.failed_cables[cable] = (kind, held)
        return held

    def clear_cable_failures(self) -> None:
        """Every cable intact again (a new run)."""
        self.failed_cables.clear()

    def _held_value(self, cable: int) -> float:
        raise NotImplementedError

    def _check_mode(self, command: Command) -> NDArray[np.float64]:
        """The command's values (n,) as the plant applies them: a broken cable slack, a
        locked winch at its held value.

        A command the plant cannot carry out is refused (``ValueError`` naming the field and
        the cable) before anything is applied, the last line of defence behind the
        controller and the UDP plant server (see :meth:`check_command`)."""
        if command.mode != self.winch_mode:
            raise ValueError(f"plant runs in {self.winch_mode!r} mode but the command is for {command.mode!r}")
        if self.winch_mode == "length" and command.rest_lengths is None:
            raise ValueError("length mode needs rest lengths in the command")
        if self.winch_mode == "torque" and command.torques is None:
            raise ValueError("torque mode needs motor torques in the command")
        cmd = self.check_command(command)
        if self.failed_cables:
            cmd = cmd.copy()
            for i, (kind, held) in self.failed_cables.items():
                if kind == "winch_lock":
                    cmd[i] = held
                else:
                    cmd[i] = self.slack_rest_length if self.winch_mode == "length" else 0.0
        return cmd

    def check_command(self, command: Command) -> NDArray[np.float64]:
        """The values (n,) of ``command`` the plant applies (tensions N in ``force`` mode, rest
        lengths m in ``length`` mode), checked; ``ValueError`` naming the field and the cable
        of the first value the plant must not apply:

        * ``tensions``: every value finite; in ``force`` mode each 0 (the winch off: the
          cable slack) or within the cable's limits ``[t_min, t_max]`` (to 1e-9 of the limit,
          or of 1 N);
        * ``rest_lengths`` (``length`` mode): every value finite, positive and at most
          :attr:`max_cable_length`;
        * ``torques`` (``torque`` mode, N m): every value finite (the drive saturates it at
          its ``torque_max``).

        The values of a cable that has failed (:meth:`fail_cable`) are not checked: the plant
        replaces them.
        """
        n = self.robot.n_cables
        model = robot_model(self.robot)
        force = self.winch_mode == "force"
        tens = self._command_field(command.tensions, "tensions", n)
        if force:
            self._refuse_fault(tens, "tensions", "N", model.tension_min, model.tension_max, 1e-9, True)
            return tens
        bounds = self._length_bounds()
        self._refuse_fault(tens, "tensions", "N", bounds[0], bounds[1], 0.0, False)  # finite
        if self.winch_mode == "torque":
            torques = self._command_field(command.torques, "torques", n)
            self._refuse_fault(torques, "torques", "N m", bounds[0], bounds[1], 0.0, False)  # finite
            return torques
        rest = self._command_field(command.rest_lengths, "rest_lengths", n)
        self._refuse_fault(rest, "rest_lengths", "m", bounds[2], bounds[3], 0.0, False)
        return rest

    _bounds_cache: tuple | None = None

    def _length_bounds(self) -> tuple:
        """(-inf, inf, smallest positive, max_cable_length), each (n,): the bounds of a
        length-mode command's tensions (any finite number) and rest lengths, made once."""
        n, longest = self.robot.n_cables, self.max_cable_length
        b = self._bounds_cache
        if b is None or b[2].shape[0] != n or b[3][0] != longest:
            b = self._bounds_cache = (np.full(n, -np.inf), np.full(n, np.inf), np.full(n, np.finfo(float).tiny),
                                      np.full(n, longest))
        return b

    @staticmethod
    def _command_field(values, field: str, n: int) -> NDArray[np.float64]:
        try:
            a = kernel_array(values)
        except (TypeError, ValueError):
            raise ValueError(f"command field {field!r}: expected {n} numbers; got {short_repr(values)}") from None
        if a.shape != (n,):
            raise ValueError(f"command field {field!r}: expected {n} numbers (one per cable); got shape {a.shape}")
        return a

    def _refuse_fault(self, values, field: str, unit: str, lo, hi, tol: float, zero_ok: bool) -> None:
        start = 0
        while True:
            code, i = _plant_kernels.command_fault(values, lo, hi, tol, zero_ok, start)
            if code == 0:
                return
            if i not in self.failed_cables:
                break
            start = i + 1
        v = float(values[i])
        if code == 1:
            raise ValueError(f"command field {field!r}, cable {i}: {v!r} is not a finite number; command refused")
        if field == "rest_lengths":
            raise ValueError(f"command field 'rest_lengths', cable {i}: {v:.6g} m is not a rest length this cable "
                             f"can have (positive, at most {hi[i]:.6g} m, the longest cable possible here); "
                             "command refused")
        raise ValueError(f"command field {field!r}, cable {i}: {v:.6g} {unit} is outside the cable's limits "
                         f"[{lo[i]:.6g}, {hi[i]:.6g}] {unit} (nor 0, the winch off); command refused")

    def _limit_length(self) -> float:
        """See :attr:`max_cable_length`: ten times the frame's span plus the platform's size."""
        a = self.robot.anchors
        span = float(np.max(np.linalg.norm(a[:, None] - a[None], axis=-1))) if len(a) > 1 else 1.0
        return 10.0 * (span + float(np.max(np.linalg.norm(self.robot.attachments, axis=1), initial=0.0)) + 1.0)


def _steps(duration: float, step: float) -> int:
    k = int(round(duration / step))
    if k < 1 or abs(k * step - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"the control period {duration} s must be a whole number of plant steps of {step} s")
    return k


def _holding_tensions(robot: CableRobot, pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """The tensions (n,) N at the attachments with which a sagging robot's torque-mode plant
    starts (its drums' angle 0): the ``qp`` tensions that hold the platform's weight at rest at
    ``pose`` (the cables wound in until they carry it, as a real robot is started), or the
    least tensions where the pose cannot be held.  Starting a sagging cable at its least
    tension would leave it metres too long: the platform would fall until the drums took it in."""
    from ..dynamics import gravity_term
    from ..tensions import distribute_tensions

    res = distribute_tensions(robot, pose, gravity_term(robot, pose), method="qp")
    if res.success and res.tensions is not None:
        return np.maximum(res.tensions, robot.tension_min)
    return np.array(robot.tension_min, dtype=float)


class OwnPlant(Plant):
    """The project's rigid-body plant (compiled RK4, see the module docstring).

    ``robot``; ``winch_mode`` ``force`` | ``length`` | ``torque``; ``step`` s;
    ``disturbance`` a :class:`~cdpr.sim.disturbance.Disturbance` (default none).

    Torque mode (every cable needs a winch, ``ValueError`` otherwise): the state holds the
    motor angles and speeds (:attr:`winch_state`); :meth:`reset` sets them to rest at angle
    0 with each cable taut at its minimum tension (:attr:`winch_zero_lengths`, the rest
    lengths at angle 0, ``l_i - t_min_i / k_i`` at the reset pose; a sagging cable's unstrained
    length at ``t_min_i``, or at the least tension its weight allows there if that is more).  The held command is the
    motor torques.  A plant step too long for the winches' fastest first-order dynamics
    (the smooth Coulomb friction's and the speed limiter's slopes, docs/winches.md) for RK4
    is refused (``ValueError`` naming the cable).
    """

    def __init__(self, robot: CableRobot, winch_mode: str = "force", step: float = 1e-4,
                 disturbance: Disturbance | None = None) -> None:
        check_winch_mode(winch_mode)
        if not step > 0:
            raise ValueError(f"plant step must be positive; got {step}")
        if winch_mode == "torque":
            check_torque_mode(robot, step)
        if winch_mode == "force" and robot.has_sag:
            raise ValueError(f"robot {robot.name!r} has sagging cables: the own plant runs them in 'length' or "
                             "'torque' winch mode (the winch gives the unstrained length; docs/sag.md), not 'force'")
        self.robot = robot
        self.winch_mode = winch_mode
        self.winch_code = winch_code(winch_mode)
        self.step = float(step)
        self.disturbance = disturbance if disturbance is not None else NoDisturbance(robot.dof)
        self._cmd = np.zeros(robot.n_cables) if winch_mode in ("force", "torque") else np.full(robot.n_cables, np.inf)
        self._zero_lengths = np.zeros(robot.n_cables)
        self.max_cable_length = self._limit_length()
        self._stage_offsets: np.ndarray | None = None
        self.time = 0.0
        self.reset(robot.home())

    def reset(self, pose, twist=None, time=0.0):
        m = self.robot.dof
        x = np.asarray(pose, dtype=float).reshape(m)
        v = np.zeros(m) if twist is None else np.asarray(twist, dtype=float).reshape(m)
        if self.robot.motion.name == "3R3T":
            q = Rotation.from_rotvec(x[3:]).as_quat()  # x, y, z, w
            self._y = np.concatenate([x[:3], [q[3], q[0], q[1], q[2]], v])
        else:
            self._y = np.concatenate([x, v])
        if self.winch_mode == "torque":
            n = self.robot.n_cables
            self._y = np.concatenate([self._y, np.zeros(2 * n)])
            self._zero_lengths = unstrained_lengths(self.robot, x, _holding_tensions(self.robot, x), at_least=True) \
                if self.robot.has_sag \
                else self.robot.cable_lengths(x) - self.robot.tension_min / self.robot.cable_stiffness
        self.time = float(time)

    @property
    def winch_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Torque mode: the motor angles (n,) rad and speeds (n,) rad/s (positive reels cable
        in; copies); assignable as a pair."""
        self._torque_only("winch_state")
        off, n = self._y.shape[0] - 2 * self.robot.n_cables, self.robot.n_cables
        return self._y[off:off + n].copy(), self._y[off + n:].copy()

    @winch_state.setter
    def winch_state(self, value: tuple[ArrayLike, ArrayLike]) -> None:
        self._torque_only("winch_state")
        n = self.robot.n_cables
        theta, omega = (np.array(v, dtype=float) for v in value)
        if theta.shape != (n,) or omega.shape != (n,) or not (np.all(np.isfinite(theta))
                                                              and np.all(np.isfinite(omega))):
            raise ValueError(f"winch_state must be two arrays of {n} finite numbers (angles rad, speeds rad/s)")
        off = self._y.shape[0] - 2 * n
        self._y[off:off + n], self._y[off + n:] = theta, omega

    @property
    def winch_zero_lengths(self) -> NDArray[np.float64]:
        """Torque mode: each cable's rest length at motor angle 0, (n,) m; assignable."""
        self._torque_only("winch_zero_lengths")
        return self._zero_lengths.copy()

    @winch_zero_lengths.setter
    def winch_zero_lengths(self, value: ArrayLike) -> None:
        self._torque_only("winch_zero_lengths")
        z = np.array(value, dtype=float)
        if z.shape != (self.robot.n_cables,) or not np.all(np.isfinite(z)):
            raise ValueError(f"winch_zero_lengths must be {self.robot.n_cables} finite numbers (m)")
        self._zero_lengths = z

    def rest_lengths(self) -> NDArray[np.float64]:
        """Torque mode: the cables' rest lengths (n,) m that the winches' angles give now."""
        theta, _ = self.winch_state
        w = self.robot.winches
        return self._zero_lengths - w[:, 0] / w[:, 1] * theta

    def _torque_only(self, what: str) -> None:
        if self.winch_mode != "torque":
            raise ValueError(f"{what}: the plant runs {self.winch_mode!r} winches; only torque mode has winch states")

    def kernel_command(self, cmd: NDArray[np.float64]) -> NDArray[np.float64]:
        """The command as the kernels take it: ``cmd`` itself, or in torque mode the torques
        then the rest lengths at angle 0 (broken cables: infinite, never taut)."""
        if self.winch_mode != "torque":
            return cmd
        zero = self._zero_lengths
        broken = [i for i, (kind, _) in self.failed_cables.items() if kind != "winch_lock"]
        if broken:
            zero = zero.copy()
            zero[broken] = np.inf
        return np.concatenate([cmd, zero])

    @property
    def state_vector(self) -> NDArray[np.float64]:
        """The integrator's state (see :mod:`._plant_kernels`): pose coordinates (3R3T:
        position and unit quaternion w, x, y, z) then twist (torque mode: then the motor
        angles and speeds); assignable."""
        return self._y

    @state_vector.setter
    def state_vector(self, y: ArrayLike) -> None:
        y = np.array(y, dtype=float)
        if y.shape != self._y.shape or not np.all(np.isfinite(y)):
            raise ValueError(f"state vector must be {self._y.shape[0]} finite numbers; got shape {y.shape}")
        self._y = y

    @property
    def held_command(self) -> NDArray[np.float64]:
        """The command held now: tensions (force mode), rest lengths (length mode) or motor
        torques (torque mode); assignable."""
        return self._cmd

    @held_command.setter
    def held_command(self, cmd: ArrayLike) -> None:
        c = np.array(cmd, dtype=float)
        if c.shape != (self.robot.n_cables,):
            raise ValueError(f"held command must have shape ({self.robot.n_cables},); got {c.shape}")
        self._cmd = c

    def _held_value(self, cable: int) -> float:
        return float(self._cmd[cable])

    def state(self):
        y = self._y
        m = self.robot.dof
        if self.robot.motion.name == "3R3T":
            rv = Rotation.from_quat([y[4], y[5], y[6], y[3]]).as_rotvec()
            return MeasuredState(np.concatenate([y[:3], rv]), y[7:13].copy())
        return MeasuredState(y[:m].copy(), y[m:2 * m].copy())

    def advance(self, duration, command):
        cmd = self._check_mode(command)
        k = _steps(duration, self.step)
        h = self.step
        t0 = self.time
        if self._stage_offsets is None or len(self._stage_offsets) != 3 * k:
            ts = h * np.arange(k)
            self._stage_offsets = np.stack([ts, ts + 0.5 * h, ts + h], axis=1).reshape(-1)
        wext = self.disturbance.at(t0 + self._stage_offsets).reshape(k, 3, self.robot.dof)
        model = robot_model(self.robot)
        y, finite, i, longest = _plant_kernels.advance_checked(model, self.winch_code, self.kernel_command(cmd),
                                                               wext, self._y, h)
        if not finite:
            raise PlantDiverged(f"own plant state became NaN or infinite between t = {t0:.6g} s and "
                                f"{t0 + duration:.6g} s")
        if longest > self.max_cable_length:
            raise PlantDiverged(f"cable {i} is {longest:.3g} m long at t = {t0 + duration:.6g} s, longer than "
                                f"physically possible here ({self.max_cable_length:.3g} m): the platform has escaped")
        self._y = y
        self._cmd = cmd
        self.time = t0 + k * h

    def cable_tensions(self):
        return _plant_kernels.state_tensions(robot_model(self.robot), self.winch_code, self._y,
                                             self.kernel_command(self._cmd))


#: the largest ``h lambda`` of the winches' fastest first-order dynamics a plant step may have
#: (RK4 is stable on the negative real axis up to about 2.785)
WINCH_STEP_LIMIT = 2.5


def check_torque_mode(robot: CableRobot, step: float) -> None:
    """``ValueError`` unless every cable of ``robot`` has a winch and the plant step ``step``
    s resolves each winch's fastest first-order dynamics for RK4: ``step * s / J <=``
    :data:`WINCH_STEP_LIMIT` with ``s`` the largest slope of the torques on the speed (the
    smooth Coulomb friction's ``tau_c / omega_s``, the speed limiter's ``torque_max /
    omega_b``, the viscous ``b``) and ``J`` the motor's inertia (docs/winches.md)."""
    from ..winches import coulomb_speed, speed_band

    missing = np.flatnonzero(~(robot.winches[:, 0] > 0.0))
    if missing.size:
        i = int(missing[0])
        raise ValueError(f"torque winch mode needs a winch on every cable; robot {robot.name!r} cable {i} "
                         f"({robot.cable_names[i]!r}) has none (a robot file's cables[{i}].winch, docs/winches.md)")
    w = robot.winches
    slope = np.maximum.reduce([w[:, 4] / coulomb_speed(w[:, 6]), w[:, 5] / speed_band(w[:, 6]), w[:, 3]])
    rate = step * slope / w[:, 2]
    bad = np.flatnonzero(rate > WINCH_STEP_LIMIT)
    if bad.size:
        i = int(bad[0])
        longest = WINCH_STEP_LIMIT * w[i, 2] / slope[i]
        raise ValueError(f"plant step {step:g} s is too long for the winch of cable {i} ({robot.cable_names[i]!r}): "
                         f"its friction and speed limiter act within {w[i, 2] / slope[i]:.3g} s (inertia over the "
                         f"steepest torque slope); a step of at most {longest:.3g} s is needed for RK4")
