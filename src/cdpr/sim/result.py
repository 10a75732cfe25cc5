"""The record of a simulation run: arrays, metrics, plots, saving and loading.

Saved as ``<name>.csv`` (one row per control step), ``<name>.json`` (metadata with a
manifest of the CSV: SHA-256, rows, columns) and, when the result knows its robot,
``<name>.robot.yaml`` (the robot file, its SHA-256 in the manifest too) and, when the plant
ran a robot of its own (a case's ``plant.robot``), ``<name>.plant-robot.yaml`` (likewise).
A run under encoder sensing (docs/sensing.md) has the estimate's columns after the others
(``<c>_est``, ``v_<c>_est``, ``fk_status``) and ``"estimated": true`` in the JSON; a run of
``torque`` winches (docs/winches.md) the winches' columns after those (``theta<i>``,
``omega<i>``, ``tau<i>``, ``tau<i>_applied``) and ``"winches": true``.
The robot files are written first, then the CSV and the JSON are written in full to temporary
files and renamed into place together; :meth:`SimulationResult.load` checks the set whole.

What :meth:`SimulationResult.load` refuses, with a ``ValueError`` naming the file and the
fault, before anything large is allocated: a file that is not a regular file (a FIFO, a
device: refused without opening it for reading, so nothing blocks), metadata over
:data:`MAX_METADATA_BYTES` or nested deeper than :data:`MAX_JSON_DEPTH`, a CSV over
:data:`MAX_RESULT_BYTES` or claiming more than :data:`MAX_RESULT_ROWS` rows, and any number
the format does not allow: every column must be finite (``lam_min`` and ``lam_max`` may be
NaN, for a step without stiffness, and the commanded tensions ``t1`` .. ``tn``, for a step
whose applied command the controller did not send: a plant's safe command), ``t`` strictly
increasing, ``slack`` 0 or 1, ``status`` an integer.  The CSV is read twice in blocks
(checksum, then parse), so memory is the result's arrays plus one block.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._files import (
    MAX_FILE_BYTES,
    atomic_write_files,
    check_output_name,
    check_regular_file,
    json_depth_over,
    megabytes,
    open_regular_file,
    read_bytes_limited,
    short_repr,
)
from .events import EVENT_KINDS

if TYPE_CHECKING:
    from ..robot import CableRobot

__all__ = ["SimulationResult", "find_results", "MAX_RESULT_ROWS", "MAX_RESULT_BYTES", "MAX_METADATA_BYTES",
           "MAX_JSON_DEPTH", "MAX_SAVED_MESSAGES"]

#: ``save``'s name when none is given (None is refused like any other name that is not text)
_DEFAULT_NAME: Any = object()

_COORDS = {"2T": ["x", "y"], "1R2T": ["x", "y", "phi"], "3T": ["x", "y", "z"],
           "3R3T": ["x", "y", "z", "rx", "ry", "rz"]}

#: most rows (control steps) of a stored result: twice the most a run may have (``cdpr.cases.MAX_CONTROL_STEPS``)
MAX_RESULT_ROWS = 2_000_000
#: largest result CSV read (bytes)
MAX_RESULT_BYTES = 2 * 1024**3
#: largest result metadata (JSON) read or written (bytes)
MAX_METADATA_BYTES = 16 * 1024 * 1024
#: deepest nesting of arrays and objects in the metadata (a result's own is 4 levels deep)
MAX_JSON_DEPTH = 32
#: failure messages kept in a saved result (the first ones; every step keeps its status code)
MAX_SAVED_MESSAGES = 10_000
#: bytes of the CSV parsed at a time
_BLOCK_BYTES = 1 << 20


@dataclass
class SimulationResult:
    """A co-simulation log, one row per control step (k steps, m coordinates, n cables).

    ``time`` (k,) s; ``pose``, ``reference``, ``error`` (= reference - pose, rotations as
    rotation vectors), ``twist`` (k, m); ``commanded`` and ``actual`` tensions (k, n) N
    (actual: in the plant at the start of the step, under the previous command); ``slack``
    (k, n) bool (the plant's tension is zero: a broken cable is slack too, see
    :attr:`broken`); ``lam_min``, ``lam_max`` (k,) eigenvalue extremes of ``sym(K)`` at the
    commanded tensions (NaN for a step without stiffness); ``status`` (k,) tension-solver
    status per step (0 = optimal); ``messages`` {step: solver message} for failed steps;
    ``completed``: False when the plant diverged, with ``message`` saying why (the log is
    kept up to that point).  ``robot``: the :class:`~cdpr.CableRobot` it ran on, the
    controller's model (None when not known, e.g. a result saved without one);
    ``plant_robot``: the plant's robot when it is another (the real robot of a case's
    ``plant.robot``, e.g. with pulleys the controller does not model: ``pose`` and ``actual``
    come from it, ``commanded``, ``lam_min`` and ``lam_max`` from ``robot``), None when the
    plant ran ``robot`` itself.  :func:`~cdpr.sim.simulate` sets both, :meth:`save` writes them
    beside the log (``<name>.robot.yaml``, ``<name>.plant-robot.yaml``) and :meth:`load`
    reads them back.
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
    robot: "CableRobot | None" = field(default=None, repr=False, compare=False)
    plant_robot: "CableRobot | None" = field(default=None, repr=False, compare=False)
    #: under encoder sensing (docs/sensing.md): the pose and twist (k, m) the controller estimated
    #: and stepped from (``pose`` and ``twist`` are the truth), and the estimator's code per step
    #: (k,) (0: the forward kinematics' pose was taken, else its status: the pose was propagated);
    #: None under pose sensing
    estimated_pose: NDArray[np.float64] | None = None
    estimated_twist: NDArray[np.float64] | None = None
    estimation_status: NDArray[np.int64] | None = None
    #: in ``torque`` winch mode (docs/winches.md, "In the log"): each motor's angle (k, n) rad and
    #: speed (k, n) rad/s at the start of the step (motor side, positive reeling in; the angle is 0
    #: where the plant was reset), the motor torque the controller commanded at the step (k, n)
    #: N m, and the torque the drive applied at the step's start (k, n) N m: the command the plant
    #: held (a locked winch's kept torque, 0 for a broken cable) saturated at ``torque_max`` and
    #: derated by the speed limiter at that speed (:func:`cdpr.winches.motor_torque`); None in the
    #: other modes
    winch_angle: NDArray[np.float64] | None = None
    winch_speed: NDArray[np.float64] | None = None
    winch_torque: NDArray[np.float64] | None = None
    winch_torque_applied: NDArray[np.float64] | None = None

    @property
    def has_winch_log(self) -> bool:
        """Whether the log holds the winches' states (a ``torque`` winch run: :attr:`winch_angle`)."""
        return self.winch_angle is not None

    @property
    def coordinate_names(self) -> list[str]:
        return _COORDS[self.motion]

    @property
    def estimated(self) -> bool:
        """Whether the controller estimated its state (encoder sensing: :attr:`estimated_pose`)."""
        return self.estimated_pose is not None

    @property
    def estimation_error(self) -> NDArray[np.float64]:
        """The estimate's error ``estimated_pose - pose`` (k, m): m, and rad as the rotation vector
        of ``R_est R^T`` (3R3T); ``ValueError`` for a run without an estimate."""
        if self.estimated_pose is None:
            raise ValueError("this run has no estimate: the controller was handed the true pose (sensing: pose)")
        from ..control.controller import pose_errors

        return pose_errors(self.motion, self.estimated_pose, self.pose)

    @property
    def estimation_position_error(self) -> NDArray[np.float64]:
        """Euclidean position error (k,) m of the estimate (:attr:`estimation_error`)."""
        d = 2 if self.motion in ("2T", "1R2T") else 3
        return np.linalg.norm(self.estimation_error[:, :d], axis=1)

    @property
    def position_error(self) -> NDArray[np.float64]:
        """Euclidean position error (k,) m."""
        d = 2 if self.motion in ("2T", "1R2T") else 3
        return np.linalg.norm(self.error[:, :d], axis=1)

    @property
    def solver_failures(self) -> int:
        """The steps whose tension solution was not OPTIMAL (an unmet LBSC bound included)."""
        return int(np.sum(self.status != 0))

    @property
    def wrench_missed(self) -> NDArray[np.bool_]:
        """(k,) bool: the controller failed at the step (its commanded tensions do not produce
        the wrench it asked for; an unmet LBSC bound alone is not that), from the metadata's
        ``wrench_missed_steps`` (inclusive ranges of steps, written by :func:`cdpr.sim.simulate`);
        a result without them (an older file, a two-process log) counts every step whose
        status is not OPTIMAL."""
        k = len(self.time)
        ranges = (self.metadata or {}).get("wrench_missed_steps")
        if not isinstance(ranges, list):
            return np.asarray(self.status) != 0
        out = np.zeros(k, dtype=bool)
        for r in ranges:
            if (isinstance(r, list) and len(r) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in r)
                    and 0 <= r[0] <= r[1]):
                out[r[0]: r[1] + 1] = True
        return out

    @property
    def broken(self) -> NDArray[np.bool_]:
        """(k, n) bool: the cable is broken at that step (a ``cable_break`` event of the
        metadata's ``events`` at or before the step's time).  A broken cable carries no
        tension, so it is also ``slack``; ``slack & ~broken`` is the cables that went slack."""
        out = np.zeros((len(self.time), len(self.cable_names)), dtype=bool)
        t = np.asarray(self.time, dtype=float)
        tol = 1e-9 * (float(t[1] - t[0]) if len(t) > 1 else 1.0)
        for e in (self.metadata or {}).get("events") or []:
            if isinstance(e, dict) and e.get("kind") == "cable_break":
                out[:, int(e["cable"])] |= t >= float(e["time"]) - tol
        return out

    def window(self, start: float = -np.inf, end: float = np.inf) -> NDArray[np.bool_]:
        """Mask of the steps with ``start <= t <= end``."""
        return (self.time >= start - 1e-12) & (self.time <= end + 1e-12)

    # --- files -----------------------------------------------------------------
    def _columns(self) -> tuple[list[str], NDArray]:
        cols = _column_names(self.motion, len(self.cable_names), self.estimated, self.has_winch_log)
        parts = [self.time, self.pose, self.reference, self.commanded, self.error, self.twist, self.actual,
                 self.slack.astype(float), self.lam_min, self.lam_max, self.status.astype(float)]
        if self.estimated_pose is not None:
            k, m = len(self.time), len(_COORDS[self.motion])
            pose, twist, codes = self.estimated_pose, self.estimated_twist, self.estimation_status
            if (twist is None or codes is None or np.shape(pose) != (k, m) or np.shape(twist) != (k, m)
                    or np.shape(codes) != (k,)):
                raise ValueError(f"the estimate's arrays must be (k, m), (k, m) and (k,) with k = {k}, m = {m}; got "
                                 f"shapes {[None if a is None else np.shape(a) for a in (pose, twist, codes)]}")
            parts += [pose, twist, np.asarray(codes, dtype=float)]
        if self.has_winch_log:
            k, n = len(self.time), len(self.cable_names)
            arrays = [self.winch_angle, self.winch_speed, self.winch_torque, self.winch_torque_applied]
            if any(a is None or np.shape(a) != (k, n) for a in arrays):
                raise ValueError(f"the winches' arrays (winch_angle, winch_speed, winch_torque, winch_torque_applied) "
                                 f"must all be (k, n) with k = {k}, n = {n}; got shapes "
                                 f"{[None if a is None else np.shape(a) for a in arrays]}")
            parts += [np.asarray(a, dtype=float) for a in arrays]
        data = np.column_stack(parts)
        return cols, data

    def save(self, folder: str | Path, name: Any = _DEFAULT_NAME) -> tuple[Path, Path]:
        """Write ``<name>.csv``, ``<name>.json`` and (with a robot) ``<name>.robot.yaml`` into ``folder``
        (and ``<name>.plant-robot.yaml`` with a :attr:`plant_robot`).

        ``name`` (left out: the metadata's ``case``, else ``"result"``) must be a plain file
        name (``ValueError`` otherwise: no ``..``, no path separators).  Returns the paths of
        the CSV and the JSON.  Refused before anything is written: a log that :meth:`load`
        would refuse (``ValueError``: non-finite numbers, time not increasing, over the
        limits), metadata JSON cannot encode (``TypeError``) or over
        :data:`MAX_METADATA_BYTES`, a robot its file cannot describe, a plant robot that does
        not fit the log (another motion pattern or other cable names).  The robot files are
        written first (:func:`cdpr.save_robot`); then the CSV and the JSON are written to
        temporary files in ``folder`` and renamed into place, CSV first.  The JSON carries
        a manifest of the CSV and the robot files (SHA-256, row count, columns) that
        :meth:`load` checks, so a save interrupted between the renames leaves a set that
        :meth:`load` refuses, never new rows read with old metadata.  At most
        :data:`MAX_SAVED_MESSAGES` failure messages are kept (the first; the metadata's
        ``messages_omitted`` counts the others).  Files get the mode ``0o666 & ~umask``.
        """
        if name is _DEFAULT_NAME:
            case = (self.metadata or {}).get("case")
            name = case if isinstance(case, str) and case else "result"
        check_output_name(name)
        folder = Path(folder)
        cols, data = self._columns()
        _check_rows(f"result {name!r}", cols, data)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        w.writerows([repr(v) for v in row] for row in data.tolist())  # shortest round-trip text
        csv_bytes = buf.getvalue().encode("utf-8")
        steps = sorted(self.messages)
        kept = {str(k): self.messages[k] for k in steps[:MAX_SAVED_MESSAGES]}
        meta: dict[str, Any] = {
            "format": _FORMAT, "version": _VERSION, "motion": self.motion, "cable_names": list(self.cable_names),
            "completed": bool(self.completed), "message": self.message, "messages": kept, "estimated": self.estimated,
            "winches": self.has_winch_log,
            "metadata": self.metadata,
            "csv": {"file": f"{name}.csv", "sha256": hashlib.sha256(csv_bytes).hexdigest(),
                    "rows": int(data.shape[0]), "columns": cols}}
        if len(steps) > MAX_SAVED_MESSAGES:
            meta["messages_omitted"] = len(steps) - MAX_SAVED_MESSAGES
        csv_path, json_path = folder / f"{name}.csv", folder / f"{name}.json"
        from ..robot_file import dump_robot, save_robot

        robots = {}  # manifest key -> (robot, path), written before the CSV and the JSON
        for key, suffix, robot in (("robot", ROBOT_SUFFIX, self.robot),
                                   ("plant_robot", PLANT_ROBOT_SUFFIX, self.plant_robot)):
            if robot is None:
                continue
            if key == "plant_robot" and (robot.motion.name != self.motion
                                         or list(robot.cable_names) != list(self.cable_names)):
                raise ValueError(f"result {name!r}: the plant robot ({robot.motion.name}, cables "
                                 f"{short_repr(list(robot.cable_names))}) does not fit the log ({self.motion}, "
                                 f"cables {short_repr(list(self.cable_names))}); not written")
            path = folder / f"{name}{suffix}"
            # the checksum of the text save_robot writes (UTF-8), known before anything is written
            meta[key] = {"file": path.name, "sha256": hashlib.sha256(dump_robot(robot).encode("utf-8")).hexdigest()}
            robots[key] = (robot, path)
        json_text = json.dumps(meta, indent=2, default=_json_default)  # a TypeError before anything is written
        if len(json_text) > MAX_METADATA_BYTES:
            raise ValueError(f"{json_path}: the metadata would be over the limit of "
                             f"{megabytes(MAX_METADATA_BYTES)}; not written")
        for robot, path in robots.values():
            save_robot(robot, path)
        atomic_write_files({csv_path: csv_bytes, json_path: json_text})
        return csv_path, json_path

    @classmethod
    def load(cls, folder: str | Path, name: str | None = None) -> "SimulationResult":
        """Read a result written by :meth:`save`, checking it whole (see the module docstring).

        ``name`` None: the one result in ``folder`` (``ValueError`` when it holds none or
        several: :func:`find_results` lists them).  ``ValueError`` naming the file and the
        fault for: a missing file or one that is not a regular file, JSON that does not parse,
        is too large or too deep or lacks a field, a CSV whose SHA-256 or row count differs
        from the manifest (truncated, changed, or an interrupted save), missing or unexpected
        columns, rows with the wrong number of cells, cells that are not numbers or numbers
        the format does not allow; a robot file that differs from its manifest, does not load
        or does not fit the log (the plant robot's likewise).  The robot of a result saved with
        one is in :attr:`robot`, its plant's own robot (if any) in :attr:`plant_robot`.
        """
        folder = Path(folder)
        if name is None:
            name = _only_result(folder)
        check_output_name(name)
        json_path, csv_path = folder / f"{name}.json", folder / f"{name}.csv"
        meta = _read_meta(json_path)
        manifest = meta["csv"]
        expected = _column_names(meta["motion"], len(meta["cable_names"]), meta["estimated"], meta["winches"])
        data = _read_rows(csv_path, json_path.name, expected, manifest)
        col = {h: i for i, h in enumerate(expected)}
        names = _COORDS[meta["motion"]]
        n = len(meta["cable_names"])

        def pick(keys: list[str]) -> NDArray[np.float64]:
            return data[:, [col[k] for k in keys]]

        robot = _read_robot(folder, json_path, meta, "robot") if "robot" in meta else None
        plant_robot = _read_robot(folder, json_path, meta, "plant_robot") if "plant_robot" in meta else None
        winches: dict[str, Any] = {}
        if meta["winches"]:
            winches = {f: pick([c.format(i + 1) for i in range(n)]) for f, c in _WINCH_COLUMNS}
        return cls(
            motion=meta["motion"], cable_names=meta["cable_names"], time=data[:, col["t"]],
            pose=pick(names), reference=pick([f"{c}_ref" for c in names]), error=pick([f"e_{c}" for c in names]),
            twist=pick([f"v_{c}" for c in names]), commanded=pick([f"t{i + 1}" for i in range(n)]),
            actual=pick([f"t{i + 1}_actual" for i in range(n)]),
            slack=pick([f"slack{i + 1}" for i in range(n)]).astype(bool),
            lam_min=data[:, col["lam_min"]], lam_max=data[:, col["lam_max"]],
            status=data[:, col["status"]].astype(np.int64),
            messages={int(k): v for k, v in meta["messages"].items()}, completed=meta["completed"],
            message=meta["message"], metadata=meta["metadata"], robot=robot, plant_robot=plant_robot,
            estimated_pose=pick([f"{c}_est" for c in names]) if meta["estimated"] else None,
            estimated_twist=pick([f"v_{c}_est" for c in names]) if meta["estimated"] else None,
            estimation_status=data[:, col["fk_status"]].astype(np.int64) if meta["estimated"] else None,
            **winches,
        )

    def plot(self, title: str | None = None, stiffness: bool = True):
        """A figure with the paper's panels: path, errors, tensions and (optionally) eigenvalues."""
        from ..plotting import plot_result

        return plot_result(self, title=title, stiffness=stiffness)

    def plot_winches(self, title: str | None = None):
        """A ``torque`` winch run's drives: torques (commanded, applied) against ``torque_max``,
        speeds against ``speed_max``, cable paid out (:func:`cdpr.plotting.plot_winches`);
        ``ValueError`` for a run without the winch log."""
        from ..plotting import plot_winches

        return plot_winches(self, title=title)

    def animate(self, path: str | Path, robot: Any = None, **options: Any) -> Any:
        """Write an ``.mp4`` or ``.gif`` animation of the run (:func:`cdpr.animation.animate_result`).

        ``robot``: the robot it ran on (default: :attr:`robot`; for a result saved without one,
        :func:`cdpr.viewer.sources.robot_for_result` finds it from its shipped case or folder;
        :class:`~cdpr._run_log.NoRobotError` when there is none); ``options``: ``fps``,
        ``speed``, ``width``, ``height``, ``tensions``, ``title``.  Returns the :class:`~cdpr.animation.AnimationInfo`.
        """
        from ..animation import animate_result

        return animate_result(self, path, robot, **options)


