"""The virtual prototype: a MuJoCo model generated from the robot file (see :mod:`.mjcf`).

It stands where the paper used MSC visualNastran: an independent physics engine, driven
only through its actuators (``ctrl``) and ``xfrc_applied``, read only through ``qpos`` and
``qvel``.  MuJoCo applies ``xfrc_applied`` at the body's centre of mass, so a disturbance
``(F, tau_p)`` about the reference point is applied as ``(F, tau_p - r_c x F)`` with
``r_c = R c``.  The disturbance is held over each MuJoCo step (evaluated at its start);
the free joint's angular velocity is in the body frame and is converted.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from .._model import robot_model
from ..messages import MeasuredState, check_winch_mode
from ..robot import CableRobot
from ._plant_kernels import com_wrench
from .disturbance import Disturbance, NoDisturbance
from .mjcf import robot_to_mjcf
from .plant import Plant, PlantDiverged, _steps

__all__ = ["MujocoPlant"]


class MujocoPlant(Plant):
    """MuJoCo plant with the same interface as :class:`~cdpr.sim.plant.OwnPlant`."""

    slack_rest_length = 1e6  # MuJoCo's actuator range: far beyond reach

    def __init__(self, robot: CableRobot, winch_mode: str = "force", step: float = 1e-4,
                 disturbance: Disturbance | None = None) -> None:
        check_winch_mode(winch_mode)
        self.robot = robot
        self.winch_mode = winch_mode
        self.step = float(step)
        self.disturbance = disturbance if disturbance is not None else NoDisturbance(robot.dof)
        self.xml = robot_to_mjcf(robot, winch_mode, step)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self._body = self.model.body("platform").id
        self.max_cable_length = self._limit_length()
        self.time = 0.0
        if winch_mode == "length":
            self.data.ctrl[:] = 1e6  # rest lengths far beyond reach: slack until commanded
        self.reset(robot.home())

    def reset(self, pose, twist=None, time=0.0):
        m = self.robot.dof
        x = np.asarray(pose, dtype=float).reshape(m)
        v = np.zeros(m) if twist is None else np.asarray(twist, dtype=float).reshape(m)
        d = self.data
        mujoco.mj_resetData(self.model, d)
        if self.robot.motion.name == "3R3T":
            R = Rotation.from_rotvec(x[3:])
            q = R.as_quat()
            d.qpos[:] = np.concatenate([x[:3], [q[3], q[0], q[1], q[2]]])
            d.qvel[:] = np.concatenate([v[:3], R.as_matrix().T @ v[3:]])
        else:
            d.qpos[:] = x
            d.qvel[:] = v
        if self.winch_mode == "length":
            d.ctrl[:] = 1e6
        mujoco.mj_forward(self.model, d)
        self.time = float(time)

    def _held_value(self, cable: int) -> float:
        return float(self.data.ctrl[cable])

    def state(self):
        d = self.data
        if self.robot.motion.name == "3R3T":
            q = d.qpos
            R = Rotation.from_quat([q[4], q[5], q[6], q[3]])
            return MeasuredState(np.concatenate([q[:3], R.as_rotvec()]),
                                 np.concatenate([d.qvel[:3], R.as_matrix() @ d.qvel[3:6]]))
        return MeasuredState(d.qpos.copy(), d.qvel.copy())

    def advance(self, duration, command):
        cmd = self._check_mode(command)
        k = _steps(duration, self.step)
        d = self.data
        d.ctrl[:] = cmd
        times = self.time + self.step * np.arange(k)
        wext = self.disturbance.at(times)
        if not np.any(wext):
            d.xfrc_applied[self._body] = 0.0
            mujoco.mj_step(self.model, d, nstep=k)
        else:
            model, body = robot_model(self.robot), self._body
            for s in range(k):
                d.xfrc_applied[body] = com_wrench(model.motion, model.idx, model.com, d.qpos, wext[s])
                mujoco.mj_step(self.model, d)
        self.time += k * self.step
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise PlantDiverged(f"MuJoCo state became NaN or infinite before t = {self.time:.6g} s")
        L = d.ten_length
        if L.max() > self.max_cable_length:
            i = int(np.argmax(L))
            raise PlantDiverged(f"cable {i} is {L[i]:.3g} m long at t = {self.time:.6g} s, longer than "
                                f"physically possible here ({self.max_cable_length:.3g} m): the platform has escaped")

    def cable_tensions(self):
        mujoco.mj_forward(self.model, self.data)
        return np.maximum(-self.data.actuator_force.copy() if self.winch_mode == "length"
                          else self.data.actuator_force.copy(), 0.0)
