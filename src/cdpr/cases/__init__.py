"""Case studies as data: YAML case files in, simulation runs out.

A case file names the robot, the trajectory, the start pose, the controller (gains,
tension method and options), the plant (own or MuJoCo, step, winch mode), the control
period, the disturbance and the duration; ``notes`` give the reason for every value the
paper does not give, ``paper`` the values the paper reports.  See ``docs/cases.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from ..control import FeedbackLinearizationController, Trajectory, trajectory_from_dict
from ..robot import CableRobot
from ..robot_file import load_robot
from ..sim import Disturbance, SimulationResult, disturbance_from_dict, make_plant, simulate
from ..tensions import METHODS

__all__ = ["Case", "CaseFileError", "load_case", "run_case", "list_cases", "case_path"]

_KEYS = {"name", "title", "figure", "robot", "trajectory", "initial_pose", "duration", "control_period",
         "plant", "controller", "disturbance", "notes", "paper", "metrics_window"}
_PLANT_KEYS = {"type", "step", "winch_mode"}
_CTRL_KEYS = {"kp", "kd", "tension_method", "tension_options", "compensate"}


class CaseFileError(ValueError):
    """A case file that cannot be used; the message names the file and the field."""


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


def _cases_dir() -> Path:
    return Path(str(resources.files(__package__)))


def list_cases() -> list[str]:
    """Names of the shipped case files."""
    return sorted(p.stem for p in _cases_dir().glob("*.yaml"))


def case_path(name_or_path: str | Path) -> Path:
    """A case file by path, or a shipped case by name."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    q = _cases_dir() / f"{name_or_path}.yaml"
    if q.is_file():
        return q
    raise CaseFileError(f"{name_or_path}: no such case file or shipped case (shipped: {', '.join(list_cases())})")


def _resolve_robot(spec: str, base: Path) -> CableRobot:
    from .. import models

    p = Path(spec)
    if not p.is_absolute():
        p = base / p
    if p.suffix in (".yaml", ".yml") and p.exists():
        return load_robot(p)
    if spec in models.list_models():
        return models.load(spec)
    raise ValueError(f"no such robot file or model {spec!r} (models: {', '.join(models.list_models())})")


