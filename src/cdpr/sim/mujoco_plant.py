"""The virtual prototype: a MuJoCo model generated from the robot file (see :mod:`.mjcf`).

It stands where the paper used MSC visualNastran: an independent physics engine, driven
only through its actuators (``ctrl``) and applied forces, read only through ``qpos`` and
``qvel``.  The disturbance is held over each MuJoCo step (evaluated at its start):

* planar and point robots: the joints are the pose coordinates (slides along the base
  axes and a hinge about z through the reference point), so the disturbance wrench about
  the reference point *is* the generalised force, ``qfrc_applied = w``, whatever the
  pose.  A control period with a disturbance is then one call into MuJoCo
  (``mujoco.rollout`` with the commands and the generalised forces of each step), as one
  without is (``mj_step`` with ``nstep``): no Python per MuJoCo step.
* ``3R3T``: MuJoCo applies ``xfrc_applied`` at the body's centre of mass, so a disturbance
  ``(F, tau_p)`` about the reference point is applied as ``(F, tau_p - r_c x F)`` with
  ``r_c = R c``, step by step (it depends on the rotation); the free joint's angular
  velocity is in the body frame and is converted.

Pulleys (docs/pulleys.md, "In the MuJoCo plant"): ``qpos`` and ``qvel`` hold the platform's
coordinates first and then each swivelling pulley's swivel and guide angles; :meth:`reset`
puts those at the model's angles and rates (:func:`~.mjcf.pulley_joint_state`) and each
planar wheel on its attachment point's side, and a run flips a planar wheel where its
attachment point crosses the axis.  Poses the MJCF's pulleys do not represent are refused:
``ValueError`` at :meth:`reset`, :class:`~cdpr.sim.plant.PlantDiverged` naming the cable in
a run.

``torque`` winches (docs/winches.md): a reel per cable on a slide joint coupled to its tendon
(:func:`.mjcf.torque_winch_mjcf`; over a pulley the reel's segment runs back along the swivel
axis from the upstream site), the motor's saturated, speed-limited torque and the smooth
Coulomb friction as generalised forces on the reels from a passive-force callback
(:func:`_reel_forces`, one compiled call, installed for the plant's own steps; MuJoCo calls it
at each of RK4's four stages); such a plant steps with one Python call per MuJoCo step when
there is a disturbance.

Commands are checked before they are applied (:meth:`~cdpr.sim.plant.Plant.check_command`).
MuJoCo's own warnings (its ``mjData.warning`` counters: a NaN or huge control, position,
velocity or acceleration, which MuJoCo answers by resetting the simulation) are read after
every control period: one of those ends the run as :class:`~cdpr.sim.plant.PlantDiverged`
naming the warning; the others are counted in :attr:`MujocoPlant.warnings`.  MuJoCo's
warning text goes to this module's handler (:func:`mujoco_messages`), never to the
``MUJOCO_LOG.TXT`` file MuJoCo writes in the working directory by default.

The Python around MuJoCo's call each control period is kept short (issue 18 item 22,
docs/mujoco.md): views of ``mjData``'s arrays made once, the state's copies made into a
:class:`~cdpr.messages.MeasuredState` without its conversions, the steps of the period length
remembered, the disturbance block's next period taken without a search when the clock is where
it should be, and a plain command (float64 arrays, every value strictly within its bounds, no
failed cable) checked by sums, ``min`` and ``max`` over Python lists; anything else takes the
full check of :meth:`~cdpr.sim.plant.Plant.check_command`, which gives the same values or
refuses the command with its message (tests/test_mujoco_period.py).  The results are those of
the long way, bit for bit.
"""

from __future__ import annotations

import collections
import math
import operator
import threading
from typing import TypeGuard

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from .._model import PULLEY_TOL, robot_model
from .._spatial import lift_vectors
from ..messages import Command, MeasuredState, check_winch_mode
from ..pulleys import geometry_of, robot_pulleys
from ..robot import CableRobot, pose_arrays
from ._plant_kernels import com_wrench, mujoco_reel_forces_into, mujoco_state_fault
from .disturbance import Disturbance, NoDisturbance
from .mjcf import (
    GUIDE,
    PLANAR_WRAP_MAX,
    TORQUE_WINCH_MARK,
    mjcf_pulleys,
    planar_wheel,
    pulley_joint_state,
    reel_offset,
    robot_to_mjcf,
)
from .plant import Plant, PlantDiverged, _steps, check_torque_mode

__all__ = ["MujocoPlant", "mujoco_messages"]

