"""Case studies as data: YAML case files in, simulation runs out.

A case file names the robot, the trajectory, the start pose, the controller (gains,
tension method and options), the plant (own or MuJoCo, step, winch mode), the control
period, the disturbance and the duration; ``notes`` give the reason for every value the
paper does not give, ``paper`` the values the paper reports.  See ``docs/cases.md``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .._files import FieldError, FileLoadError, check_output_name, check_regular_file, number_field, short_repr
from ..control import FeedbackLinearizationController, Trajectory, trajectory_from_dict
from ..perturbation import check_perturbation
from ..planning import planned_from_dict
from ..robot import CableRobot
from ..robot_file import shown_name
from ..sensing import EncoderSensing, sensing_from_dict
from ..sim import Disturbance, SimulationResult, disturbance_from_dict, make_plant, simulate
from ..sim.events import EVENT_KINDS, CableEvent, check_events
from ..tensions import METHODS
from ._checks import _check_tension_option, _notes, _paper, _robot_file_message, _rule

__all__ = ["Case", "CaseFileError", "load_case", "run_case", "list_cases", "case_path", "case_from_dict",
           "check_duration", "run_length", "MAX_CONTROL_STEPS", "MAX_PLANT_STEPS"]

#: Most control steps one run may take (1000 s at the shipped cases' 1 ms control period).
MAX_CONTROL_STEPS = 1_000_000
#: Most plant integration steps one run may take (1000 s at the shipped cases' 0.1 ms plant step).
MAX_PLANT_STEPS = 10_000_000

_KEYS = {"name", "title", "figure", "robot", "trajectory", "initial_pose", "duration", "control_period",
         "plant", "controller", "disturbance", "notes", "paper", "metrics_window", "events", "sensing"}
_EVENT_KEYS = {"time", "cable", "kind", "detected_after"}
_EVENT_REQUIRED = {"time", "cable", "kind"}
_PLANT_KEYS = {"type", "step", "winch_mode", "robot", "perturb"}
_CTRL_KEYS = {"kp", "kd", "tension_method", "tension_options", "compensate", "max_tension_step"}


#: "no value shown" in a message (a value None is shown as None)
_NOTHING = object()


class CaseFileError(ValueError):
    """A case file that cannot be used; the message names the file and the field."""


def check_duration(duration: object, control_period: float, plant_step: float, what: str = "duration") -> int:
    """Validate the length of one run; returns its number of control steps.

    ``duration``, ``control_period`` and ``plant_step`` in s.  Refused with a one-line
    ``ValueError`` that names the value and the limit: a duration that is not a number,
    not finite or not positive, shorter than one control period, or one that needs more
    than :data:`MAX_CONTROL_STEPS` control steps or :data:`MAX_PLANT_STEPS` plant steps.
    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float, np.integer, np.floating)):
        raise ValueError(f"{what} must be a number of seconds; got {short_repr(duration)}")
    d = float(duration)
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"{what} {d:g} s: expected a finite, positive number of seconds")
    if d < control_period * (1.0 - 1e-9):
        raise ValueError(f"{what} {d:g} s is shorter than one control period ({control_period:g} s); "
                         f"a run takes at least one control step")
    ratio = d / control_period
    if not ratio <= MAX_CONTROL_STEPS + 0.5:
        raise ValueError(f"{what} {d:g} s needs {ratio:.3g} control steps of {control_period:g} s; at most "
                         f"{MAX_CONTROL_STEPS:,} control steps per run ({MAX_CONTROL_STEPS * control_period:g} s)")
    steps = max(1, int(round(ratio)))
    per_period = control_period / plant_step
    plant_steps = steps * per_period
    if not plant_steps <= MAX_PLANT_STEPS + 0.5:
        raise ValueError(f"{what} {d:g} s needs {plant_steps:.3g} plant steps of {plant_step:g} s; at most "
                         f"{MAX_PLANT_STEPS:,} plant steps per run ({MAX_PLANT_STEPS * plant_step:g} s at this step)")
    return steps


