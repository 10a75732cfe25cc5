"""Validation of a robot's fields, one rule for ``CableRobot(...)`` and robot files:
:func:`validate_robot` and :class:`RobotValidationError` (it names the field)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._files import short_repr
from ._model import PULLEY_TOL
from .motion import MOTION_PATTERNS, MotionPattern
from .motion import motion_of as _motion

__all__ = ["RobotValidationError", "field_label", "home_reach", "validate_robot", "validate_pulleys",
           "validate_winches", "validate_cable_mass", "WINCH_FIELDS"]

#: the fields of a winch, the columns of a robot's ``winches`` (n, 8) array (:mod:`cdpr.winches`)
WINCH_FIELDS = ("drum_radius", "gear_ratio", "inertia", "viscous", "coulomb", "torque_max", "speed_max",
                "encoder_counts")
_WINCH_RULES = {
    "drum_radius": ("positive", "a positive finite number (m)"),
    "gear_ratio": ("positive", "a positive finite number (motor turns per drum turn)"),
    "inertia": ("positive", "a positive finite number (kg m^2, motor side)"),
    "viscous": ("non-negative", "a finite number >= 0 (N m s/rad, motor side)"),
    "coulomb": ("non-negative", "a finite number >= 0 (N m, motor side)"),
    "torque_max": ("positive", "a positive finite number (N m)"),
    "speed_max": ("positive", "a positive finite number (rad/s, motor side)"),
    "encoder_counts": ("count", "a whole number >= 1 (counts per motor revolution)"),
}

#: the array fields of a robot (validated into read-only float arrays)
_ARRAY_FIELDS = ("anchors", "attachments", "cable_stiffness", "tension_min", "tension_max", "inertia",
                 "center_of_mass", "gravity", "home_pose", "workspace_box", "pulley_radii", "pulley_axes",
                 "length_offsets", "winches", "cable_mass_per_length", "cable_ea")


class RobotValidationError(ValueError):
    """A value of a :class:`CableRobot` that breaks a rule.

    ``path`` names the field in the robot's terms, e.g. ``("tension_min", 2)`` or
    ``("anchors", 1, 0)``; ``expected`` says what is expected and ``got`` shows the value
    (bounded); the message joins them.  :func:`cdpr.load_robot` maps ``path`` to the
    robot file's field (``cables[2].tension_limits``) and raises a ``RobotFileError``.
    """

    def __init__(self, path: tuple, expected: str, got: str | None = None, robot: str = "") -> None:
        self.path = path
        self.expected = expected
        self.got = got
        self.robot = robot
        where = f"robot {short_repr(robot)}: " if robot else ""
        tail = "" if got is None else f"; got {got}"
        super().__init__(f"{where}field '{field_label(path)}': expected {expected}{tail}")

    def __reduce__(self):  # picklable (e.g. across processes) with its fields
        return (RobotValidationError, (self.path, self.expected, self.got, self.robot))


def field_label(path: tuple) -> str:
    """A path such as ``("anchors", 1, 0)`` as the text ``anchors[1][0]``."""
    head, *index = path
    if head == "tension_limits":  # the pair (tension_min[i], tension_max[i])
        return ", ".join(f"{f}[{index[0]}]" for f in ("tension_min", "tension_max")) if index else "tension_limits"
    return str(head) + "".join(f".{i}" if isinstance(i, str) else f"[{i}]" for i in index)


def _float_array(path: tuple, value: Any, what: str) -> NDArray[np.float64]:
    """``value`` as a new float array; bools, strings, None and ragged lists are refused."""
    def err() -> RobotValidationError:  # made when needed: showing the value costs more than the check
        return RobotValidationError(path, what, short_repr(value))

    if value is None or isinstance(value, (str, bytes)):
        raise err()
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        raise err() from None
    if a.dtype.kind not in "iuf":
        raise err()
    return np.array(a, dtype=float)


def _check_finite(path: tuple, a: NDArray[np.float64], what: str = "a finite number") -> None:
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise RobotValidationError(path + idx, what, short_repr(float(a[idx])))


def _vector(path: tuple, value: Any, size: int, unit: str = "") -> NDArray[np.float64]:
    a = _float_array(path, value, f"{size} numbers{unit}")
    if a.shape != (size,):
        raise RobotValidationError(path, f"{size} numbers{unit} (shape ({size},))", f"shape {a.shape}")
    _check_finite(path, a)
    return a


def _per_cable(path: tuple, value: Any, n: int, what: str) -> NDArray[np.float64]:
    a = _float_array(path, value, f"{what}: a number or {n} numbers, one per cable")
    if a.ndim > 1 or a.shape not in ((), (n,)):
        raise RobotValidationError(path, f"{what}: a number or {n} numbers, one per cable", f"shape {a.shape}")
    return np.array(np.broadcast_to(a, (n,)))


def _positive_scalar(path: tuple, value: Any, what: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise RobotValidationError(path, what, short_repr(value))
    a = _float_array(path, value, what)
    if a.size != 1:
        raise RobotValidationError(path, what, f"shape {a.shape}")
    x = float(a.reshape(-1)[0])
    if not (math.isfinite(x) and x > 0):
        raise RobotValidationError(path, what, short_repr(x))
    return x


def _text(path: tuple, value: Any, *, empty: bool = False) -> str:
    if not isinstance(value, str) or (not empty and not value.strip()):
        raise RobotValidationError(path, "a string" if empty else "a non-empty string", short_repr(value))
    return str(value)


def _inertia(mp: MotionPattern, value: Any) -> NDArray[np.float64]:
    path = ("inertia",)
    if mp.is_point:
        if value is not None:
            a = _float_array(path, value, f"no inertia for a {mp.name} point mass (None or an empty array)")
            if a.size and np.any(a != 0):
                raise RobotValidationError(path, f"no inertia for a {mp.name} point mass (None or an empty array)",
                                           short_repr(a.tolist()))
        return np.zeros((0, 0))
    if mp.rot_dof == 1:
        return np.array([[_positive_scalar(path, value, "a positive finite number (kg m^2)")]])
    a = _float_array(path, value, "a 3x3 matrix or [Ixx, Iyy, Izz] (kg m^2)")
    if a.shape == (3,):
        a = np.diag(a)
    if a.shape != (3, 3):
        raise RobotValidationError(path, "a 3x3 matrix or [Ixx, Iyy, Izz] (kg m^2)", f"shape {a.shape}")
    _check_finite(path, a)
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(a).max()))):
        raise RobotValidationError(path, "a symmetric matrix", short_repr(a.tolist()))
    if np.linalg.eigvalsh(a).min() <= 0:
        raise RobotValidationError(path, "a positive definite matrix", short_repr(a.tolist()))
    return a


def _field(cable: int, name: str) -> tuple:
    """The path of a cable's pulley field for :class:`RobotValidationError` (its label is
    the robot file's field name, e.g. ``cables[2].pulley.radius``)."""
    return (f"cables[{cable}].{name}",)


