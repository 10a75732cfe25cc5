"""Building a plant server and a controller client from a case file (or a robot), and
writing a run's files; what ``cdpr serve-plant`` and ``cdpr control`` do."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import FileLoadError, atomic_write_files, check_output_name, load_yaml_file
from ..cases import Case, load_case, run_length
from ..control import FeedbackLinearizationController
from ..sensing import EncoderSensing
from ..sim import Disturbance, make_plant
from ..sim.plant import Plant
from .controller_client import RealtimeRun

__all__ = ["PlantSpec", "plant_spec", "make_served_plant", "case_controller", "write_run", "write_plant_record"]


@dataclass
class PlantSpec:
    """What a plant server serves: a robot, its initial pose (m,), the plant kind, step (s),
    winch mode and disturbance; ``name``: the case's or the robot's; ``sensing``: the case's
    encoder sensing (the states carry its counts), None: the true pose."""

    name: str
    robot: object
    initial_pose: np.ndarray
    plant: str
    step: float
    winch_mode: str
    disturbance: Disturbance | None
    sensing: EncoderSensing | None = None


def _is_case_file(path: Path) -> bool:
    try:
        data = load_yaml_file(path, "case or robot file")
    except FileLoadError:
        return False
    return isinstance(data, dict) and ("controller" in data or "trajectory" in data)


def plant_spec(spec: str, *, plant: str | None = None, step: float | None = None,
               winch_mode: str | None = None) -> PlantSpec:
    """A case (file or shipped name: its robot -- its ``plant.robot`` when it gives the plant a
    robot of its own --, start pose, plant, step, winch mode, disturbance and sensing) or a
    robot (file or model name: home pose, own plant, 0.1 ms, force winches, no disturbance,
    the true pose); ``plant``, ``step`` (s) and ``winch_mode`` (``force`` | ``length`` |
    ``torque``) override."""
    from ..messages import check_winch_mode

    if winch_mode is not None:
        check_winch_mode(winch_mode)
    from .. import models
    from ..cases import list_cases
    from ..robot_file import load_robot

    p = Path(spec)
    is_case = spec in list_cases() or (p.suffix in (".yaml", ".yml") and p.is_file() and _is_case_file(p))
    if step is not None and not (math.isfinite(step) and step > 0):
        raise ValueError(f"--step {step:g} s: expected a positive plant step")
    if is_case:
        c = load_case(spec)
        return PlantSpec(c.name, c.real_robot, np.array(c.initial_pose, dtype=float), plant or c.plant,
                         step or c.plant_step, winch_mode or c.winch_mode, c.disturbance, c.sensing)
    if not (p.exists() or spec in models.list_models()):
        raise ValueError(f"{spec}: no such case, robot file or model "
                         f"(cases: {', '.join(list_cases())}; models: {', '.join(models.list_models())})")
    robot = load_robot(p) if p.exists() else models.load(spec)
    return PlantSpec(robot.name, robot, robot.home(), plant or "own", step or 1e-4, winch_mode or "force", None)


def make_served_plant(spec: PlantSpec) -> Plant:
    """The plant of ``spec``, in any winch mode the plant takes (``torque`` needs a winch on every
    cable, a plant step short enough for the drives, and on MuJoCo a robot without pulleys: a
    ``ValueError`` from the plant says which)."""
    return make_plant(spec.plant, spec.robot, spec.winch_mode, spec.step, spec.disturbance)


def case_controller(case: Case, winch_mode: str | None = None) -> FeedbackLinearizationController:
    """The case's controller (gains, tension method and options, compensation).  Under the
    case's encoder sensing it steps from the estimate a :class:`~.controller_client.ControllerClient`
    given ``sensing=case.sensing`` makes of the plant's counts (docs/protocol.md).  In ``torque``
    mode its commands carry the motor torques (protocol version 4)."""
    return FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd,
                                           tension_method=case.tension_method, tension_options=case.tension_options,
                                           winch_mode=winch_mode or case.winch_mode, compensate=case.compensate,
                                           max_tension_step=case.max_tension_step)


def control_length(case: Case, duration: float | None, rate: float | None) -> tuple[float, float]:
    """(duration s, control period s) of a real-time run of ``case``; ``ValueError`` naming the option."""
    if rate is not None and not (math.isfinite(rate) and 0 < rate <= 100_000):
        raise ValueError(f"--rate {rate:g} Hz: expected a rate above 0 and at most 100000 Hz")
    period = case.control_period if rate is None else 1.0 / rate
    c = case if rate is None else _with_period(case, period)
    dur, _ = run_length(c, duration, "--duration")
    return dur, period


def _with_period(case: Case, period: float) -> Case:
    import dataclasses

    return dataclasses.replace(case, control_period=period)


def write_run(run: RealtimeRun, out: str | Path, name: str) -> list[Path]:
    """``<name>.csv``, ``<name>.json`` and ``<name>.robot.yaml`` (the result, with the robot it
    ran on: ``cdpr view`` and ``cdpr animate`` find it there) and ``<name>_timing.csv`` in ``out``."""
    check_output_name(name)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = run.result.save(folder, name)
    timing = folder / f"{name}_timing.csv"
    atomic_write_files({timing: run.timing.csv_text()})
    return [csv_path, json_path, timing]


def write_plant_record(record_dict: dict, out: str | Path, name: str = "plant") -> Path:
    """The plant server's record as ``<name>.json`` in ``out``."""
    check_output_name(name)
    path = Path(out) / f"{name}.json"
    atomic_write_files({path: json.dumps(record_dict, indent=1)})
    return path
