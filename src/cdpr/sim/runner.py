"""The co-simulation runner: controller and plant exchange signals at a fixed period.

At each control step k (``t = k T``) the plant's state, optionally with measurement
noise and a delay of whole control periods, goes to the controller; its command is held
(zero-order hold) while the plant integrates one period with its own step.  Nothing else
passes between them.
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from .._model import OPTIMAL, PLANT_ESCAPED, PLANT_NAN, robot_model
from ..control.controller import FeedbackLinearizationController, pose_errors
from ..control.estimation import EncoderEstimator
from ..messages import MeasuredState
from ..robot import CableRobot
from ..sensing import EncoderSensing
from ._loop_kernels import EstimateLog, LoopLog, closed_loop_1d, closed_loop_encoders_1d
from .events import CableEvent, check_events, describe_event, detection_steps, event_steps
from .plant import OwnPlant, Plant, PlantDiverged
from .result import SimulationResult
from .sensors import EncoderSensor

__all__ = ["simulate", "distinct_plant_robot"]


#: the per-step arrays of a SimulationResult
_LOG_FIELDS = ("time", "pose", "reference", "error", "twist", "commanded", "actual", "slack", "lam_min", "lam_max",
               "status")
#: the per-step arrays of a SimulationResult under encoder sensing (None under pose sensing)
_ESTIMATE_FIELDS = ("estimated_pose", "estimated_twist", "estimation_status")
#: the per-step arrays of a SimulationResult in torque winch mode (None in the others)
_WINCH_FIELDS = ("winch_angle", "winch_speed", "winch_torque", "winch_torque_applied")
#: control steps the compiled loop runs per call (bounds the memory of its disturbance samples)
CHUNK_STEPS = 20000
#: the fewest control steps of a compiled call while progress is shown (a call from Python
#: costs about 0.2 ms: handing the loop its kernels by address)
PROGRESS_CHUNK_STEPS = 500
#: default share of the steps of any :data:`FAILURE_WINDOW` on which the controller may fail
#: before a run counts as failed
MAX_FAILURE_FRACTION = 0.05
#: the window (s) over which the controller's failures are counted (see :func:`judge_run`)
FAILURE_WINDOW = 0.5
#: default speeds above which the platform has left any cable robot's workspace, m/s and rad/s
MAX_SPEED = 100.0
MAX_ANGULAR_SPEED = 1000.0


def failure_burst(failed: np.ndarray, window_steps: int) -> tuple[int, int]:
    """The most failures within ``window_steps`` consecutive steps of ``failed`` (k,) bool, and
    the first step of the first window holding that many.  A run shorter than the window is
    one window (as if it went on without failure): the count never depends on how long the
    run is, only on the steps it has."""
    f = np.asarray(failed, dtype=np.int64)
    k, w = len(f), max(1, int(window_steps))
    if k == 0:
        return 0, 0
    s = np.concatenate([[0], np.cumsum(f)])
    if k <= w:
        return int(s[-1]), 0
    counts = s[w:] - s[:-w]
    i = int(np.argmax(counts))
    return int(counts[i]), i


def judge_run(res: SimulationResult, anchors: np.ndarray, missed: list[int],
              max_failure_fraction: float = MAX_FAILURE_FRACTION, max_speed: float = MAX_SPEED,
              max_angular_speed: float = MAX_ANGULAR_SPEED, events: Sequence[CableEvent] = (), *,
              control_period: float | None = None, failure_window: float = FAILURE_WINDOW) -> SimulationResult:
    """The run's outcome by the rules of :func:`simulate`: ``res`` itself, or a copy cut at
    the step where the platform left the workspace, with ``completed=False`` and the reason.

    ``missed``: the steps where the controller failed (its tensions do not produce the
    wrench it asked for; ``StepLog.wrench_missed``); ``events`` the run's cable events,
    named in the message of a run that failed after one.

    The controller's failures are counted in every window of ``failure_window`` s
    (``W = round(failure_window / control_period)`` consecutive steps; ``control_period``
    default: the log's time step): the run fails when some window holds more than
    ``max_failure_fraction * W`` of them (:func:`failure_burst`).  A count over a window of
    fixed length, not a fraction of the whole run, so the verdict does not flip with the
    run's length: the 13 start-up failures of a short run are judged as those of a long one,
    and 980 failures in one second are not diluted by a long quiet run after them.  A run
    shorter than the window is judged by the same count (at most 25 failures at the defaults
    and a 1 ms period, however short the run)."""
    k = len(res.time)
    if k == 0:
        return res
    d = 2 if res.motion in ("2T", "1R2T") else 3
    lo, hi = anchors.min(axis=0), anchors.max(axis=0)
    size = float(np.max(hi - lo))  # the box grown by its largest side on every side
    pos = res.pose[:, :d]
    outside = np.any((pos < lo - size) | (pos > hi + size), axis=1)
    lin = np.linalg.norm(res.twist[:, :d], axis=1)
    ang = np.linalg.norm(res.twist[:, d:], axis=1) if res.twist.shape[1] > d else np.zeros(k)
    bad = outside | ~(lin <= max_speed) | ~(ang <= max_angular_speed)
    after = ""
    if events:
        after = "; " + ", ".join(describe_event(e, res.cable_names) for e in events)
    if np.any(bad):
        i = int(np.argmax(bad))
        why = (f"its position {np.array2string(pos[i], precision=3)} m is far outside the anchors' box"
               if outside[i] else f"its speed is {lin[i]:.3g} m/s" if not lin[i] <= max_speed
               else f"it turns at {ang[i]:.3g} rad/s")
        cut: dict[str, Any] = {f: getattr(res, f)[: i + 1] for f in _log_fields(res)}
        return replace(res, **cut, messages={s: v for s, v in res.messages.items() if s <= i}, completed=False,
                       message=f"the platform left the workspace at t = {res.time[i]:.6g} s: {why} "
                               f"(limits {max_speed:g} m/s, {max_angular_speed:g} rad/s){after}")
    period = control_period if control_period is not None else (
        float(res.time[1] - res.time[0]) if k > 1 else failure_window)
    window = max(1, int(round(failure_window / period)))
    failed = np.zeros(k, dtype=bool)
    failed[[s for s in missed if 0 <= s < k]] = True
    fails, start = failure_burst(failed, window)
    if res.completed and fails > max_failure_fraction * window:
        inside = start + np.flatnonzero(failed[start:start + window])
        first, last = int(inside[0]), int(inside[-1])
        where = (f"between t = {res.time[first]:.6g} s and {res.time[last]:.6g} s" if last > first
                 else f"at t = {res.time[first]:.6g} s")
        allowed = int(np.floor(max_failure_fraction * window + 1e-9))
        return replace(res, completed=False,
                       message=f"the controller failed on {fails} steps {where} (more than the "
                               f"{max_failure_fraction:.0%}, {allowed} of {window} steps, allowed in any "
                               f"{failure_window:g} s){after}; the first: {res.messages.get(first, '')}")
    return res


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
    max_failure_fraction: float = MAX_FAILURE_FRACTION,
    max_speed: float = MAX_SPEED,
    max_angular_speed: float = MAX_ANGULAR_SPEED,
    events: Sequence[CableEvent] = (),
    failure_window: float = FAILURE_WINDOW,
    sensing: EncoderSensing | None = None,
    stretch_correction: bool = True,
    tension_time_constant: float | None = None,
) -> SimulationResult:
    """Run the closed loop for ``duration`` s; returns a :class:`SimulationResult`.

    ``noise_std``: standard deviation of Gaussian noise added to the measured pose and
    twist (scalar or (2m,)); ``delay_steps``: measurement delay in control periods;
    ``progress(k, total)`` is called after each step.  A diverging plant ends the run
    early with ``completed=False`` and its message; the log up to then is kept.

    A run is judged when it ends (:func:`judge_run`): it is not ``completed`` when the
    controller failed (no tensions within the limits met its request) on more than
    ``max_failure_fraction`` of the steps of some ``failure_window`` s of the run (a run
    shorter than the window: of the window's steps), or when the platform left the workspace
    (its position outside the anchors' bounding box grown by the box's size on every side, or
    a speed above ``max_speed`` m/s or ``max_angular_speed`` rad/s: the log is cut at that step).

    The result carries the robot (:attr:`SimulationResult.robot`: the controller's) and, when
    the plant runs a robot of its own (``plant.robot`` is another robot: the real robot, e.g.
    with pulleys the controller's model lacks), that one as :attr:`SimulationResult.plant_robot`;
    the two must have the same motion pattern and cable names (``ValueError``).  Its metadata
    say which plant ran: ``plant`` (``own``, ``mujoco``, else the plant's class name),
    ``plant_step`` (s) and ``winch_mode``.

    With the own plant of the controller's robot, no noise or delay, and a controller whose
    tension step has a compiled form (``lp`` or ``lbsc`` at degree of redundancy 1), the loop
    runs compiled (one robot model serves both in it; a plant robot of its own, or a robot with
    sagging cables, runs the step-by-step loop)
    (``compiled=False`` forces the step-by-step Python loop; both give the same log).
    A step the compiled tension solver cannot finish (infeasible, singular) is done by the
    general path, with its message and safe command.

    ``events``: cable failures (:class:`~cdpr.sim.events.CableEvent`), each at the first
    control step at or after its time: the plant applies it, then the controller is told
    (:meth:`~cdpr.control.FeedbackLinearizationController.lose_cable`).  The compiled loop
    runs up to the first event and the step-by-step loop from there; the events are in the
    result's metadata.  An event at or after the run's end cannot happen: it is not applied,
    and the metadata's ``warnings`` (a list of lines) say so.

    ``sensing``: None (the controller is handed the plant's true state, with ``noise_std`` and
    ``delay_steps``), or :class:`~cdpr.sensing.EncoderSensing` (docs/sensing.md): the plant's
    encoders (:class:`~cdpr.sim.sensors.EncoderSensor` on the plant's robot, noise seeded by
    ``seed``) go to an :class:`~cdpr.control.estimation.EncoderEstimator` on the controller's
    robot, whose pose and twist (delayed by ``delay_steps``; ``noise_std`` must be 0: the
    sensing has its own noise) the controller steps from.  The compiled loop runs it (when it
    would run without it), else the step-by-step loop.  The result holds the estimate beside
    the truth (:attr:`~cdpr.sim.SimulationResult.estimated_pose`, ``estimated_twist``,
    ``estimation_status``); a step whose forward kinematics failed (the estimate was
    propagated) counts as a failed step of the controller in the run's judgement, and the
    metadata's ``estimation`` say how many there were (``fk_failures``, ``fk_failed_steps``),
    with the iterations and the estimate's largest error.  In ``torque`` winch mode the encoders
    count the drums (the cable paid out) and the estimator adds the stretch of its tension
    estimate, the commanded tensions low-passed with ``tension_time_constant`` s (None:
    :func:`~cdpr.control.estimation.stretch_time_constant` of the controller's robot and gains;
    ``stretch_correction=False``: it takes the counts as changes of the geometric length, an
    inextensible cable; docs/sensing.md).
    """
    if not control_period > 0 or not duration > 0:
        raise ValueError(f"duration and control_period must be positive; got {duration}, {control_period}")
    if delay_steps < 0:
        raise ValueError(f"delay_steps must be >= 0; got {delay_steps}")
    if not (np.isfinite(failure_window) and failure_window > 0):
        raise ValueError(f"failure_window must be a positive number of s; got {failure_window}")
    if sensing is not None and np.any(np.asarray(noise_std) != 0):
        raise ValueError("noise_std must be 0 under encoder sensing: the sensing has its own noise (length_noise, "
                         "pose_measurement.noise)")
    if controller.winch_mode != plant.winch_mode:
        raise ValueError(f"the controller commands {controller.winch_mode!r} winches but the plant's are "
                         f"{plant.winch_mode!r}: use the same winch mode for both")
    robot = plant.robot
    own_robot = distinct_plant_robot(controller.robot, robot)
    m = robot.dof
    steps = int(round(duration / control_period))
    events = check_events(events, robot.n_cables)
    at_step = event_steps(events, control_period)
    plant.reset(robot.home() if initial_pose is None else initial_pose, initial_twist)
    plant.clear_cable_failures()
    controller.reset()
    meta = dict(metadata or {})
    meta.update(plant=plant_name(plant), plant_step=float(plant.step), winch_mode=plant.winch_mode)
    late = [e for e, at in zip(events, at_step) if at >= steps]
    if late:
        events = [e for e in events if e not in late]
        at_step = event_steps(events, control_period)
        meta["warnings"] = list(meta.get("warnings") or []) + [
            late_event_warning(late, steps * control_period, robot.cable_names)]
    if events:
        meta["events"] = [e.as_dict() for e in events]
    rng = np.random.default_rng(seed)
    noise = np.broadcast_to(np.asarray(noise_std, dtype=float), (2 * m,))
    sense: _Sensing | None = None
    if sensing is not None:
        estimator = EncoderEstimator.for_controller(controller, sensing, control_period,
                                                    stretch_correction=stretch_correction,
                                                    tension_time_constant=tension_time_constant)
        tau = estimator.tension_time_constant
        sense = _Sensing(EncoderSensor(robot, sensing, control_period, seed, plant.winch_mode), estimator)
        meta["sensing"] = sensing.as_dict()
        if plant.winch_mode == "torque":  # how the drums' counts (the cable paid out) were taken
            meta["encoder_stretch"] = ({"correction": True, "tension_time_constant": tau} if stretch_correction
                                       else {"correction": False})
    first = min(at_step[0], steps) if events else steps
    parts = []
    # the fused loop's controller step assumes straight cables: never for a robot with sag
    if compiled and controller.compiled and isinstance(plant, OwnPlant) and own_robot is None \
            and not robot.has_sag and not np.any(noise) and delay_steps == 0 and first > 0:
        # the compiled loop up to the first cable event; the Python loop does the rest
        parts.append(_simulate_compiled(controller, plant, first, control_period, progress, meta, steps, sense))
        k0 = first
    else:
        k0 = 0
    if k0 < steps and (not parts or parts[-1].completed):
        told = detection_steps(events, control_period)
        if sense is not None and parts:  # the true poses the pose measurements still to arrive were taken of
            for j in range(max(0, k0 - sense.sensor.latency_steps - 1), k0):
                sense.sensor.record(j, parts[-1].pose[j])
        parts.append(_simulate_python(controller, plant, k0, steps, control_period, noise, delay_steps, rng,
                                      progress, meta, list(zip(at_step, told, events)), sense))
    res = parts[0] if len(parts) == 1 else _joined(parts)
    count = len(res.time)
    res.metadata["wrench_missed_steps"] = step_ranges(controller.log.wrench_missed, count)
    missed = list(controller.log.wrench_missed)
    if sense is not None:
        res = _with_estimation_record(res, sense.estimator, control_period)
        missed = sorted(set(missed) | set(int(s) for s in np.flatnonzero(res.estimation_status != OPTIMAL)))
    judge = (robot.anchors, missed, max_failure_fraction, max_speed, max_angular_speed)
    return judge_run(replace(res, robot=controller.robot, plant_robot=own_robot), *judge, events=events,
                     control_period=control_period, failure_window=failure_window)


class _Sensing(NamedTuple):
    """Encoder sensing in a run: the plant's sensor and the controller's estimator."""

    sensor: EncoderSensor
    estimator: EncoderEstimator


#: the estimator's codes as the messages of the steps where it failed say them
_FK_FAILURE_TEXT = {1: "lengths no pose has (a residual above sensing.max_residual)",
                    2: "a singular Jacobian or a cable without geometry", 4: "no convergence within max_iterations"}


def _with_estimation_record(res: SimulationResult, estimator: EncoderEstimator, period: float) -> SimulationResult:
    """``res`` with the estimator's record: the metadata's ``estimation`` (steps, FK failures and
    their step ranges, iterations per step, the estimate's largest errors) and a message at each
    step whose forward kinematics failed (where the step has none of its own)."""
    codes = np.asarray(res.estimation_status)
    count = len(codes)
    failed = np.flatnonzero(codes != OPTIMAL)
    messages = dict(res.messages)
    for s in failed.tolist():
        why = _FK_FAILURE_TEXT.get(int(codes[s]), f"status {int(codes[s])}")
        messages.setdefault(s, f"forward kinematics from the encoder counts failed ({why}): the controller "
                               f"stepped from its last estimate moved on by the estimated twist")
    err = res.estimation_error if count else np.zeros((0, 1))
    d = 2 if res.motion in ("2T", "1R2T") else 3
    meta = dict(res.metadata)
    meta["estimation"] = {
        "steps": count, "fk_failures": int(len(failed)), "fk_failed_steps": step_ranges(failed.tolist(), count),
        "fk_iterations_per_step": float(estimator.iterations / max(1, estimator.state.counters[0])),
        "max_position_error": float(np.max(np.linalg.norm(err[:, :d], axis=1))) if count else 0.0,
        "max_rotation_error": (float(np.max(np.linalg.norm(err[:, d:], axis=1)))
                               if count and err.shape[1] > d else 0.0)}
    return replace(res, messages=messages, metadata=meta)


def distinct_plant_robot(model: CableRobot, real: CableRobot) -> CableRobot | None:
    """The plant's robot ``real`` when it is not the controller's ``model`` (another robot
    file: :func:`cdpr.robot_file.dump_robot` differs), None when it is; ``ValueError`` when
    the two do not have the same motion pattern, number of cables and cable names."""
    if real is model:
        return None
    if (real.motion.name, real.n_cables, list(real.cable_names)) != (model.motion.name, model.n_cables,
                                                                     list(model.cable_names)):
        raise ValueError(f"the plant's robot {real.name!r} ({real.motion.name}, cables {list(real.cable_names)}) "
                         f"does not fit the controller's {model.name!r} ({model.motion.name}, cables "
                         f"{list(model.cable_names)}): the same motion pattern and cables are needed")
    from ..robot_file import dump_robot

    return None if dump_robot(real) == dump_robot(model) else real


def step_ranges(steps: Sequence[int], count: int) -> list[list[int]]:
    """The sorted step indices ``steps`` below ``count`` as inclusive ranges ``[[first, last], ...]``
    (what a result's metadata keep of the steps where the controller failed: a few ranges, not
    one number per step)."""
    out: list[list[int]] = []
    for s in sorted(set(int(s) for s in steps if 0 <= s < count)):
        if out and s == out[-1][1] + 1:
            out[-1][1] = s
        else:
            out.append([s, s])
    return out


def plant_name(plant: Plant) -> str:
    """Which plant it is: ``own`` (:class:`~cdpr.sim.plant.OwnPlant`), ``mujoco``
    (:class:`~cdpr.sim.mujoco_plant.MujocoPlant`), ``mujoco-chain``
    (:class:`~cdpr.sim.mujoco_chain.MujocoChainPlant`: MuJoCo with lumped-mass sagging
    cables, what ``make_plant("mujoco", ...)`` builds for a sagging robot), else the class's name."""
    if isinstance(plant, OwnPlant):
        return "own"
    name, module = type(plant).__name__, type(plant).__module__
    if name == "MujocoPlant" and module.endswith("mujoco_plant"):
        return "mujoco"
    return "mujoco-chain" if name == "MujocoChainPlant" and module.endswith("mujoco_chain") else name


def late_event_warning(late: Sequence[CableEvent], end: float, names: Sequence[str] | None = None) -> str:
    """The line that says cable events at or after a run's end (``end`` s) were not applied."""
    what = "; ".join(describe_event(e, names) for e in late)
    return (f"{len(late)} cable event(s) at or after the run's end (t = {end:g} s) not applied: {what}")


def _joined(parts: list[SimulationResult]) -> SimulationResult:
    """Two consecutive logs of one run as one (the second's outcome)."""
    a, b = parts
    cols: dict[str, Any] = {f: np.concatenate([getattr(a, f), getattr(b, f)]) for f in _log_fields(a)}
    return replace(b, **cols, messages={**a.messages, **b.messages})


def _log_fields(res: SimulationResult) -> tuple[str, ...]:
    """The per-step arrays of ``res``: :data:`_LOG_FIELDS`, the estimate's with one, the winches'
    in torque mode."""
    return (_LOG_FIELDS + (_ESTIMATE_FIELDS if res.estimated_pose is not None else ())
            + (_WINCH_FIELDS if res.has_winch_log else ()))


def winch_log(robot: CableRobot, angle, speed, commanded, held) -> dict[str, np.ndarray]:
    """The winch arrays of a :class:`SimulationResult` (torque mode; each (k, n)): the motors'
    ``angle`` rad and ``speed`` rad/s at the steps' starts, the ``commanded`` torques N m, and
    the torques the drives applied there: the ``held`` command (the plant's values: a failed
    cable's replaced) through the drive's saturation and speed limiter,
    :func:`cdpr.winches.motor_torque` with the plant ``robot``'s ``torque_max`` and ``speed_max``."""
    from ..winches import motor_torque

    w = robot.winches
    n = robot.n_cables
    a, v, c, h = (np.asarray(x, dtype=float).reshape(-1, n) for x in (angle, speed, commanded, held))
    return dict(winch_angle=a, winch_speed=v, winch_torque=c,
                winch_torque_applied=motor_torque(h, v, w[:, 5][None, :], w[:, 6][None, :]))


def _held_torques(plant: Plant, torques: np.ndarray) -> np.ndarray:
    """The motor torques (n,) the plant applies for the commanded ``torques``: a locked winch's
    kept torque, 0 for a broken cable (:meth:`~cdpr.sim.plant.Plant._check_mode`'s rule)."""
    if not plant.failed_cables:
        return torques
    out = np.array(torques, dtype=float)
    for i, (kind, held) in plant.failed_cables.items():
        out[i] = held if kind == "winch_lock" else 0.0
    return out


def _simulate_python(controller, plant: Plant, k0: int, steps: int, control_period: float, noise, delay_steps: int,
                     rng, progress, metadata: dict, events: list, sense: _Sensing | None = None) -> SimulationResult:
    """Control steps k0 .. steps-1 of :func:`simulate`, one by one, applying the cable events
    (plant step, controller step, event): to the plant at the first, and the controller is
    told at the second.  ``sense``: encoder sensing (the sensor reads the plant, the estimator
    gives what the controller sees)."""
    robot = plant.robot
    m, n = robot.dof, robot.n_cables
    buf: deque[MeasuredState] = deque()
    names = ("time", "pose", "reference", "twist", "commanded", "actual", "est_pose", "est_twist", "angle", "speed",
             "torque", "held")
    torque = plant.winch_mode == "torque"
    cols: dict[str, list] = {k: [] for k in names}
    noisy = bool(np.any(noise))  # asked once, not every period
    completed, message = True, "completed"
    log0 = len(controller.log.status)
    codes0 = len(sense.estimator.codes) if sense is not None else 0
    held: dict[int, float] = {}
    for k in range(k0, steps):
        for at, told, event in events:
            if at == k:
                held[event.cable] = plant.fail_cable(event.cable, event.kind)
        for at, told, event in events:
            if told == k:
                controller.lose_cable(event.cable, event.kind, held[event.cable])
        t = k * control_period
        true = plant.state()
        meas = true
        if sense is not None:
            sense.sensor.record(k, true.pose)
            meas = sense.estimator.estimate(sense.sensor.read(plant, true.pose, k), sense.sensor.arriving(k),
                                            tensions=controller.previous_tensions)
            cols["est_pose"].append(meas.pose)
            cols["est_twist"].append(meas.twist)
        elif noisy:
            z = rng.normal(size=2 * m) * noise
            meas = MeasuredState(true.pose + z[:m], true.twist + z[m:])
        seen = meas
        if delay_steps:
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
        cols["twist"].append(true.twist)
        cols["commanded"].append(cmd.tensions)
        cols["actual"].append(actual)
        if torque:
            assert cmd.torques is not None  # a torque-mode controller's command
            angle, speed = plant.winch_state  # type: ignore[attr-defined]  # both plants have it in torque mode
            cols["angle"].append(angle)
            cols["speed"].append(speed)
            cols["torque"].append(np.array(cmd.torques, dtype=float))
            cols["held"].append(_held_torques(plant, np.asarray(cmd.torques, dtype=float)))
        try:
            plant.advance(control_period, cmd)
        except PlantDiverged as exc:
            completed, message = False, str(exc)
            break
        if progress is not None:
            progress(k + 1, steps)
    count = len(cols["time"])
    actual_log = np.array(cols["actual"]).reshape(count, n)
    log = controller.log
    sl = slice(log0, log0 + count)
    est: dict[str, Any] = {}
    if sense is not None:
        est = dict(estimated_pose=np.array(cols["est_pose"]).reshape(count, m),
                   estimated_twist=np.array(cols["est_twist"]).reshape(count, m),
                   estimation_status=np.array(sense.estimator.codes[codes0:codes0 + count], dtype=np.int64))
    if torque:
        est.update(winch_log(robot, *(np.array(cols[c]).reshape(count, n) for c in ("angle", "speed", "torque",
                                                                                      "held"))))
    return SimulationResult(
        motion=robot.motion.name, cable_names=list(robot.cable_names),
        time=np.array(cols["time"]), pose=np.array(cols["pose"]).reshape(count, m),
        reference=np.array(cols["reference"]).reshape(count, m),
        error=pose_errors(robot.motion, np.array(cols["reference"]).reshape(count, m),
                          np.array(cols["pose"]).reshape(count, m)),
        twist=np.array(cols["twist"]).reshape(count, m), commanded=np.array(cols["commanded"]).reshape(count, n),
        actual=actual_log, slack=actual_log <= 0.0,
        lam_min=np.array(log.lam_min[sl]), lam_max=np.array(log.lam_max[sl]),
        status=np.array(log.status[sl], dtype=np.int64),
        messages={k: v for k, v in log.messages.items() if log0 <= k < log0 + count},
        completed=completed, message=message, metadata=dict(metadata), **est,
    )


def _simulate_compiled(controller, plant: OwnPlant, steps: int, period: float, progress, metadata,
                       total: int, sense: _Sensing | None = None) -> SimulationResult:
    """Control steps 0 .. steps-1 of :func:`simulate` in one compiled kernel (see its
    docstring); ``total`` the run's steps (for ``progress``); ``sense`` encoder sensing (the
    kernel :data:`~._loop_kernels.closed_loop_encoders_1d`)."""
    robot = plant.robot
    if robot.has_sag:
        raise ValueError(f"robot {robot.name!r} has sagging cables: the compiled loop's controller step assumes "
                         "straight cables (the step-by-step loop runs it)")
    m, n = robot.dof, robot.n_cables
    sub = int(round(period / plant.step))
    if sub < 1 or abs(sub * plant.step - period) > 1e-9 * period:
        raise ValueError(f"the control period {period} s must be a whole number of plant steps of {plant.step} s")
    times = np.asarray(period * np.arange(steps), dtype=np.float64)
    refs = np.empty((steps, 3, m))
    for s, t in enumerate(times):
        refs[s, 0], refs[s, 1], refs[s, 2] = controller.trajectory.evaluate(float(t))
    h = plant.step
    offs = h * np.arange(sub)

    def disturbance_samples(k0: int, k1: int) -> np.ndarray:
        """The disturbance at every RK stage of steps k0 .. k1-1: (k1 - k0, sub, 3, m)."""
        stage = (times[k0:k1, None, None] + offs[None, :, None] + np.array([0.0, 0.5 * h, h])[None, None, :])
        return np.ascontiguousarray(plant.disturbance.at(stage.reshape(-1)).reshape(k1 - k0, sub, 3, m))
    torque = plant.winch_mode == "torque"
    rows = steps if torque else 0  # the winch arrays: torque mode only
    log = LoopLog(np.zeros((steps, m)), np.zeros((steps, m)), np.zeros((steps, n)), np.zeros((steps, n)),
                  np.zeros(steps), np.zeros(steps), np.zeros((rows, n)), np.zeros((rows, n)), np.zeros((rows, n)))
    status = np.zeros(steps, dtype=np.int64)
    elog = EstimateLog(np.zeros((steps, m)), np.zeros((steps, m)), np.zeros(steps, dtype=np.int64))
    messages: dict[int, str] = {}
    params = controller.step_params()
    model = robot_model(robot)
    completed, message = True, "completed"
    k, count = 0, steps
    # chunks: for the progress bar, and so that the disturbance samples never need memory in
    # proportion to the whole run (at most CHUNK_STEPS steps of them at a time)
    chunk = max(1, min(max(steps // 50, PROGRESS_CHUNK_STEPS) if progress is not None else steps, CHUNK_STEPS))
    first_basis = np.ones((n, 1))
    while k < steps:
        k1 = min(k + chunk, steps)
        prev = controller.tracker.last(first_basis)
        if sense is None:
            knext, y, N, cmd, step_code, plant_code = closed_loop_1d(
                model, params, plant.winch_code, h, plant.max_cable_length, plant.state_vector, k, k1, refs,
                disturbance_samples(k, k1), log, prev, plant.kernel_command(plant.held_command))
        else:
            sensor, estimator = sense.sensor, sense.estimator
            lat = sensor.latency_steps
            pnoise = np.zeros((k1 - k, m))  # by arrival step: the error of the measurement taken lat steps before
            j0 = max(0, k - lat)
            if sensor.measurement_every > 0 and j0 < k1 - lat:
                pnoise[j0 + lat - k:] = sensor.pose_noise(j0, k1 - lat)
            knext, y, N, cmd, step_code, plant_code = closed_loop_encoders_1d(
                model, params, estimator.params, estimator.state, sensor.home_lengths, sensor.resolution,
                plant.winch_code, h, plant.max_cable_length, plant.state_vector, k, k1, refs,
                disturbance_samples(k, k1), log, elog, sensor.length_noise(k, k1), pnoise,
                sensor.measurement_every, prev, plant.kernel_command(plant.held_command))
            estimator.codes.extend(int(c) for c in elog.codes[k:knext + (1 if step_code != OPTIMAL else 0)])
        plant.state_vector, plant.held_command = y, cmd[:n]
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
            controller.previous_tensions = log.commanded[s - 1].copy() if s else None  # the loop's last command
            seen = st if sense is None else MeasuredState(elog.poses[s], elog.twists[s])  # estimated in the kernel
            cmd_obj = controller.step(float(times[s]), seen, compiled=False)
            if torque:
                log.winch_angle[s], log.winch_speed[s] = plant.winch_state
                log.winch_torque[s] = cmd_obj.torques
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
            progress(k, total)
    controller.previous_tensions = log.commanded[count - 1].copy() if count else None  # for the Python loop after
    sl = slice(0, count)
    err = pose_errors(robot.motion, refs[sl, 0], log.poses[sl])
    est: dict[str, Any] = {}
    if sense is not None:
        est = dict(estimated_pose=elog.poses[sl], estimated_twist=elog.twists[sl], estimation_status=elog.codes[sl])
    if torque:  # no cable has failed in the compiled part: the plant held the commanded torques
        est.update(winch_log(robot, log.winch_angle[sl], log.winch_speed[sl], log.winch_torque[sl],
                             log.winch_torque[sl]))
    return SimulationResult(
        motion=robot.motion.name, cable_names=list(robot.cable_names), time=times[sl], pose=log.poses[sl],
        reference=refs[sl, 0], error=err, twist=log.twists[sl], commanded=log.commanded[sl], actual=log.actual[sl],
        slack=log.actual[sl] <= 0.0, lam_min=log.lam_min[sl], lam_max=log.lam_max[sl], status=status[sl],
        messages=messages, completed=completed, message=message, metadata=dict(metadata or {}), **est,
    )