_FORMAT = "cdpr simulation result"
_VERSION = 1
#: the robot file of result ``<name>`` is ``<name>`` + this
ROBOT_SUFFIX = ".robot.yaml"
#: the plant's own robot file of result ``<name>`` (:attr:`SimulationResult.plant_robot`) is ``<name>`` + this
PLANT_ROBOT_SUFFIX = ".plant-robot.yaml"


#: the winches' arrays of a result and their CSV columns (``{}`` the cable's number from 1)
_WINCH_COLUMNS = (("winch_angle", "theta{}"), ("winch_speed", "omega{}"), ("winch_torque", "tau{}"),
                  ("winch_torque_applied", "tau{}_applied"))


def _column_names(motion: str, n: int, estimated: bool = False, winches: bool = False) -> list[str]:
    """The CSV columns of a result of ``motion`` with ``n`` cables, in order (``estimated``: with
    the estimate's columns ``<c>_est``, ``v_<c>_est`` and ``fk_status`` at the end; ``winches``:
    then the torque winches' ``theta<i>`` rad, ``omega<i>`` rad/s, ``tau<i>`` and
    ``tau<i>_applied`` N m)."""
    names = _COORDS[motion]
    cols = (["t"] + names + [f"{c}_ref" for c in names] + [f"t{i + 1}" for i in range(n)]
            + [f"e_{c}" for c in names] + [f"v_{c}" for c in names]
            + [f"t{i + 1}_actual" for i in range(n)] + [f"slack{i + 1}" for i in range(n)]
            + ["lam_min", "lam_max", "status"])
    if estimated:
        cols += [f"{c}_est" for c in names] + [f"v_{c}_est" for c in names] + ["fk_status"]
    if winches:
        cols += [c.format(i + 1) for _, c in _WINCH_COLUMNS for i in range(n)]
    return cols