def _has_bool(value: Any, depth: int = 0) -> bool:
    """True when a (nested) list holds a bool (``np.asarray`` would read it as 0 or 1)."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, (list, tuple)) and depth < 3:
        return any(_has_bool(v, depth + 1) for v in value)
    return isinstance(value, np.ndarray) and value.dtype.kind == "b"


def _numbers(name: str, value: Any, shape: tuple[int, ...], what: str) -> NDArray[np.float64]:
    """``value`` as a float array of ``shape``; anything else is a ``ValueError`` naming ``name``."""
    err = RobotValidationError((name,), what, short_repr(value))
    if value is None or isinstance(value, (str, bytes)) or _has_bool(value):
        raise err
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise err from None
    if arr.dtype.kind not in "iuf":
        raise err
    if arr.shape != shape:
        raise RobotValidationError((name,), what, f"shape {arr.shape}")
    return np.array(arr, dtype=float)


def validate_pulleys(radii: Any, axes: Any, dim: int, length_offsets: Any, cables: Sequence[int] | None,
                     point_radius: bool, count: int | None = None,
                     names: tuple[str, str, str] = ("radii", "axes", "length_offsets"),
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The rules of :func:`cdpr.pulleys.check_pulleys` and of a robot's pulleys: ``(radii (k,),
    unit axes (k, dim), length offsets (k,))``, new float arrays.

    ``point_radius``: a radius of 0 is allowed (a point anchor; its axis is not used: it
    comes back normalised where it is finite and nonzero, else as zeros); ``count``: the number of pulleys (default: the
    number of radii); ``cables``: each pulley's cable index, for the field names
    (``cables[i].pulley.radius``, ``cables[i].pulley.axis``, ``cables[i].length_offset``);
    ``names``: the arguments' names, in the message of a wrong shape.
    """
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3; got {short_repr(dim)}")
    if count is None:
        shape: tuple[int, ...] = ()
        try:
            if radii is not None and not isinstance(radii, (str, bytes)):
                shape = np.shape(radii)
        except ValueError:  # ragged
            pass
        if len(shape) != 1:
            raise RobotValidationError((names[0],), "one radius per pulley (a 1-D list of numbers, m)",
                                       short_repr(radii))
        count = shape[0]
    k = count
    index = list(range(k)) if cables is None else [int(i) for i in cables]
    if len(index) != k:
        raise ValueError(f"cables: expected {k} cable indices, one per pulley; got {len(index)}")
    rad = _numbers(names[0], radii, (k,), f"{k} radii, one per pulley (m)")
    ax = _numbers(names[1], axes, (k, dim), f"a ({k}, {dim}) array: one {dim}-vector swivel axis per pulley")
    off = (np.zeros(k) if length_offsets is None else
           _numbers(names[2], length_offsets, (k,), f"{k} length offsets, one per pulley (m)"))
    least = "a finite number >= 0 (m; 0: a point anchor)" if point_radius else "a positive finite number (m)"
    for p, i in enumerate(index):
        ok_radius = np.isfinite(rad[p]) and (rad[p] >= 0 if point_radius else rad[p] > 0)
        if not ok_radius:
            raise RobotValidationError(_field(i, "pulley.radius"), least, short_repr(float(rad[p])))
        if not (np.isfinite(off[p]) and off[p] >= 0):
            raise RobotValidationError(_field(i, "length_offset"), "a finite number >= 0 (m)",
                                       short_repr(float(off[p])))
        if rad[p] == 0.0:  # a point anchor: the axis is not used (normalised where it can be)
            norm = float(np.sqrt(np.sum(ax[p] * ax[p]))) if np.all(np.isfinite(ax[p])) else 0.0
            ax[p] = ax[p] / norm if norm > PULLEY_TOL else 0.0
            continue
        if not np.all(np.isfinite(ax[p])):  # named by its component, as the other vectors' are
            j = int(np.argmin(np.isfinite(ax[p])))
            raise RobotValidationError(_field(i, f"pulley.axis[{j}]"), "a finite number", short_repr(float(ax[p][j])))
        norm = float(np.sqrt(np.sum(ax[p] * ax[p])))
        if not norm > PULLEY_TOL:
            raise RobotValidationError(_field(i, "pulley.axis"), f"a nonzero {dim}-vector (norm > {PULLEY_TOL:g})",
                                       short_repr(ax[p].tolist()))
        ax[p] = ax[p] / norm
    return rad, ax, off


