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

``torque`` winches (docs/winches.md): a reel per cable on a slide joint coupled to its tendon
(:func:`.mjcf.torque_winch_mjcf`), the motor's saturated, speed-limited torque and the smooth
Coulomb friction as generalised forces on the reels from a passive-force callback
(:func:`_reel_forces`, installed for the plant's own steps); such a plant steps with one
Python call per MuJoCo step when there is a disturbance.

Commands are checked before they are applied (:meth:`~cdpr.sim.plant.Plant.check_command`).
MuJoCo's own warnings (its ``mjData.warning`` counters: a NaN or huge control, position,
velocity or acceleration, which MuJoCo answers by resetting the simulation) are read after
every control period: one of those ends the run as :class:`~cdpr.sim.plant.PlantDiverged`
naming the warning; the others are counted in :attr:`MujocoPlant.warnings`.  MuJoCo's
warning text goes to this module's handler (:func:`mujoco_messages`), never to the
``MUJOCO_LOG.TXT`` file MuJoCo writes in the working directory by default.
"""

from __future__ import annotations

import collections
import threading

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from .._model import robot_model
from ..messages import MeasuredState, check_winch_mode
from ..robot import CableRobot
from ..winches import coulomb_speed, motor_torque
from ._plant_kernels import com_wrench, mujoco_state_fault
from .disturbance import Disturbance, NoDisturbance
from .mjcf import TORQUE_WINCH_MARK, reel_offset, robot_to_mjcf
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
    (:func:`cdpr.winches.motor_torque`); the viscous friction is the reels' joint damping.
    A model without the ``cdpr_winches`` numeric is left alone."""
    if m.nnumeric != 1 or m.numeric_data[0] != TORQUE_WINCH_MARK:
        return
    data = m.numeric_data
    n, first = int(data[1]), int(data[2])
    w = data[3:3 + 8 * n].reshape(n, 8)
    ratio = w[:, 1] / w[:, 0]
    omega = ratio * d.qvel[first:first + n]
    tau = motor_torque(d.userdata[:n], omega, w[:, 5], w[:, 6]) - w[:, 4] * np.tanh(omega / coulomb_speed(w[:, 6]))
    d.qfrc_passive[first:first + n] += ratio * tau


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

    def cable_lengths(self, d) -> np.ndarray:
        """The cables' lengths (n,) m: the tendons' less the reels' segment ``d0 + q``."""
        return d.ten_length[: self.n] - self.offset - d.qpos[self.qpos0:self.qpos0 + self.n]

    def tensions(self, d) -> np.ndarray:
        return self.stiffness * np.maximum(d.ten_length[: self.n] - self.rest, 0.0)


