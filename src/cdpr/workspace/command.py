"""What ``cdpr workspace`` does, as a library function (the command line only parses).

:func:`prepare_workspace` checks every option against the robot (conditions, metrics, the
box, the step, the orientations, the output folder) before anything runs: a bad one is a
``ValueError`` quoting the option as typed (``condition 'stiffness-feasible:50:weights=0,1,1':
weights: ...``), values shown as plain lists.  :meth:`WorkspaceRun.run` then evaluates the
grid and writes into the folder: the result file (``workspace.npz``, or the Zarr store
``workspace.zarr`` written chunk by chunk), ``summary.json`` (per condition: poses tried,
count, fraction, volume, time; written before the figure, so a figure that fails leaves the
numbers) and the figure ``workspace.png`` (drawn from a subsample of a large grid).  Every
file is written atomically: an interrupted run leaves no half-written file (and, for the
store, no new store: one from an earlier run stays whole until the new one replaces it).
:func:`run_workspace` is both steps.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .._files import atomic_path, atomic_write_text, short_repr
from .conditions import METRIC_NAMES, Condition, parse_condition
from .evaluate import DEFAULT_CHUNK, EvaluationPlan, plan_evaluation, run_evaluation
from .grid import MAX_GRID_POSES, Grid, default_box, grid_counts

__all__ = ["run_workspace", "prepare_workspace", "WorkspaceRun", "parse_numbers", "default_step",
           "parse_cli_condition"]

_AXES = "xyz"


def parse_numbers(option: str, text: str | None, size: int, what: str | None = None,
                  repeat: bool = True) -> np.ndarray | None:
    """``"a,b[,c]"`` as ``size`` finite numbers (with ``repeat``, a single number is repeated
    for every axis); None stays None.  ``what`` says in a message what is expected (default:
    the coordinates)."""
    if text is None:
        return None
    want = what or (f"expected {size} comma-separated numbers ({','.join(_AXES[:size])}, m), "
                    "or one number for every axis")
    parts = [p.strip() for p in str(text).split(",")]
    try:
        v = np.array([float(p) for p in parts])
    except ValueError:
        raise ValueError(f"{option} {short_repr(text)}: {want}") from None
    if v.size == 1 and repeat:
        v = np.full(size, v[0])
    if v.shape != (size,):
        raise ValueError(f"{option} {short_repr(text)}: {want}; got {v.size} "
                         f"number{'' if v.size == 1 else 's'}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{option} {short_repr(text)}: expected finite numbers")
    return v


def default_step(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """About 100 points along the box's longest side (planar), 40 (spatial)."""
    span = float(np.max(upper - lower))
    per = 100 if lower.shape[0] == 2 else 40
    return np.full(lower.shape[0], span / per if span > 0 else 1.0)


def _orientations(robot: Any, values: Sequence[str]) -> Any:
    if not values:
        return None
    name = robot.motion.name
    if robot.motion.is_point:
        raise ValueError(f"--orientation: a {name} robot (point mass) has no orientation")
    if name == "1R2T":
        rows = [parse_numbers("--orientation", v, 1, f"a {name} robot's orientation is one angle phi (rad)",
                              repeat=False) for v in values]
    else:
        rows = [parse_numbers("--orientation", v, 3,
                              f"a {name} robot's orientation is a rotation vector rx,ry,rz (3 numbers, rad)",
                              repeat=False) for v in values]
    return np.array(rows)


#: the condition's fields (library names) as the command line's keys
_CLI_FIELDS = {"wrenches": "wrench", "wrench": "wrench", "weights": "weights", "sigma_min": "the bound SIGMA",
               "min_distance": "the distance D"}


def parse_cli_condition(text: str, robot: Any) -> Condition:
    """A condition from its command-line form, checked against ``robot``; every error is one
    ``ValueError`` starting ``condition '<text as typed>': ...`` (or ``unknown condition``)."""
    c = parse_condition(text)  # its messages quote the text already
    try:
        c.check(robot)
    except ValueError as exc:
        msg = str(exc)
        head, sep, rest = msg.partition(": ")
        name, dot, fld = head.partition(".")
        if sep and dot and name == c.name:
            msg = f"{_CLI_FIELDS.get(fld, fld)}: {rest}"
        raise ValueError(f"condition {short_repr(text)}: {msg}") from None
    return c