def _check_rows(where: str, cols: list[str], data: NDArray[np.float64]) -> None:
    """``ValueError`` naming ``where`` and the column when ``data`` (k, columns) holds a
    number the format does not allow (see the module docstring)."""
    if data.shape[0] > MAX_RESULT_ROWS:
        raise ValueError(f"{where}: {data.shape[0]} rows, over the limit of {MAX_RESULT_ROWS:,}")
    # NaN: a step without stiffness (lam_*), a step whose applied command this controller did not
    # send (commanded t1..tn: the plant's own safe command, in a two-process run's log)
    may_be_nan = {"lam_min", "lam_max"} | {c for c in cols if re.fullmatch(r"t\d+", c)}
    for j, c in enumerate(cols):
        v = data[:, j]
        ok = np.isfinite(v) | (np.isnan(v) if c in may_be_nan else False)
        if not np.all(ok):
            i = int(np.argmin(ok))
            allowed = "finite numbers or NaN" if c in may_be_nan else "finite numbers"
            raise ValueError(f"{where}: data row {i + 1}, column '{c}': {float(v[i])!r}; the column holds {allowed}")
        if c.startswith("slack") and not np.all((v == 0) | (v == 1)):
            i = int(np.argmax((v != 0) & (v != 1)))
            raise ValueError(f"{where}: data row {i + 1}, column '{c}': {float(v[i])!r}; slack columns hold 0 or 1")
        if c in ("status", "fk_status") and not np.all((v == np.round(v)) & (np.abs(v) < 2**31)):
            i = int(np.argmax((v != np.round(v)) | (np.abs(v) >= 2**31)))
            raise ValueError(f"{where}: data row {i + 1}, column '{c}': {float(v[i])!r}; the {c} column holds "
                             "integers")
    t = data[:, 0]
    if len(t) > 1 and not np.all(np.diff(t) > 0):
        i = int(np.argmin(np.diff(t) > 0))
        raise ValueError(f"{where}: data row {i + 2}, column 't': {float(t[i + 1])!r} after {float(t[i])!r}; "
                         "the time must increase strictly")