@dataclass
class Case:
    """A validated case study."""

    name: str
    title: str
    robot: CableRobot
    robot_spec: str
    trajectory: Trajectory
    trajectory_spec: dict
    initial_pose: np.ndarray
    duration: float
    control_period: float
    plant: str
    plant_step: float
    winch_mode: str
    kp: np.ndarray
    kd: np.ndarray
    tension_method: str
    tension_options: dict
    compensate: bool
    disturbance: Disturbance
    disturbance_spec: dict | None
    figure: str | None = None
    metrics_window: tuple[float, float] = (0.0, np.inf)
    notes: dict[str, str] = field(default_factory=dict)
    paper: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    events: list[CableEvent] = field(default_factory=list)
    #: the tension-step bound, N per control period (controller.max_tension_step; None: none)
    max_tension_step: float | None = None
    #: the plant's own robot (``plant.robot``: the real robot, e.g. with pulleys, while ``robot``
    #: is the controller's model); None: the plant runs ``robot``
    plant_robot: CableRobot | None = None
    #: ``plant.robot`` as the file gives it (a robot file or a shipped model's name); None without one
    plant_robot_spec: str | None = None
    #: ``plant.perturb``: how ``cdpr sweep`` perturbs the plant's robot (docs/sweep.md; a single run
    #: ignores it); None without one
    plant_perturb: dict[str, float] | None = None
    #: ``sensing``: what the controller knows (docs/sensing.md); None: the true pose (``sensing: pose``)
    sensing: EncoderSensing | None = None

    @property
    def real_robot(self) -> CableRobot:
        """The robot the plant runs: :attr:`plant_robot`, else :attr:`robot`."""
        return self.robot if self.plant_robot is None else self.plant_robot

    @property
    def disturbance_window(self) -> tuple[float, float] | None:
        """``(start, end)`` in s of the disturbance (``end`` may be inf), or None without one."""
        start, end = getattr(self.disturbance, "start", None), getattr(self.disturbance, "end", None)
        if start is None or end is None:
            return None
        return float(start), float(end)


def _cases_dir() -> Path:
    return Path(str(resources.files(__package__)))


def list_cases() -> list[str]:
    """Names of the shipped case files."""
    return sorted(p.stem for p in _cases_dir().glob("*.yaml"))


