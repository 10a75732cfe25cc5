"""The record of a simulation run: arrays, metrics, plots, saving and loading.

Saved as ``<name>.csv`` (one row per control step) and ``<name>.json`` (metadata with a
manifest of the CSV: SHA-256, rows, columns), both written in full to temporary files and
then renamed into place together; :meth:`SimulationResult.load` checks the pair whole.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._files import atomic_write_files, check_output_name, short_repr

__all__ = ["SimulationResult"]

_COORDS = {"2T": ["x", "y"], "1R2T": ["x", "y", "phi"], "3T": ["x", "y", "z"],
           "3R3T": ["x", "y", "z", "rx", "ry", "rz"]}


@dataclass
class SimulationResult:
    """A co-simulation log, one row per control step (k steps, m coordinates, n cables).

    ``time`` (k,) s; ``pose``, ``reference``, ``error`` (= reference - pose, rotations as
    rotation vectors), ``twist`` (k, m); ``commanded`` and ``actual`` tensions (k, n) N
    (actual: in the plant at the start of the step, under the previous command); ``slack``
    (k, n) bool; ``lam_min``, ``lam_max`` (k,) eigenvalue extremes of ``sym(K)`` at the
    commanded tensions; ``status`` (k,) tension-solver status per step (0 = optimal);
    ``messages`` {step: solver message} for failed steps; ``completed``: False when the
    plant diverged, with ``message`` saying why (the log is kept up to that point).
    """

    motion: str
    cable_names: list[str]
    time: NDArray[np.float64]
    pose: NDArray[np.float64]
    reference: NDArray[np.float64]
    error: NDArray[np.float64]
    twist: NDArray[np.float64]
    commanded: NDArray[np.float64]
    actual: NDArray[np.float64]
    slack: NDArray[np.bool_]
    lam_min: NDArray[np.float64]
    lam_max: NDArray[np.float64]
    status: NDArray[np.int64]
    messages: dict[int, str] = field(default_factory=dict)
    completed: bool = True
    message: str = "completed"
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def coordinate_names(self) -> list[str]:
        return _COORDS[self.motion]

    @property
    def position_error(self) -> NDArray[np.float64]:
        """Euclidean position error (k,) m."""
        d = 2 if self.motion in ("2T", "1R2T") else 3
        return np.linalg.norm(self.error[:, :d], axis=1)

    @property
    def solver_failures(self) -> int:
        return int(np.sum(self.status != 0))

    def window(self, start: float = -np.inf, end: float = np.inf) -> NDArray[np.bool_]:
        """Mask of the steps with ``start <= t <= end``."""
        return (self.time >= start - 1e-12) & (self.time <= end + 1e-12)

    # --- files -----------------------------------------------------------------
    def _columns(self) -> tuple[list[str], NDArray]:
        cols = _column_names(self.motion, len(self.cable_names))
        data = np.column_stack([self.time, self.pose, self.reference, self.commanded, self.error, self.twist,
                                self.actual, self.slack.astype(float), self.lam_min, self.lam_max,
                                self.status.astype(float)])
        return cols, data

    def save(self, folder: str | Path, name: str) -> tuple[Path, Path]:
        """Write ``<name>.csv`` and ``<name>.json`` into ``folder`` as one commit.

        ``name`` must be a plain file name (``ValueError`` otherwise: no ``..``, no path
        separators).  Both texts are built first (an unserialisable metadata value raises
        ``TypeError`` before anything is written), then written to temporary files in
        ``folder`` and renamed into place, CSV first.  The JSON carries a manifest of the
        CSV (SHA-256, row count, columns) that :meth:`load` checks, so a save interrupted
        between the two renames leaves a pair that :meth:`load` refuses, never new rows
        read with old metadata.  Files get the ordinary mode ``0o666 & ~umask``.
        """
        check_output_name(name)
        folder = Path(folder)
        cols, data = self._columns()
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        w.writerows([repr(v) for v in row] for row in data.tolist())  # shortest round-trip text
        csv_bytes = buf.getvalue().encode("utf-8")
        meta = {"format": _FORMAT, "version": _VERSION, "motion": self.motion, "cable_names": list(self.cable_names),
                "completed": bool(self.completed), "message": self.message,
                "messages": {str(k): v for k, v in self.messages.items()}, "metadata": self.metadata,
                "csv": {"file": f"{name}.csv", "sha256": hashlib.sha256(csv_bytes).hexdigest(),
                        "rows": int(data.shape[0]), "columns": cols}}
        json_text = json.dumps(meta, indent=2, default=_json_default)
        csv_path, json_path = folder / f"{name}.csv", folder / f"{name}.json"
        atomic_write_files({csv_path: csv_bytes, json_path: json_text})
        return csv_path, json_path

    @classmethod
    def load(cls, folder: str | Path, name: str) -> "SimulationResult":
        """Read a result written by :meth:`save`, checking it whole.

        ``ValueError`` naming the file and the fault for: a missing file, JSON that does
        not parse or lacks a field, a CSV whose SHA-256 or row count differs from the
        manifest (truncated, changed, or an interrupted save), missing or unexpected
        columns, rows with the wrong number of cells and cells that are not numbers.
        """
        check_output_name(name)
        folder = Path(folder)
        json_path, csv_path = folder / f"{name}.json", folder / f"{name}.csv"
        meta = _read_meta(json_path)
        try:
            raw = csv_path.read_bytes()
        except FileNotFoundError:
            raise ValueError(f"{csv_path}: no such result file (the rows of {json_path.name})") from None
        except OSError as exc:
            raise ValueError(f"{csv_path}: cannot read the result ({exc.strerror or exc})") from None
        manifest = meta["csv"]
        if hashlib.sha256(raw).hexdigest() != manifest["sha256"]:
            raise ValueError(f"{csv_path}: does not match its metadata {json_path.name} (SHA-256 differs): "
                             "the file was truncated or changed, or a save was interrupted")
        data = _parse_rows(csv_path, raw, _column_names(meta["motion"], len(meta["cable_names"])), manifest)
        col = {h: i for i, h in enumerate(manifest["columns"])}
        names = _COORDS[meta["motion"]]
        n = len(meta["cable_names"])

        def pick(keys: list[str]) -> NDArray[np.float64]:
            return data[:, [col[k] for k in keys]]

        slack = pick([f"slack{i + 1}" for i in range(n)])
        status = data[:, col["status"]]
        if not np.all((slack == 0) | (slack == 1)):
            raise ValueError(f"{csv_path}: slack columns must hold 0 or 1")
        if not np.all(np.isfinite(status) & (status == np.round(status))):
            raise ValueError(f"{csv_path}: the status column must hold integers")
        return cls(
            motion=meta["motion"], cable_names=meta["cable_names"], time=data[:, col["t"]],
            pose=pick(names), reference=pick([f"{c}_ref" for c in names]), error=pick([f"e_{c}" for c in names]),
            twist=pick([f"v_{c}" for c in names]), commanded=pick([f"t{i + 1}" for i in range(n)]),
            actual=pick([f"t{i + 1}_actual" for i in range(n)]), slack=slack.astype(bool),
            lam_min=data[:, col["lam_min"]], lam_max=data[:, col["lam_max"]], status=status.astype(np.int64),
            messages={int(k): v for k, v in meta["messages"].items()}, completed=meta["completed"],
            message=meta["message"], metadata=meta["metadata"],
        )

    def plot(self, title: str | None = None, stiffness: bool = True):
        """A figure with the paper's panels: path, errors, tensions and (optionally) eigenvalues."""
        from ..plotting import plot_result

        return plot_result(self, title=title, stiffness=stiffness)

    def animate(self, path: str | Path, robot: Any = None, **options: Any) -> Any:
        """Write an ``.mp4`` or ``.gif`` animation of the run (:func:`cdpr.animation.animate_result`).

        ``robot``: the robot it ran on (default: the shipped case named in the metadata);
        ``options``: ``fps``, ``speed``, ``width``, ``height``, ``tensions``, ``title``.
        Returns the :class:`~cdpr.animation.AnimationInfo`.
        """
        from ..animation import animate_result

        return animate_result(self, path, robot, **options)