def _json_default(value: Any) -> Any:
    """JSON for NumPy values in metadata; anything else is a ``TypeError`` naming its type."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"metadata value of type {type(value).__name__} is not JSON serialisable: {short_repr(value)}")


# --- reading files ------------------------------------------------------------------------
def _parse_json(path: Path, data: bytes, what: str) -> Any:
    """JSON of at most :data:`MAX_JSON_DEPTH` levels; ``ValueError`` naming ``path`` otherwise."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text file (not UTF-8 at byte {exc.start}); expected {what}") from None
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise ValueError(f"{path}: JSON nested deeper than {MAX_JSON_DEPTH} levels") from None
    except ValueError as exc:  # e.g. an integer over Python's digit limit
        raise ValueError(f"{path}: not valid JSON ({short_repr(str(exc), 120)})") from None
    if json_depth_over(value, MAX_JSON_DEPTH):
        raise ValueError(f"{path}: JSON nested deeper than {MAX_JSON_DEPTH} levels")
    return value


def _read_meta(path: Path) -> dict[str, Any]:
    """The JSON metadata of a result, every field checked; ``ValueError`` naming ``path`` and the field."""
    meta = _parse_json(path, read_bytes_limited(path, "result metadata file", MAX_METADATA_BYTES), "result metadata")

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
    if not isinstance(msgs, dict) or not all(isinstance(v, str) and k.lstrip("-").isdigit() and len(k) < 20
                                             for k, v in msgs.items()):
        raise bad("messages", "a mapping of step numbers to strings")
    omitted = meta.get("messages_omitted", 0)
    if isinstance(omitted, bool) or not isinstance(omitted, int) or omitted < 0:
        raise bad("messages_omitted", "a count >= 0")
    if not isinstance(meta.get("metadata"), dict):
        raise bad("metadata", "a mapping")
    meta.setdefault("estimated", False)  # written since encoder sensing; a file before it has no estimate
    if not isinstance(meta["estimated"], bool):
        raise bad("estimated", "true or false (whether the log holds the controller's estimate)")
    meta.setdefault("winches", False)  # written since the winch log; a file before it has none
    if not isinstance(meta["winches"], bool):
        raise bad("winches", "true or false (whether the log holds the torque winches' states)")
    _check_events(path, meta["metadata"].get("events"), len(names))
    man = meta["csv"]
    if (not isinstance(man, dict) or not isinstance(man.get("sha256"), str)
            or not isinstance(man.get("rows"), int) or isinstance(man.get("rows"), bool) or man["rows"] < 0
            or not isinstance(man.get("columns"), list) or not all(isinstance(c, str) for c in man["columns"])):
        raise bad("csv", "a manifest with 'sha256' (text), 'rows' (an integer >= 0) and 'columns' (a list of names)")
    if man["rows"] > MAX_RESULT_ROWS:
        raise bad("csv", f"at most {MAX_RESULT_ROWS:,} rows")
    for key, suffix in (("robot", ROBOT_SUFFIX), ("plant_robot", PLANT_ROBOT_SUFFIX)):
        if key in meta:
            rb = meta[key]
            if (not isinstance(rb, dict) or not isinstance(rb.get("sha256"), str)
                    or not isinstance(rb.get("file"), str) or rb["file"] != path.stem + suffix):
                raise bad(key, f"a manifest with 'file' ({path.stem + suffix!r}) and 'sha256' (text)")
    return meta


