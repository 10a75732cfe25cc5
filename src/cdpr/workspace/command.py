"""What ``cdpr workspace`` does, as a library function (the command line only parses).

:func:`run_workspace` evaluates a grid, then writes into a folder: the result file
(``workspace.npz``, or the Zarr store ``workspace.zarr`` written chunk by chunk),
``summary.json`` (per condition: poses tried, count, fraction, volume, time; written before
the figure, so a figure that fails leaves the numbers) and the figure ``workspace.png``
(drawn from a subsample of a large grid).  Every file is written atomically: an interrupted run leaves no
half-written file (and, for the store, no store at all).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .._files import atomic_path, atomic_write_text, short_repr
from .conditions import parse_condition
from .evaluate import DEFAULT_CHUNK, evaluate
from .grid import Grid, box_of

__all__ = ["run_workspace", "parse_numbers", "default_step"]


def parse_numbers(option: str, text: str | None, size: int) -> np.ndarray | None:
    """``"a,b[,c]"`` as ``size`` finite numbers (a single number is repeated); None stays None."""
    if text is None:
        return None
    parts = [p.strip() for p in str(text).split(",")]
    try:
        v = np.array([float(p) for p in parts])
    except ValueError:
        raise ValueError(f"{option} {short_repr(text)}: expected {size} comma-separated numbers") from None
    if v.size == 1:
        v = np.full(size, v[0])
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{option} {short_repr(text)}: expected {size} comma-separated finite numbers")
    return v


def default_step(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """About 100 points along the box's longest side (planar), 40 (spatial)."""
    span = float(np.max(upper - lower))
    per = 100 if lower.shape[0] == 2 else 40
    return np.full(lower.shape[0], span / per if span > 0 else 1.0)


def _orientations(robot: Any, values: Sequence[str]) -> Any:
    if not values:
        return None
    if robot.motion.is_point:
        raise ValueError(f"--orientation: a {robot.motion.name} robot (point mass) has no orientation")
    size = 1 if robot.motion.name == "1R2T" else 3
    rows = [parse_numbers("--orientation", v, size) for v in values]
    return np.array(rows)


def run_workspace(robot: Any, out: str | os.PathLike, *, conditions: Sequence[str] = (),
                  metrics: Sequence[str] = (), lower: str | None = None, upper: str | None = None,
                  step: str | None = None, orientation: Sequence[str] = (), client: Any = None,
                  zarr_store: bool = False, chunk_size: int = DEFAULT_CHUNK,
                  progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Evaluate and write the result, ``summary.json`` and ``workspace.png`` into ``out``.

    ``conditions`` in command-line form (default ``wrench-closure``); ``lower``, ``upper``,
    ``step`` comma-separated metres (default: the robot's ``workspace_box`` or its anchors'
    bounding box, about 100 (planar) or 40 (spatial) points along the longest side);
    ``orientation`` one string per orientation (``phi`` or ``rx,ry,rz`` rad).  Returns the
    summary (also written).  Everything is checked before anything runs or is written.
    """
    d = robot.motion.dim
    conds = [parse_condition(c) for c in (conditions or ["wrench-closure"])]
    lo_box, hi_box = box_of(robot)
    lo = parse_numbers("--lower", lower, d)
    hi = parse_numbers("--upper", upper, d)
    lo = lo_box if lo is None else lo
    hi = hi_box if hi is None else hi
    st = parse_numbers("--step", step, d)
    st = default_step(lo, hi) if st is None else st
    grid = Grid(lo, hi, st, orientation=_orientations(robot, orientation))
    outp = Path(out)
    store = outp / "workspace.zarr" if zarr_store else None
    outp.mkdir(parents=True, exist_ok=True)
    res = evaluate(robot, grid, conds, list(metrics), client=client, out=store, chunk_size=chunk_size,
                   progress=progress)
    summary = {"robot": robot.name, "motion": robot.motion.name, "grid": grid.to_dict(), "shape": list(grid.shape),
               "poses": len(grid), "orientations": grid.n_orientations, "wall_time_s": res.wall_time,
               "scheduler": None if client is None else str(getattr(client.scheduler, "address", "cluster")),
               "results": res.summary(), "parameters": res.parameters}
    files = []
    if store is None:
        res.save(outp / "workspace.npz")
        files.append("workspace.npz")
    else:
        files.append("workspace.zarr")
    # the summary first (a figure that fails leaves the numbers), again once the figure is there
    summary["files"] = files + ["summary.json"]
    atomic_write_text(outp / "summary.json", json.dumps(summary, indent=2))
    import matplotlib.pyplot as plt

    fig = res.plot()  # from a subsample of a large grid: reads only the values it draws
    try:
        with atomic_path(outp / "workspace.png") as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    finally:
        plt.close(fig)
    summary["files"] = files + ["summary.json", "workspace.png"]
    atomic_write_text(outp / "summary.json", json.dumps(summary, indent=2))
    return summary
