"""A calibration's measurements: encoder lengths per pose and, optionally, external poses.

:class:`Measurements` holds them validated; :func:`read_measurements` reads them from a CSV
file (columns ``l1 .. ln``, m, and optionally the pose coordinates, docs/calibration.md) and
:func:`measurements_csv` writes one; :func:`simulate_measurements` makes a campaign from a
plant robot whose geometry is known (the exact lengths over its pulleys, encoder offsets,
Gaussian length noise, quantisation to encoder counts, pose-measurement noise).
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._files import check_regular_file, read_bytes_limited, short_repr
from ..robot import CableRobot
from ..winches import length_per_count

__all__ = ["Measurements", "simulate_measurements", "read_measurements", "measurements_csv", "length_columns",
           "pose_columns"]

_POSE_COLUMNS = {"2T": ["x", "y"], "1R2T": ["x", "y", "phi"], "3T": ["x", "y", "z"],
                 "3R3T": ["x", "y", "z", "rx", "ry", "rz"]}


def length_columns(n: int) -> list[str]:
    """The CSV columns of the n encoder lengths: ``l1`` .. ``ln`` (m)."""
    return [f"l{i + 1}" for i in range(n)]


def pose_columns(motion: str) -> list[str]:
    """The CSV columns of an external pose measurement: the array form's coordinates
    (``x, y[, z]``, ``phi`` or ``rx, ry, rz`` as a rotation vector; m, rad)."""
    return list(_POSE_COLUMNS[motion])


def _finite_array(value: Any, what: str, source: str) -> NDArray[np.float64]:
    where = f"{source}: " if source else ""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}{what}: expected numbers; got {short_repr(value)}") from None
    return a


@dataclass(frozen=True, init=False)
class Measurements:
    """A measurement campaign of P poses of an n-cable robot.

    ``lengths`` (P, n) m: each cable's encoder reading, its true length plus an unknown
    constant offset per cable.  ``poses`` (P, m) or None: an external measurement of each
    pose in the robot's array-form coordinates (m, rad).  ``pose_std`` None or a positive
    number or (m,) positive numbers: the external measurement's standard deviation per
    coordinate; None with ``poses`` means the poses are known exactly.  ``source`` names
    where they came from (a file), for messages.  Everything is validated here: shapes,
    finite numbers (a NaN names the pose and the cable); the cable count is checked against
    the robot by :func:`~cdpr.calibration.calibrate`.
    """

    lengths: NDArray[np.float64]
    poses: NDArray[np.float64] | None
    pose_std: NDArray[np.float64] | None
    source: str

    def __init__(self, lengths: ArrayLike, poses: ArrayLike | None = None, pose_std: ArrayLike | None = None,
                 *, source: str = "") -> None:
        where = f"{source}: " if source else ""
        L = _finite_array(lengths, "lengths", source)
        if L.ndim != 2 or L.shape[0] < 1 or L.shape[1] < 1:
            raise ValueError(f"{where}lengths: expected a (P, n) array (P poses, n cables), m; got shape {L.shape}")
        bad = np.argwhere(~np.isfinite(L))
        if bad.size:
            k, i = (int(v) for v in bad[0])
            raise ValueError(f"{where}lengths: pose {k}, cable {i} (column 'l{i + 1}') is {L[k, i]}; expected a "
                             "finite number (m)")
        X = None
        if poses is not None:
            X = _finite_array(poses, "poses", source)
            if X.ndim != 2 or X.shape[0] != L.shape[0]:
                raise ValueError(f"{where}poses: expected one pose per row of lengths, a ({L.shape[0]}, m) array; got "
                                 f"shape {X.shape}")
            bad = np.argwhere(~np.isfinite(X))
            if bad.size:
                k, j = (int(v) for v in bad[0])
                raise ValueError(f"{where}poses: pose {k}, coordinate {j} is {X[k, j]}; expected a finite number")
        S = None
        if pose_std is not None:
            if X is None:
                raise ValueError(f"{where}pose_std: given without poses (an external pose measurement)")
            S = np.broadcast_to(_finite_array(pose_std, "pose_std", source), (X.shape[1],)).copy() \
                if np.ndim(pose_std) == 0 else _finite_array(pose_std, "pose_std", source)
            if S.shape != (X.shape[1],) or not np.all(np.isfinite(S)) or not np.all(S > 0):
                raise ValueError(f"{where}pose_std: expected a positive number or {X.shape[1]} positive numbers (m, "
                                 f"rad); got {short_repr(pose_std)}")
        for a in (L, X, S):
            if a is not None:
                a.flags.writeable = False
        object.__setattr__(self, "lengths", L)
        object.__setattr__(self, "poses", X)
        object.__setattr__(self, "pose_std", S)
        object.__setattr__(self, "source", str(source))

    @property
    def n_poses(self) -> int:
        return int(self.lengths.shape[0])

    @property
    def n_cables(self) -> int:
        return int(self.lengths.shape[1])

    def check_robot(self, robot: CableRobot) -> None:
        """``ValueError`` unless the measurements fit ``robot``: its cable count, its pose size."""
        where = f"{self.source}: " if self.source else ""
        if self.n_cables != robot.n_cables:
            raise ValueError(f"{where}{self.n_cables} cable lengths per pose (columns "
                             f"{', '.join(length_columns(self.n_cables))}); robot {robot.name!r} has {robot.n_cables} "
                             "cables")
        if self.poses is not None and self.poses.shape[1] != robot.dof:
            raise ValueError(f"{where}poses have {self.poses.shape[1]} coordinates; a {robot.motion.name} pose has "
                             f"{robot.dof} ({', '.join(pose_columns(robot.motion.name))})")


def simulate_measurements(plant_robot: CableRobot, poses: ArrayLike, *, offsets: ArrayLike | None = None,
                          length_std: float = 0.0, pose_std: float | ArrayLike | None = 0.0,
                          encoder_counts: bool | float | ArrayLike | None = None,
                          length_resolution: float | ArrayLike | None = None,
                          seed: int | np.random.Generator | None = None) -> Measurements:
    """A measurement campaign on ``plant_robot`` (the true geometry) at the poses (P, m).

    Each reading is the plant's exact cable length (over its pulleys, with its
    ``length_offsets``: :meth:`CableRobot.cable_lengths`) plus ``offsets`` (n,) m (default
    0: the encoders' zeros), plus Gaussian noise of ``length_std`` m, then quantised to the
    encoder's counts: ``round(y / q) q`` with q the length per count, from
    ``length_resolution`` (m per count, a number or (n,)) or ``encoder_counts`` (True: the
    plant's winches, :func:`cdpr.winches.length_per_count`; a number or (n,): counts per motor
    revolution with the plant winches' drums and gears); neither: no quantisation.
    ``pose_std``: None gives no external pose measurement (self-calibration); 0 the exact
    poses (known, ``Measurements.pose_std`` None); a positive number or (m,) numbers: poses
    with that Gaussian noise per coordinate (m, rad of the array form).  ``seed`` seeds the
    noise (a ``numpy.random.Generator`` is used as it is)."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    X = np.asarray(poses, dtype=float)
    if X.ndim == 1:
        X = X[None]
    if X.ndim != 2 or X.shape[1] != plant_robot.dof:
        raise ValueError(f"poses: expected a (P, {plant_robot.dof}) array of {plant_robot.motion.name} poses; got "
                         f"shape {X.shape}")
    n = plant_robot.n_cables
    y = plant_robot.cable_lengths(X)
    if offsets is not None:
        o = np.asarray(offsets, dtype=float)
        if o.shape != (n,) or not np.all(np.isfinite(o)):
            raise ValueError(f"offsets: expected {n} finite numbers (m); got {short_repr(offsets)}")
        y = y + o
    if not (np.isfinite(length_std) and length_std >= 0):
        raise ValueError(f"length_std: expected a finite number >= 0 (m); got {length_std!r}")
    if length_std > 0:
        y = y + rng.normal(0.0, length_std, y.shape)
    q = _resolution(plant_robot, encoder_counts, length_resolution)
    if q is not None:
        y = np.round(y / q) * q
    if pose_std is None:
        return Measurements(y)
    s = np.broadcast_to(np.asarray(pose_std, dtype=float), (plant_robot.dof,))
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ValueError(f"pose_std: expected numbers >= 0 (m, rad); got {short_repr(pose_std)}")
    if not np.any(s > 0):
        return Measurements(y, X)
    if np.any(s == 0):
        raise ValueError("pose_std: give every coordinate a positive standard deviation, or all 0 (exact poses)")
    return Measurements(y, X + rng.normal(0.0, 1.0, X.shape) * s, s)


def _resolution(robot: CableRobot, encoder_counts: Any, length_resolution: Any) -> NDArray[np.float64] | None:
    n = robot.n_cables
    if length_resolution is not None:
        if encoder_counts is not None:
            raise ValueError("give the quantisation as encoder_counts or as length_resolution, not both")
        q = np.broadcast_to(np.asarray(length_resolution, dtype=float), (n,))
        if not np.all(np.isfinite(q)) or np.any(q <= 0):
            raise ValueError(f"length_resolution: expected positive numbers (m per count); got "
                             f"{short_repr(length_resolution)}")
        return q
    if encoder_counts is None or encoder_counts is False:
        return None
    if not robot.has_winches:
        raise ValueError(f"encoder_counts: robot {robot.name!r} has no winch on every cable (a winch's drum and gear "
                         "give the length per count); give length_resolution (m per count) instead")
    if encoder_counts is True:
        return length_per_count(robot.winches)
    c = np.broadcast_to(np.asarray(encoder_counts, dtype=float), (n,))
    if not np.all(np.isfinite(c)) or np.any(c <= 0):
        raise ValueError(f"encoder_counts: expected positive numbers (counts per motor revolution); got "
                         f"{short_repr(encoder_counts)}")
    w = robot.winches
    return 2.0 * np.pi * w[:, 0] / (w[:, 1] * c)


def measurements_csv(measurements: Measurements, motion: str) -> str:
    """The CSV text of a campaign: a header ``l1, ..., ln`` (and the pose columns where there
    are poses), one row per pose, numbers written with 17 significant digits."""
    cols = length_columns(measurements.n_cables)
    data = measurements.lengths
    if measurements.poses is not None:
        cols = cols + pose_columns(motion)
        data = np.hstack([data, measurements.poses])
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    for row in data:
        buf.write(",".join(f"{v:.17g}" for v in row) + "\n")
    return buf.getvalue()


def read_measurements(path: str | os.PathLike, robot: CableRobot, *,
                      pose_std: float | ArrayLike | None = None) -> Measurements:
    """The measurements of a CSV file for ``robot`` (docs/calibration.md).

    A header row, then one row per pose.  Columns: ``l1 .. ln`` (the n encoder lengths, m;
    all required) and, optionally, all of the pose coordinates (``x, y, z, rx, ry, rz`` for
    ``3R3T``, ``x, y, phi`` for ``1R2T``, ...: an external pose measurement), in any order.
    ``pose_std`` (with pose columns): their standard deviation (None: exact).  A missing or
    unknown column, a cell that is not a finite number, a wrong cable count: ``ValueError``
    naming the file, the row and the column."""
    check_regular_file(path, "measurements file")
    data = read_bytes_limited(path, "measurements file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text file (not UTF-8 at byte {exc.start}); expected a measurements CSV") \
            from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise ValueError(f"{path}: empty; expected a header row (columns {', '.join(length_columns(robot.n_cables))}) "
                         "and one row per pose")
    header = [c.strip() for c in lines[0].split(",")]
    n = robot.n_cables
    lcols, pcols = length_columns(n), pose_columns(robot.motion.name)
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ValueError(f"{path}: column {dup[0]!r} appears more than once")
    extra = [c for c in header if c not in lcols and c not in pcols]
    if extra:
        more = [c for c in extra if c.startswith("l") and c[1:].isdigit()]
        if more:
            raise ValueError(f"{path}: column {more[0]!r}: robot {robot.name!r} has {n} cables (columns "
                             f"{lcols[0]} to {lcols[-1]}); the file has more cable columns")
        raise ValueError(f"{path}: column {extra[0]!r} is not a measurement column; expected {', '.join(lcols)} and, "
                         f"optionally, the pose coordinates {', '.join(pcols)}")
    missing = [c for c in lcols if c not in header]
    if missing:
        raise ValueError(f"{path}: column {missing[0]!r} is missing (robot {robot.name!r} has {n} cables: columns "
                         f"{', '.join(lcols)})")
    have_pose = [c for c in pcols if c in header]
    if have_pose and len(have_pose) != len(pcols):
        gone = [c for c in pcols if c not in header]
        raise ValueError(f"{path}: column {gone[0]!r} is missing (the pose columns come all or none: "
                         f"{', '.join(pcols)})")
    values = np.empty((len(lines) - 1, len(header)))
    for r, line in enumerate(lines[1:]):
        cells = line.split(",")
        if len(cells) != len(header):
            raise ValueError(f"{path}: row {r + 1} has {len(cells)} cells; the header has {len(header)} columns")
        for j, cell in enumerate(cells):
            try:
                v = float(cell)
            except ValueError:
                raise ValueError(f"{path}: row {r + 1}, column {header[j]!r}: {short_repr(cell.strip())} is not a "
                                 "number") from None
            if not np.isfinite(v):
                raise ValueError(f"{path}: row {r + 1}, column {header[j]!r}: {cell.strip()} is not a finite number")
            values[r, j] = v
    if values.shape[0] < 1:
        raise ValueError(f"{path}: no data rows (one row per pose)")
    L = values[:, [header.index(c) for c in lcols]]
    X = values[:, [header.index(c) for c in pcols]] if have_pose else None
    if pose_std is not None and X is None:
        raise ValueError(f"{path}: a pose standard deviation was given but the file has no pose columns "
                         f"({', '.join(pcols)})")
    return Measurements(L, X, pose_std, source=str(path))