def _metres(a: np.ndarray) -> str:
    """A short vector of metres as a plain list of up to 6 significant digits."""
    return "[" + ", ".join(f"{float(x):.6g}" for x in np.asarray(a).reshape(-1)) + "]"


def _corner(option: str, text: str | None, default: np.ndarray, d: int) -> tuple[np.ndarray, str]:
    v = parse_numbers(option, text, d)
    if v is None:
        return default, f"the default {'lower' if option == '--lower' else 'upper'} corner {_metres(default)}"
    return v, f"{option} {short_repr(text)}"


@dataclass(frozen=True, eq=False)
class WorkspaceRun:
    """A checked ``cdpr workspace`` run (:func:`prepare_workspace`): the grid, the checked
    evaluation, the output folder, where the box comes from (``box_source``) and the files
    of an earlier run it will replace (``replacing``, names in ``out``) or leave
    (``stale``: a result of the other format, not this run's)."""

    robot: Any
    grid: Grid
    plan: EvaluationPlan
    out: Path
    store: Path | None
    box_source: str
    replacing: tuple[str, ...]
    stale: tuple[str, ...]

    def box_line(self) -> str:
        """One line saying which box, step and grid are evaluated, and why that box."""
        g = self.grid
        return (f"box: lower {_metres(g.lower)} m, upper {_metres(g.upper)} m, step {_metres(g.step)} m, "
                f"{' x '.join(str(s) for s in g.shape)} positions ({self.box_source})")

    def notes(self) -> list[str]:
        """Lines to show before the run: the box, the files replaced, a stale result left."""
        lines = [self.box_line()]
        if self.replacing:
            lines.append(f"replacing {', '.join(str(self.out / n) for n in self.replacing)} of an earlier run "
                         "(each when its new version is complete)")
        for n in self.stale:
            lines.append(f"note: {self.out / n} is from an earlier run, not this one (left as it is)")
        return lines

    def run(self, client: Any = None, progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
        """Evaluate and write the result, ``summary.json`` and ``workspace.png``; returns the
        summary (also written)."""
        outp = self.out
        outp.mkdir(parents=True, exist_ok=True)
        res = run_evaluation(self.plan, client=client, progress=progress)
        grid = self.grid
        summary = {"robot": self.robot.name, "motion": self.robot.motion.name, "grid": grid.to_dict(),
                   "shape": list(grid.shape), "box": {"lower": grid.lower.tolist(), "upper": grid.upper.tolist(),
                                                      "source": self.box_source},
                   "poses": len(grid), "orientations": grid.n_orientations, "wall_time_s": res.wall_time,
                   "scheduler": None if client is None else str(getattr(client.scheduler, "address", "cluster")),
                   "results": res.summary(), "parameters": res.parameters}
        files = []
        if self.store is None:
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


def _check_out(out: str | os.PathLike) -> Path:
    """The output folder: a folder, or nothing yet under a folder that can hold it."""
    outp = Path(out)
    if outp.exists() and not outp.is_dir():
        raise ValueError(f"--out {short_repr(str(out))}: exists and is not a folder")
    parent = outp
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"--out {short_repr(str(out))}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"--out {short_repr(str(out))}: cannot write into {parent}")
    return outp


def prepare_workspace(robot: Any, out: str | os.PathLike, *, conditions: Sequence[str] = (),
                      metrics: Sequence[str] = (), lower: str | None = None, upper: str | None = None,
                      step: str | None = None, orientation: Sequence[str] = (), zarr_store: bool = False,
                      chunk_size: int = DEFAULT_CHUNK) -> WorkspaceRun:
    """Check every option of a ``cdpr workspace`` run; nothing runs and nothing is written.

    ``conditions`` in command-line form (default ``wrench-closure``); ``lower``, ``upper``,
    ``step`` comma-separated metres, or one number for every axis (default: the robot's
    ``workspace_box`` or its home-reach box, :func:`~cdpr.workspace.grid.default_box`;
    about 100 (planar) or 40 (spatial) points along the longest side); ``orientation`` one
    string per orientation (``phi`` or ``rx,ry,rz`` rad).  Each error is one
    ``ValueError`` quoting the option as typed.
    """
    d = robot.motion.dim
    conds = [parse_cli_condition(c, robot) for c in (conditions or ["wrench-closure"])]
    for m in metrics:
        if m not in METRIC_NAMES:
            raise ValueError(f"--metric {short_repr(m)}: unknown metric; known: {', '.join(METRIC_NAMES)}")
    given = lower is not None and upper is not None
    box = None if given else default_box(robot)
    lo, lo_name = _corner("--lower", lower, box.lower if box is not None else np.zeros(d), d)
    hi, hi_name = _corner("--upper", upper, box.upper if box is not None else np.zeros(d), d)
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"{lo_name} exceeds {hi_name} along {_AXES[k]} ({lo[k]:g} > {hi[k]:g} m)")
    if given:
        source = "given: --lower, --upper"
    elif lower is None and upper is None:
        assert box is not None
        source = box.source
    else:
        assert box is not None
        source = f"{'--lower' if lower is not None else '--upper'} given, the other corner from {box.source}"
    st = parse_numbers("--step", step, d, f"expected a step (m): one number, or {d} comma-separated numbers "
                                          f"({','.join(_AXES[:d])})")
    if st is not None and np.any(st <= 0):
        raise ValueError(f"--step {short_repr(step)}: expected positive steps (m)")
    st = default_step(lo, hi) if st is None else st
    rot = _orientations(robot, orientation)
    n_pos = float(np.prod(grid_counts(lo, hi, st).astype(float)))
    n_rot = 1 if rot is None else rot.shape[0]
    if n_pos * n_rot > MAX_GRID_POSES:
        raise ValueError(f"--step {short_repr(step)}: {n_pos:.3g} positions x {n_rot} orientation(s) in the box "
                         f"{_metres(lo)} to {_metres(hi)} m, more than MAX_GRID_POSES = {MAX_GRID_POSES:.0e} poses")
    grid = Grid(lo, hi, st, orientation=rot)
    outp = _check_out(out)
    store = outp / "workspace.zarr" if zarr_store else None
    if store is not None and store.exists() and not (store / "zarr.json").exists():
        raise ValueError(f"--out {short_repr(str(out))}: {store} exists and is not a Zarr store; "
                         "refusing to replace it")
    try:
        plan = plan_evaluation(robot, grid, conds, list(metrics), out=store, chunk_size=chunk_size)
    except ValueError as exc:
        if step is not None and str(exc).startswith("grid: "):  # too large for memory: say which option makes it so
            raise ValueError(f"--step {short_repr(step)}: {str(exc)[len('grid: '):]}") from None
        raise
    result = "workspace.zarr" if store is not None else "workspace.npz"
    other = "workspace.npz" if store is not None else "workspace.zarr"
    replacing = tuple(n for n in (result, "summary.json", "workspace.png") if (outp / n).exists())
    stale = (other,) if (outp / other).exists() else ()
    return WorkspaceRun(robot=robot, grid=grid, plan=plan, out=outp, store=store, box_source=source,
                        replacing=replacing, stale=stale)


def run_workspace(robot: Any, out: str | os.PathLike, *, conditions: Sequence[str] = (),
                  metrics: Sequence[str] = (), lower: str | None = None, upper: str | None = None,
                  step: str | None = None, orientation: Sequence[str] = (), client: Any = None,
                  zarr_store: bool = False, chunk_size: int = DEFAULT_CHUNK,
                  progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """:func:`prepare_workspace` (every check first), then :meth:`WorkspaceRun.run`: evaluate
    and write the result, ``summary.json`` and ``workspace.png`` into ``out``.  Returns the
    summary (also written)."""
    run = prepare_workspace(robot, out, conditions=conditions, metrics=metrics, lower=lower, upper=upper, step=step,
                            orientation=orientation, zarr_store=zarr_store, chunk_size=chunk_size)
    return run.run(client=client, progress=progress)