#: MuJoCo's warnings by their ``mjtWarning`` index, in words
WARNING_NAMES = {int(w): name for name, w in mujoco.mjtWarning.__members__.items() if name != "mjNWARNING"}
#: the warnings after which MuJoCo has reset the simulation (or would integrate garbage), with
#: the word MuJoCo's text of each contains
FATAL_WARNINGS = {int(mujoco.mjtWarning.mjWARN_BADQPOS): "QPOS", int(mujoco.mjtWarning.mjWARN_BADQVEL): "QVEL",
                  int(mujoco.mjtWarning.mjWARN_BADQACC): "QACC", int(mujoco.mjtWarning.mjWARN_BADCTRL): "CTRL"}

try:  # one call into MuJoCo per control period (mujoco.rollout's Rollout: MuJoCo 3.3 and later)
    from mujoco.rollout import Rollout as _Rollout
except ImportError:  # pragma: no cover - older MuJoCo: the same forces, one Python call per step
    _Rollout = None

#: the smallest rest length a command may have (m; as Plant.check_command: positive)
_TINY = float(np.finfo(float).tiny)
#: the indices of :data:`FATAL_WARNINGS` in ``mjData.warning`` (read every control period)
_BADQPOS, _BADQVEL, _BADQACC, _BADCTRL = FATAL_WARNINGS
_le = operator.le


def _state_of(pose: np.ndarray, twist: np.ndarray) -> MeasuredState:
    """The :class:`~cdpr.messages.MeasuredState` of ``pose`` and ``twist``, two fresh
    C-contiguous, writeable float64 arrays (copies of ``mjData``'s), without the conversions
    of its ``__post_init__``, which would return such arrays as they are (they cost about 7 us
    of the 50-odd us of Python a control period had on the development machine)."""
    state = object.__new__(MeasuredState)
    object.__setattr__(state, "pose", pose)
    object.__setattr__(state, "twist", twist)
    return state


def spatial_state(d) -> MeasuredState:
    """A 3R3T platform's state from ``mjData`` ``d`` (its free joint first): the position and
    the rotation vector of the quaternion, the linear velocity and the angular velocity in the
    base frame (MuJoCo's free joint gives it in the body frame)."""
    q = d.qpos
    R = Rotation.from_quat([q[4], q[5], q[6], q[3]])
    return MeasuredState(np.concatenate([q[:3], R.as_rotvec()]),
                         np.concatenate([d.qvel[:3], R.as_matrix() @ d.qvel[3:6]]))


def _plain(values: object, n: int) -> TypeGuard[np.ndarray]:
    """Whether ``values`` is a float64 array of shape (n,) (a command field the plant takes as it is)."""
    return type(values) is np.ndarray and values.dtype == np.float64 and values.shape == (n,)


_MESSAGES: collections.deque[str] = collections.deque(maxlen=100)
_HANDLER_LOCK = threading.Lock()


def _record_message(message: str) -> None:
    _MESSAGES.append(str(message))


def _capture_mujoco_warnings() -> None:
    """Install :func:`_record_message` as MuJoCo's warning handler unless another is installed
    (MuJoCo's default writes ``MUJOCO_LOG.TXT`` in the working directory).  The handler is
    global to the process, as MuJoCo's is."""
    with _HANDLER_LOCK:
        if getattr(mujoco, "get_mju_user_warning", lambda: None)() is None:
            mujoco.set_mju_user_warning(_record_message)


def mujoco_messages() -> list[str]:
    """The last (up to 100) warning texts MuJoCo gave in this process, oldest first (MuJoCo
    gives the text the first time a warning occurs in a simulation; the counts are in
    :attr:`MujocoPlant.warnings`)."""
    return list(_MESSAGES)


def _reel_forces(m, d) -> None:
    """MuJoCo's passive-force callback for torque winches (docs/winches.md): on each reel
    (slide joint, coordinate ``q = (r / G) theta``) the generalised force
    ``(G / r) (tau_m(tau_cmd, omega) - tau_c tanh(omega / omega_s))`` with
    ``omega = (G / r) q'`` and the torque command ``tau_cmd`` in ``userdata``
    (:func:`cdpr.winches.motor_torque`; one compiled call,
    :func:`~._plant_kernels.mujoco_reel_forces_into`); the viscous friction is the reels'
    joint damping.  MuJoCo calls it at each of RK4's four stages of a step.  A model without
    the ``cdpr_winches`` numeric is left alone."""
    if m.nnumeric != 1 or m.numeric_data[0] != TORQUE_WINCH_MARK:
        return
    mujoco_reel_forces_into(m.numeric_data, d.userdata, d.qvel, d.qfrc_passive)