_FORMAT = "cdpr simulation result"
_VERSION = 1


def _column_names(motion: str, n: int) -> list[str]:
    """The CSV columns of a result of ``motion`` with ``n`` cables, in order."""
    names = _COORDS[motion]
    return (["t"] + names + [f"{c}_ref" for c in names] + [f"t{i + 1}" for i in range(n)]
            + [f"e_{c}" for c in names] + [f"v_{c}" for c in names]
            + [f"t{i + 1}_actual" for i in range(n)] + [f"slack{i + 1}" for i in range(n)]
            + ["lam_min", "lam_max", "status"])


def _json_default(value: Any) -> Any:
    """JSON for NumPy values in metadata; anything else is a ``TypeError`` naming its type."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"metadata value of type {type(value).__name__} is not JSON serialisable: {short_repr(value)}")


def _read_meta(path: Path) -> dict[str, Any]:
    """The JSON metadata of a result, every field checked; ``ValueError`` naming ``path`` and the field."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such result metadata file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the result metadata ({short_repr(str(exc), 120)})") from None
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise ValueError(f"{path}: not valid JSON (nested too deeply)") from None

    def bad(field: str, expected: str) -> ValueError:
        got = short_repr(meta.get(field)) if isinstance(meta, dict) and field in meta else "nothing"
        return ValueError(f"{path}: field '{field}': expected {expected}; got {got}")

    if not isinstance(meta, dict):
        raise ValueError(f"{path}: expected a JSON object of result metadata; got {short_repr(meta)}")
    if meta.get("format") != _FORMAT or "csv" not in meta:
        raise bad("format", f"{_FORMAT!r} with a checksum manifest (a file written by SimulationResult.save)")
    if meta.get("version") != _VERSION:
        raise bad("version", f"{_VERSION}")
    if meta.get("motion") not in _COORDS:
        raise bad("motion", f"one of {', '.join(_COORDS)}")
    names = meta.get("cable_names")
    if not isinstance(names, list) or not names or not all(isinstance(c, str) for c in names):
        raise bad("cable_names", "a non-empty list of strings")
    if not isinstance(meta.get("completed"), bool):
        raise bad("completed", "true or false")
    if not isinstance(meta.get("message"), str):
        raise bad("message", "a string")
    msgs = meta.get("messages")
    if not isinstance(msgs, dict) or not all(isinstance(v, str) and k.lstrip("-").isdigit() for k, v in msgs.items()):
        raise bad("messages", "a mapping of step numbers to strings")
    if not isinstance(meta.get("metadata"), dict):
        raise bad("metadata", "a mapping")
    man = meta["csv"]
    if (not isinstance(man, dict) or not isinstance(man.get("sha256"), str)
            or not isinstance(man.get("rows"), int) or isinstance(man.get("rows"), bool) or man["rows"] < 0
            or not isinstance(man.get("columns"), list) or not all(isinstance(c, str) for c in man["columns"])):
        raise bad("csv", "a manifest with 'sha256' (text), 'rows' (an integer >= 0) and 'columns' (a list of names)")
    return meta


