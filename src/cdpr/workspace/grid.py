"""A lazy grid of poses: a box of positions at a fixed orientation or a set of orientations.

``Grid(lower, upper, step, orientation=None)``: positions ``lower + i * step`` along each
axis up to ``upper`` (inclusive within rounding), C order (the last axis fastest).  Nothing
is built until asked: ``len(grid)`` positions, ``grid.positions(start, stop)`` a chunk of
them, ``grid.poses(start, stop, motion)`` the array-form poses of a chunk (positions times
orientations, position-major).  ``orientation``: None (identity); for planar grids (2
coordinates) an angle phi (rad) or a list of angles; for spatial grids a rotation vector
(3,) rad or a list of them (k, 3).  With several orientations a position belongs to the
total-orientation workspace only if the conditions hold at every orientation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._files import short_repr

__all__ = ["Grid", "grid_counts", "box_of", "default_box", "DefaultBox", "as_pose_array", "number_array", "shown",
           "MAX_GRID_POSES", "MAX_IN_MEMORY_BYTES"]

#: most poses (positions times orientations) a grid may have
MAX_GRID_POSES = 10**13
#: most bytes of masks and metrics a result held in memory may have (1 per condition and 8 per
#: metric for each position, 8 per coordinate of plain poses): ``evaluate`` without ``out=``
#: refuses a larger grid, ``load`` a larger ``.npz``, a stored array is not read whole beyond it
MAX_IN_MEMORY_BYTES = 1 << 30


def shown(value: Any, limit: int = 80) -> str:
    """``value`` for a message: numpy arrays and scalars as plain lists and numbers
    (``[0.0, 1.0]``, never ``array([0., 1.])``), cut by :func:`cdpr._files.short_repr`."""
    if isinstance(value, np.ndarray):
        flat = value.reshape(-1)
        if flat.size > 64:  # never convert a huge array whole: its first values and its shape
            return short_repr(flat[:8].tolist(), limit // 2) + f" (an array of shape {list(value.shape)})"
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    return short_repr(value, limit)


def _holds_bool(value: Any) -> bool:
    """Whether a (nested) list or tuple holds a boolean anywhere (numpy would make it 1.0)."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, (bool, np.bool_)):
            return True
        if isinstance(v, (list, tuple)):
            stack.extend(v)
        elif isinstance(v, np.ndarray) and v.dtype.kind in "bO":
            return True
    return False


def number_array(name: str, value: Any) -> NDArray[np.float64]:
    """``value`` as a new float64 array; ``ValueError`` naming ``name`` for anything that is
    not made of numbers: booleans (``True`` is not 1 rad), strings, None, ragged lists."""
    if value is None or isinstance(value, (str, bytes)):
        raise ValueError(f"{name}: expected numbers; got {shown(value)}")
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected numbers; got {shown(value)}") from None
    if a.dtype.kind == "b" or (not isinstance(value, np.ndarray) and _holds_bool(value)):
        raise ValueError(f"{name}: expected numbers, not booleans; got {shown(value)}")
    if a.dtype.kind not in "iuf":
        raise ValueError(f"{name}: expected numbers; got {shown(value)}")
    return np.array(a, dtype=np.float64)