def validate_winches(value: Any, n: int) -> NDArray[np.float64]:
    """A robot's ``winches``: None (no winches) or an (n, 8) array, columns
    :data:`WINCH_FIELDS`, a row of zeros for a cable without a winch; checked field by field
    (``RobotValidationError`` with the path ``("winches", i, field)``, the robot file's
    ``cables[i].winch.field``):

    * ``drum_radius``, ``gear_ratio``, ``inertia``, ``torque_max``, ``speed_max`` positive
      and finite; ``viscous``, ``coulomb`` finite and ``>= 0``; ``encoder_counts`` a whole
      number ``>= 1``;
    * ``coulomb < torque_max`` (a motor that cannot overcome its own friction never turns).
    """
    k = len(WINCH_FIELDS)
    if value is None:
        return np.zeros((n, k))
    what = f"an ({n}, {k}) array: one row per cable ({', '.join(WINCH_FIELDS)}), zeros for no winch"
    w = _float_array(("winches",), value, what)
    if w.shape != (n, k):
        raise RobotValidationError(("winches",), what, f"shape {w.shape}")
    for i in range(n):
        if not np.any(w[i] != 0.0) and np.all(np.isfinite(w[i])):
            continue
        for j, name in enumerate(WINCH_FIELDS):
            rule, expected = _WINCH_RULES[name]
            x = float(w[i, j])
            ok = math.isfinite(x) and (x > 0 if rule == "positive" else x >= 0 if rule == "non-negative"
                                       else x >= 1 and x == math.floor(x))
            if not ok:
                raise RobotValidationError(("winches", i, name), expected, short_repr(x))
        if not w[i, 4] < w[i, 5]:
            raise RobotValidationError(("winches", i, "coulomb"), f"a Coulomb friction below torque_max "
                                       f"({w[i, 5]:g} N m): the motor could not overcome it",
                                       short_repr(float(w[i, 4])))
    return w