class _Reels:
    """The torque winches of a MuJoCo model: addresses and the pull-only springs' rest points."""

    def __init__(self, robot: CableRobot, model) -> None:
        n = robot.n_cables
        self.n = n
        self.qpos0 = model.nq - n      # the reels' coordinates come after the platform's
        self.dof0 = model.nv - n
        self.offset = reel_offset(robot)
        self.stiffness = robot.cable_stiffness.copy()
        self.rest = np.full(n, 1e9)    # tendon length at which each cable is taut (m), set at reset
        # cable length = tendon length - (d0 + q) + shift (the straight part before a pulley, the length offsets)
        self.shift = robot.length_offsets - mjcf_pulleys(robot).upstream

    def cable_lengths(self, d) -> np.ndarray:
        """The cables' lengths (n,) m: the tendons' less the reels' segment ``d0 + q``, plus the shift."""
        return d.ten_length[: self.n] - self.offset - d.qpos[self.qpos0:self.qpos0 + self.n] + self.shift

    def rest_lengths(self, d) -> np.ndarray:
        """The cables' rest lengths (n,) m, as the own plant's (the cable is taut beyond them):
        the tendon springs' ``U`` less the reels' segment, plus the shift."""
        return self.rest - self.offset - d.qpos[self.qpos0:self.qpos0 + self.n] + self.shift

    def tensions(self, d) -> np.ndarray:
        return self.stiffness * np.maximum(d.ten_length[: self.n] - self.rest, 0.0)


