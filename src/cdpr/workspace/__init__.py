"""Workspace analysis: where a cable robot works (definitions: ``docs/workspace.md``).

>>> from cdpr import workspace as ws
>>> robot = cdpr.models.load("paper_planar")                       # doctest: +SKIP
>>> grid = ws.Grid([0, 0], [1, 1], 0.01, orientation=0.0)          # doctest: +SKIP
>>> res = ws.evaluate(robot, grid, [ws.WrenchClosure(), ws.StiffnessFeasible(sigma_min=50.0)],
...                   metrics=["lbsc-cost"])                         # doctest: +SKIP
>>> res.fraction("stiffness-feasible"), res.volume("stiffness-feasible")  # doctest: +SKIP

Conditions: :class:`WrenchClosure`, :class:`WrenchFeasible`, :class:`InterferenceFree`,
:class:`StiffnessFeasible` (or their names ``wrench-closure``, ``wrench-feasible``,
``interference-free[:d]``, ``stiffness-feasible:sigma``).  Metrics: ``condition-number``,
``capacity-margin``, ``max-min-eigenvalue``, ``lbsc-cost``.  :func:`evaluate` runs them on a
:class:`Grid` or on poses, in process (both cores) or on a Dask cluster (``client=``), and
can write a Zarr store chunk by chunk (``out="grid.zarr"``); :func:`verify_trajectory`
checks the samples of a trajectory.  Robots with pulleys (docs/pulleys.md) are evaluated
with them; :func:`cable_status` says where a cable has no free segment (such a pose is
outside every workspace).  Kernels compile on first use.
"""

from __future__ import annotations

from .conditions import (
    CONDITION_NAMES,
    METRIC_NAMES,
    Condition,
    InterferenceFree,
    StiffnessFeasible,
    WrenchClosure,
    WrenchFeasible,
    parse_condition,
    wrench_box,
)
from .evaluate import DEFAULT_CHUNK, NO_GEOMETRY, cable_status, evaluate
from .grid import DefaultBox, Grid, box_of, default_box
from .paper import paper_figure
from .result import WorkspaceResult, load
from .trajectory import TrajectoryCheck, verify_trajectory

__all__ = [
    "CONDITION_NAMES", "METRIC_NAMES", "Condition", "InterferenceFree", "StiffnessFeasible", "WrenchClosure",
    "WrenchFeasible", "parse_condition", "wrench_box", "DEFAULT_CHUNK", "evaluate", "cable_status", "NO_GEOMETRY",
    "Grid", "box_of",
    "default_box", "DefaultBox",
    "WorkspaceResult", "load", "TrajectoryCheck", "verify_trajectory", "paper_figure",
]