class MujocoPlant(Plant):
    """MuJoCo plant with the same interface as :class:`~cdpr.sim.plant.OwnPlant`."""

    slack_rest_length = 1e6  # MuJoCo's actuator range: far beyond reach

    def __init__(self, robot: CableRobot, winch_mode: str = "force", step: float = 1e-4,
                 disturbance: Disturbance | None = None) -> None:
        check_winch_mode(winch_mode)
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
        # one call into MuJoCo per control period with a disturbance (planar and point robots)
        self._state_spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._control_spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        self._state0 = np.empty((1, mujoco.mj_stateSize(self.model, self._state_spec)))
        self._control = np.zeros((1, 0, self.model.nu + self.model.nv))
        self._block: tuple | None = None  # the disturbance evaluated ahead (see _disturbance_over)
        self._rollout = None if _Rollout is None else _Rollout(nthread=0)  # runs on the calling thread
        self._applied = False  # qfrc_applied or xfrc_applied may be non-zero
        if winch_mode == "length":
            self.data.ctrl[:] = 1e6  # rest lengths far beyond reach: slack until commanded
        self.reset(robot.home())

    def reset(self, pose, twist=None, time=0.0):
        m = self.robot.dof
        x = np.asarray(pose, dtype=float).reshape(m)
        v = np.zeros(m) if twist is None else np.asarray(twist, dtype=float).reshape(m)
        d = self.data
        mujoco.mj_resetData(self.model, d)  # also the warning counters
        self._applied = False
        if self._spatial:
            R = Rotation.from_rotvec(x[3:])
            q = R.as_quat()
            d.qpos[:7] = np.concatenate([x[:3], [q[3], q[0], q[1], q[2]]])
            d.qvel[:6] = np.concatenate([v[:3], R.as_matrix().T @ v[3:]])
        else:
            d.qpos[:m] = x
            d.qvel[:m] = v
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

    def state(self):
        d = self.data
        if self._spatial:
            q = d.qpos
            R = Rotation.from_quat([q[4], q[5], q[6], q[3]])
            return MeasuredState(np.concatenate([q[:3], R.as_rotvec()]),
                                 np.concatenate([d.qvel[:3], R.as_matrix() @ d.qvel[3:6]]))
        m = self.robot.dof
        return MeasuredState(d.qpos[:m].copy(), d.qvel[:m].copy())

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
            j = int(np.searchsorted(block[2], self.time))
            if j >= block[2].shape[0] or block[2][j] != self.time:
                j = -1
        if block is None or j < 0:
            starts = np.add.accumulate(np.r_[self.time, np.full(self.DISTURBANCE_BLOCK - 1, k * self.step)])
            times = (starts[:, None] + self.step * np.arange(k)[None, :]).reshape(-1)
            w = self.disturbance.at(times).reshape(self.DISTURBANCE_BLOCK, k, -1)
            block = self._block = (self.disturbance, k, starts, w, w.any(axis=(1, 2)))
            j = 0
        return block[3][j] if block[4][j] else None

    def advance(self, duration, command):
        cmd = self._check_mode(command)
        k = _steps(duration, self.step)
        d, model = self.data, self.model
        wext = self._disturbance_over(k)
        if self._reels is not None:
            self._advance_reels(cmd, wext, k)
            return
        if wext is None:
            if self._applied:
                d.qfrc_applied[:] = 0.0
                d.xfrc_applied[self._body] = 0.0
                self._applied = False
            d.ctrl[:] = cmd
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
        self.time += k * self.step
        self._check_after_steps()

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
            if wext is None:
                d.qfrc_applied[:] = 0.0
                d.xfrc_applied[self._body] = 0.0
                mujoco.mj_step(model, d, nstep=k)
            else:
                rm, body, m = robot_model(self.robot), self._body, self.robot.dof
                for s in range(k):
                    if self._spatial:
                        d.xfrc_applied[body] = com_wrench(rm.motion, rm.idx, rm.com, d.qpos[:7].copy(), wext[s])
                    else:
                        d.qfrc_applied[:m] = wext[s]
                    mujoco.mj_step(model, d)
        finally:
            mujoco.set_mjcb_passive(before)
        self.time += k * self.step
        self._check_after_steps()

    def _step_with_generalised_forces(self, cmd: np.ndarray, wext: np.ndarray, k: int) -> None:
        """k MuJoCo steps in one call: the commands ``cmd`` (nu,) held, the disturbance
        ``wext`` (k, m) as the generalised forces of each step (see the module)."""
        model, d = self.model, self.data
        control = self._control
        if control.shape[1] != k:
            control = self._control = np.zeros((1, k, model.nu + model.nv))
        control[0, :, :model.nu] = cmd
        control[0, :, model.nu:] = wext
        self._applied = True
        if self._rollout is None:  # pragma: no cover - older MuJoCo
            d.ctrl[:] = cmd
            for s in range(k):
                d.qfrc_applied[:] = wext[s]
                mujoco.mj_step(model, d)
            return
        mujoco.mj_getState(model, d, self._state0[0], self._state_spec)
        # skip_checks: the arrays are made here in the shapes rollout takes; it leaves d at the last step
        self._rollout.rollout([model], [d], self._state0, control, control_spec=self._control_spec,
                              skip_checks=True, nstep=k)

    def _check_after_steps(self) -> None:
        """Raise :class:`PlantDiverged` on a non-finite state, an escaped platform or a
        MuJoCo warning after which its state cannot be trusted (see the module)."""
        d = self.data
        counts = d.warning.number
        for w, word in FATAL_WARNINGS.items():
            if counts[w]:
                text = next((m for m in reversed(_MESSAGES) if word in m), "")
                raise PlantDiverged(f"MuJoCo warned {WARNING_NAMES[w]} ({int(counts[w])} times) before "
                                    f"t = {self.time:.6g} s{': ' + text if text else ''}")
        lengths = d.ten_length if self._reels is None else self._reels.cable_lengths(d)
        finite, i, longest = mujoco_state_fault(d.qpos, d.qvel, lengths)
        if not finite:
            raise PlantDiverged(f"MuJoCo state became NaN or infinite before t = {self.time:.6g} s")
        if not longest <= self.max_cable_length:
            raise PlantDiverged(f"cable {i} is {longest:.3g} m long at t = {self.time:.6g} s, longer than "
                                f"physically possible here ({self.max_cable_length:.3g} m): the platform has escaped")

    def cable_tensions(self):
        mujoco.mj_forward(self.model, self.data)
        if self._reels is not None:
            return self._reels.tensions(self.data)
        return np.maximum(-self.data.actuator_force.copy() if self.winch_mode == "length"
                          else self.data.actuator_force.copy(), 0.0)