def _vector(name: str, value: Any, size: int | None = None) -> NDArray[np.float64]:
    a = number_array(f"Grid.{name}", value)
    if a.ndim == 0 and size is not None:
        a = np.full(size, float(a))
    if a.ndim != 1 or (size is not None and a.shape[0] != size):
        raise ValueError(f"Grid.{name}: expected {size if size else 2} or 3 numbers; got {shown(value)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"Grid.{name}: expected finite numbers; got {shown(value)}")
    return a


def grid_counts(lower: NDArray[np.float64], upper: NDArray[np.float64], step: NDArray[np.float64]) -> NDArray[np.int64]:
    """Points per axis (d,) of the box ``lower``..``upper`` (m) at ``step`` (m, > 0): the
    positions ``lower + i step`` up to ``upper`` (inclusive within rounding)."""
    return np.floor((upper - lower) / step * (1 + 1e-12) + 1e-9).astype(np.int64) + 1


@dataclass(frozen=True, eq=False)
class Grid:
    """A box of positions (m) with a step per axis (m) and one or more orientations.

    ``lower``, ``upper`` (d,) with d = 2 (planar) or 3 (spatial); ``step`` a number or (d,),
    > 0; ``orientation`` see the module docstring.  ``shape`` the number of points per
    axis; ``len(grid)`` the number of positions.
    """

    lower: Any
    upper: Any
    step: Any
    orientation: Any = None

    def __post_init__(self) -> None:
        lo = _vector("lower", self.lower)
        d = lo.shape[0]
        if d not in (2, 3):
            raise ValueError(f"Grid.lower: expected 2 (planar) or 3 (spatial) numbers; got {short_repr(lo.tolist())}")
        hi = _vector("upper", self.upper, d)
        st = _vector("step", self.step, d)
        if np.any(st <= 0):
            raise ValueError(f"Grid.step: expected positive steps (m); got {short_repr(st.tolist())}")
        if np.any(lo > hi):
            raise ValueError(f"Grid.lower {shown(lo)} exceeds Grid.upper {shown(hi)}")
        counts = grid_counts(lo, hi, st)
        rot = self._orientations(self.orientation, d)
        n_rot = 1 if rot is None else rot.shape[0]
        n_pos = float(np.prod(counts.astype(float)))
        if n_pos * n_rot > MAX_GRID_POSES:
            raise ValueError(f"Grid.step: {shown(st)} gives {n_pos:.3g} positions x {n_rot} "
                             f"orientation(s), more than MAX_GRID_POSES = {MAX_GRID_POSES:.0e} poses")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "step", st)
        object.__setattr__(self, "_shape", tuple(int(c) for c in counts))
        object.__setattr__(self, "orientation", rot)

    @staticmethod
    def _orientations(value: Any, d: int) -> NDArray[np.float64] | None:
        if value is None:
            return None
        r = 1 if d == 2 else 3
        a = number_array("Grid.orientation", value)
        if d == 2:
            a = a.reshape(-1, 1) if a.ndim <= 1 else a
        elif a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != r or a.shape[0] < 1:
            want = "an angle phi (rad) or a list of angles" if d == 2 else "a rotation vector (3,) or a (k, 3) list"
            raise ValueError(f"Grid.orientation: expected {want}; got {shown(value)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"Grid.orientation: expected finite numbers; got {shown(value)}")
        return np.ascontiguousarray(a)

    @property
    def n_poses(self) -> int:
        """Poses evaluated: positions times orientations (1 without orientations)."""
        return len(self) * self.n_orientations

    @property
    def dim(self) -> int:
        """Number of position coordinates (2 planar, 3 spatial)."""
        return int(self.lower.shape[0])

    @property
    def shape(self) -> tuple[int, ...]:
        """Points per axis."""
        return self._shape  # type: ignore[attr-defined]

    def __len__(self) -> int:
        return int(np.prod(self.shape))

    @property
    def n_orientations(self) -> int:
        return 1 if self.orientation is None else int(self.orientation.shape[0])

    def axes(self) -> list[NDArray[np.float64]]:
        """The coordinates (m) along each axis."""
        return [self.lower[k] + self.step[k] * np.arange(self.shape[k]) for k in range(self.dim)]

    @property
    def cell(self) -> float:
        """Area (m^2) or volume (m^3) a grid position stands for (the product of the steps
        along the axes with more than one point)."""
        return float(np.prod([self.step[k] for k in range(self.dim) if self.shape[k] > 1]))

    def positions(self, start: int = 0, stop: int | None = None) -> NDArray[np.float64]:
        """Positions (k, d) m of the flat indices start..stop (C order)."""
        n = len(self)
        stop = n if stop is None else min(int(stop), n)
        start = max(0, int(start))
        idx = np.unravel_index(np.arange(start, max(start, stop), dtype=np.int64), self.shape)
        return np.stack([self.lower[k] + self.step[k] * idx[k] for k in range(self.dim)], axis=-1)

    def check_motion(self, motion: Any) -> None:
        """``ValueError`` when the grid does not fit the robot's motion pattern."""
        name = str(getattr(motion, "name", motion))
        d = 2 if name in ("2T", "1R2T") else 3
        if d != self.dim:
            raise ValueError(f"Grid.lower: a {name} robot needs {d} position coordinates; the grid has {self.dim}")
        if self.orientation is not None and name in ("2T", "3T"):
            raise ValueError(f"Grid.orientation: a {name} robot (point mass) has no orientation; "
                             f"got {short_repr(self.orientation.tolist())}")

    def poses(self, start: int, stop: int, motion: Any) -> NDArray[np.float64]:
        """Array-form poses (k * n_orientations, m) of the positions start..stop, each
        position repeated for every orientation (position-major)."""
        name = str(getattr(motion, "name", motion))
        P = self.positions(start, stop)
        if name in ("2T", "3T"):
            return np.ascontiguousarray(P)
        r = 1 if name == "1R2T" else 3
        rot = np.zeros((1, r)) if self.orientation is None else self.orientation
        k, q = P.shape[0], rot.shape[0]
        out = np.empty((k * q, self.dim + r))
        out[:, : self.dim] = np.repeat(P, q, axis=0)
        out[:, self.dim:] = np.tile(rot, (k, 1))
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain values (JSON-able) that rebuild the grid with ``Grid(**d)``."""
        return {"lower": self.lower.tolist(), "upper": self.upper.tolist(), "step": self.step.tolist(),
                "orientation": None if self.orientation is None else self.orientation.tolist()}

    def __repr__(self) -> str:
        return (f"Grid(lower={self.lower.tolist()}, upper={self.upper.tolist()}, step={self.step.tolist()}, "
                f"shape={self.shape}, orientations={self.n_orientations})")


_AXES = "xyz"


@dataclass(frozen=True, eq=False)
class DefaultBox:
    """The box a grid covers when none is given: ``lower``, ``upper`` (d,) m, and
    ``source``, a phrase saying where it comes from (``cdpr workspace`` prints it)."""

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    source: str


def default_box(robot: Any) -> DefaultBox:
    """The default box of ``robot``'s positions (m).

    ``robot.workspace_box`` where the robot has one (CASPR import; a flat axis there is
    kept: the grid is a slice, and ``source`` says so).  Else the *home-reach box*
    (:func:`cdpr._robot_validation.home_reach`, the rule the home pose obeys): the anchors'
    bounding box grown on every side by the largest distance of an attachment point from
    the reference point, and, along gravity, down to a finite depth: the box reaches along
    gravity as far as it is wide (its largest extent across gravity), at least as far as the
    grown anchors reach, so a robot hung from anchors in one plane gets a box below them,
    not the plane.  An axis that would still have no extent (every anchor in one plane
    across it and a point platform) is widened by the box's largest extent, centred, and
    ``source`` says so; a robot whose anchors all coincide has no default box
    (``ValueError``: give ``lower`` and ``upper``).
    """
    box = getattr(robot, "workspace_box", None)
    d = robot.motion.dim
    if box is not None:
        b = np.asarray(box, dtype=np.float64)
        if b.shape != (2, d) or not np.all(np.isfinite(b)) or np.any(b[0] > b[1]):
            raise ValueError(f"robot.workspace_box: expected [lower, upper] of {d} finite numbers each; "
                             f"got {shown(box)}")
        flat = [_AXES[k] for k in range(d) if b[0][k] == b[1][k]]
        note = f" (flat along {', '.join(flat)}: the grid is a slice there)" if flat else ""
        return DefaultBox(b[0].copy(), b[1].copy(), f"the robot's workspace_box{note}")
    from .._robot_validation import home_reach

    A = np.asarray(robot.anchors, dtype=np.float64)
    B = np.asarray(robot.attachments, dtype=np.float64)
    g = np.asarray(robot.gravity, dtype=np.float64)
    grow = float(np.linalg.norm(B, axis=1).max()) if B.size else 0.0
    lower, upper = home_reach(A, B, g)
    lower, upper = lower.copy(), upper.copy()
    finite = np.isfinite(lower) & np.isfinite(upper)
    across = (upper - lower)[finite]
    width = float(across.max()) if across.size else 0.0
    if width <= 0:  # gravity along every axis, or a flat box across it: the grown anchors' extent
        width = float(np.max(A.max(axis=0) - A.min(axis=0))) + 2 * grow
    parts = ["the home-reach box: the anchors' bounding box " + (
        f"grown by the largest attachment distance {grow:.4g} m" if grow > 0 else "(a point platform: not grown)")]
    for k in range(d):
        if np.isneginf(lower[k]):
            reach = A[:, k].min() - grow
            lower[k] = min(reach, upper[k] - width)
            why = "the lowest anchor's reach" if reach <= lower[k] else "as deep as the box is wide"
            parts.append(f"along gravity down to {_AXES[k]} = {lower[k]:.4g} m ({why})")
        elif np.isposinf(upper[k]):
            reach = A[:, k].max() + grow
            upper[k] = max(reach, lower[k] + width)
            why = "the highest anchor's reach" if reach >= upper[k] else "as far as the box is wide"
            parts.append(f"along gravity up to {_AXES[k]} = {upper[k]:.4g} m ({why})")
    flat_axes = [k for k in range(d) if upper[k] - lower[k] <= 0]
    if flat_axes and width <= 0:
        raise ValueError(f"robot: every anchor is at {shown(A[0])} m and the platform is a point: there is no "
                         "default box; give one (--lower and --upper, or Grid(lower, upper, step))")
    for k in flat_axes:
        lower[k] -= width / 2
        upper[k] += width / 2
        parts.append(f"flat along {_AXES[k]} (every anchor at {_AXES[k]} = {A[0, k]:.4g} m): widened by "
                     f"{width / 2:.4g} m to each side")
    return DefaultBox(lower, upper, "; ".join(parts))


def box_of(robot: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The default box (lower, upper) m of :func:`default_box`: ``robot.workspace_box``
    where the robot has one (CASPR import), else the home-reach box down to a finite depth
    along gravity."""
    box = default_box(robot)
    return box.lower, box.upper


def as_pose_array(robot: Any, poses: Any) -> NDArray[np.float64]:
    """Array-form poses (N, m) of ``robot`` from an array (N, m) or (m,); checked."""
    X = number_array("poses", poses)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != robot.dof:
        raise ValueError(f"poses: expected an (N, {robot.dof}) array ({robot.motion.name} poses); "
                         f"got shape {list(X.shape)}")
    if not np.all(np.isfinite(X)):
        bad = int(np.argwhere(~np.isfinite(X))[0, 0])
        raise ValueError(f"poses: row {bad} is not finite: {short_repr(X[bad].tolist())}")
    return np.ascontiguousarray(X)
