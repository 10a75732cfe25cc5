"""What ``cdpr view`` and ``cdpr animate`` are pointed at: a robot, a model, a case or a result.

:func:`resolve_view_source` turns the command-line argument into a :class:`ViewSource`
(the robot, a start pose, the tension method and bound, and a simulation result or a
reference path where there is one).  :func:`load_result_path` reads a result from its
folder or its ``.json`` file, and :func:`robot_for_result` finds the robot it ran on.
Every failure is a ``ValueError`` with a one-line message.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..robot import CableRobot
from ..sim.result import SimulationResult

__all__ = ["ViewSource", "find_results", "load_result_path", "resolve_view_source", "robot_for_result"]

_RESULT_FORMAT = "cdpr simulation result"


@dataclass
class ViewSource:
    """What to show: ``robot``, a start ``pose`` (m,), the tension ``method`` and LBSC
    ``sigma_min``, a ``result`` to play back (or None), a ``reference`` path (N, m) to draw
    (or None), a ``workspace`` result to show as a point cloud (a
    :class:`cdpr.workspace.WorkspaceResult`, or None) and a ``title``."""

    robot: CableRobot
    pose: NDArray[np.float64]
    method: str = "lp"
    sigma_min: float = 0.0
    result: SimulationResult | None = None
    reference: NDArray[np.float64] | None = None
    title: str = ""
    workspace: Any = None


def find_results(folder: Path) -> list[str]:
    """Names of the results (``<name>.json`` written by ``SimulationResult.save``) in ``folder``."""
    names = []
    for p in sorted(folder.glob("*.json")):
        try:
            with open(p, encoding="utf-8") as f:
                head = json.load(f)
        except (OSError, ValueError):
            continue
        if isinstance(head, dict) and head.get("format") == _RESULT_FORMAT:
            names.append(p.stem)
    return names


def load_result_path(path: str | Path) -> tuple[SimulationResult, Path]:
    """A result from a folder holding exactly one (or a ``<name>.json`` file); returns it and its folder."""
    p = Path(path)
    if p.is_file() and p.suffix == ".json":
        return SimulationResult.load(p.parent, p.stem), p.parent
    if not p.is_dir():
        raise ValueError(f"{p}: no such result directory")
    names = find_results(p)
    if not names:
        raise ValueError(f"{p}: no simulation result in this directory (no <name>.json written by 'cdpr simulate')")
    if len(names) > 1:
        raise ValueError(f"{p}: holds {len(names)} results ({', '.join(names)}); name one: {p / names[0]}.json")
    return SimulationResult.load(p, names[0]), p


def robot_for_result(result: SimulationResult, folder: Path | None = None,
                     robot: CableRobot | None = None) -> CableRobot:
    """The robot of a result: ``robot`` if given, else the robot of the shipped case named in
    its metadata, else ``robot.yaml`` in its folder; it must fit the result's motion and cables."""
    from ..cases import list_cases, load_case
    from ..robot_file import load_robot

    found = robot
    where = "--robot"
    if found is None:
        case = (result.metadata or {}).get("case")
        if isinstance(case, str) and case in list_cases():
            found, where = load_case(case).robot, f"case {case!r}"
    if found is None and folder is not None and (folder / "robot.yaml").is_file():
        found, where = load_robot(folder / "robot.yaml"), str(folder / "robot.yaml")
    if found is None:
        raise ValueError("the result names no shipped case and its folder has no robot.yaml: give the robot "
                         "(--robot MODEL|FILE)")
    if found.motion.name != result.motion or found.n_cables != len(result.cable_names):
        raise ValueError(f"the robot of {where} ({found.motion.name}, {found.n_cables} cables) does not fit the "
                         f"result ({result.motion}, {len(result.cable_names)} cables)")
    return found


def _is_case_file(p: Path) -> bool:
    from .._files import FileLoadError, load_yaml_file

    try:
        data = load_yaml_file(p, "robot or case file")
    except FileLoadError:
        return False
    return isinstance(data, dict) and "trajectory" in data


def resolve_view_source(spec: str, *, robot: str | None = None) -> ViewSource:
    """The robot, model, case or result named by ``spec`` (see ``cdpr view --help``).

    A ``.npz`` file or ``.zarr`` store is a workspace result (:mod:`cdpr.workspace`); a
    directory or ``.json`` file is a simulation result; a ``.yaml`` file is a case when it has a
    trajectory, else a robot; a bare name is a shipped model, then a shipped case.
    ``robot`` (a model name or robot file) gives a result's robot when it cannot be found.
    """
    from .. import models
    from ..cases import list_cases, load_case
    from ..robot_file import load_robot

    p = Path(spec)
    if p.suffix in (".npz", ".zarr"):
        from ..workspace import load as load_workspace

        if not p.exists():
            raise ValueError(f"{p}: no such workspace result")
        ws = load_workspace(p)
        return ViewSource(ws.robot, ws.robot.home(), "lp", 0.0, workspace=ws, title=f"{ws.robot.name}: workspace")
    if p.is_dir() or p.suffix == ".json":
        res, folder = load_result_path(p)
        given = None if robot is None else _robot_from_spec(robot)
        r = robot_for_result(res, folder, given)
        sigma = float((res.metadata or {}).get("sigma_min") or 0.0)
        method = str((res.metadata or {}).get("tension_method") or "lp")
        return ViewSource(r, np.array(res.pose[0]), method, sigma, res, np.asarray(res.reference),
                          str((res.metadata or {}).get("title") or p.name))
    if p.suffix in (".yaml", ".yml") or p.exists():
        if p.exists() and p.is_file() and _is_case_file(p):
            return _case_source(load_case(p))
        r = load_robot(p)
        return ViewSource(r, r.home(), "lp", 0.0, title=r.name)
    if spec in models.list_models():
        r = models.load(spec)
        return ViewSource(r, r.home(), "lp", 0.0, title=r.name)
    if spec in list_cases():
        return _case_source(load_case(spec))
    raise ValueError(f"{spec}: no such robot file, model, case or result directory "
                     f"(models: {', '.join(models.list_models())}; cases: {', '.join(list_cases())})")


def _robot_from_spec(spec: str) -> CableRobot:
    from .. import models

    return models.resolve(spec, label=f"--robot {spec}")


def _case_source(case) -> ViewSource:
    times = np.linspace(0.0, case.duration, 201)
    ref = case.trajectory.sample(times)
    sigma = float(case.tension_options.get("sigma_min", 0.0))
    return ViewSource(case.robot, np.asarray(case.initial_pose, dtype=float), case.tension_method, sigma,
                      None, ref, case.title)