def case_path(name_or_path: str | Path) -> Path:
    """A case file by path, or a shipped case by name.

    A path that exists, or a name ending in ``.yaml``/``.yml``, must be a regular file
    (:func:`cdpr._files.check_regular_file`: a directory, a FIFO or a device is refused
    before anything opens it); otherwise a shipped case's name.  A shipped robot model's
    name is refused as what it is (the message says how to look at it and that a case
    file names it in its ``robot`` field)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or os.path.lexists(p):
        try:
            return check_regular_file(p, "case file")
        except FileLoadError as exc:
            raise CaseFileError(str(exc)) from None
    name = str(name_or_path)
    if name in list_cases():
        return _cases_dir() / f"{name}.yaml"
    from .. import models

    if name in models.list_models():
        raise CaseFileError(f"{name}: a shipped robot model, not a case; a case file names its robot in its "
                            f"'robot' field; look at the robot with `cdpr info {name}` (shipped cases: "
                            f"{', '.join(list_cases())})")
    raise CaseFileError(f"{name}: no such case file or shipped case (shipped: {', '.join(list_cases())})")


def _resolve_robot(spec: Any, base: Path, source: str, field: str = "robot") -> CableRobot:
    """The case's ``robot`` field (or ``plant.robot``, ``field``): a robot file (relative to the
    case file's folder) or a shipped model (:func:`cdpr.models.resolve`); :class:`CaseFileError`
    naming the field and the path it looked for, whole."""
    from .. import models

    label = f"{source}: field '{field}'"
    if not isinstance(spec, str) or not spec or len(spec) > 4096:
        raise CaseFileError(f"{label}: expected a robot file or a shipped model's name (a non-empty string of at "
                            f"most 4096 characters); got {short_repr(spec)}")
    try:
        return models.resolve(spec, label=label, base=base)
    except ValueError as exc:
        msg = str(exc)
        if msg.startswith(label):
            raise CaseFileError(msg) from None
        raise CaseFileError(f"{label}: the robot {shown_name(spec)} does not load: {msg}") from None


def _num(ck, field, value, positive=False):
    try:
        return number_field(field, value, positive=positive)
    except FieldError as exc:
        raise ck(field, exc.expected, value) from None


def case_from_dict(data: Any, source: str = "", base: Path | None = None) -> Case:
    """Validate a parsed case mapping; :class:`CaseFileError` names the field."""
    base = base or Path(".")

    def fail(field, expected, got=_NOTHING):
        tail = "" if got is _NOTHING else f"; got {short_repr(got)}"
        return CaseFileError(f"{source}: field '{field}': expected {expected}{tail}")

    if not isinstance(data, dict):
        raise fail("<top level>", "a mapping", data)
    robot_file = _robot_file_message(data, source)
    if robot_file:
        raise CaseFileError(robot_file)
    unknown = sorted(str(k) for k in set(data) - _KEYS)
    if unknown:
        raise fail(unknown[0], f"no such key (allowed: {', '.join(sorted(_KEYS))})")
    for k in ("name", "robot", "trajectory", "duration", "control_period", "plant", "controller"):
        if k not in data:
            raise fail(k, "a value (required key is missing)")
    for k in ("name", "figure"):  # both become file names in the output folder: plain file names only
        if k in data and not (k == "figure" and data[k] is None):
            try:
                check_output_name(data[k])
            except ValueError as exc:
                raise CaseFileError(f"{source}: field '{k}': {exc}") from None
    if "title" in data and not isinstance(data["title"], str):
        raise fail("title", "a string", data["title"])
    robot = _resolve_robot(data["robot"], base, source)
    m = robot.dof
    try:
        spec = data["trajectory"]
        traj: Trajectory
        if isinstance(spec, dict) and spec.get("type") == "time_optimal":  # planned for the robot
            traj = planned_from_dict(robot, spec)
        else:
            traj = trajectory_from_dict(robot.motion, spec)
    except ValueError as exc:
        raise CaseFileError(f"{source}: {exc}") from None
    x0 = data.get("initial_pose")
    if x0 is None:
        init = traj.evaluate(0.0)[0]
    else:
        if not isinstance(x0, list) or len(x0) != m:
            raise fail("initial_pose", f"a list of {m} numbers", x0)
        init = np.array([_num(fail, f"initial_pose[{i}]", v) for i, v in enumerate(x0)])
    duration = _num(fail, "duration", data["duration"], positive=True)
    period = _num(fail, "control_period", data["control_period"], positive=True)

    def section(name: str, allowed: set[str]) -> dict:
        value = data[name]
        if not isinstance(value, dict):
            raise fail(name, f"a mapping with keys among {', '.join(sorted(allowed))}", value)
        bad = sorted(str(k) for k in set(value) - allowed)
        if bad:
            raise fail(f"{name}.{bad[0]}", f"no such key (allowed: {', '.join(sorted(allowed))})")
        return value

    plant = section("plant", _PLANT_KEYS)
    plant_robot = _plant_robot(fail, plant, robot, base, source)
    try:
        perturb = check_perturbation(plant["perturb"]) if "perturb" in plant else None
    except ValueError as exc:
        raise CaseFileError(f"{source}: {exc}") from None
    kind = plant.get("type", "own")
    if kind not in ("own", "mujoco"):
        raise fail("plant.type", "own or mujoco", kind)
    step = _num(fail, "plant.step", plant.get("step", 1e-4), positive=True)
    per_period = period / step
    if per_period > MAX_PLANT_STEPS:  # before rounding: period / step may be inf
        raise fail("plant.step", f"at most {MAX_PLANT_STEPS:,} plant steps per run; a step of {step:g} s needs "
                   f"{per_period:.3g} plant steps in each control period of {period:g} s", step)
    k = round(per_period)
    if k < 1 or abs(k * step - period) > 1e-9 * period:
        raise fail("plant.step", f"a step that divides the control period {period} s", step)
    try:
        check_duration(duration, period, step)
    except ValueError as exc:
        field_name = "plant.step" if "plant steps" in str(exc) else "duration"
        raise CaseFileError(f"{source}: field '{field_name}': {exc}") from None
    mode = plant.get("winch_mode", "force")
    if mode not in ("force", "length", "torque"):
        raise fail("plant.winch_mode", "force, length or torque", mode)
    if mode == "torque":
        for which, r in (("robot", robot), ("plant.robot", plant_robot)):
            if r is not None and not r.has_winches:
                i = int(np.flatnonzero(~(r.winches[:, 0] > 0.0))[0])
                raise fail("plant.winch_mode", f"force or length: torque winches need a winch on every cable, and "
                           f"the {which} {r.name!r} has none on cable {i} (a robot file's cables[{i}].winch, "
                           "docs/winches.md)", mode)
        from ..sim.plant import check_torque_mode

        try:
            check_torque_mode(plant_robot if plant_robot is not None else robot, step)
        except ValueError as exc:
            raise fail("plant.step", str(exc), step) from None
    ctrl = section("controller", _CTRL_KEYS)
    gains = {}
    for g in ("kp", "kd"):
        if g not in ctrl:
            raise fail(f"controller.{g}", "a value (required key is missing)")
        v = ctrl[g]
        vals = v if isinstance(v, list) else [v] * m
        if len(vals) != m:
            raise fail(f"controller.{g}", f"a number or a list of {m}", v)
        arr = np.array([_num(fail, f"controller.{g}" + (f"[{i}]" if isinstance(v, list) else ""), x)
                        for i, x in enumerate(vals)])
        if np.any(arr < 0):
            raise fail(f"controller.{g}", "non-negative gains", v)
        gains[g] = arr
    method = ctrl.get("tension_method", "lp")
    if not isinstance(method, str) or method not in METHODS:
        raise fail("controller.tension_method", f"one of {', '.join(METHODS)}", method)
    opts = ctrl.get("tension_options", {}) or {}
    if not isinstance(opts, dict):
        raise fail("controller.tension_options", "a mapping", opts)
    allowed_opts = set(METHODS[method].options) | {"tension_min", "tension_max"}
    bad = sorted(str(k) for k in set(opts) - allowed_opts)
    if bad:
        raise fail(f"controller.tension_options.{bad[0]}", f"an option of {method} ({', '.join(sorted(allowed_opts))})")
    for name, value in opts.items():
        _check_tension_option(fail, str(name), value, robot)
    if method == "lbsc":
        if "sigma_min" not in opts:
            raise fail("controller.tension_options.sigma_min", "the LBSC bound (N/m)")
        _num(fail, "controller.tension_options.sigma_min", opts["sigma_min"])  # any finite bound (N/m)
    step_bound = ctrl.get("max_tension_step")
    if step_bound is not None and (isinstance(step_bound, bool) or not isinstance(step_bound, (int, float))
                                   or not (math.isfinite(step_bound) and step_bound > 0)):
        raise fail("controller.max_tension_step", "a positive number, N per control period", step_bound)
    compensate = ctrl.get("compensate", True)
    if not isinstance(compensate, bool):
        raise fail("controller.compensate", "true or false", compensate)
    try:
        dist = disturbance_from_dict(data.get("disturbance"), m)
    except ValueError as exc:
        raise CaseFileError(f"{source}: {exc}") from None
    win = data.get("metrics_window", [0.0, duration])
    if not isinstance(win, list) or len(win) != 2:
        raise fail("metrics_window", "[start, end] in s, finite, with 0 <= start < end", win)
    win = [_rule(fail, f"metrics_window[{i}]", v, {"unit": " (s)"}) for i, v in enumerate(win)]
    if not 0 <= win[0] < win[1]:
        raise fail("metrics_window", "[start, end] in s, finite, with 0 <= start < end", win)
    notes = _notes(fail, data.get("notes"))
    paper = _paper(fail, data.get("paper"))
    events = _events_from_list(fail, data.get("events"), robot, duration)
    sensing = _sensing(data.get("sensing"), robot, plant_robot, period, source)
    return Case(
        name=data["name"], title=str(data.get("title", data["name"])), robot=robot,
        robot_spec=str(data["robot"]), trajectory=traj, trajectory_spec=dict(data["trajectory"]),
        initial_pose=init, duration=duration, control_period=period, plant=kind, plant_step=step,
        winch_mode=mode, kp=gains["kp"], kd=gains["kd"], tension_method=method, tension_options=dict(opts),
        compensate=compensate, disturbance=dist,
        disturbance_spec=data.get("disturbance"), figure=data.get("figure"),
        metrics_window=(float(win[0]), float(win[1])), notes=notes,
        paper=dict(paper), source=source, events=events,
        max_tension_step=None if step_bound is None else float(step_bound),
        plant_robot=plant_robot, plant_robot_spec=None if plant_robot is None else str(plant["robot"]),
        plant_perturb=perturb, sensing=sensing,
    )


def _sensing(spec: Any, robot: CableRobot, plant_robot: CableRobot | None, period: float,
             source: str) -> EncoderSensing | None:
    """``sensing``: :func:`cdpr.sensing.sensing_from_dict`, and a calibration pose where every
    cable of the controller's robot and of the plant's has its geometry; :class:`CaseFileError`
    naming the field."""
    from ..winches import length_per_count

    per_count = length_per_count((plant_robot if plant_robot is not None else robot).winches)  # the plant's encoders
    same = bool(np.all(np.isfinite(per_count)) and np.ptp(per_count) <= 1e-12 * per_count.max())
    try:
        sensing = sensing_from_dict(spec, robot.dof, period, winch_resolution=float(per_count[0]) if same else None)
    except ValueError as exc:
        raise CaseFileError(f"{source}: {exc}") from None
    if sensing is not None:
        from ..control.estimation import calibration_lengths

        for what, r in (("controller's robot", robot), ("plant's robot", plant_robot)):
            if r is not None:
                try:
                    calibration_lengths(r, sensing, what)
                except ValueError as exc:
                    raise CaseFileError(f"{source}: field 'sensing.calibration_pose': {exc}") from None
    return sensing


def _plant_robot(fail, plant: dict, robot: CableRobot, base: Path, source: str) -> CableRobot | None:
    """``plant.robot``: the plant's own robot (a robot file relative to the case file's folder
    or a shipped model), or None when the key is not given; it must have the motion pattern,
    the number of cables and the cable names of the case's ``robot`` (the controller's model),
    else :class:`CaseFileError` naming ``plant.robot``."""
    if "robot" not in plant:
        return None
    spec = plant["robot"]
    real = _resolve_robot(spec, base, source, "plant.robot")
    same = f"the controller's robot {robot.name!r} (the case's 'robot')"
    if real.motion.name != robot.motion.name:
        raise fail("plant.robot", f"a robot of the motion pattern of {same}, {robot.motion.name}; the robot "
                   f"{real.name!r} is {real.motion.name}", spec)
    if real.n_cables != robot.n_cables:
        raise fail("plant.robot", f"a robot with the {robot.n_cables} cables of {same}; the robot {real.name!r} "
                   f"has {real.n_cables}", spec)
    if list(real.cable_names) != list(robot.cable_names):
        i = next(i for i, (a, b) in enumerate(zip(real.cable_names, robot.cable_names)) if a != b)
        raise fail("plant.robot", f"a robot with the cable names of {same}; its cable {i} is called "
                   f"{real.cable_names[i]!r} there and {robot.cable_names[i]!r} in the case's robot", spec)
    return real


def _events_from_list(fail, raw, robot: CableRobot, duration: float) -> list[CableEvent]:
    """``events``: a list of ``{time: s, cable: index from 0 or the cable's name, kind:
    cable_break | winch_lock, detected_after: s (optional, default 0)}``;
    :class:`CaseFileError` naming ``events[k].field``."""
    if raw is None:
        return []
    if not isinstance(raw, list):
        raise fail("events", "a list of {time, cable, kind}", raw)
    names = list(robot.cable_names)
    out = []
    for k, e in enumerate(raw):
        where = f"events[{k}]"
        if not isinstance(e, dict):
            raise fail(where, "a mapping {time, cable, kind}", e)
        bad = sorted(str(k) for k in set(e) - _EVENT_KEYS) or sorted(_EVENT_REQUIRED - set(e))
        if bad:
            raise fail(f"{where}.{bad[0]}", "the keys time, cable, kind and (optional) detected_after", e)
        t = e["time"]
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (math.isfinite(t) and 0 <= t < duration):
            raise fail(f"{where}.time", f"a time in s within the run, 0 <= t < {duration:g}", t)
        c = e["cable"]
        if isinstance(c, str) and c in names:
            c = names.index(c)
        if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < robot.n_cables:
            named = f" ({short_repr(', '.join(map(str, names)), 160)})" if names else ""
            raise fail(f"{where}.cable", f"a cable index from 0 to {robot.n_cables - 1} or a cable name{named}", c)
        if e["kind"] not in EVENT_KINDS:
            raise fail(f"{where}.kind", " or ".join(EVENT_KINDS), e["kind"])
        d = e.get("detected_after", 0.0)
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not (math.isfinite(d) and d >= 0):
            raise fail(f"{where}.detected_after", "a delay in s >= 0", d)
        out.append(CableEvent(float(t), int(c), str(e["kind"]), float(d)))
    try:
        return check_events(out, robot.n_cables)
    except ValueError as exc:
        raise fail("events", str(exc)) from None


def load_case(name_or_path: str | Path) -> Case:
    """Read and validate a case file (or a shipped case by name)."""
    p = case_path(name_or_path)
    from .._files import FileLoadError, load_yaml_file

    try:  # bounded: file size, alias expansion, nesting (cdpr._files)
        data = load_yaml_file(p, "case file")
    except FileLoadError as exc:
        raise CaseFileError(str(exc)) from None
    return case_from_dict(data, str(p), p.parent)


def run_length(case: Case, duration: float | None = None, what: str = "duration") -> tuple[float, int]:
    """The duration (s) and number of control steps of a run of ``case``.

    ``duration`` None: the case's own.  Otherwise it is checked by :func:`check_duration`
    against the case's control period and plant step (``what`` names it in the message).
    """
    d = case.duration if duration is None else duration
    steps = check_duration(d, case.control_period, case.plant_step, what)
    return float(d), steps


def run_case(case: Case, *, plant: str | None = None, winch_mode: str | None = None,
             duration: float | None = None, tension_options: dict | None = None,
             progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Run a case; ``plant``, ``winch_mode``, ``duration`` (s), ``tension_options`` override the file.

    The controller runs on the case's ``robot``, the plant on its ``plant.robot`` when the
    case gives one (:attr:`Case.real_robot`; the result's
    :attr:`~cdpr.sim.SimulationResult.plant_robot`, its metadata's ``plant_robot`` the field
    as written).

    A ``duration`` that :func:`check_duration` refuses (not finite, not positive, shorter
    than one control period, or over the step limits) raises ``ValueError`` before anything runs.
    The result's metadata carry the case's ``metrics_window`` and ``disturbance_window`` (s).
    """
    dur, _ = run_length(case, duration)
    mode = winch_mode or case.winch_mode
    opts = dict(case.tension_options)
    if tension_options:
        opts.update(tension_options)
    ctl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd,
                                          tension_method=case.tension_method, tension_options=opts,
                                          winch_mode=mode, compensate=case.compensate,
                                          max_tension_step=case.max_tension_step)
    pl = make_plant(plant or case.plant, case.real_robot, mode, case.plant_step, case.disturbance)
    meta = {"case": case.name, "title": case.title, "plant": plant or case.plant, "winch_mode": mode,
            "tension_method": case.tension_method, "control_period": case.control_period,
            "plant_step": case.plant_step, "metrics_window": list(case.metrics_window)}
    if case.plant_robot_spec is not None:
        meta["plant_robot"] = case.plant_robot_spec
    if case.disturbance_window is not None:  # an open end (inf) is stored as None: JSON has no inf
        start, end = case.disturbance_window
        meta["disturbance_window"] = [start, end if math.isfinite(end) else None]
    if "sigma_min" in opts:
        meta["sigma_min"] = float(opts["sigma_min"])
    if case.max_tension_step is not None:
        meta["max_tension_step"] = case.max_tension_step
    return simulate(ctl, pl, dur, case.control_period, initial_pose=case.initial_pose,
                    progress=progress, metadata=meta, events=[e for e in case.events if e.time < dur],
                    sensing=case.sensing, seed=case.sensing.seed if case.sensing is not None else 0)