def _check_events(path: Path, events: Any, n: int) -> None:
    """The metadata's ``events`` (as :func:`~cdpr.sim.simulate` writes them), if any."""
    if events is None:
        return
    ok = isinstance(events, list)
    for e in events if ok else []:
        ok = ok and isinstance(e, dict) and e.get("kind") in EVENT_KINDS
        ok = ok and isinstance(e.get("cable"), int) and not isinstance(e.get("cable"), bool) and 0 <= e["cable"] < n
        t = e.get("time") if isinstance(e, dict) else None
        ok = ok and isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) and t >= 0
    if not ok:
        raise ValueError(f"{path}: field 'metadata.events': expected a list of events (time >= 0 s, cable index "
                         f"from 0 to {n - 1}, kind {' or '.join(EVENT_KINDS)}); got {short_repr(events)}")


def _read_rows(path: Path, meta_name: str, expected: list[str], manifest: dict[str, Any]) -> NDArray[np.float64]:
    """The numbers of a result CSV (k, columns), checked; ``ValueError`` naming ``path``, row and column.

    Read in blocks twice: the SHA-256 first, then the rows into an array of the manifest's
    row count (checked against the file's size before it is allocated)."""
    with open_regular_file(path, f"result file (the rows of {meta_name})") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > MAX_RESULT_BYTES:
            raise ValueError(f"{path}: the result file is {megabytes(size)}, over the limit of "
                             f"{megabytes(MAX_RESULT_BYTES)}")
        digest = hashlib.sha256()
        read = 0
        for block in iter(lambda: fh.read(_BLOCK_BYTES), b""):
            digest.update(block)
            read += len(block)
            if read > MAX_RESULT_BYTES:
                raise ValueError(f"{path}: the result file is over the limit of {megabytes(MAX_RESULT_BYTES)}")
        if digest.hexdigest() != manifest["sha256"]:
            raise ValueError(f"{path}: does not match its metadata {meta_name} (SHA-256 differs): "
                             "the file was truncated or changed, or a save was interrupted")
        fh.seek(0)
        head = fh.readline(64 * 1024)
        if not head:
            raise ValueError(f"{path}: empty: no header row")
        try:
            header = head.decode("utf-8").rstrip("\r\n").split(",")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path}: not a text file (not UTF-8 at byte {exc.start})") from None
        if header != expected or manifest["columns"] != expected:
            missing = [c for c in expected if c not in header]
            extra = [c for c in header if c not in expected]
            detail = (f"missing {short_repr(missing)}" if missing else "") + (
                f"{'; ' if missing else ''}unexpected {short_repr(extra)}" if extra else "")
            raise ValueError(f"{path}: the columns are not those of a {len(expected)}-column result "
                             f"({detail or 'in another order'})")
        rows, width = manifest["rows"], len(expected)
        if rows * 2 * width > size:  # each row holds width cells of a character and their separators
            raise ValueError(f"{path}: its metadata {meta_name} says {rows} data rows, more than a file of "
                             f"{size} bytes can hold")
        out = np.empty((rows, width))
        done = 0
        while True:
            lines = fh.readlines(_BLOCK_BYTES)
            if not lines:
                break
            if done + len(lines) > rows:
                raise ValueError(f"{path}: has more than {rows} data rows; its metadata says {rows}")
            out[done: done + len(lines)] = _parse_block(path, lines, header, done)
            done += len(lines)
        if done != rows:
            raise ValueError(f"{path}: has {done} data rows; its metadata says {rows}")
    _check_rows(str(path), expected, out)
    return out


