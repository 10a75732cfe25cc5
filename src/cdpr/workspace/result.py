"""The result of a workspace evaluation, its file (``.npz``) and its Zarr store.

A result file is a NumPy ``.npz`` archive (no pickles) written atomically: ``meta`` (JSON:
format, version, the robot as its YAML fields, the grid or none, the number of poses, the
names, the resolved parameters, times), ``poses`` (N, m) when no grid made them,
``mask:<name>`` (N,) bool and ``metric:<name>`` (N,) float64.  A Zarr store written by
``evaluate(..., out="x.zarr")`` holds the same under ``masks/<name>``, ``metrics/<name>``
and the attribute ``cdpr_workspace``.  Both are read back field by field: a missing or
malformed field is a ``ValueError`` naming the file and the field.

Nothing read is trusted: an ``.npz`` is read member by member through :mod:`zipfile`, each
member's ``.npy`` header (dtype, shape) is checked against the metadata and the member's
size before its data are read (no allocation a file can choose beyond
:data:`~cdpr.workspace.grid.MAX_IN_MEMORY_BYTES`), the metadata JSON is refused past
:data:`MAX_JSON_DEPTH` levels; a store's arrays are checked against its grid (shape, dtype,
chunk size) and every chunk must be a file (a missing chunk is an error, not a fill value);
a chunk that does not decode is a ``ValueError`` when it is read.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import stat
import zipfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from numpy.typing import NDArray

from .._files import MAX_FILE_BYTES, atomic_path, check_regular_file, json_depth_over, short_repr
from .conditions import CONDITION_NAMES, METRIC_NAMES
from .grid import MAX_IN_MEMORY_BYTES, Grid

__all__ = ["WorkspaceResult", "load", "open_store", "FORMAT", "VERSION", "MAX_JSON_DEPTH", "MAX_STORE_CHUNKS"]

FORMAT = "cdpr-workspace"
VERSION = 1
#: deepest nesting of lists and objects the metadata JSON may have
MAX_JSON_DEPTH = 64
#: most chunks one array of a Zarr store may have (each is checked to be a file when loaded)
MAX_STORE_CHUNKS = 10_000_000
#: values read per block when a stored array is scanned (count, summary)
_BLOCK = 1 << 20


def _meta(robot: Any, grid: Grid | None, spec: Any, total: int) -> dict[str, Any]:
    from ..robot_file import robot_to_dict

    return {"format": FORMAT, "version": VERSION, "robot": _jsonable(robot_to_dict(robot)),
            "grid": None if grid is None else grid.to_dict(), "n": int(total),
            "conditions": list(spec.conditions), "metrics": list(spec.metrics), "parameters": spec.parameters()}


def _jsonable(x: Any) -> Any:
    return json.loads(json.dumps(x, default=lambda v: v.tolist() if hasattr(v, "tolist") else str(v)))


def _chunked(a: Any, size: int = _BLOCK) -> Iterator[NDArray]:
    """The values of a 1-D array (in memory or stored) in blocks of about ``size``, aligned
    to the store's chunks."""
    chunks = getattr(a, "chunks", None)
    if chunks and isinstance(chunks[0], int) and chunks[0] > 0:
        size = max(1, size // chunks[0]) * chunks[0]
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
        self._check_whole(self.robot.dof)
        if self.total_orientation:
            return self.grid.positions()
        return self.grid.poses(0, len(self.grid), self.robot.motion)

    @property
    def positions(self) -> NDArray[np.float64]:
        """Positions (N, d) m."""
        if self.grid is not None:
            self._check_whole(self.grid.dim)
            return self.grid.positions()
        return self.poses[:, : self.robot.motion.dim]

    def _check_whole(self, columns: int) -> None:
        need = len(self) * columns * 8
        if need > MAX_IN_MEMORY_BYTES:
            raise ValueError(f"{self.source or 'result'}: its {len(self)} poses ({need / 2**30:.3g} GiB) are more than "
                             f"MAX_IN_MEMORY_BYTES = {MAX_IN_MEMORY_BYTES / 2**30:g} GiB to build whole; "
                             "use grid.positions(start, stop) by chunks")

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
            c = self.count(n)  # one pass over a stored mask's chunks, not one per quantity
            row: dict[str, Any] = {"poses": len(self), "count": c, "fraction": c / len(self) if len(self) else 0.0,
                                   "time_s": self.times.get(n)}
            par = self.parameters.get(n)
            if isinstance(par, dict) and isinstance(par.get("method"), str):
                row["method"] = par["method"]
            if self.grid is not None:
                row["volume"] = c * self.grid.cell
                row["volume_unit"] = "m^2" if self.grid.dim == 2 or 1 in self.grid.shape else "m^3"
            out[n] = row
        for n, v in self.metrics.items():
            finite, lo, hi = 0, math.inf, -math.inf
            for block in _chunked(v):
                fin = block[np.isfinite(block)]
                if fin.size:
                    finite += int(fin.size)
                    lo, hi = min(lo, float(fin.min())), max(hi, float(fin.max()))
            out[n] = {"poses": len(self), "finite": finite, "min": lo if finite else None,
                      "max": hi if finite else None, "time_s": self.times.get(n)}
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
    if not isinstance(times, dict) or not all(isinstance(k, str) and (t is None or (
            isinstance(t, (int, float)) and not isinstance(t, bool))) for k, t in times.items()):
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


def _regular_file(path: Path, what: str) -> os.stat_result:
    """``os.stat`` of ``path``, refused unless a regular file (:func:`cdpr._files.check_regular_file`:
    a FIFO would block ``open`` for ever)."""
    return os.stat(check_regular_file(path, what))


_JSON_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def _json_depth(text: str) -> int:
    """The deepest nesting of lists and objects in a JSON text (strings skipped)."""
    depth = deepest = 0
    for tok in _JSON_TOKENS.finditer(text):
        c = tok.group()[0]
        if c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth -= 1
    return deepest


def _parse_meta(source: str, text: str) -> Any:
    depth = _json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise _fail(source, "meta", f"a JSON text nested at most {MAX_JSON_DEPTH} deep (MAX_JSON_DEPTH)",
                    f"deeper ({depth} levels)")
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise _fail(source, "meta", "a JSON text", str(exc)) from None


def _broken(source: str, what: str, exc: BaseException) -> ValueError:
    msg = str(exc).splitlines()[0] if str(exc).strip() else ""
    kind = type(exc).__name__ if type(exc).__module__ == "builtins" else f"{type(exc).__module__}.{type(exc).__name__}"
    return ValueError(f"{source}: {what}: {kind}{': ' + short_repr(msg, 120) if msg else ''}")


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, source: str, fld: str, dtype: Any,
                 shape: tuple[int, ...] | None, max_bytes: int) -> NDArray:
    """One ``.npy`` member: header checked (dtype ``dtype`` or, for None, any unicode text;
    shape ``shape`` or, for None, 0-d), its size against ``max_bytes`` and the member's, then
    the data read into an array of exactly that size."""
    try:
        with zf.open(info) as zfile:
            f: Any = zfile  # a ZipExtFile (readinto)
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                hdr = np.lib.format.read_array_header_1_0(f)
            elif version == (2, 0):
                hdr = np.lib.format.read_array_header_2_0(f)
            else:
                raise _fail(source, fld, ".npy format 1.0 or 2.0", f"version {version}")
            got_shape, fortran, got_dtype = hdr
            want_shape = () if shape is None else shape
            if tuple(got_shape) != want_shape:
                raise _fail(source, fld, f"shape {want_shape}", tuple(got_shape))
            if shape is None:
                if got_dtype.kind != "U" or got_dtype.byteorder == ">":
                    raise _fail(source, fld, "a text", str(got_dtype))
            elif got_dtype != np.dtype(dtype) or got_dtype.byteorder == ">":
                raise _fail(source, fld, str(np.dtype(dtype)), str(got_dtype))
            count = math.prod(want_shape)
            nbytes = count * got_dtype.itemsize
            if nbytes > max_bytes:
                raise _fail(source, fld, f"at most {max_bytes} bytes", f"{nbytes} bytes")
            if info.file_size != f.tell() + nbytes:
                raise _fail(source, fld, f"{f.tell() + nbytes} bytes (header and data)",
                            f"a member of {info.file_size} bytes")
            buf = np.empty(nbytes, dtype=np.uint8)
            view, done = buf.data, 0
            while done < nbytes:
                k = f.readinto(view[done:])
                if not k:
                    raise _fail(source, fld, f"{nbytes} bytes of data", f"{done} (truncated)")
                done += k
            if f.read(1):  # also makes zipfile check the CRC
                raise _fail(source, fld, f"{nbytes} bytes of data", "more")
    except ValueError as exc:
        if str(exc).startswith(source):
            raise
        raise _broken(source, f"member {fld!r} unreadable", exc) from None
    except Exception as exc:  # zipfile, zlib, bz2, lzma raise many types on a corrupt member
        raise _broken(source, f"member {fld!r} unreadable", exc) from None
    if got_dtype == np.bool_ and nbytes and int(buf.max()) > 1:
        raise _fail(source, fld, "booleans (bytes 0 or 1)", f"byte value {int(buf.max())}")
    a = buf.view(got_dtype)
    return a.reshape(want_shape, order="F" if fortran else "C")


