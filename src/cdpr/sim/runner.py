"""The co-simulation runner: controller and plant exchange signals at a fixed period.

At each control step k (``t = k T``) the plant's state, optionally with measurement
noise and a delay of whole control periods, goes to the controller; its command is held
(zero-order hold) while the plant integrates one period with its own step.  Nothing else
passes between them.
"""

from __future__ import annotations

from collections import deque
from typing import Callable

import numpy as np

from ..control.controller import FeedbackLinearizationController, MeasuredState, pose_error
from .plant import Plant, PlantDiverged
from .result import SimulationResult

__all__ = ["simulate"]


def simulate(
    controller: FeedbackLinearizationController,
    plant: Plant,
    duration: float,
    control_period: float,
    *,
    initial_pose=None,
    initial_twist=None,
    noise_std: float | np.ndarray = 0.0,
    delay_steps: int = 0,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    metadata: dict | None = None,
) -> SimulationResult:
    """Run the closed loop for ``duration`` s; returns a :class:`SimulationResult`.

    ``noise_std``: standard deviation of Gaussian noise added to the measured pose and
    twist (scalar or (2m,)); ``delay_steps``: measurement delay in control periods;
    ``progress(k, total)`` is called after each step.  A diverging plant ends the run
    early with ``completed=False`` and its message; the log up to then is kept.
    """
    if not control_period > 0 or not duration > 0:
        raise ValueError(f"duration and control_period must be positive; got {duration}, {control_period}")
    if delay_steps < 0:
        raise ValueError(f"delay_steps must be >= 0; got {delay_steps}")
    robot = plant.robot
    m, n = robot.dof, robot.n_cables
    steps = int(round(duration / control_period))
    plant.reset(robot.home() if initial_pose is None else initial_pose, initial_twist)
    controller.reset()
    rng = np.random.default_rng(seed)
    noise = np.broadcast_to(np.asarray(noise_std, dtype=float), (2 * m,))
    buf: deque[MeasuredState] = deque()
    cols = {k: [] for k in ("time", "pose", "reference", "error", "twist", "commanded", "actual", "slack")}
    completed, message = True, "completed"
    for k in range(steps):
        t = k * control_period
        true = plant.state()
        meas = true
        if np.any(noise):
            z = rng.normal(size=2 * m) * noise
            meas = MeasuredState(true.pose + z[:m], true.twist + z[m:])
        buf.append(meas)
        if len(buf) > delay_steps + 1:
            buf.popleft()
        seen = buf[0]
        actual = plant.cable_tensions()
        cmd = controller.step(t, seen)
        xd, _, _ = controller.trajectory.evaluate(t)
        cols["time"].append(t)
        cols["pose"].append(true.pose)
        cols["reference"].append(xd)
        cols["error"].append(pose_error(robot.motion.name, xd, true.pose))
        cols["twist"].append(true.twist)
        cols["commanded"].append(cmd.tensions)
        cols["actual"].append(actual)
        cols["slack"].append(actual <= 0.0)
        try:
            plant.advance(control_period, cmd)
        except PlantDiverged as exc:
            completed, message = False, str(exc)
            break
        if progress is not None:
            progress(k + 1, steps)
    count = len(cols["time"])
    log = controller.log
    return SimulationResult(
        motion=robot.motion.name, cable_names=list(robot.cable_names),
        time=np.array(cols["time"]), pose=np.array(cols["pose"]).reshape(count, m),
        reference=np.array(cols["reference"]).reshape(count, m), error=np.array(cols["error"]).reshape(count, m),
        twist=np.array(cols["twist"]).reshape(count, m), commanded=np.array(cols["commanded"]).reshape(count, n),
        actual=np.array(cols["actual"]).reshape(count, n), slack=np.array(cols["slack"]).reshape(count, n),
        lam_min=np.array(log.lam_min[:count]), lam_max=np.array(log.lam_max[:count]),
        status=np.array(log.status[:count], dtype=np.int64),
        messages={k: v for k, v in log.messages.items() if k < count},
        completed=completed, message=message, metadata=dict(metadata or {}),
    )
