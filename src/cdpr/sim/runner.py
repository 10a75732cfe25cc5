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
from .. import _kernels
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
    robot = plant.robot
    m, n = robot.dof, robot.n_cables
    steps = int(round(duration / control_period))
    plant.reset(robot.home() if initial_pose is None else initial_pose, initial_twist)
    controller.reset()
    rng = np.random.default_rng(seed)
    noise = np.broadcast_to(np.asarray(noise_std, dtype=float), (2 * m,))
    if compiled and controller.fast and isinstance(plant, OwnPlant) and not np.any(noise) and delay_steps == 0:
        return _simulate_compiled(controller, plant, steps, control_period, progress, metadata)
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
        xd = controller.last_reference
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
    lr = plant._lr
    sub = int(round(period / plant.step))
    if sub < 1 or abs(sub * plant.step - period) > 1e-9 * period:
        raise ValueError(f"the control period {period} s must be a whole number of plant steps of {plant.step} s")
    times = period * np.arange(steps)
    refs = np.empty((steps, 3, m))
    for s, t in enumerate(times):
        refs[s] = np.stack(controller.trajectory.evaluate(float(t)))
    h = plant.step
    offs = h * np.arange(sub)
    stage = (times[:, None, None] + offs[None, :, None] + np.array([0.0, 0.5 * h, h])[None, None, :]).reshape(-1)
    wext = np.ascontiguousarray(plant.disturbance.at(stage).reshape(steps, sub, 3, m))
    poses, twists = np.zeros((steps, m)), np.zeros((steps, m))
    commanded, actual = np.zeros((steps, n)), np.zeros((steps, n))
    lam_lo, lam_hi = np.zeros(steps), np.zeros(steps)
    status = np.zeros(steps, dtype=np.int64)
    messages: dict[int, str] = {}
    method, sigma, weights, cost = controller.fast_arguments()
    mode = plant._mode
    N = np.ones((n, 1))
    completed, message = True, "completed"
    k, count = 0, steps
    chunk = max(1, steps // 50) if progress is not None else steps
    while k < steps:
        k1 = min(k + chunk, steps)
        prev = controller.tracker.previous if controller.tracker.previous is not None else N
        knext, y, N, cmd, reason = _kernels.closed_loop_1d(
            lr.code, lr.idx, lr.anchors, lr.attachments, lr.stiffness, lr.mass, lr.com, lr.inertia, lr.gravity,
            controller.kp, controller.kd, robot.tension_min, robot.tension_max, method, sigma, weights, cost,
            prev, 1e-9, mode, h, plant._max_len, plant._y, k, k1, refs, wext, poses, twists, commanded, actual,
            lam_lo, lam_hi, plant._cmd)
        plant._y, plant._cmd = y, cmd
        plant.time = knext * period
        if knext > k or reason == 1:
            controller.tracker.previous = N
        if reason == 2:
            completed, message, count = False, f"own plant state became NaN or infinite before t = {knext * period:.6g} s", knext
            break
        if reason == 3:
            completed, count = False, knext
            message = (f"a cable is longer than physically possible here ({plant._max_len:.3g} m) at "
                       f"t = {knext * period:.6g} s: the platform has escaped")
            break
        if reason == 1:  # the general path does this step, with its message and fallback
            s = knext
            st = plant.state()
            poses[s], twists[s] = st.pose, st.twist
            actual[s] = plant.cable_tensions()
            before = len(controller.log.status)
            cmd_obj = controller.step(float(times[s]), st)
            status[s] = controller.log.status[before]
            if before in controller.log.messages:
                messages[s] = controller.log.messages[before]
            commanded[s] = cmd_obj.tensions
            lam_lo[s], lam_hi[s] = controller.log.lam_min[before], controller.log.lam_max[before]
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
    err = np.array([pose_error(robot.motion.name, refs[s, 0], poses[s]) for s in range(count)]).reshape(count, m)
    log = controller.log
    log.status[:] = status[sl].tolist()
    log.lam_min[:] = lam_lo[sl].tolist()
    log.lam_max[:] = lam_hi[sl].tolist()
    log.messages = dict(messages)
    return SimulationResult(
        motion=robot.motion.name, cable_names=list(robot.cable_names), time=times[sl], pose=poses[sl],
        reference=refs[sl, 0], error=err, twist=twists[sl], commanded=commanded[sl], actual=actual[sl],
        slack=actual[sl] <= 0.0, lam_min=lam_lo[sl], lam_max=lam_hi[sl], status=status[sl],
        messages=messages, completed=completed, message=message, metadata=dict(metadata or {}),
    )