def load(path: str | os.PathLike) -> WorkspaceResult:
    """Read a result written by :meth:`WorkspaceResult.save` (``.npz``) or a store written by
    ``evaluate(..., out=...)`` (``.zarr``), checked field by field.  Any corrupt, tampered or
    oversized file is one ``ValueError`` naming the file and what is wrong."""
    p = Path(path)
    if p.suffix == ".zarr" or (p.is_dir() and (p / "zarr.json").exists()):
        return open_store(p)
    src = str(p)
    _regular_file(p, "workspace result (.npz)")
    try:
        zf = zipfile.ZipFile(p)
    except Exception as exc:  # BadZipFile, OSError, EOFError, struct and overflow errors
        raise _broken(src, "not a readable workspace result (.npz)", exc) from None
    with zf:
        try:
            infos = zf.infolist()
        except Exception as exc:  # pragma: no cover - infolist is a list already read
            raise _broken(src, "not a readable workspace result (.npz)", exc) from None
        members: dict[str, zipfile.ZipInfo] = {}
        for info in infos:
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if name in members:
                raise ValueError(f"{src}: member {short_repr(name)} appears twice")
            members[name] = info
        if "meta" not in members:
            raise _fail(src, "meta", "a JSON text (missing)")
        raw = _read_member(zf, members["meta"], src, "meta", None, None, 4 * MAX_FILE_BYTES)
        meta = _parse_meta(src, str(raw[()]))
        robot, grid, n, conds, mets, params, times, wall = _check_meta(meta, src)
        expected = {"meta"} | {f"mask:{c}" for c in conds} | {f"metric:{m}" for m in mets}
        if grid is None:
            expected.add("poses")
        extra = sorted(set(members) - expected)
        if extra:
            raise ValueError(f"{src}: unexpected member {short_repr(extra[0])} (the metadata names "
                             f"{', '.join(sorted(expected))})")
        per_position = len(conds) + 8 * len(mets) + (8 * robot.dof if grid is None else 0)
        if n * per_position > MAX_IN_MEMORY_BYTES:
            raise _fail(src, "n", f"a result of at most MAX_IN_MEMORY_BYTES = {MAX_IN_MEMORY_BYTES} bytes "
                        f"in memory ({per_position} bytes per pose)", n)

        def member(fld: str, dtype: Any, shape: tuple[int, ...]) -> NDArray:
            if fld not in members:
                raise _fail(src, fld, f"an array of shape {shape} (missing)")
            return _read_member(zf, members[fld], src, fld, dtype, shape, MAX_IN_MEMORY_BYTES)

        poses = None
        if grid is None:
            poses = member("poses", np.float64, (n, robot.dof))
            if not np.all(np.isfinite(poses)):
                raise _fail(src, "poses", f"an ({n}, {robot.dof}) array of finite float64", "non-finite values")
        masks = {c: member(f"mask:{c}", np.bool_, (n,)) for c in conds}
        metrics = {m: member(f"metric:{m}", np.float64, (n,)) for m in mets}
    return WorkspaceResult(robot, grid, poses, masks, metrics, params, times, wall, source=src)