class MujocoPlant(Plant):
    """MuJoCo plant with the same interface as :class:`~cdpr.sim.plant.OwnPlant`."""

    slack_rest_length = 1e6  # MuJoCo's actuator range: far beyond reach

    def __init__(self, robot: CableRobot, winch_mode: str = "force", step: float = 1e-4,
                 disturbance: Disturbance | None = None) -> None:
        check_winch_mode(winch_mode)
        if robot.has_sag:
            raise ValueError(f"the MuJoCo plant's tendons are massless and straight; robot {robot.name!r} has sagging "
                             "cables (mass_per_length > 0): run it on the own plant or on MujocoChainPlant, its "
                             "cables lumped-mass chains (make_plant('mujoco', ...) builds that one; docs/sag.md)")
        if winch_mode == "torque":
            check_torque_mode(robot, step)
        _capture_mujoco_warnings()
        self.robot = robot
        self.winch_mode = winch_mode
        self.step = float(step)
        self.disturbance = disturbance if disturbance is not None else NoDisturbance(robot.dof)
        self.xml = robot_to_mjcf(robot, winch_mode, step)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self._reels = _Reels(robot, self.model) if winch_mode == "torque" else None
        self.data = mujoco.MjData(self.model)
        self._body = self.model.body("platform").id
        self.max_cable_length = self._limit_length()
        self.time = 0.0
        self._spatial = robot.motion.name == "3R3T"
        # the platform's coordinates come first in qpos (nq of them) and qvel (dof); then the pulleys' hinges
        self._nq = 7 if self._spatial else robot.dof
        self._pulleys = mjcf_pulleys(robot)
        # cable length = tendon length + shift (the straight part before each pulley, the length offsets)
        shift = robot.length_offsets - self._pulleys.upstream
        self._length_shift = shift if np.any(shift != 0.0) else None
        self._pulley_limits = self._pulley_region() if robot.has_pulleys else None
        # one call into MuJoCo per control period with a disturbance (planar and point robots)
        self._state_spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._control_spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        self._state0 = np.empty((1, mujoco.mj_stateSize(self.model, self._state_spec)))
        self._flip_state = np.empty(self._state0.shape[1])  # before a step in which a planar wheel may flip
        self._control = np.zeros((1, 0, self.model.nu + self.model.nv))
        self._block: tuple | None = None  # the disturbance evaluated ahead (see _disturbance_over)
        self._rollout = None if _Rollout is None else _Rollout(nthread=0)  # runs on the calling thread
        self._applied = False  # qfrc_applied or xfrc_applied may be non-zero
        # per control period (see advance): views of mjData's arrays (they stay valid: MuJoCo never moves them),
        # the steps of the last period length, the next period of the disturbance block
        d = self.data
        self._qpos, self._qvel, self._ctrl, self._actuator_force = d.qpos, d.qvel, d.ctrl, d.actuator_force
        self._ten_length, self._warning_number = d.ten_length, d.warning.number
        self._pose_view, self._twist_view = d.qpos[:self._nq], d.qvel[:robot.dof]  # planar and point robots' state
        self._models, self._datas = [self.model], [d]  # rollout's arguments
        self._control_cmd = self._control_wext = self._control[0]  # views of _control: commands, disturbance
        # a planar wheel may flip in a period (see _wheel_flip_ahead)
        self._planar_wheels = self._pulley_limits is not None and not self._pulleys.swivelling
        self._n_cables = robot.n_cables  # the MJCF is built for them
        self._bounds: tuple = (None, [], [])  # force mode: (robot model, tension_min, tension_max as lists)
        self._period: tuple[float, float, int] = (math.nan, math.nan, 0)  # (duration s, step s, steps)
        self._block_next = 0
        if winch_mode == "length":
            self.data.ctrl[:] = 1e6  # rest lengths far beyond reach: slack until commanded
        self.reset(robot.home())

    def reset(self, pose, twist=None, time=0.0):
        m = self.robot.dof
        x = np.asarray(pose, dtype=float).reshape(m)
        v = np.zeros(m) if twist is None else np.asarray(twist, dtype=float).reshape(m)
        # the swivels and guides where the pulley model has them, moving with it (a pose the pulleys cannot take
        # is refused before anything changes)
        hinges = pulley_joint_state(self.robot, x, v)
        if self._pulley_limits is not None and not self._pulleys.swivelling:
            for j, e in enumerate(self._planar_sides(x)):
                self._place_wheel(j, e)
        d = self.data
        mujoco.mj_resetData(self.model, d)  # also the warning counters
        self._applied = False
        nq = self._nq
        if self._spatial:
            R = Rotation.from_rotvec(x[3:])
            q = R.as_quat()
            d.qpos[:nq] = np.concatenate([x[:3], [q[3], q[0], q[1], q[2]]])
            d.qvel[:m] = np.concatenate([v[:3], R.as_matrix().T @ v[3:]])
        else:
            d.qpos[:nq] = x
            d.qvel[:m] = v
        hq, hv = hinges  # the pulleys' hinges follow the platform's coordinates (torque reels after them)
        d.qpos[nq:nq + len(hq)], d.qvel[m:m + len(hv)] = hq, hv
        if self.winch_mode == "length":
            d.ctrl[:] = 1e6
        mujoco.mj_forward(self.model, d)
        if self._reels is not None:  # reels at 0, at rest; every cable taut at its minimum tension
            reels = self._reels
            reels.rest = d.ten_length[: reels.n] - self.robot.tension_min / self.robot.cable_stiffness
            self.model.tendon_lengthspring[: reels.n, 1] = reels.rest
            mujoco.mj_forward(self.model, d)
        self.time = float(time)

    @property
    def warnings(self) -> dict[str, int]:
        """MuJoCo's warnings since the last :meth:`reset`: ``mjtWarning`` name -> count
        (only those that occurred)."""
        counts = self.data.warning.number
        return {WARNING_NAMES[i]: int(c) for i, c in enumerate(counts) if c and i in WARNING_NAMES}

    def _held_value(self, cable: int) -> float:
        return float(self.data.userdata[cable] if self._reels is not None else self.data.ctrl[cable])

    @property
    def winch_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Torque mode: the motor angles (n,) rad and speeds (n,) rad/s, ``theta = (G / r) q``
        of the reels' coordinates (as :attr:`cdpr.sim.plant.OwnPlant.winch_state`)."""
        if self._reels is None:
            raise ValueError(f"winch_state: the plant runs {self.winch_mode!r} winches; only torque mode has them")
        i, n = self._reels.qpos0, self._reels.n
        ratio = self.robot.winches[:, 1] / self.robot.winches[:, 0]
        j = self._reels.dof0
        return ratio * self.data.qpos[i:i + n], ratio * self.data.qvel[j:j + n]

    def rest_lengths(self) -> np.ndarray:
        """Torque mode: the cables' rest lengths (n,) m the reels give now (as
        :meth:`cdpr.sim.plant.OwnPlant.rest_lengths`: each cable pulls ``k (l - l0)^+``)."""
        if self._reels is None:
            raise ValueError(f"rest_lengths: the plant runs {self.winch_mode!r} winches; only torque mode has reels")
        return self._reels.rest_lengths(self.data)

    def state(self):
        if self._spatial:
            return spatial_state(self.data)
        return _state_of(self._pose_view.copy(), self._twist_view.copy())

    #: control periods whose disturbance is evaluated in one call (see :meth:`_disturbance_over`)
    DISTURBANCE_BLOCK = 100

    def _disturbance_over(self, k: int) -> np.ndarray | None:
        """The disturbance (k, m) at the starts of the next k MuJoCo steps; None where it is zero.

        Evaluated ahead for :attr:`DISTURBANCE_BLOCK` periods of k steps at once, at the
        times the plant will have (its clock advanced period by period, as :meth:`advance`
        does); a clock that went elsewhere (a reset), another k or another disturbance
        object starts a new block."""
        if isinstance(self.disturbance, NoDisturbance):
            return None
        block = self._block
        j = -1
        if block is not None and block[0] is self.disturbance and block[1] == k:  # where the clock is in it
            starts = block[2]
            j = self._block_next  # the period after the last one (as advance goes), else a search
            if not (j < len(starts) and starts[j] == self.time):
                j = int(np.searchsorted(starts, self.time))
                if j >= len(starts) or starts[j] != self.time:
                    j = -1
        if block is None or j < 0:
            starts = np.add.accumulate(np.r_[self.time, np.full(self.DISTURBANCE_BLOCK - 1, k * self.step)])
            times = (starts[:, None] + self.step * np.arange(k)[None, :]).reshape(-1)
            w = self.disturbance.at(times).reshape(self.DISTURBANCE_BLOCK, k, -1)
            # starts and the periods' "any" as lists: indexed from Python every period
            block = self._block = (self.disturbance, k, starts.tolist(), w, w.any(axis=(1, 2)).tolist())
            j = 0
        self._block_next = j + 1
        return block[3][j] if block[4][j] else None

    def advance(self, duration, command):
        cmd = self._command_values(command)
        period = self._period
        if duration != period[0] or self.step != period[1]:
            period = self._period = (duration, self.step, _steps(duration, self.step))
        k = period[2]
        wext = self._disturbance_over(k)
        if self._reels is not None:
            self._advance_reels(cmd, wext, k)
            return
        if self._planar_wheels and self._wheel_flip_ahead(k):  # step by step, a wheel flipped at B's crossing
            start = self.time
            for s in range(k):
                self._step_flipping_wheels(cmd, None if wext is None else wext[s:s + 1])
                self.time = start + (s + 1) * self.step
                self._check_pulleys()
        else:
            self._run_steps(cmd, wext, k)
            self.time += k * self.step
        self._check_after_steps()

    def _command_values(self, command: Command) -> np.ndarray:
        """The values (n,) of ``command`` the plant applies, as :meth:`~cdpr.sim.plant.Plant._check_mode`
        gives them (and refuses them), in fewer steps for a command that is plainly valid: with no
        failed cable, a command of the plant's mode whose tensions (and rest lengths) are float64
        arrays (n,), each value strictly within its bounds (``force``: the cable's ``[t_min,
        t_max]``; ``length``: finite tensions, rest lengths in ``[tiny, max_cable_length]``), compared
        in Python (a NaN fails every comparison; length mode: finite sums of the values, then their
        ``min`` and ``max``), is taken as it is.  Any other command, a tension
        of 0 (a winch off) or within the check's tolerance of a limit included, takes the full
        check, which refuses a bad one with its message."""
        n = self._n_cables
        if not self.__dict__.get("_failed") and command.mode == self.winch_mode and _plain(command.tensions, n):
            if self.winch_mode == "force":
                model = robot_model(self.robot)
                bounds = self._bounds
                if bounds[0] is not model:
                    bounds = self._bounds = (model, model.tension_min.tolist(), model.tension_max.tolist())
                tens = command.tensions
                values = tens.tolist()
                if all(map(_le, bounds[1], values)) and all(map(_le, values, bounds[2])):  # a NaN fails both
                    return tens
            else:
                rest = command.rest_lengths
                # finite sums: no NaN or infinity among the values (a sum that overflows takes the full check)
                if _plain(rest, n):
                    values = rest.tolist()
                    if (math.isfinite(sum(command.tensions.tolist())) and math.isfinite(sum(values))
                            and min(values) >= _TINY and max(values) <= self.max_cable_length):
                        return rest
        return self._check_mode(command)

    def _run_steps(self, cmd: np.ndarray, wext: np.ndarray | None, k: int) -> None:
        """k MuJoCo steps holding the command ``cmd`` (nu,), the disturbance ``wext`` (k, m) or
        none (see the module)."""
        d, model = self.data, self.model
        if self._reels is not None:  # torque winches: the motors are the callback's (see _advance_reels)
            self._reel_steps(wext, k)
            return
        if wext is None:
            if self._applied:
                d.qfrc_applied[:] = 0.0
                d.xfrc_applied[self._body] = 0.0
                self._applied = False
            self._ctrl[:] = cmd
            mujoco.mj_step(model, d, nstep=k)
        elif not self._spatial:
            self._step_with_generalised_forces(cmd, wext, k)
        else:
            d.ctrl[:] = cmd
            rm, body = robot_model(self.robot), self._body
            self._applied = True
            for s in range(k):
                d.xfrc_applied[body] = com_wrench(rm.motion, rm.idx, rm.com, d.qpos, wext[s])
                mujoco.mj_step(model, d)

    def _planar_distances(self) -> list[float]:
        """Each planar pulley's B distance from its axis on its wheel's side (m; negative
        across), at MuJoCo's present site positions."""
        sites, anchors, _, sides, _, _, _, _ = self._pulley_limits  # type: ignore[misc]
        return [(bx - ax) * ex + (by - ay) * ey
                for (bx, by, _), (ax, ay, _), (ex, ey, _) in zip(self.data.site_xpos[sites].tolist(), anchors, sides)]

    def _step_flipping_wheels(self, cmd: np.ndarray, wext: np.ndarray | None) -> None:
        """One MuJoCo step; where a planar pulley's B crosses its axis in it, the step again in
        two parts, the wheel flipped over to B's side between them, at the crossing (its time
        interpolated linearly in B's distance from the axis), as the model's pulley flips."""
        model, d = self.model, self.data
        mujoco.mj_kinematics(model, d)
        before = self._planar_distances()
        state = self._flip_state
        mujoco.mj_getState(model, d, state, self._state_spec)
        self._run_steps(cmd, wext, 1)
        mujoco.mj_kinematics(model, d)
        after = self._planar_distances()
        crossing = [(b / (b - a), j) for j, (b, a) in enumerate(zip(before, after)) if b > 0.0 > a]
        if not crossing:
            return
        fraction, j = min(crossing)
        mujoco.mj_setState(model, d, state, self._state_spec)
        sides = self._pulley_limits[3]  # type: ignore[index]
        try:
            model.opt.timestep = fraction * self.step
            self._run_steps(cmd, wext, 1)
            self._place_wheel(j, [-v for v in sides[j]])
            model.opt.timestep = (1.0 - fraction) * self.step
            self._run_steps(cmd, wext, 1)
        finally:
            model.opt.timestep = self.step
        mujoco.mj_kinematics(model, d)

    def _wheel_flip_ahead(self, k: int) -> bool:
        """Whether an attachment point of a planar pulley, moving at its present velocity, reaches
        its axis within twice the next k steps: :meth:`advance` then checks the pulleys after
        every MuJoCo step rather than once, so that the wheel flips within a step of the crossing
        (where B crosses behind the anchor the model's cable direction jumps there: a period's
        lag was measured to move a tracking error's peak by 7 %)."""
        limits = self._pulley_limits
        if limits is None or self._pulleys.swivelling:
            return False
        sites, anchors, _, sides, _, _, _, _ = limits
        d = self.data
        q, v = d.qpos, d.qvel
        px, py, vx, vy = float(q[0]), float(q[1]), float(v[0]), float(v[1])
        w = float(v[2]) if self.robot.dof == 3 else 0.0
        horizon = 2.0 * k * self.step
        for j, (bx, by, _) in enumerate(d.site_xpos[sites].tolist()):
            ex, ey, _ = sides[j]
            ax, ay, _ = anchors[j]
            rho = (bx - ax) * ex + (by - ay) * ey  # B's distance from the axis on the wheel's side (e is normal to it)
            rate = (vx - w * (by - py)) * ex + (vy + w * (bx - px)) * ey
            if rate < 0.0 and rho + rate * horizon <= 0.0:
                return True
        return False

    def _advance_reels(self, cmd: np.ndarray, wext: np.ndarray | None, k: int) -> None:
        """Torque mode: k MuJoCo steps with the motor torques ``cmd`` (n,) held in ``userdata``
        and the reels' forces from the passive-force callback, installed for these steps only
        (it is global to the process; the one there before is put back).  A broken cable's
        spring is moved out of reach."""
        d, model, reels = self.data, self.model, self._reels
        assert reels is not None
        d.userdata[: reels.n] = cmd
        rest = reels.rest.copy()
        for i, (kind, _) in self.failed_cables.items():
            if kind != "winch_lock":
                rest[i] = 1e9
        model.tendon_lengthspring[: reels.n, 1] = rest
        before = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(_reel_forces)
        try:
            if self._wheel_flip_ahead(k):  # step by step, a planar wheel flipped where its B crosses the axis
                start = self.time
                for s in range(k):
                    self._step_flipping_wheels(cmd, None if wext is None else wext[s:s + 1])
                    self.time = start + (s + 1) * self.step
                    self._check_pulleys()
            else:
                self._reel_steps(wext, k)
                self.time += k * self.step
        finally:
            mujoco.set_mjcb_passive(before)
        self._check_after_steps()

    def _reel_steps(self, wext: np.ndarray | None, k: int) -> None:
        """Torque mode: k MuJoCo steps under the disturbance ``wext`` (k, m) or none, the motor
        torques in ``userdata`` and the reels' callback installed (:meth:`_advance_reels`)."""
        d, model = self.data, self.model
        if wext is None:
            d.qfrc_applied[:] = 0.0
            d.xfrc_applied[self._body] = 0.0
            mujoco.mj_step(model, d, nstep=k)
            return
        rm, body, m = robot_model(self.robot), self._body, self.robot.dof
        for s in range(k):
            if self._spatial:
                d.xfrc_applied[body] = com_wrench(rm.motion, rm.idx, rm.com, d.qpos[:7].copy(), wext[s])
            else:
                d.qfrc_applied[:m] = wext[s]
            mujoco.mj_step(model, d)

    def _step_with_generalised_forces(self, cmd: np.ndarray, wext: np.ndarray, k: int) -> None:
        """k MuJoCo steps in one call: the commands ``cmd`` (nu,) held, the disturbance
        ``wext`` (k, m) as the generalised forces of each step (see the module)."""
        model, d = self.model, self.data
        control = self._control
        if control.shape[1] != k:
            control = self._control = np.zeros((1, k, model.nu + model.nv))
            # the platform's generalised forces; the pulleys' hinges get none
            nu = model.nu
            self._control_cmd, self._control_wext = control[0, :, :nu], control[0, :, nu:nu + wext.shape[1]]
        self._control_cmd[...] = cmd
        self._control_wext[...] = wext
        self._applied = True
        if self._rollout is None:  # pragma: no cover - older MuJoCo
            d.ctrl[:] = cmd
            for s in range(k):
                d.qfrc_applied[:wext.shape[1]] = wext[s]
                mujoco.mj_step(model, d)
            return
        mujoco.mj_getState(model, d, self._state0[0], self._state_spec)
        # skip_checks: the arrays are made here in the shapes rollout takes; it leaves d at the last step
        self._rollout.rollout(self._models, self._datas, self._state0, control, control_spec=self._control_spec,
                              skip_checks=True, nstep=k)

    def _check_after_steps(self) -> None:
        """Raise :class:`PlantDiverged` on a non-finite state, an escaped platform or a
        MuJoCo warning after which its state cannot be trusted (see the module)."""
        counts = self._warning_number.tolist()
        if counts[_BADQPOS] or counts[_BADQVEL] or counts[_BADQACC] or counts[_BADCTRL]:
            for w, word in FATAL_WARNINGS.items():
                if counts[w]:
                    text = next((m for m in reversed(_MESSAGES) if word in m), "")
                    raise PlantDiverged(f"MuJoCo warned {WARNING_NAMES[w]} ({int(counts[w])} times) before "
                                        f"t = {self.time:.6g} s{': ' + text if text else ''}")
        if self._reels is not None:
            lengths = self._reels.cable_lengths(self.data)
        else:
            lengths = self._ten_length if self._length_shift is None else self._ten_length + self._length_shift
        # a finite sum: every value finite (a NaN or an infinity makes the sum so) and max() exact; a fault, or a
        # sum that overflowed, takes the compiled check, which says what is wrong
        values = lengths.tolist()
        if not (math.isfinite(sum(self._qpos.tolist()) + sum(self._qvel.tolist()) + sum(values))
                and max(values) <= self.max_cable_length):
            finite, i, longest = mujoco_state_fault(self._qpos, self._qvel, lengths)
            if not finite:
                raise PlantDiverged(f"MuJoCo state became NaN or infinite before t = {self.time:.6g} s")
            if not longest <= self.max_cable_length:
                raise PlantDiverged(f"cable {i} is {longest:.3g} m long at t = {self.time:.6g} s, longer than "
                                    f"physically possible here ({self.max_cable_length:.3g} m): the platform has "
                                    "escaped")
        if self._pulley_limits is not None:
            self._check_pulleys()

    def _pulley_region(self) -> tuple[list, ...]:
        """What :meth:`_check_pulleys` needs, per pulley cable, as Python lists (its loop over
        scalars is several times faster than NumPy on a few cables): the attachment sites' ids;
        the anchors A, the axes a and, for planar wheels, the side ``e`` each wheel is on now
        (3-lists; :meth:`_place_wheel` changes it); the radii r; the shortest free length squared
        the MJCF's pulleys represent: 0 (planar, B outside the wheel) or ``(2 g)^2`` with g the
        cable guide's distance from the exit point (spatial, as :func:`~.mjcf.pulley_joint_state`);
        the planar wheels' geom and side-site ids."""
        robot, k, model = self.robot, self._pulleys.cables, self.model
        sites = [int(model.site(f"attach{i}").id) for i in k]
        A, a = lift_vectors(robot.anchors)[k], lift_vectors(robot.pulley_axes)[k]
        r = robot.pulley_radii[k]
        if self._pulleys.swivelling:
            side = np.zeros_like(A)
            shortest = (2.0 * np.sqrt(GUIDE ** 2 - 1.0) * r) ** 2
            wheels, side_sites = [], []
        else:
            side = self._planar_sides(robot.home())
            shortest = np.zeros_like(r)
            wheels = [int(model.geom(f"wheel{i}").id) for i in k]
            side_sites = [int(model.site(f"side{i}").id) for i in k]
        return sites, A.tolist(), a.tolist(), side.tolist(), r.tolist(), shortest.tolist(), wheels, side_sites

    def _planar_sides(self, pose: np.ndarray) -> np.ndarray:
        """The side ``e`` (k, 3) of each planar pulley's axis that B is on at ``pose``."""
        robot = self.robot
        p, R, _ = pose_arrays(robot, pose)
        B = p[0] + robot.attachments @ R[0].T
        return lift_vectors(geometry_of(robot.anchors, robot_pulleys(robot), B[None]).swivel[0])[self._pulleys.cables]

    def _place_wheel(self, j: int, side) -> None:
        """Put planar pulley j's wheel and side site on the side ``side`` (3,) of its axis
        (model parameters MuJoCo reads at every step: :func:`~.mjcf.planar_wheel`)."""
        limits = self._pulley_limits
        assert limits is not None
        _, anchors, axes, sides, radii, _, wheels, side_sites = limits
        e = np.asarray(side, dtype=float)
        M, quat, site = planar_wheel(np.asarray(anchors[j]), np.asarray(axes[j]), e, radii[j])
        self.model.geom_pos[wheels[j]] = M
        self.model.geom_quat[wheels[j]] = quat
        self.model.site_pos[side_sites[j]] = site
        sides[j] = e.tolist()

    def _check_pulleys(self) -> None:
        """Raise :class:`PlantDiverged` where an attachment point has left the poses the MJCF's
        pulleys represent faithfully: on a swivel axis (the model's singular pose), inside a
        wheel, closer to its exit point than twice the cable guide's distance (spatial), or
        wrapping a planar wheel by more than :data:`~.mjcf.PLANAR_WRAP_MAX`.  A planar wheel
        whose B has crossed its axis is moved over to B's side first (:meth:`_place_wheel`),
        as the model's planar pulley flips: MuJoCo's next step wraps it there.  B is MuJoCo's
        site position, computed at the start of the last MuJoCo step, so the flip comes up to
        one control period after the crossing (the tendon is straight from the upstream site
        meanwhile where B crossed in front of the anchor: shorter than the model's by about
        ``1.5 r theta^2 / 2``, theta B's angle from the axis seen from A).  Measured: 18 us a control
        period for 8 pulleys on the loaded 2-core development machine (a NumPy version: 80 us)."""
        sites, anchors, axes, sides, radii, shortest, _, _ = self._pulley_limits  # type: ignore[misc]
        points = self.data.site_xpos[sites].tolist()
        planar = not self._pulleys.swivelling
        for j in range(len(sites)):
            (bx, by, bz), (ax, ay, az), (ux, uy, uz) = points[j], anchors[j], axes[j]
            qx, qy, qz = bx - ax, by - ay, bz - az
            h = qx * ux + qy * uy + qz * uz
            ox, oy, oz = qx - h * ux, qy - h * uy, qz - h * uz
            if planar:  # signed: negative across the axis
                ex, ey, ez = sides[j]
                rho = ox * ex + oy * ey + oz * ez
                if rho < -PULLEY_TOL:  # B crossed the axis: the wheel flips over to its side, as the model's
                    self._place_wheel(j, [-ex, -ey, -ez])
                    rho = -rho
            else:
                rho = math.sqrt(ox * ox + oy * oy + oz * oz)
            r = radii[j]
            free2 = h * h + rho * (rho - 2.0 * r)
            if rho > PULLEY_TOL and free2 > shortest[j]:
                if not planar or h >= 0.0:  # a wrap over pi has B behind the anchor
                    continue
                free = math.sqrt(free2)  # (cos, sin) of the wrap angle: the tangent t (docs/pulleys.md)
                beta = math.atan2(free * (rho - r) + r * h, free * h - r * (rho - r)) % (2.0 * math.pi)
                if beta <= PLANAR_WRAP_MAX:
                    continue
            i = int(self._pulleys.cables[j])
            if rho > PULLEY_TOL and free2 > shortest[j]:
                why = (f"wrapped {beta:.4g} rad around its wheel, more than a fixed planar wheel represents "
                       f"({PLANAR_WRAP_MAX} rad)")
                raise PlantDiverged(f"MuJoCo pulleys: cable {i} is {why} at t = {self.time:.6g} s; the MuJoCo plant "
                                    "does not represent that pose (docs/pulleys.md, 'In the MuJoCo plant')")
            if rho <= PULLEY_TOL:
                why = "on its pulley's swivel axis (singular)"
            elif free2 <= 0.0:
                why = "inside its pulley's wheel"
            else:
                why = (f"{math.sqrt(free2):.3g} m from its exit point, closer than twice the distance of the "
                       f"model's cable guide ({0.5 * math.sqrt(shortest[j]):.3g} m)")
            raise PlantDiverged(f"MuJoCo pulleys: cable {i}'s attachment point is {why} at t = {self.time:.6g} "
                                "s; the MuJoCo plant does not represent that pose (docs/pulleys.md, 'In the MuJoCo "
                                "plant')")

    def cable_tensions(self):
        mujoco.mj_forward(self.model, self.data)
        if self._reels is not None:
            return self._reels.tensions(self.data)
        if self.winch_mode == "length":  # the actuators push: the tension is the negative force
            tensions = np.negative(self._actuator_force)
            return np.maximum(tensions, 0.0, out=tensions)
        return np.maximum(self._actuator_force, 0.0)
