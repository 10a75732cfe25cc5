"""Trajectory verification: do the workspace conditions hold at every sample of a path?

``verify_trajectory(robot, trajectory, conditions, times=...)`` evaluates the conditions
(and optional metrics) at the trajectory's samples with the same kernels as
:func:`~cdpr.workspace.evaluate` and says, per sample, which conditions hold and, per
condition, the first time it fails (what CASPR users check before running a robot).  A
robot with pulleys is checked with them (the structure matrix, stiffness and free segments
over the pulleys, docs/pulleys.md); a sample where a cable has no free segment (an
attachment point inside a pulley's wheel or on its swivel axis) fails every condition, and
the report says so and where.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._model import PULLEY_OK
from ..pulleys import STATUS_TEXT
from .evaluate import cable_status, evaluate
from .grid import as_pose_array, shown

__all__ = ["TrajectoryCheck", "verify_trajectory"]


@dataclass
class TrajectoryCheck:
    """Per-sample outcome of :func:`verify_trajectory`.

    ``times`` (T,) s; ``poses`` (T, m) array form; ``masks[name]`` (T,) bool; ``metrics[name]``
    (T,) float; ``holds`` (T,) bool, every condition at once; ``first_failure[name]`` the
    first time (s) the condition fails, or None; ``cable_status`` (T, n) the status of each
    cable's geometry (:func:`~cdpr.workspace.evaluate.cable_status`: 0 where the cable has
    a free segment; None when not computed).
    """

    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    masks: dict[str, NDArray[np.bool_]]
    metrics: dict[str, NDArray[np.float64]]
    cable_status: NDArray[np.int64] | None = None

    @property
    def holds(self) -> NDArray[np.bool_]:
        out = np.ones(self.times.shape[0], dtype=bool)
        for v in self.masks.values():
            out &= v
        return out

    @property
    def ok(self) -> bool:
        """True when every condition holds at every sample."""
        return bool(np.all(self.holds))

    @property
    def first_failure(self) -> dict[str, float | None]:
        out: dict[str, float | None] = {}
        for n, v in self.masks.items():
            bad = np.flatnonzero(~v)
            out[n] = float(self.times[bad[0]]) if bad.size else None
        return out

    def report(self) -> list[str]:
        """One line per condition: held throughout, or where it first fails and how often;
        first, where a cable has no free segment, a line saying at how many samples, the
        first time and why."""
        lines = []
        if self.cable_status is not None:
            bad = np.flatnonzero(np.any(self.cable_status != PULLEY_OK, axis=1))
            if bad.size:
                k = int(bad[0])
                i = int(np.flatnonzero(self.cable_status[k] != PULLEY_OK)[0])
                lines.append(f"cable geometry: missing at {bad.size} of {self.times.size} samples (outside every "
                             f"workspace), first at t = {self.times[k]:.6g} s, cable {i}: "
                             f"{STATUS_TEXT[int(self.cable_status[k, i])]}")
        for n, v in self.masks.items():
            bad = np.flatnonzero(~v)
            if not bad.size:
                lines.append(f"{n}: holds at all {v.size} samples")
            else:
                lines.append(f"{n}: fails at {bad.size} of {v.size} samples, first at t = {self.times[bad[0]]:.6g} s "
                             f"(pose {np.array2string(self.poses[bad[0]], precision=4)})")
        return lines


def _times(value: Any) -> NDArray[np.float64]:
    try:
        t = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"times: expected numbers (s); got {shown(value)}") from None
    if t.size == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ValueError(f"times: expected finite, non-decreasing times (s); got {shown(value)}")
    return t


def verify_trajectory(robot: Any, trajectory: Any, conditions: Any, *, times: Any = None, metrics: Any = None,
                      samples: int = 201) -> TrajectoryCheck:
    """Check ``conditions`` along ``trajectory``.

    ``trajectory`` a :class:`cdpr.control.trajectories.Trajectory` (sampled at ``times``,
    s; default ``samples`` points over its ``duration`` where it has one) or array-form
    poses (T, m) (``times`` default 0, 1, 2, ...).  ``conditions`` and ``metrics`` as in
    :func:`~cdpr.workspace.evaluate`.
    """
    if hasattr(trajectory, "evaluate") and hasattr(trajectory, "sample"):
        if times is None:
            dur = getattr(trajectory, "duration", None)
            if dur is None:
                raise ValueError("times: this trajectory has no duration; give the sample times (s)")
            times = np.linspace(0.0, float(dur), int(samples))
        t = _times(times)
        X = as_pose_array(robot, trajectory.sample(t))
    else:
        X = as_pose_array(robot, trajectory)
        t = np.arange(X.shape[0], dtype=np.float64) if times is None else _times(times)
        if t.shape[0] != X.shape[0]:
            raise ValueError(f"times: expected {X.shape[0]} times, one per pose; got {t.shape[0]}")
    res = evaluate(robot, X, conditions, metrics)
    return TrajectoryCheck(times=t, poses=X, masks={n: np.asarray(v) for n, v in res.masks.items()},
                           metrics={n: np.asarray(v) for n, v in res.metrics.items()},
                           cable_status=cable_status(robot, X))