def _parse_block(path: Path, lines: list[bytes], header: list[str], first: int) -> NDArray[np.float64]:
    """Rows ``first + 1 ...`` of a result CSV as numbers (len(lines), width); the fast parser
    first, then cell by cell to name the row and column of a fault."""
    width = len(header)
    try:
        text = b"".join(lines).decode("utf-8")
    except UnicodeDecodeError:
        for i, ln in enumerate(lines):
            try:
                ln.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise ValueError(f"{path}: data row {first + i + 1} is not text (not UTF-8 at its byte "
                                 f"{exc.start})") from None
        raise
    try:
        block = np.loadtxt(io.StringIO(text), delimiter=",", comments=None, dtype=np.float64, ndmin=2)
        if block.shape == (len(lines), width):
            return block
    except ValueError:
        pass
    out = np.empty((len(lines), width))
    for i, raw in enumerate(lines):  # the slow way: Python's float, naming the bad cell
        cells = raw.decode("utf-8").rstrip("\r\n").split(",")
        if len(cells) != width:
            raise ValueError(f"{path}: data row {first + i + 1} has {len(cells)} cells, expected {width}")
        for j, cell in enumerate(cells):
            try:
                out[i, j] = float(cell)
            except ValueError:
                raise ValueError(f"{path}: data row {first + i + 1}, column '{header[j]}': {short_repr(cell)} is not "
                                 "a number") from None
    return out