def validate_cable_mass(mass_per_length: Any, ea: Any, n: int, pulley_radii: NDArray[np.float64],
                        length_offsets: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A robot's cable mass and axial rigidity (docs/sag.md): ``(mass_per_length (n,) kg/m,
    EA (n,) N)``, new float arrays.

    ``mass_per_length`` None (massless cables) or a number or n numbers, finite, ``>= 0``
    (0: today's massless straight cable); ``ea`` None or a number or n numbers, finite,
    ``>= 0`` N (0: not given, the cable's ``EA`` is then ``stiffness`` times its length at the
    home pose, :attr:`cdpr.CableRobot.axial_rigidity`).  A massive cable (mass > 0) over a
    pulley or with a length offset is refused: sag is modelled on the free span from a point
    anchor only.  Errors name ``cables[i].mass_per_length`` / ``cables[i].EA``.
    """
    mu = np.zeros(n) if mass_per_length is None else _per_cable(
        ("cable_mass_per_length",), mass_per_length, n, "mass per length (kg/m)")
    ea_arr = np.zeros(n) if ea is None else _per_cable(("cable_ea",), ea, n, "axial rigidity EA (N)")
    for i in range(n):
        if not (math.isfinite(mu[i]) and mu[i] >= 0.0):
            raise RobotValidationError(("cable_mass_per_length", i), "a finite number >= 0 (kg/m; 0: a massless "
                                       "cable)", short_repr(float(mu[i])))
        if not (math.isfinite(ea_arr[i]) and ea_arr[i] >= 0.0):
            raise RobotValidationError(("cable_ea", i), "a positive finite number (N; 0: not given, EA = stiffness "
                                       "times the cable's length at the home pose)", short_repr(float(ea_arr[i])))
        if mu[i] > 0.0 and pulley_radii[i] > 0.0:
            raise RobotValidationError(("cable_mass_per_length", i), "0 for a cable over a pulley (sagging cables "
                                       "are modelled from a point anchor only, docs/sag.md)", short_repr(float(mu[i])))
        if mu[i] > 0.0 and length_offsets[i] != 0.0:
            raise RobotValidationError(("cable_mass_per_length", i), "0 for a cable with a length_offset (a "
                                       "sagging cable's unstrained length is that of its free span from the "
                                       "anchor, docs/sag.md)", short_repr(float(mu[i])))
    return mu, ea_arr


def validate_robot(values: Mapping[str, Any]) -> dict[str, Any]:
    """Check every field of a robot and return them normalised (arrays float, read-only).

    ``values`` maps each :class:`CableRobot` field to its raw value.  The rules (the same
    for the constructor, for attribute assignment and, through it, for robot files):

    * ``name`` a non-empty string; ``motion`` one of ``2T``, ``1R2T``, ``3T``, ``3R3T``;
    * ``anchors`` (n, d) finite m, with n at least the degrees of freedom m;
      ``attachments`` (n, d) finite m (zeros, or None, for point masses);
    * ``cable_stiffness`` positive finite N/m; ``tension_min`` finite, ``>= 0``;
      ``tension_max`` not NaN (``+inf`` for no upper limit), ``>= tension_min`` (each a
      number for all cables or n numbers);
    * ``mass`` positive finite kg; ``inertia`` positive finite kg m^2 (``1R2T``) or a
      symmetric positive definite 3x3 (``3R3T``; ``[Ixx, Iyy, Izz]`` means the diagonal),
      none for point masses; ``center_of_mass`` (d,) finite m (the origin for point
      masses); ``gravity`` (d,) finite m/s^2 (None: no gravity);
    * no two cables with the same anchor and attachment (to ``np.allclose``);
    * ``cable_names`` n non-empty strings (empty: "cable 1", ...); ``home_pose`` None or m
      finite numbers; ``description`` a string; ``notes`` a mapping of strings to
      strings; ``references`` a list of strings;
    * ``workspace_box`` None or a (2, d) array of finite m: the lower and the upper corner
      of the box of platform positions (base frame) that the robot is meant to work in,
      lower <= upper in each coordinate (the default grid of a workspace analysis);
    * the position of ``home_pose`` within ``workspace_box`` (when both are given) and within
      :func:`home_reach`: between the anchors (their bounding box grown by the largest
      attachment distance), unbounded only in the direction gravity pulls;
    * cable names all different (a case event names a cable by its name);
    * ``pulley_radii`` None (no pulleys) or a number or n numbers, finite, >= 0 m (0: the
      cable leaves from a point anchor); ``pulley_axes`` (n, d), finite and nonzero where
      the radius is positive, normalised (zeros where it is 0); ``length_offsets`` None or a
      number or n numbers, finite, >= 0 m (docs/pulleys.md; the fields are named as the
      robot file names them, ``cables[i].pulley.radius`` ...); arrays of zeros for another
      number of cables mean none (so ``dataclasses.replace(robot, anchors=...)`` works on a
      robot without pulleys);
    * ``winches`` None (no winches) or an (n, 8) array (:func:`validate_winches`,
      docs/winches.md); a cable with a winch has the tension limit its drive can give:
      ``tension_max`` becomes ``min(tension_max, torque_max G / r)``, and a ``tension_min``
      above the drive's limit is refused naming ``cables[i].winch.torque_max``;
    * ``cable_mass_per_length`` None or a number or n numbers, finite, ``>= 0`` kg/m, and
      ``cable_ea`` None or a number or n numbers, finite, ``>= 0`` N (0: not given), by
      :func:`validate_cable_mass` (docs/sag.md: no sag over pulleys or with length offsets).

    Raises :class:`RobotValidationError` (a ``ValueError``) naming the first field that
    breaks a rule, what was expected and the value.
    """
    try:
        mp = _motion(values["motion"])
    except ValueError:
        raise RobotValidationError(("motion",), f"one of {', '.join(MOTION_PATTERNS)}",
                                   short_repr(values["motion"])) from None
    d, m = mp.dim, mp.dof
    out: dict[str, Any] = {"name": _text(("name",), values["name"]), "motion": mp}

    anchors = _float_array(("anchors",), values["anchors"], f"an (n, {d}) array of anchor points (m)")
    if anchors.ndim != 2 or anchors.shape[1] != d or anchors.shape[0] == 0:
        raise RobotValidationError(("anchors",), f"an (n, {d}) array of anchor points (m)", f"shape {anchors.shape}")
    n = anchors.shape[0]
    _check_finite(("anchors",), anchors)
    if n < m:
        raise RobotValidationError(("cables",), f"at least {m} cables for {mp.name} ({m} degrees of freedom)",
                                   f"{n} cables")
    if values["attachments"] is None and mp.is_point:
        attachments = np.zeros((n, d))
    else:
        attachments = _float_array(("attachments",), values["attachments"], f"an ({n}, {d}) array (m)")
        if attachments.shape != (n, d):
            raise RobotValidationError(("attachments",), f"an ({n}, {d}) array (m), one row per anchor",
                                       f"shape {attachments.shape}")
        _check_finite(("attachments",), attachments)
        if mp.is_point:
            bad = np.flatnonzero(np.any(attachments != 0, axis=1))
            if bad.size:
                i = int(bad[0])
                raise RobotValidationError(("attachments", i), f"the origin for a {mp.name} point mass",
                                           short_repr(attachments[i].tolist()))
    out["anchors"], out["attachments"] = anchors, attachments

    k = _per_cable(("cable_stiffness",), values["cable_stiffness"], n, "stiffness (N/m)")
    bad = np.flatnonzero(~(np.isfinite(k) & (k > 0)))
    if bad.size:
        i = int(bad[0])
        raise RobotValidationError(("cable_stiffness", i), "a positive finite number (N/m)", short_repr(float(k[i])))
    out["cable_stiffness"] = k

    lo = _per_cable(("tension_min",), values["tension_min"], n, "minimum tension (N)")
    hi = _per_cable(("tension_max",), values["tension_max"], n, "maximum tension (N)")
    for i in range(n):
        if not math.isfinite(lo[i]):
            raise RobotValidationError(("tension_min", i), "a finite number (N)", short_repr(float(lo[i])))
        if lo[i] < 0:
            raise RobotValidationError(("tension_min", i), "a minimum tension >= 0 (cables only pull)",
                                       short_repr(float(lo[i])))
        if math.isnan(hi[i]):
            raise RobotValidationError(("tension_max", i), "a number, not NaN (+inf for no upper limit)",
                                       short_repr(float(hi[i])))
        if lo[i] > hi[i]:
            raise RobotValidationError(("tension_limits", i), "[min, max] with min <= max",
                                       short_repr([float(lo[i]), float(hi[i])]))
    out["tension_min"], out["tension_max"] = lo, hi

    out["mass"] = _positive_scalar(("mass",), values["mass"], "a positive finite number (kg)")
    out["inertia"] = _inertia(mp, values["inertia"])
    com = values["center_of_mass"]
    out["center_of_mass"] = np.zeros(d) if com is None else _vector(("center_of_mass",), com, d, " (m)")
    if mp.is_point and np.any(out["center_of_mass"] != 0):
        raise RobotValidationError(("center_of_mass",), f"the origin for a {mp.name} point mass",
                                   short_repr(out["center_of_mass"].tolist()))
    g = values["gravity"]
    out["gravity"] = np.zeros(d) if g is None else _vector(("gravity",), g, d, " (m/s^2)")

    if n > 1:  # a cable must differ from every earlier one (same rule as np.allclose(c_i, c_j))
        same = (np.all(np.isclose(anchors[:, None], anchors[None]), axis=-1)
                & np.all(np.isclose(attachments[:, None], attachments[None]), axis=-1))
        for i in range(1, n):
            j = np.flatnonzero(same[i, :i])
            if j.size:
                raise RobotValidationError(("cables", i),
                                           f"a cable different from cables[{int(j[0])}] (same anchor and attachment)")

    names = values["cable_names"]
    if names is None or (isinstance(names, (list, tuple)) and len(names) == 0):
        out["cable_names"] = [f"cable {i + 1}" for i in range(n)]
    else:
        if not isinstance(names, (list, tuple)) or len(names) != n:
            raise RobotValidationError(("cable_names",), f"a list of {n} names, one per cable", short_repr(names))
        out["cable_names"] = [_text(("cable_names", i), v) for i, v in enumerate(names)]
    first: dict[str, int] = {}
    for i, name in enumerate(out["cable_names"]):
        if name in first:
            raise RobotValidationError(
                ("cable_names", i), f"a name no other cable has (cables[{first[name]}] has it too; an unnamed "
                "cable k is called 'cable k')", repr(name) if len(name) <= 200 else short_repr(name))
        first[name] = i
    home = values["home_pose"]
    out["home_pose"] = None if home is None else _vector(("home_pose",), home, m, f" (the {mp.name} array form)")
    desc = values["description"]
    out["description"] = "" if desc is None else _text(("description",), desc, empty=True)
    notes = values["notes"]
    if notes is None:
        notes = {}
    if not isinstance(notes, Mapping):
        raise RobotValidationError(("notes",), "a mapping of topic to text (strings)", short_repr(notes))
    for key, text in notes.items():
        if not (isinstance(key, str) and isinstance(text, str)):
            raise RobotValidationError(("notes", str(key)), "a topic (a string) and its text (a string)",
                                       short_repr(text if isinstance(key, str) else key))
    out["notes"] = dict(notes)
    refs = values["references"]
    if refs is None:
        refs = []
    if not isinstance(refs, (list, tuple)):
        raise RobotValidationError(("references",), "a list of strings", short_repr(refs))
    for i, ref in enumerate(refs):
        if not isinstance(ref, str):
            raise RobotValidationError(("references", i), "a reference (a string)", short_repr(ref))
    out["references"] = list(refs)
    out["workspace_box"] = _workspace_box(values["workspace_box"], d)
    radii, axes, offsets = (_none_when_zeros(values.get(key), n) for key in ("pulley_radii", "pulley_axes",
                                                                            "length_offsets"))
    if radii is not None and not isinstance(radii, (str, bytes)) and np.ndim(radii) == 0:
        radii = [radii] * n
    if radii is not None and axes is None:
        raise RobotValidationError(("pulley_axes",), f"an ({n}, {d}) array: the swivel axis of each cable's pulley "
                                   "(given pulley_radii)")
    if offsets is not None and not isinstance(offsets, (str, bytes)) and np.ndim(offsets) == 0:
        offsets = [offsets] * n
    out["pulley_radii"], out["pulley_axes"], out["length_offsets"] = validate_pulleys(
        np.zeros(n) if radii is None else radii, np.zeros((n, d)) if axes is None else axes, d, offsets, None,
        point_radius=True, count=n, names=("pulley_radii", "pulley_axes", "length_offsets"))
    winches = _none_when_zeros(values.get("winches"), n)
    out["winches"] = validate_winches(winches, n)
    out["cable_mass_per_length"], out["cable_ea"] = validate_cable_mass(
        _none_when_zeros(values.get("cable_mass_per_length"), n), _none_when_zeros(values.get("cable_ea"), n), n,
        out["pulley_radii"], out["length_offsets"])
    _drive_limits(out)
    if out["home_pose"] is not None:
        _check_home_position(out["home_pose"][:d], out)

    for key in _ARRAY_FIELDS:
        if out[key] is not None:
            out[key] = _frozen(out[key])
    return out


def _drive_limits(out: dict[str, Any]) -> None:
    """``tension_max`` lowered to the drives' ``T_max = torque_max G / r`` where a cable has a
    winch; a ``tension_min`` the drive cannot give is refused (its ``torque_max`` named)."""
    w = out["winches"]
    has = w[:, 0] > 0.0
    if not np.any(has):
        return
    drive = np.full(w.shape[0], np.inf)
    drive[has] = w[has, 5] * w[has, 1] / w[has, 0]
    lo = out["tension_min"]
    for i in np.flatnonzero(has):
        if lo[i] > drive[i]:
            raise RobotValidationError(
                ("winches", int(i), "torque_max"), f"a torque that gives the cable's minimum tension {lo[i]:g} N "
                f"(the drive gives at most torque_max G / r = {drive[i]:.6g} N)", short_repr(float(w[i, 5])))
    out["tension_max"] = np.minimum(out["tension_max"], drive)


def _none_when_zeros(value: Any, n: int) -> Any:
    """None for a value that says "none" for another number of cables than n: an array of
    zeros (``dataclasses.replace(robot, anchors=fewer)`` on a robot without pulleys)."""
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf" and value.ndim >= 1 and value.shape[0] != n \
            and not np.any(value):
        return None
    return value


def _workspace_box(value: Any, d: int) -> NDArray[np.float64] | None:
    """``None`` or the (2, d) box ``[lower, upper]`` of positions (m), checked."""
    if value is None:
        return None
    what = f"a (2, {d}) array: the lower and the upper corner of the box of positions (m)"
    box = _float_array(("workspace_box",), value, what)
    if box.shape != (2, d):
        raise RobotValidationError(("workspace_box",), what, f"shape {box.shape}")
    _check_finite(("workspace_box.lower",), box[0])
    _check_finite(("workspace_box.upper",), box[1])
    bad = np.flatnonzero(box[0] > box[1])
    if bad.size:
        i = int(bad[0])
        raise RobotValidationError(("workspace_box",),
                                   f"lower <= upper in each coordinate (lower[{i}] > upper[{i}])",
                                   short_repr({"lower": box[0].tolist(), "upper": box[1].tolist()}))
    return box


def home_reach(anchors: NDArray[np.float64], attachments: NDArray[np.float64],
               gravity: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The box ``(lower, upper)`` (each (d,), m, base frame) in which a platform's reference
    point can sit: the anchors' bounding box grown on every side by the largest distance of an
    attachment point from the reference point (the cables' ends may then still lie between
    the anchors), and open below along gravity (a suspended platform hangs under its
    anchors): in a coordinate in which gravity pulls, the side it pulls toward is unbounded.
    """
    grow = float(np.linalg.norm(attachments, axis=1).max()) if attachments.size else 0.0
    lower = anchors.min(axis=0) - grow
    upper = anchors.max(axis=0) + grow
    lower = np.where(gravity < 0, -np.inf, lower)
    upper = np.where(gravity > 0, np.inf, upper)
    return lower, upper


_AXES = "xyz"


def _check_home_position(position: NDArray[np.float64], out: Mapping[str, Any]) -> None:
    """The home position lies within the ``workspace_box`` when there is one, and within
    :func:`home_reach` of the anchors (not above a suspended robot's anchors, not outside a
    planar frame)."""
    box = out["workspace_box"]
    shown = short_repr(out["home_pose"].tolist())
    if box is not None:
        bad = np.flatnonzero((position < box[0]) | (position > box[1]))
        if bad.size:
            i = int(bad[0])
            raise RobotValidationError(
                ("home_pose",), f"a position within the workspace_box (its {_AXES[i]} = {position[i]:g} m is "
                f"outside [{box[0][i]:g}, {box[1][i]:g}] m)", shown)
    lower, upper = home_reach(out["anchors"], out["attachments"], out["gravity"])
    bad = np.flatnonzero((position < lower) | (position > upper))
    if bad.size:
        i = int(bad[0])
        side = f"above the highest anchor's reach {upper[i]:g} m" if position[i] > upper[i] else \
            f"below the lowest anchor's reach {lower[i]:g} m"
        raise RobotValidationError(
            ("home_pose",), "a position between the anchors (their bounding box grown by the largest attachment "
            f"distance, open below along gravity): its {_AXES[i]} = {position[i]:g} m is {side}", shown)


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """A read-only view of a read-only array (so ``flags.writeable = True`` is refused too)."""
    a.flags.writeable = False
    view = a.view()
    view.flags.writeable = False
    return view
