"""Robot descriptions: motion patterns, poses and :class:`CableRobot`.

Conventions (see ``docs/conventions.md``):

* SI units everywhere.
* A pose is ``Pose(position, rotation)``: the platform reference point in the base
  frame and the platform-to-base rotation matrix (identity for point masses).
* Array forms of a pose, accepted by every public function:
  ``2T`` ``(x, y)``; ``1R2T`` ``(x, y, phi)``; ``3T`` ``(x, y, z)``;
  ``3R3T`` ``(x, y, z, rx, ry, rz)`` with ``(rx, ry, rz)`` a rotation vector
  (axis times angle, base frame).  A leading axis makes a batch of poses.
* Small pose changes ``dX = (dp, dtheta)``: ``p <- p + dp``,
  ``R <- expm(skew(dtheta)) R`` (``dtheta`` in the base frame).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ._files import short_repr
from ._model import MOTION_CODES

__all__ = [
    "MotionPattern",
    "MOTION_PATTERNS",
    "Pose",
    "CableRobot",
    "RobotValidationError",
    "validate_robot",
    "check_rotation",
    "ROTATION_TOL",
    "pose_arrays",
    "pose_coordinates",
    "perturb_pose",
    "planar_rotation",
    "so3_left_jacobian",
]


class MotionPattern(str):
    """A motion pattern: the string ``"2T"``, ``"1R2T"``, ``"3T"`` or ``"3R3T"`` itself
    (so ``robot.motion == "1R2T"``), with its spatial dimension ``dim``, degrees of
    freedom ``dof`` and rotational degrees of freedom ``rot_dof`` (0, 1 or 3).
    """

    dim: int
    dof: int
    rot_dof: int

    def __new__(cls, name: str, dim: int, dof: int, rot_dof: int) -> "MotionPattern":
        obj = super().__new__(cls, name)
        obj.dim, obj.dof, obj.rot_dof = dim, dof, rot_dof
        return obj

    def __reduce__(self):
        return (MotionPattern, (str(self), self.dim, self.dof, self.rot_dof))

    @property
    def name(self) -> str:
        """The pattern's name as a plain string."""
        return str(self)

    @property
    def code(self) -> int:
        """The kernels' integer code of this pattern (``cdpr._model.MOTION_CODES``)."""
        return MOTION_CODES[str(self)]

    @property
    def is_point(self) -> bool:
        """True for point-mass patterns (no rotation)."""
        return self.rot_dof == 0

    @property
    def wrench_index3d(self) -> tuple[int, ...]:
        """Indices of this pattern's coordinates inside a spatial 6-vector ``(f, m)``."""
        return {"2T": (0, 1), "1R2T": (0, 1, 5), "3T": (0, 1, 2), "3R3T": (0, 1, 2, 3, 4, 5)}[self.name]


MOTION_PATTERNS: dict[str, MotionPattern] = {
    "2T": MotionPattern("2T", 2, 2, 0),
    "1R2T": MotionPattern("1R2T", 2, 3, 1),
    "3T": MotionPattern("3T", 3, 3, 0),
    "3R3T": MotionPattern("3R3T", 3, 6, 3),
}


def planar_rotation(phi: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices ``(..., 2, 2)`` for angles ``phi`` (rad)."""
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


@dataclass(frozen=True)
class Pose:
    """Platform pose: ``position`` (d,) or (N, d) in m; ``rotation`` (d, d) or (N, d, d).

    ``rotation`` maps platform-frame vectors to the base frame; ``None`` means identity.
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float)
        object.__setattr__(self, "position", p)
        if self.rotation is not None:
            R = np.asarray(self.rotation, dtype=float)
            check_rotation(R)
            object.__setattr__(self, "rotation", R)

    def __len__(self) -> int:
        if self.position.ndim == 1:
            raise TypeError("a single Pose has no length; it is not a batch")
        return self.position.shape[0]


#: largest deviation from orthogonality, ``max |R^T R - I|``, accepted in a rotation matrix
ROTATION_TOL = 1e-9