class StoredArray:
    """A 1-D array of a Zarr store, read by slices or coordinates; a chunk that does not
    decode is a ``ValueError`` naming the store and the field.  Read whole (``np.asarray``)
    only within :data:`~cdpr.workspace.grid.MAX_IN_MEMORY_BYTES`."""

    def __init__(self, array: Any, source: str, fld: str) -> None:
        self._array = array
        self.source = source
        self.field = fld
        self.shape: tuple[int, ...] = tuple(array.shape)
        self.dtype = np.dtype(array.dtype)
        self.chunks: tuple[int, ...] = tuple(array.chunks)

    def __len__(self) -> int:
        return self.shape[0]

    def _read(self, how: Any, key: Any) -> NDArray:
        try:
            return np.asarray(how(key))
        except Exception as exc:  # codecs raise RuntimeError, ValueError, ...; a chunk turned into a folder OSError
            raise _broken(self.source, f"field '{self.field}': a chunk cannot be read", exc) from None

    def __getitem__(self, key: Any) -> NDArray:
        return self._read(self._array.__getitem__, key)

    def get_coordinate_selection(self, index: Any) -> NDArray:
        """The values at the flat indices ``index`` (reads only the chunks holding them)."""
        return self._read(self._array.get_coordinate_selection, np.asarray(index, dtype=np.int64))

    def __array__(self, dtype: Any = None, copy: Any = None) -> NDArray:
        nbytes = self.shape[0] * self.dtype.itemsize
        if nbytes > MAX_IN_MEMORY_BYTES:
            raise ValueError(f"{self.source}: field '{self.field}': {self.shape[0]} values "
                             f"({nbytes / 2**30:.3g} GiB) are more than MAX_IN_MEMORY_BYTES = "
                             f"{MAX_IN_MEMORY_BYTES / 2**30:g} GiB to read whole; read it by slices")
        a = self[:]
        return a if dtype is None else a.astype(dtype)


