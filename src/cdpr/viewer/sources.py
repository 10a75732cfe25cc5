"""What ``cdpr view`` and ``cdpr animate`` are pointed at: a robot, a model, a case or a result.

:func:`resolve_view_source` turns the command-line argument into a :class:`ViewSource`
(the robot, a start pose, the tension method and bound, and a simulation result or a
reference path where there is one).  :func:`load_result_path` reads a result from its
folder or its ``.json`` file, and :func:`robot_for_result` finds the robot it ran on.
Every failure is a ``ValueError`` with a one-line message.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._run_log import NoRobotError, check_robot_fits, robot_of
from ..robot import CableRobot
from ..robot_file import load_robot
from ..sim.result import SimulationResult, find_results

__all__ = ["NoRobotError", "ViewSource", "find_results", "load_result_path", "resolve_view_source",
           "robot_for_result"]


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


def load_result_path(path: str | Path) -> tuple[SimulationResult, Path]:
    """A result from a folder holding exactly one (or a ``<name>.json`` file); returns it and its folder."""
    p = Path(path)
    if p.suffix == ".json" and not p.is_dir():
        return SimulationResult.load(p.parent, p.stem), p.parent
    names = find_results(p) if p.is_dir() else []
    if len(names) > 1:
        raise ValueError(f"{p}: holds {len(names)} results ({', '.join(names)}); name one: {p / names[0]}.json")
    # the folder scanned once: its one result by name; none (or no folder) is said by load itself
    return SimulationResult.load(p, names[0] if names else None), p


def robot_for_result(result: SimulationResult, folder: Path | None = None,
                     robot: CableRobot | None = None) -> CableRobot:
    """The robot of a result: ``robot`` if given, else the one the result carries
    (:attr:`SimulationResult.robot`, read back from its ``<name>.robot.yaml``; these two by
    :func:`cdpr._run_log.robot_of`), else the robot of the shipped case named in its metadata,
    else ``robot.yaml`` in ``folder`` (results saved before results carried their robot); it
    must fit the result's motion and cables.  :class:`NoRobotError` when none is found."""
    from ..cases import list_cases, load_case

    if robot is not None or result.robot is not None:
        return robot_of(result, robot)
    case = (result.metadata or {}).get("case")
    if isinstance(case, str) and case in list_cases():
        return check_robot_fits(load_case(case).robot, result, f"of case {case!r}")
    if folder is not None and (folder / "robot.yaml").exists():
        return check_robot_fits(load_robot(folder / "robot.yaml"), result, f"of {folder / 'robot.yaml'}")
    raise NoRobotError("the result carries no robot (saved without one), names no shipped case, and its folder "
                       "has no robot.yaml: give the robot it ran on")


def _is_case_file(p: Path) -> bool:
    from .._files import FileLoadError, load_yaml_file

    try:
        data = load_yaml_file(p, "robot or case file")
    except FileLoadError:
        return False
    return isinstance(data, dict) and "trajectory" in data


def resolve_view_source(spec: str, *, robot: CableRobot | str | None = None) -> ViewSource:
    """The robot, model, case or result named by ``spec`` (see ``cdpr view --help``).

    A ``.npz`` file or ``.zarr`` store is a workspace result (:mod:`cdpr.workspace`); a
    directory or ``.json`` file is a simulation result; a ``.yaml`` file is a case when it has a
    trajectory, else a robot; a bare name is a shipped model, then a shipped case.
    ``robot`` (a robot, a model name or a robot file) gives a result's robot (default: the
    one :func:`robot_for_result` finds).  A result without steps is refused (``ValueError``).
    """
    from .. import models
    from ..cases import list_cases, load_case

    p = Path(spec)
    if p.suffix in (".npz", ".zarr"):
        from ..workspace import load as load_workspace

        if not p.exists():
            raise ValueError(f"{p}: no such workspace result")
        ws = load_workspace(p)
        return ViewSource(ws.robot, ws.robot.home(), "lp", 0.0, workspace=ws, title=f"{ws.robot.name}: workspace")
    if p.is_dir() or p.suffix == ".json":
        res, folder = load_result_path(p)
        if len(res.time) == 0:
            raise ValueError(f"{p}: the result has no steps to show")
        given = _robot_from_spec(robot) if isinstance(robot, str) else robot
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

    return models.resolve(spec, label=f"robot {spec}")


def _case_source(case) -> ViewSource:
    times = np.linspace(0.0, case.duration, 201)
    ref = case.trajectory.sample(times)
    sigma = float(case.tension_options.get("sigma_min", 0.0))
    return ViewSource(case.robot, np.asarray(case.initial_pose, dtype=float), case.tension_method, sigma,
                      None, ref, case.title)