def check_rotation(R: NDArray[np.float64]) -> None:
    """Refuse (``ValueError``) anything but rotation matrices ``(d, d)`` or ``(N, d, d)``.

    A rotation is orthogonal (``max |R^T R - I| <= ROTATION_TOL``; its entries are at most
    1, so the tolerance is relative) with determinant +1 (a reflection is refused).
    """
    if R.ndim not in (2, 3) or R.shape[-1] != R.shape[-2] or R.shape[-1] not in (2, 3):
        raise ValueError(f"Pose.rotation must be a (d, d) or (N, d, d) matrix with d = 2 or 3; got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError("Pose.rotation contains NaN or infinite values")
    R3 = R.reshape(-1, R.shape[-1], R.shape[-1])
    d = R3.shape[-1]
    dev = np.abs(np.einsum("kji,kjl->kil", R3, R3) - np.eye(d)).max(axis=(1, 2))
    det = np.linalg.det(R3)
    bad = np.flatnonzero((dev > ROTATION_TOL) | (det <= 0))
    if bad.size:
        k = int(bad[0])
        where = f" (pose {k} of the batch)" if R.ndim == 3 else ""
        if dev[k] > ROTATION_TOL:
            raise ValueError(f"Pose.rotation{where} is not a rotation matrix: not orthogonal "
                             f"(max |R^T R - I| = {dev[k]:.3g} > {ROTATION_TOL:g})")
        raise ValueError(f"Pose.rotation{where} is not a rotation matrix: determinant {det[k]:.6g}, "
                         "not +1 (a reflection)")


def _motion(obj: Any) -> MotionPattern:
    """The motion pattern of a name, a :class:`MotionPattern` or a robot; ``ValueError`` otherwise."""
    if isinstance(obj, MotionPattern):
        return obj
    if isinstance(obj, str):
        try:
            return MOTION_PATTERNS[obj]
        except KeyError:
            raise ValueError(
                f"unknown motion pattern {short_repr(obj)}; expected one of {', '.join(MOTION_PATTERNS)}"
            ) from None
    motion = getattr(obj, "motion", None)
    if isinstance(motion, MotionPattern):
        return motion
    if isinstance(motion, str):  # e.g. a SimulationResult, whose motion is its name
        return _motion(motion)
    raise ValueError(
        f"expected a motion pattern (one of {', '.join(MOTION_PATTERNS)}) or a robot; got {short_repr(obj)}"
    )


def pose_arrays(
    motion: MotionPattern | str | "CableRobot", pose: Pose | ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    """Validate a pose (or batch) and return ``(p (N, d), R (N, d, d), batched)``.

    Raises ``ValueError`` naming the shape that arrived when it does not fit the
    motion pattern, or when it holds NaN or infinite numbers.
    """
    mp = _motion(motion)
    d = mp.dim
    if isinstance(pose, Pose):
        p = pose.position
        batched = p.ndim == 2
        if p.ndim not in (1, 2) or p.shape[-1] != d:
            raise ValueError(
                f"Pose.position must have shape ({d},) or (N, {d}) for {mp.name}; got {p.shape}"
            )
        p2 = p.reshape(-1, d)
        if pose.rotation is None:
            R = np.broadcast_to(np.eye(d), (p2.shape[0], d, d))
        else:
            R = pose.rotation
            if R.shape[-2:] != (d, d) or R.ndim not in (2, 3):
                raise ValueError(
                    f"Pose.rotation must have shape ({d}, {d}) or (N, {d}, {d}); got {R.shape}"
                )
            R = np.broadcast_to(R.reshape(-1, d, d), (p2.shape[0], d, d))
            if mp.is_point and not np.allclose(R, np.eye(d)):
                raise ValueError(f"a {mp.name} point-mass pose has no rotation; got a non-identity one")
        if not (np.all(np.isfinite(p2)) and np.all(np.isfinite(R))):
            raise ValueError("pose contains NaN or infinite values")
        return p2, R, batched
    x = np.asarray(pose, dtype=float)
    if x.ndim not in (1, 2) or x.shape[-1] != mp.dof:
        raise ValueError(
            f"a {mp.name} pose array must have shape ({mp.dof},) or (N, {mp.dof}); got {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        raise ValueError("pose contains NaN or infinite values")
    batched = x.ndim == 2
    x2 = x.reshape(-1, mp.dof)
    p = x2[:, :d]
    if mp.name == "1R2T":
        R = planar_rotation(x2[:, 2])
    elif mp.name == "3R3T":
        R = Rotation.from_rotvec(x2[:, 3:6]).as_matrix().reshape(-1, 3, 3)
    else:
        R = np.broadcast_to(np.eye(d), (x2.shape[0], d, d))
    return p, R, batched


def pose_coordinates(motion: MotionPattern | str, p: ArrayLike, R: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`pose_arrays` for array forms: ``(N, m)`` coordinates from ``p``, ``R``."""
    mp = _motion(motion)
    p = np.asarray(p, dtype=float).reshape(-1, mp.dim)
    R = np.asarray(R, dtype=float).reshape(-1, mp.dim, mp.dim)
    if mp.name == "1R2T":
        return np.column_stack([p, np.arctan2(R[:, 1, 0], R[:, 0, 0])])
    if mp.name == "3R3T":
        return np.column_stack([p, Rotation.from_matrix(R).as_rotvec().reshape(-1, 3)])
    return p.copy()


def so3_left_jacobian(theta: ArrayLike) -> NDArray[np.float64]:
    """Left Jacobian of SO(3): base-frame angular velocity per rate of the rotation vector."""
    theta = np.asarray(theta, dtype=float)
    a = float(np.linalg.norm(theta))
    S = np.array([[0, -theta[2], theta[1]], [theta[2], 0, -theta[0]], [-theta[1], theta[0], 0]])
    if a < 1e-8:
        return np.eye(3) + 0.5 * S
    return np.eye(3) + (1 - np.cos(a)) / a**2 * S + (a - np.sin(a)) / a**3 * (S @ S)


def _expm_skew(theta: NDArray[np.float64]) -> NDArray[np.float64]:
    return Rotation.from_rotvec(np.asarray(theta, dtype=float).reshape(-1, 3)).as_matrix().reshape(-1, 3, 3)


def perturb_pose(motion: MotionPattern | str, pose: Pose | ArrayLike, dX: ArrayLike) -> Pose:
    """Apply a small change ``dX`` (m,) to a single pose: ``p + dp``, ``expm(skew(dtheta)) R``."""
    mp = _motion(motion)
    p, R, _ = pose_arrays(mp, pose)
    dX = np.asarray(dX, dtype=float)
    d = mp.dim
    p_new = p[0] + dX[:d]
    if mp.name == "1R2T":
        R_new = planar_rotation(dX[2]) @ R[0]
    elif mp.name == "3R3T":
        R_new = _expm_skew(dX[3:6])[0] @ R[0]
    else:
        R_new = R[0]
    return Pose(p_new, R_new)


# --- validation of a robot's values ------------------------------------------------------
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
    return str(head) + "".join(f"[{i}]" for i in index)


def _float_array(path: tuple, value: Any, what: str) -> NDArray[np.float64]:
    """``value`` as a new float array; bools, strings, None and ragged lists are refused."""
    err = RobotValidationError(path, what, short_repr(value))
    if value is None or isinstance(value, (str, bytes)):
        raise err
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        raise err from None
    if a.dtype.kind not in "iuf":
        raise err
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
      strings; ``references`` a list of strings.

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
    home = values["home_pose"]
    out["home_pose"] = None if home is None else _vector(("home_pose",), home, m, f" (the {mp.name} array form)")
    desc = values["description"]
    out["description"] = "" if desc is None else _text(("description",), desc, empty=True)
    notes = values["notes"]
    if notes is None:
        notes = {}
    if not isinstance(notes, Mapping) or not all(isinstance(k, str) and isinstance(v, str) for k, v in notes.items()):
        raise RobotValidationError(("notes",), "a mapping of topic to text (strings)", short_repr(notes))
    out["notes"] = dict(notes)
    refs = values["references"]
    if refs is None:
        refs = []
    if not isinstance(refs, (list, tuple)) or not all(isinstance(v, str) for v in refs):
        raise RobotValidationError(("references",), "a list of strings", short_repr(refs))
    out["references"] = list(refs)

    for key in _ARRAY_FIELDS:
        if out[key] is not None:
            out[key] = _frozen(out[key])
    return out


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """A read-only view of a read-only array (so ``flags.writeable = True`` is refused too)."""
    a.flags.writeable = False
    view = a.view()
    view.flags.writeable = False
    return view


_ARRAY_FIELDS = ("anchors", "attachments", "cable_stiffness", "tension_min", "tension_max", "inertia",
                 "center_of_mass", "gravity", "home_pose")


@dataclass(eq=False)
class CableRobot:
    """A cable-driven parallel robot with one rigid platform (or a point mass).

    Attributes (n cables, d = spatial dimension, r = rotational dof):

    * ``anchors`` (n, d) m, base frame; ``attachments`` (n, d) m, platform frame.
    * ``cable_stiffness`` (n,) N/m: ``t_i = k_i (l_i - l0_i)`` when taut.
    * ``tension_min``, ``tension_max`` (n,) N.
    * ``mass`` kg; ``inertia`` (r, r) kg m^2 about the centre of mass, platform frame
      (``(1, 1)`` for planar rigid bodies, ``(0, 0)`` for point masses).
    * ``center_of_mass`` (d,) m, platform frame; ``gravity`` (d,) m/s^2, base frame.
    * ``revision``: an integer, 0 after construction, increased by every change.

    Every value is checked when the robot is built (:func:`validate_robot`; a
    ``ValueError`` names the field and the value), and the arrays are stored read-only:
    ``robot.tension_max[0] = 5`` raises.  Assigning a field (``robot.tension_max = 60.0``)
    checks the whole robot again, changes nothing if a rule breaks, and increases
    ``revision`` (compiled kernels cache the robot under its revision).
    """

    name: str
    motion: MotionPattern
    anchors: NDArray[np.float64]
    attachments: NDArray[np.float64]
    cable_stiffness: NDArray[np.float64]
    tension_min: NDArray[np.float64]
    tension_max: NDArray[np.float64]
    mass: float
    inertia: NDArray[np.float64]
    center_of_mass: NDArray[np.float64]
    gravity: NDArray[np.float64]
    cable_names: list[str] = field(default_factory=list)
    home_pose: NDArray[np.float64] | None = None
    description: str = ""
    notes: dict[str, str] = field(default_factory=dict)
    references: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        checked = self._checked(self.__dict__)
        for key, value in checked.items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "revision", 0)

    def _checked(self, values: Mapping[str, Any]) -> dict[str, Any]:
        try:
            return validate_robot({f: values.get(f) for f in _FIELDS})
        except RobotValidationError as exc:
            name = values.get("name")
            raise RobotValidationError(exc.path, exc.expected, exc.got,
                                       name if isinstance(name, str) else "") from None

    def __setattr__(self, key: str, value: Any) -> None:
        if key == "revision":
            raise AttributeError("CableRobot.revision is kept by the robot (it counts the changes)")
        if key in _FIELD_SET and "revision" in self.__dict__:
            values = {f: self.__dict__[f] for f in _FIELDS}
            values[key] = value
            checked = self._checked(values)
            for k, v in checked.items():
                object.__setattr__(self, k, v)
            object.__setattr__(self, "revision", self.__dict__["revision"] + 1)
            return
        object.__setattr__(self, key, value)

    def __getstate__(self) -> dict[str, Any]:
        # private caches (e.g. compiled models) are not copied: a copy builds its own
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        checked = self._checked(state)
        for k, v in checked.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "revision", int(state.get("revision", 0)))

    # --- sizes -----------------------------------------------------------------
    @property
    def n_cables(self) -> int:
        """Number of cables n."""
        return self.anchors.shape[0]

    @property
    def dof(self) -> int:
        """Degrees of freedom m of the motion pattern."""
        return self.motion.dof

    @property
    def redundancy(self) -> int:
        """Degree of redundancy ``n - m`` (0 means fully constrained, no redundancy)."""
        return self.n_cables - self.dof

    # --- convenience -------------------------------------------------------------
    def home(self) -> NDArray[np.float64]:
        """Home pose as an array: the file's ``home_pose``, else the anchors' centroid."""
        if self.home_pose is not None:
            return self.home_pose.copy()
        x = np.zeros(self.dof)
        x[: self.motion.dim] = self.anchors.mean(axis=0)
        return x

    def cable_lengths(self, pose: Pose | ArrayLike) -> NDArray[np.float64]:
        """Cable lengths ``l`` (n,) or (N, n), m."""
        from .kinematics import cable_lengths

        return cable_lengths(self, pose)

    def jacobian(self, pose: Pose | ArrayLike) -> NDArray[np.float64]:
        """Jacobian ``J = dl/dX`` (n, m) or (N, n, m); paper eq. (1)."""
        from .kinematics import jacobian

        return jacobian(self, pose)

    def structure_matrix(self, pose: Pose | ArrayLike) -> NDArray[np.float64]:
        """Structure matrix ``A^T = -J^T`` (m, n) or (N, m, n); paper eq. (6)."""
        from .kinematics import structure_matrix

        return structure_matrix(self, pose)

    def __repr__(self) -> str:
        return (
            f"CableRobot(name={self.name!r}, motion={self.motion.name!r}, n_cables={self.n_cables}, "
            f"dof={self.dof}, mass={self.mass})"
        )


_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(CableRobot))
_FIELD_SET = frozenset(_FIELDS)