def _check_store_array(src: str, root: Path, g: Any, fld: str, n: int, kind: str) -> StoredArray:
    """The array ``fld`` of the store: a 1-D array of ``n`` values of its kind in chunks of at
    least one value, at most :data:`MAX_STORE_CHUNKS` of them, every one a regular file."""
    import zarr

    md = root / fld / "zarr.json"
    try:
        if md.exists() and _regular_file(md, "array metadata").st_size > MAX_FILE_BYTES:
            raise ValueError(f"{md}: the array metadata has more than {MAX_FILE_BYTES} bytes")
        a = g.get(fld)
    except ValueError as exc:
        if str(exc).startswith(str(md)) or str(exc).startswith(src):
            raise
        raise _broken(src, f"field '{fld}': not a readable array", exc) from None
    except Exception as exc:  # zarr raises many types on broken metadata (ZeroDivisionError for a 0 chunk)
        raise _broken(src, f"field '{fld}': not a readable array", exc) from None
    if a is not None and not isinstance(a, zarr.Array):
        raise _fail(src, fld, "an array", type(a).__name__)
    _check_array(src, fld, a, n, kind)
    assert a is not None
    try:
        chunks = tuple(int(c) for c in a.chunks)
        shards = getattr(a, "shards", None)
    except Exception as exc:
        raise _broken(src, f"field '{fld}': no readable chunk shape", exc) from None
    if len(chunks) != 1 or chunks[0] < 1 or shards is not None:
        raise _fail(src, fld, "chunks of at least one value (unsharded)", chunks)
    count = -(-n // chunks[0])
    if count > MAX_STORE_CHUNKS:
        raise _fail(src, fld, f"at most MAX_STORE_CHUNKS = {MAX_STORE_CHUNKS} chunks",
                    f"{count} chunks of {chunks[0]}")
    for k in range(count):
        key = a.metadata.encode_chunk_key((k,))
        chunk = root / fld / key
        try:
            st = os.stat(chunk)
        except OSError:
            raise _fail(src, fld, f"all {count} chunks written", f"chunk {k} ({fld}/{key}) missing") from None
        if not stat.S_ISREG(st.st_mode):
            raise _fail(src, fld, f"all {count} chunks written", f"chunk {k} ({fld}/{key}) not a regular file")
    return StoredArray(a, src, fld)


def open_store(path: Path) -> WorkspaceResult:
    """A result backed by a Zarr store (masks and metrics stay on disk, read by chunks),
    checked against its grid; every chunk must be there."""
    try:
        import zarr
    except ImportError:  # pragma: no cover - the optional extra
        raise ValueError("reading a .zarr store needs zarr: pip install 'cdpr[distributed]'") from None
    src = str(path)
    if not path.is_dir():
        raise ValueError(f"{src}: not a readable Zarr store (no such folder)")
    top = path / "zarr.json"
    if top.exists():
        st = _regular_file(top, "store metadata")
        if st.st_size > MAX_FILE_BYTES:
            raise ValueError(f"{top}: the store metadata has {st.st_size} bytes, more than {MAX_FILE_BYTES}")
    try:
        g = zarr.open_group(src, mode="r")
        raw: Any = g.attrs.get("cdpr_workspace")
        times_raw, wall_raw = g.attrs.get("times", {}), g.attrs.get("wall_time", 0.0)
    except Exception as exc:  # zarr raises several types for a missing or broken store
        raise _broken(src, "not a readable Zarr store", exc) from None
    meta = dict(raw) if isinstance(raw, dict) else {}
    if not meta:
        raise _fail(src, "cdpr_workspace", "the workspace attributes (missing)")
    meta["times"] = times_raw
    meta["wall_time"] = wall_raw
    if json_depth_over(meta, MAX_JSON_DEPTH):
        raise _fail(src, "cdpr_workspace", f"attributes nested at most {MAX_JSON_DEPTH} deep (MAX_JSON_DEPTH)",
                    "deeper")
    robot, grid, n, conds, mets, params, times, wall = _check_meta(meta, src)
    if grid is None:
        raise _fail(src, "grid", "a grid (stores hold grid results)")
    masks = {c: _check_store_array(src, path, g, f"masks/{c}", n, "bool") for c in conds}
    metrics = {m: _check_store_array(src, path, g, f"metrics/{m}", n, "float") for m in mets}
    return WorkspaceResult(robot, grid, None, masks, metrics, params, times, wall, source=src)
