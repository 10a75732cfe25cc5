"""What the drawing modules see of a run, and the robot it ran on (below ``sim`` and them).

:class:`RunLog` names the parts of a run that :mod:`cdpr.plotting` and
:mod:`cdpr.animation` read (a :class:`cdpr.sim.SimulationResult` is one), so that they
never import ``sim``: ``SimulationResult.plot`` and ``SimulationResult.animate`` call them,
and the import graph keeps no circle (``docs/architecture.md``, ``tests/test_import_graph.py``).
:func:`robot_of` is the robot a run is drawn with: the one given, else the one it carries;
:func:`cdpr.viewer.sources.robot_for_result` adds the lookups above ``sim`` (a shipped case,
a ``robot.yaml`` beside an older result).  Imports nothing of ``cdpr`` but ``_metrics`` and
the robot's type.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from ._metrics import RunRecord

if TYPE_CHECKING:
    from .robot import CableRobot

__all__ = ["NoRobotError", "RunLog", "check_robot_fits", "robot_of"]


class RunLog(RunRecord, Protocol):
    """A run's log as the figures and animations read it (k steps, m coordinates, n cables;
    the arrays of :class:`cdpr.sim.SimulationResult`, which documents them)."""

    @property
    def motion(self) -> str: ...

    @property
    def cable_names(self) -> Sequence[str]: ...

    @property
    def pose(self) -> NDArray[np.float64]: ...

    @property
    def reference(self) -> NDArray[np.float64]: ...

    @property
    def error(self) -> NDArray[np.float64]: ...

    @property
    def commanded(self) -> NDArray[np.float64]: ...

    @property
    def actual(self) -> NDArray[np.float64]: ...

    @property
    def slack(self) -> NDArray[np.bool_]: ...

    @property
    def lam_min(self) -> NDArray[np.float64]: ...

    @property
    def lam_max(self) -> NDArray[np.float64]: ...

    @property
    def status(self) -> NDArray[np.int64]: ...

    @property
    def robot(self) -> CableRobot | None: ...

    @property
    def coordinate_names(self) -> list[str]: ...

    @property
    def position_error(self) -> NDArray[np.float64]: ...

    @property
    def broken(self) -> NDArray[np.bool_]: ...


class NoRobotError(ValueError):
    """A result whose robot cannot be found (it carries none, and nothing else names it): the
    caller must give it."""


def check_robot_fits(robot: CableRobot, result: RunLog, where: str) -> CableRobot:
    """``robot`` if it fits the run's motion pattern and cable count, else ``ValueError``
    (``where`` says where the robot came from: ``"given"``, ``"the result carries"``, ...)."""
    if robot.motion.name != result.motion or robot.n_cables != len(result.cable_names):
        raise ValueError(f"the robot {where} ({robot.motion.name}, {robot.n_cables} cables) does not fit the "
                         f"result ({result.motion}, {len(result.cable_names)} cables)")
    return robot


def robot_of(result: RunLog, robot: CableRobot | None = None) -> CableRobot:
    """The robot to draw ``result`` with: ``robot`` if given, else the one the result carries
    (:attr:`cdpr.sim.SimulationResult.robot`); it must fit the result (``ValueError``).
    :class:`NoRobotError` when there is neither."""
    if robot is not None:
        return check_robot_fits(robot, result, "given")
    if result.robot is not None:
        return check_robot_fits(result.robot, result, "the result carries")
    raise NoRobotError("the result carries no robot (it was saved without one): give the robot it ran on")
