"""The record of a simulation run: arrays, metrics, plots, saving and loading.

Saved as ``<name>.csv`` (one row per control step) and ``<name>.json`` (metadata), each
written to a temporary name and renamed, so an interrupted run leaves no partial file.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..robot_file import atomic_write_text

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
        names = self.coordinate_names
        n = len(self.cable_names)
        cols = (["t"] + names + [f"{c}_ref" for c in names] + [f"t{i + 1}" for i in range(n)]
                + [f"e_{c}" for c in names] + [f"v_{c}" for c in names]
                + [f"t{i + 1}_actual" for i in range(n)] + [f"slack{i + 1}" for i in range(n)]
                + ["lam_min", "lam_max", "status"])
        data = np.column_stack([self.time, self.pose, self.reference, self.commanded, self.error, self.twist,
                                self.actual, self.slack.astype(float), self.lam_min, self.lam_max,
                                self.status.astype(float)])
        return cols, data

    def save(self, folder: str | Path, name: str) -> tuple[Path, Path]:
        """Write ``<name>.csv`` and ``<name>.json`` into ``folder`` atomically."""
        folder = Path(folder)
        cols, data = self._columns()
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for row in data:
            w.writerow([repr(float(v)) for v in row])
        meta = {"motion": self.motion, "cable_names": self.cable_names, "completed": self.completed,
                "message": self.message, "messages": {str(k): v for k, v in self.messages.items()},
                "metadata": self.metadata}
        csv_path, json_path = folder / f"{name}.csv", folder / f"{name}.json"
        atomic_write_text(csv_path, buf.getvalue())
        atomic_write_text(json_path, json.dumps(meta, indent=2, default=float))
        return csv_path, json_path

    @classmethod
    def load(cls, folder: str | Path, name: str) -> "SimulationResult":
        """Read a result written by :meth:`save`."""
        folder = Path(folder)
        meta = json.loads((folder / f"{name}.json").read_text())
        with open(folder / f"{name}.csv", newline="") as fh:
            rows = list(csv.reader(fh))
        header, data = rows[0], np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
        col = {h: i for i, h in enumerate(header)}
        names = _COORDS[meta["motion"]]
        n = len(meta["cable_names"])

        def pick(keys):
            return data[:, [col[k] for k in keys]]

        return cls(
            motion=meta["motion"], cable_names=meta["cable_names"], time=data[:, col["t"]],
            pose=pick(names), reference=pick([f"{c}_ref" for c in names]), error=pick([f"e_{c}" for c in names]),
            twist=pick([f"v_{c}" for c in names]), commanded=pick([f"t{i + 1}" for i in range(n)]),
            actual=pick([f"t{i + 1}_actual" for i in range(n)]),
            slack=pick([f"slack{i + 1}" for i in range(n)]).astype(bool),
            lam_min=data[:, col["lam_min"]], lam_max=data[:, col["lam_max"]],
            status=data[:, col["status"]].astype(np.int64),
            messages={int(k): v for k, v in meta["messages"].items()}, completed=meta["completed"],
            message=meta["message"], metadata=meta["metadata"],
        )

    def plot(self, title: str | None = None, stiffness: bool = True):
        """A figure with the paper's panels: path, errors, tensions and (optionally) eigenvalues."""
        from ..plotting import plot_result

        return plot_result(self, title=title, stiffness=stiffness)
