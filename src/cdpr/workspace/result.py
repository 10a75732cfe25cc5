"""The result of a workspace evaluation, its file (``.npz``) and its Zarr store.

A result file is a NumPy ``.npz`` archive (no pickles) written atomically: ``meta`` (JSON:
format, version, the robot as its YAML fields, the grid or none, the number of poses, the
names, the resolved parameters, times), ``poses`` (N, m) when no grid made them,
``mask:<name>`` (N,) bool and ``metric:<name>`` (N,) float64.  A Zarr store written by
``evaluate(..., out="x.zarr")`` holds the same under ``masks/<name>``, ``metrics/<name>``
and the attribute ``cdpr_workspace``.  Both are read back field by field: a missing or
malformed field is a ``ValueError`` naming the file and the field.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._files import atomic_path, short_repr
from .conditions import CONDITION_NAMES, METRIC_NAMES
from .grid import Grid

__all__ = ["WorkspaceResult", "load", "open_store", "FORMAT", "VERSION"]

FORMAT = "cdpr-workspace"
VERSION = 1


def _meta(robot: Any, grid: Grid | None, spec: Any, total: int) -> dict[str, Any]:
    from ..robot_file import robot_to_dict

    return {"format": FORMAT, "version": VERSION, "robot": _jsonable(robot_to_dict(robot)),
            "grid": None if grid is None else grid.to_dict(), "n": int(total),
            "conditions": list(spec.conditions), "metrics": list(spec.metrics), "parameters": spec.parameters()}


def _jsonable(x: Any) -> Any:
    return json.loads(json.dumps(x, default=lambda v: v.tolist() if hasattr(v, "tolist") else str(v)))


def _chunked(a: Any, size: int = 1 << 20):
    for s in range(0, a.shape[0], size):
        yield np.asarray(a[s:s + size])


class WorkspaceResult:
    """Masks and metrics of a workspace evaluation.

    ``robot`` the robot; ``grid`` the :class:`Grid` (None for plain poses); ``masks[name]``
    (N,) bool and ``metrics[name]`` (N,) float (NumPy arrays, or Zarr arrays for a result
    read from a store); ``parameters`` the resolved parameters of each condition;
    ``times`` seconds spent per name (summed over chunks and workers); ``wall_time`` s.
    """


    def __init__(self, robot: Any, grid: Grid | None, poses: NDArray[np.float64] | None, masks: dict,
                 metrics: dict, parameters: dict | None = None, times: dict | None = None,
                 wall_time: float = 0.0, source: str | None = None) -> None:
        self.robot = robot
        self.grid = grid
        self.poses_array = poses
        self.masks = dict(masks)
        self.metrics = dict(metrics)
        self.parameters = dict(parameters or {})
        self.times = dict(times or {})
        self.wall_time = float(wall_time)
        self.source = source

    def __len__(self) -> int:
        if self.grid is not None:
            return len(self.grid)
        return 0 if self.poses_array is None else int(self.poses_array.shape[0])

    @property
    def total_orientation(self) -> bool:
        """True when each position stands for a set of orientations (all must pass)."""
        return self.grid is not None and self.grid.orientation is not None and self.grid.n_orientations > 1

    @property
    def poses(self) -> NDArray[np.float64]:
        """Array-form poses (N, m); for a total-orientation grid the positions (N, d)
        (each stands for all of ``grid.orientation``).  Built on demand for a grid."""
        if self.grid is None:
            assert self.poses_array is not None
            return self.poses_array
        if self.total_orientation:
            return self.grid.positions()
        return self.grid.poses(0, len(self.grid), self.robot.motion)

    @property
    def positions(self) -> NDArray[np.float64]:
        """Positions (N, d) m."""
        if self.grid is not None:
            return self.grid.positions()
        return self.poses[:, : self.robot.motion.dim]

    @property
    def names(self) -> list[str]:
        return list(self.masks) + list(self.metrics)

    def _mask(self, name: str) -> Any:
        if name not in self.masks:
            raise ValueError(f"name: no condition {short_repr(name)} in this result (it has: "
                             f"{', '.join(self.masks) or 'none'})")
        return self.masks[name]

    def count(self, name: str) -> int:
        """Number of poses (positions) where the condition ``name`` holds."""
        return int(sum(int(np.count_nonzero(c)) for c in _chunked(self._mask(name))))

    def fraction(self, name: str) -> float:
        """Fraction of the poses tried where the condition ``name`` holds."""
        n = len(self)
        return self.count(name) / n if n else 0.0

    def volume(self, name: str) -> float:
        """Volume (m^3) or area (m^2) of the positions where ``name`` holds: the count times
        the grid's cell (needs a grid; the axes with a single point count as slices)."""
        if self.grid is None:
            raise ValueError("volume: needs a Grid (plain poses have no cell size)")
        return self.count(name) * self.grid.cell

    def summary(self) -> dict[str, Any]:
        """Per condition: poses tried, count, fraction, volume (grid only), time (s) and, for
        wrench closure and feasibility, the method (exact, or the solver fallback)."""
        out: dict[str, Any] = {}
        for n in self.masks:
            row: dict[str, Any] = {"poses": len(self), "count": self.count(n), "fraction": self.fraction(n),
                                   "time_s": self.times.get(n)}
            par = self.parameters.get(n)
            if isinstance(par, dict) and isinstance(par.get("method"), str):
                row["method"] = par["method"]
            if self.grid is not None:
                row["volume"] = self.volume(n)
                row["volume_unit"] = "m^2" if self.grid.dim == 2 or 1 in self.grid.shape else "m^3"
            out[n] = row
        for n, v in self.metrics.items():
            vals = np.concatenate(list(_chunked(v))) if len(self) else np.zeros(0)
            fin = vals[np.isfinite(vals)]
            out[n] = {"poses": len(self), "finite": int(fin.size), "min": float(fin.min()) if fin.size else None,
                      "max": float(fin.max()) if fin.size else None, "time_s": self.times.get(n)}
        return out

    def plot(self, names: Any = None, **kwargs: Any):
        """Figure of the masks and metrics (see :func:`cdpr.workspace.plot.plot_workspace`)."""
        from .plot import plot_workspace

        return plot_workspace(self, names, **kwargs)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the result as a ``.npz`` file, atomically (an interrupted write leaves none)."""
        from ..robot_file import robot_to_dict

        p = Path(path)
        if p.suffix != ".npz":
            raise ValueError(f"path: expected a file name ending in .npz; got {short_repr(str(path))}")
        meta = {"format": FORMAT, "version": VERSION, "robot": _jsonable(robot_to_dict(self.robot)),
                "grid": None if self.grid is None else self.grid.to_dict(), "n": len(self),
                "conditions": list(self.masks), "metrics": list(self.metrics), "parameters": self.parameters,
                "times": self.times, "wall_time": self.wall_time}
        arrays: dict[str, Any] = {"meta": np.array(json.dumps(meta))}
        if self.grid is None:
            arrays["poses"] = np.asarray(self.poses_array, dtype=np.float64)
        for n, v in self.masks.items():
            arrays[f"mask:{n}"] = np.asarray(v[:], dtype=np.bool_)
        for n, v in self.metrics.items():
            arrays[f"metric:{n}"] = np.asarray(v[:], dtype=np.float64)
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        with atomic_path(p) as tmp:
            tmp.write_bytes(buf.getvalue())
        return p


# --- reading, field by field ---------------------------------------------------------------
def _fail(source: str, fld: str, expected: str, got: Any = None) -> ValueError:
    tail = f"; got {short_repr(got)}" if got is not None else ""
    return ValueError(f"{source}: field '{fld}': expected {expected}{tail}")


def _check_meta(meta: Any, source: str) -> tuple[Any, Grid | None, int, list[str], list[str], dict, dict, float]:
    from ..robot_file import robot_from_dict

    if not isinstance(meta, dict):
        raise _fail(source, "meta", "a JSON object", type(meta).__name__)
    if meta.get("format") != FORMAT:
        raise _fail(source, "format", repr(FORMAT), meta.get("format"))
    if meta.get("version") != VERSION:
        raise _fail(source, "version", str(VERSION), meta.get("version"))
    try:
        robot = robot_from_dict(meta.get("robot"), source=f"{source} (field 'robot')")
    except ValueError as exc:
        raise ValueError(f"{source}: field 'robot': {str(exc).splitlines()[0]}") from None
    g = meta.get("grid")
    grid = None
    if g is not None:
        if not isinstance(g, dict) or set(g) != {"lower", "upper", "step", "orientation"}:
            raise _fail(source, "grid", "an object with lower, upper, step, orientation", g)
        try:
            grid = Grid(**g)
            grid.check_motion(robot.motion)
        except ValueError as exc:
            raise ValueError(f"{source}: field 'grid': {exc}") from None
    n = meta.get("n")
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise _fail(source, "n", "a whole number >= 0", n)
    if grid is not None and len(grid) != n:
        raise _fail(source, "n", f"{len(grid)} (the grid's size)", n)
    names = []
    for key, known in (("conditions", CONDITION_NAMES), ("metrics", METRIC_NAMES)):
        v = meta.get(key)
        if not isinstance(v, list) or any(x not in known for x in v) or len(set(v)) != len(v):
            raise _fail(source, key, f"a list of distinct names from {', '.join(known)}", v)
        names.append(v)
    params = meta.get("parameters", {})
    if not isinstance(params, dict):
        raise _fail(source, "parameters", "an object", params)
    times = meta.get("times", {})
    if not isinstance(times, dict) or not all(isinstance(k, str) and (t is None or isinstance(t, (int, float)))
                                              for k, t in times.items()):
        raise _fail(source, "times", "an object of seconds", times)
    wall = meta.get("wall_time", 0.0)
    if isinstance(wall, bool) or not isinstance(wall, (int, float)):
        raise _fail(source, "wall_time", "seconds", wall)
    return robot, grid, n, names[0], names[1], params, times, float(wall)


def _check_array(source: str, fld: str, a: Any, n: int, kind: str) -> None:
    if a is None:
        raise _fail(source, fld, f"an array of {n} values (missing)")
    if tuple(a.shape) != (n,):
        raise _fail(source, fld, f"shape ({n},)", tuple(a.shape))
    if kind == "bool" and a.dtype != np.bool_:
        raise _fail(source, fld, "booleans", str(a.dtype))
    if kind == "float" and a.dtype != np.float64:
        raise _fail(source, fld, "float64 numbers", str(a.dtype))


def load(path: str | os.PathLike) -> WorkspaceResult:
    """Read a result written by :meth:`WorkspaceResult.save` (``.npz``) or a store written by
    ``evaluate(..., out=...)`` (``.zarr``), checked field by field."""
    p = Path(path)
    if p.suffix == ".zarr" or (p.is_dir() and (p / "zarr.json").exists()):
        return open_store(p)
    src = str(p)
    try:
        z = np.load(p, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"{src}: not a readable workspace result (.npz): {str(exc).splitlines()[0]}") from None
    with z:
        files = set(z.files)
        if "meta" not in files:
            raise _fail(src, "meta", "a JSON text (missing)")
        try:
            meta = json.loads(str(z["meta"][()]))
        except (ValueError, TypeError) as exc:
            raise _fail(src, "meta", "a JSON text", str(exc)) from None
        robot, grid, n, conds, mets, params, times, wall = _check_meta(meta, src)
        poses = None
        if grid is None:
            if "poses" not in files:
                raise _fail(src, "poses", f"an ({n}, {robot.dof}) array (missing)")
            poses = z["poses"]
            if poses.shape != (n, robot.dof) or poses.dtype != np.float64 or not np.all(np.isfinite(poses)):
                raise _fail(src, "poses", f"an ({n}, {robot.dof}) array of finite float64", poses.shape)
        masks, metrics = {}, {}
        for c in conds:
            a = z[f"mask:{c}"] if f"mask:{c}" in files else None
            _check_array(src, f"mask:{c}", a, n, "bool")
            masks[c] = a
        for m in mets:
            a = z[f"metric:{m}"] if f"metric:{m}" in files else None
            _check_array(src, f"metric:{m}", a, n, "float")
            metrics[m] = a
    return WorkspaceResult(robot, grid, poses, masks, metrics, params, times, wall, source=src)


def open_store(path: Path) -> WorkspaceResult:
    """A result backed by a Zarr store (masks and metrics stay on disk, read by chunks)."""
    try:
        import zarr
    except ImportError:  # pragma: no cover - the optional extra
        raise ValueError("reading a .zarr store needs zarr: pip install 'cdpr[distributed]'") from None
    src = str(path)
    try:
        g = zarr.open_group(src, mode="r")
    except Exception as exc:  # zarr raises several types for a missing or broken store
        raise ValueError(f"{src}: not a readable Zarr store: {str(exc).splitlines()[0] if str(exc) else exc!r}") \
            from None
    raw: Any = g.attrs.get("cdpr_workspace")
    meta = dict(raw) if isinstance(raw, dict) else {}
    if not meta:
        raise _fail(src, "cdpr_workspace", "the workspace attributes (missing)")
    meta["times"] = g.attrs.get("times", {})
    meta["wall_time"] = g.attrs.get("wall_time", 0.0)
    robot, grid, n, conds, mets, params, times, wall = _check_meta(meta, src)
    if grid is None:
        raise _fail(src, "grid", "a grid (stores hold grid results)")
    masks, metrics = {}, {}
    for c in conds:
        a = g.get(f"masks/{c}")
        _check_array(src, f"masks/{c}", a, n, "bool")
        masks[c] = a
    for m in mets:
        a = g.get(f"metrics/{m}")
        _check_array(src, f"metrics/{m}", a, n, "float")
        metrics[m] = a
    return WorkspaceResult(robot, grid, None, masks, metrics, params, times, wall, source=src)