def _read_robot(folder: Path, json_path: Path, meta: dict[str, Any], key: str = "robot") -> "CableRobot":
    """The robot file named by the manifest's ``key`` (``robot``, or ``plant_robot``: the
    plant's own): its SHA-256 checked, then loaded; it must fit the log."""
    from .._files import FileLoadError, load_yaml_text
    from ..robot_file import RobotFileError, robot_from_dict

    path = folder / meta[key]["file"]
    what = "the robot" if key == "robot" else "the plant's robot"
    data = read_bytes_limited(path, f"robot file ({what} of {json_path.name})", MAX_FILE_BYTES)
    if hashlib.sha256(data).hexdigest() != meta[key]["sha256"]:
        raise ValueError(f"{path}: does not match its result {json_path.name} (SHA-256 differs): the file was "
                         "changed or a save was interrupted")
    try:
        robot = robot_from_dict(load_yaml_text(data.decode("utf-8"), str(path)), str(path))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text file (not UTF-8 at byte {exc.start}); expected a robot file") from None
    except (FileLoadError, RobotFileError) as exc:
        raise ValueError(str(exc)) from None
    if robot.motion.name != meta["motion"] or list(robot.cable_names) != list(meta["cable_names"]):
        raise ValueError(f"{path}: the robot ({robot.motion.name}, cables {short_repr(list(robot.cable_names))}) "
                         f"does not fit its result {json_path.name} ({meta['motion']}, cables "
                         f"{short_repr(meta['cable_names'])})")
    return robot