def _num(ck, field, value, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ck(field, "a finite number", value)
    if positive and not value > 0:
        raise ck(field, "a positive number", value)
    return float(value)


def case_from_dict(data: Any, source: str = "", base: Path | None = None) -> Case:
    """Validate a parsed case mapping; :class:`CaseFileError` names the field."""
    base = base or Path(".")

    def fail(field, expected, got=None):
        tail = "" if got is None else f"; got {got!r}"
        return CaseFileError(f"{source}: field '{field}': expected {expected}{tail}")

    if not isinstance(data, dict):
        raise fail("<top level>", "a mapping", data)
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise fail(unknown[0], f"no such key (allowed: {', '.join(sorted(_KEYS))})")
    for k in ("name", "robot", "trajectory", "duration", "control_period", "plant", "controller"):
        if k not in data:
            raise fail(k, "a value (required key is missing)")
    try:
        robot = _resolve_robot(str(data["robot"]), base)
    except ValueError as exc:
        raise fail("robot", "a robot file or model name", f"{data['robot']} ({exc})") from None
    m = robot.dof
    try:
        traj = trajectory_from_dict(robot.motion, data["trajectory"])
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
        bad = sorted(set(value) - allowed)
        if bad:
            raise fail(f"{name}.{bad[0]}", f"no such key (allowed: {', '.join(sorted(allowed))})")
        return value

    plant = section("plant", _PLANT_KEYS)
    kind = plant.get("type", "own")
    if kind not in ("own", "mujoco"):
        raise fail("plant.type", "own or mujoco", kind)
    step = _num(fail, "plant.step", plant.get("step", 1e-4), positive=True)
    k = round(period / step)
    if k < 1 or abs(k * step - period) > 1e-9 * period:
        raise fail("plant.step", f"a step that divides the control period {period} s", step)
    mode = plant.get("winch_mode", "force")
    if mode not in ("force", "length"):
        raise fail("plant.winch_mode", "force or length", mode)
    ctrl = section("controller", _CTRL_KEYS)
    gains = {}
    for g in ("kp", "kd"):
        if g not in ctrl:
            raise fail(f"controller.{g}", "a value (required key is missing)")
        v = ctrl[g]
        vals = v if isinstance(v, list) else [v] * m
        if len(vals) != m:
            raise fail(f"controller.{g}", f"a number or a list of {m}", v)
        arr = np.array([_num(fail, f"controller.{g}", x) for x in vals])
        if np.any(arr < 0):
            raise fail(f"controller.{g}", "non-negative gains", v)
        gains[g] = arr
    method = ctrl.get("tension_method", "lp")
    if method not in METHODS:
        raise fail("controller.tension_method", f"one of {', '.join(METHODS)}", method)
    opts = ctrl.get("tension_options", {}) or {}
    if not isinstance(opts, dict):
        raise fail("controller.tension_options", "a mapping", opts)
    allowed_opts = set(METHODS[method].options) | {"tension_min", "tension_max"}
    bad = sorted(set(opts) - allowed_opts)
    if bad:
        raise fail(f"controller.tension_options.{bad[0]}", f"an option of {method} ({', '.join(sorted(allowed_opts))})")
    if method == "lbsc":
        if "sigma_min" not in opts:
            raise fail("controller.tension_options.sigma_min", "the LBSC bound (N/m)")
        s = _num(fail, "controller.tension_options.sigma_min", opts["sigma_min"])
        if s < 0:
            raise fail("controller.tension_options.sigma_min", "a bound >= 0", s)
    try:
        dist = disturbance_from_dict(data.get("disturbance"), m)
    except ValueError as exc:
        raise CaseFileError(f"{source}: {exc}") from None
    win = data.get("metrics_window", [0.0, duration])
    if not isinstance(win, list) or len(win) != 2:
        raise fail("metrics_window", "[start, end] in s", win)
    notes = data.get("notes", {}) or {}
    if not isinstance(notes, dict):
        raise fail("notes", "a mapping of topic to text", notes)
    paper = data.get("paper", {}) or {}
    if not isinstance(paper, dict):
        raise fail("paper", "a mapping of reported quantities", paper)
    return Case(
        name=str(data["name"]), title=str(data.get("title", data["name"])), robot=robot,
        robot_spec=str(data["robot"]), trajectory=traj, trajectory_spec=dict(data["trajectory"]),
        initial_pose=init, duration=duration, control_period=period, plant=kind, plant_step=step,
        winch_mode=mode, kp=gains["kp"], kd=gains["kd"], tension_method=method, tension_options=dict(opts),
        compensate=bool(ctrl.get("compensate", True)), disturbance=dist,
        disturbance_spec=data.get("disturbance"), figure=data.get("figure"),
        metrics_window=(float(win[0]), float(win[1])), notes={str(k): str(v) for k, v in notes.items()},
        paper=dict(paper), source=source,
    )


def load_case(name_or_path: str | Path) -> Case:
    """Read and validate a case file (or a shipped case by name)."""
    p = case_path(name_or_path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CaseFileError(f"{p}: no such case file") from None
    except yaml.YAMLError as exc:
        raise CaseFileError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return case_from_dict(data, str(p), p.parent)


def run_case(case: Case, *, plant: str | None = None, winch_mode: str | None = None,
             duration: float | None = None, tension_options: dict | None = None,
             progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Run a case; ``plant``, ``winch_mode``, ``duration``, ``tension_options`` override the file."""
    mode = winch_mode or case.winch_mode
    opts = dict(case.tension_options)
    if tension_options:
        opts.update(tension_options)
    ctl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd,
                                          tension_method=case.tension_method, tension_options=opts,
                                          winch_mode=mode, compensate=case.compensate)
    pl = make_plant(plant or case.plant, case.robot, mode, case.plant_step, case.disturbance)
    meta = {"case": case.name, "title": case.title, "plant": plant or case.plant, "winch_mode": mode,
            "tension_method": case.tension_method, "control_period": case.control_period,
            "plant_step": case.plant_step}
    if "sigma_min" in opts:
        meta["sigma_min"] = float(opts["sigma_min"])
    return simulate(ctl, pl, duration or case.duration, case.control_period, initial_pose=case.initial_pose,
                    progress=progress, metadata=meta)