def _parse_rows(path: Path, raw: bytes, expected: list[str], manifest: dict[str, Any]) -> NDArray[np.float64]:
    """The numbers of a result CSV (k, columns); ``ValueError`` naming ``path``, row and column."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text file (not UTF-8 at byte {exc.start})") from None
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ValueError(f"{path}: not a valid CSV file ({exc})") from None
    if not rows:
        raise ValueError(f"{path}: empty: no header row")
    header = rows[0]
    if header != expected or manifest["columns"] != expected:
        missing = [c for c in expected if c not in header]
        extra = [c for c in header if c not in expected]
        detail = (f"missing {short_repr(missing)}" if missing else "") + (
            f"{'; ' if missing else ''}unexpected {short_repr(extra)}" if extra else "")
        raise ValueError(f"{path}: the columns are not those of a {len(expected)}-column result "
                         f"({detail or 'in another order'})")
    body = rows[1:]
    width = len(header)
    for i, row in enumerate(body, start=1):
        if len(row) != width:
            raise ValueError(f"{path}: data row {i} has {len(row)} cells, expected {width}")
    if len(body) != manifest["rows"]:
        raise ValueError(f"{path}: has {len(body)} data rows; its metadata says {manifest['rows']}")
    try:
        return np.array(body, dtype=float).reshape(len(body), width)
    except ValueError:
        pass
    out = np.empty((len(body), width))
    for i, row in enumerate(body, start=1):  # the slow way: Python's float, naming the bad cell
        for j, cell in enumerate(row):
            try:
                out[i - 1, j] = float(cell)
            except ValueError:
                raise ValueError(f"{path}: data row {i}, column '{header[j]}': {short_repr(cell)} is not a number") \
                    from None
    return out