#: how much of a JSON file :func:`find_results` reads to tell a result's metadata
_HEAD_BYTES = 4096


def find_results(folder: str | Path) -> list[str]:
    """Names of the results (``<name>.json`` written by :meth:`SimulationResult.save`) in ``folder``.

    Only regular files are opened (a FIFO is skipped, never waited on), and only their
    first bytes read: the format line :meth:`SimulationResult.save` writes first."""
    folder = Path(folder)
    names = []
    marker = re.compile(rb'"format"\s*:\s*' + json.dumps(_FORMAT).encode())
    for p in sorted(folder.glob("*.json")):
        try:
            with open_regular_file(p, "file") as fh:
                head = fh.read(_HEAD_BYTES)
        except ValueError:
            continue
        if marker.search(head):
            names.append(p.stem)
    return names


def _only_result(folder: Path) -> str:
    """The name of the one result in ``folder``; ``ValueError`` when there is none or several."""
    if not folder.is_dir():
        raise ValueError(f"{folder}: no such result directory")
    names = find_results(folder)
    if not names:
        odd = [p.name for p in sorted(folder.glob("*.json")) if p.exists() and not p.is_file()]
        if odd:  # a FIFO or a directory where a result's metadata would be: say so, not "no result"
            check_regular_file(folder / odd[0], "result metadata file")
        raise ValueError(f"{folder}: no simulation result in this directory (no <name>.json written by "
                         "SimulationResult.save)")
    if len(names) > 1:
        raise ValueError(f"{folder}: holds {len(names)} results ({short_repr(', '.join(names), 200)}); name one")
    return names[0]
