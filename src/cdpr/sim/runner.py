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

from .._model import OPTIMAL, PLANT_ESCAPED, PLANT_NAN, robot_model
from ..control.controller import FeedbackLinearizationController, pose_error
from ..messages import MeasuredState
from ._loop_kernels import LoopLog, closed_loop_1d
from .plant import OwnPlant, Plant, PlantDiverged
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
    compiled: bool = True,
) -> SimulationResult:
    """Run the closed loop for ``duration`` s; returns a :class:`SimulationResult`.

    ``noise_std``: standard deviation of Gaussian noise added to the measured pose and
    twist (scalar or (2m,)); ``delay_steps``: measurement delay in control periods;
    ``progress(k, total)`` is called after each step.  A diverging plant ends the run
    early with ``completed=False`` and its message; the log up to then is kept.

    With the own plant, no noise or delay, and a controller whose tension step has a
    compiled form (``lp`` or ``lbsc`` at degree of redundancy 1), the loop runs compiled
    (``compiled=False`` forces the step-by-step Python loop; both give the same log).
    A step the compiled tension solver cannot finish (infeasible, singular) is done by the
    general path, with its message and safe command.
    """
    if not control_period > 0 or not duration > 0:
        raise ValueError(f"duration and control_period must be positive; got {duration}, {control_period}")
    if delay_steps < 0:
        raise ValueError(f"delay_steps must be >= 0; got {delay_steps}")
    if controller.winch_mode != plant.winch_mode:
        raise ValueError(f"the controller commands {controller.winch_mode!r} winches but the plant's are "
                         f"{plant.winch_mode!r}: use the same winch mode for both")
    robot = plant.robot
    m, n = robot.dof, robot.n_cables
    steps = int(round(duration / control_period))
    plant.reset(robot.home() if initial_pose is None else initial_pose, initial_twist)
    controller.reset()
    rng = np.random.default_rng(seed)
    noise = np.broadcast_to(np.asarray(noise_std, dtype=float), (2 * m,))
    if compiled and controller.compiled and isinstance(plant, OwnPlant) and not np.any(noise) and delay_steps == 0:
        return _simulate_compiled(controller, plant, steps, control_period, progress, metadata)
    buf: deque[MeasuredState] = deque()
    names = ("time", "pose", "reference", "error", "twist", "commanded", "actual", "slack")
    cols: dict[str, list] = {k: [] for k in names}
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
        xd = controller.last_reference
        assert xd is not None  # set by step()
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


def _simulate_compiled(controller, plant: OwnPlant, steps: int, period: float, progress, metadata) -> SimulationResult:
    """The loop of :func:`simulate` in one compiled kernel (see its docstring)."""
    robot = plant.robot
    m, n = robot.dof, robot.n_cables
    sub = int(round(period / plant.step))
    if sub < 1 or abs(sub * plant.step - period) > 1e-9 * period:
        raise ValueError(f"the control period {period} s must be a whole number of plant steps of {plant.step} s")
    times = np.asarray(period * np.arange(steps), dtype=np.float64)
    refs = np.empty((steps, 3, m))
    for s, t in enumerate(times):
        refs[s] = np.stack(controller.trajectory.evaluate(float(t)))
    h = plant.step
    offs = h * np.arange(sub)
    stage = (times[:, None, None] + offs[None, :, None] + np.array([0.0, 0.5 * h, h])[None, None, :]).reshape(-1)
    wext = np.ascontiguousarray(plant.disturbance.at(stage).reshape(steps, sub, 3, m))
    log = LoopLog(np.zeros((steps, m)), np.zeros((steps, m)), np.zeros((steps, n)), np.zeros((steps, n)),
                  np.zeros(steps), np.zeros(steps))
    status = np.zeros(steps, dtype=np.int64)
    messages: dict[int, str] = {}
    params = controller.step_params()
    model = robot_model(robot)
    completed, message = True, "completed"
    k, count = 0, steps
    chunk = max(1, steps // 50) if progress is not None else steps
    while k < steps:
        k1 = min(k + chunk, steps)
        prev = controller.tracker.last(np.ones((n, 1)))
        knext, y, N, cmd, step_code, plant_code = closed_loop_1d(
            model, params, plant.winch_code, h, plant.max_cable_length, plant.state_vector, k, k1, refs, wext, log,
            prev, plant.held_command)
        plant.state_vector, plant.held_command = y, cmd
        plant.time = knext * period
        controller.log.extend(status[k:knext], log.lam_min[k:knext], log.lam_max[k:knext])
        if knext > k or step_code != OPTIMAL:
            controller.tracker.accept(N)
        if plant_code == PLANT_NAN:
            completed, count = False, knext
            message = f"own plant state became NaN or infinite before t = {knext * period:.6g} s"
            break
        if plant_code == PLANT_ESCAPED:
            completed, count = False, knext
            message = (f"a cable is longer than physically possible here ({plant.max_cable_length:.3g} m) at "
                       f"t = {knext * period:.6g} s: the platform has escaped")
            break
        if step_code != OPTIMAL:  # the general path does this step, with its message and fallback
            s = knext
            st = plant.state()
            log.poses[s], log.twists[s] = st.pose, st.twist
            log.actual[s] = plant.cable_tensions()
            before = len(controller.log.status)
            cmd_obj = controller.step(float(times[s]), st, compiled=False)
            status[s] = controller.log.status[before]
            if before in controller.log.messages:
                messages[s] = controller.log.messages[before]
            log.commanded[s] = cmd_obj.tensions
            log.lam_min[s], log.lam_max[s] = controller.log.lam_min[before], controller.log.lam_max[before]
            try:
                plant.advance(period, cmd_obj)
            except PlantDiverged as exc:
                completed, message, count = False, str(exc), s + 1
                break
            knext = s + 1
        k = knext
        if progress is not None:
            progress(k, steps)
    sl = slice(0, count)
    err = np.array([pose_error(robot.motion, refs[s, 0], log.poses[s]) for s in range(count)]).reshape(count, m)
    return SimulationResult(
        motion=robot.motion.name, cable_names=list(robot.cable_names), time=times[sl], pose=log.poses[sl],
        reference=refs[sl, 0], error=err, twist=log.twists[sl], commanded=log.commanded[sl], actual=log.actual[sl],
        slack=log.actual[sl] <= 0.0, lam_min=log.lam_min[sl], lam_max=log.lam_max[sl], status=status[sl],
        messages=messages, completed=completed, message=message, metadata=dict(metadata or {}),
    )
