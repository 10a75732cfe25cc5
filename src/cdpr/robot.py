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

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ._files import short_repr
from ._geometry import geometry_arrays, lengths_arrays, structure_from_geometry
from ._model import PULLEY_OK
from ._robot_validation import RobotValidationError, field_label, home_reach, validate_robot
from .motion import MOTION_PATTERNS, MotionPattern
from .motion import motion_of as _motion
from .pulleys import STATUS_TEXT, Pulleys, cable_paths, swivel_references
from .winches import Winch, drive_tension_max, winch_of

__all__ = [
    "MotionPattern",
    "MOTION_PATTERNS",
    "Pose",
    "CableRobot",
    "RobotValidationError",
    "field_label",
    "validate_robot",
    "home_reach",
    "check_rotation",
    "ROTATION_TOL",
    "pose_arrays",
    "pose_coordinates",
    "perturb_pose",
    "planar_rotation",
    "so3_left_jacobian",
]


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
        R = Rotation.from_rotvec(x2[:, 3:6].copy()).as_matrix().reshape(-1, 3, 3)  # (SciPy refuses read-only)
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
    * ``workspace_box`` None or (2, d) m, base frame: the lower and the upper corner of the
      box of positions the robot is meant to work in (e.g. a CASPR model's ``q_min`` /
      ``q_max``); the default grid of a workspace analysis.
    * ``pulley_radii`` (n,) m: the radius of each cable's swivelling exit pulley, 0 for a
      cable that leaves from its anchor point; ``pulley_axes`` (n, d): each pulley's unit
      swivel axis, the direction the cable travels as it arrives at the anchor (zero rows
      where there is no pulley); ``length_offsets`` (n,) m: cable between the winch and the
      anchor, added to every length.  None gives no pulleys and no offsets
      (docs/pulleys.md).
    * ``winches`` (n, 8): each cable's winch drivetrain, columns
      :data:`cdpr.winches.WINCH_FIELDS` (drum radius m, gear ratio, motor-side inertia
      kg m^2, viscous N m s/rad, Coulomb N m, torque limit N m, speed limit rad/s, encoder
      counts per motor revolution), a row of zeros for a cable without one; None gives
      none (docs/winches.md).  A cable with a winch has ``tension_max`` at most its drive's
      ``torque_max G / r``; drives that cannot hold the platform's weight at the home pose
      are refused.
    * ``cable_mass_per_length`` (n,) kg/m: 0 for today's massless straight cable; a cable
      with mass is an elastic catenary under the robot's gravity (docs/sag.md; not over a
      pulley, not with a length offset).  ``cable_ea`` (n,) N: the cable's axial rigidity
      EA as given, 0 where not given (then ``axial_rigidity`` is ``cable_stiffness`` times
      the cable's length at the home pose).  None gives zeros.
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
    workspace_box: NDArray[np.float64] | None = None
    # None in the constructor means none; validated, always arrays (so typed as arrays)
    pulley_radii: NDArray[np.float64] = None  # type: ignore[assignment]
    pulley_axes: NDArray[np.float64] = None  # type: ignore[assignment]
    length_offsets: NDArray[np.float64] = None  # type: ignore[assignment]
    winches: NDArray[np.float64] = None  # type: ignore[assignment]
    cable_mass_per_length: NDArray[np.float64] = None  # type: ignore[assignment]
    cable_ea: NDArray[np.float64] = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        checked = self._checked(self.__dict__)
        for key, value in checked.items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "revision", 0)

    def _checked(self, values: Mapping[str, Any]) -> dict[str, Any]:
        try:
            checked = validate_robot({f: values.get(f) for f in _FIELDS})
            _check_pulleys_at_home(checked)
            _check_drives_hold_weight(checked)
            return checked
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

    @property
    def has_pulleys(self) -> bool:
        """Whether any cable leaves over a pulley (a positive ``pulley_radii`` entry)."""
        return bool(np.any(self.pulley_radii > 0.0))

    @property
    def has_winches(self) -> bool:
        """Whether every cable has a winch drivetrain (the ``torque`` winch mode needs it)."""
        return bool(np.all(self.winches[:, 0] > 0.0))

    @property
    def has_sag(self) -> bool:
        """Whether any cable has mass (a positive ``cable_mass_per_length``): an elastic
        catenary in :mod:`cdpr.statics` and the own plant (docs/sag.md)."""
        return bool(np.any(self.cable_mass_per_length > 0.0))

    @property
    def cable_weights(self) -> NDArray[np.float64]:
        """(n,) N/m: each cable's weight per unstrained metre, ``mass_per_length |gravity|``."""
        return self.cable_mass_per_length * float(np.linalg.norm(self.gravity))

    @property
    def axial_rigidity(self) -> NDArray[np.float64]:
        """(n,) N: each cable's EA, the one given (``cable_ea``) or, where none is, the
        straight cable's ``cable_stiffness`` times its length at the home pose (docs/sag.md)."""
        given = self.cable_ea > 0.0
        if np.all(given):
            return np.array(self.cable_ea)
        return np.where(given, self.cable_ea, self.cable_stiffness * self.cable_lengths(self.home()))

    def winch(self, cable: int) -> "Winch | None":
        """Cable ``cable``'s :class:`~cdpr.winches.Winch`, None without one."""
        return winch_of(self.winches, cable)

    @property
    def pulley_references(self) -> NDArray[np.float64]:
        """(n, d) unit vectors perpendicular to the pulley axes, where the swivel angle is 0
        (:func:`cdpr.pulleys.swivel_references`; zero rows where there is no pulley)."""
        refs = swivel_references(np.where(self.pulley_radii[:, None] > 0.0, self.pulley_axes, 1.0))
        return np.where(self.pulley_radii[:, None] > 0.0, refs, 0.0)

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
        p, R, batched = pose_arrays(self, pose)
        lengths = lengths_arrays(self, p, R)
        return lengths if batched else lengths[0]

    def jacobian(self, pose: Pose | ArrayLike) -> NDArray[np.float64]:
        """Jacobian ``J = dl/dX`` (n, m) or (N, n, m); paper eq. (1)."""
        return -np.swapaxes(self.structure_matrix(pose), -1, -2)

    def structure_matrix(self, pose: Pose | ArrayLike) -> NDArray[np.float64]:
        """Structure matrix ``A^T = -J^T`` (m, n) or (N, m, n); paper eq. (6)."""
        p, R, batched = pose_arrays(self, pose)
        AT = structure_from_geometry(self, geometry_arrays(self, p, R))
        return AT if batched else AT[0]

    def __repr__(self) -> str:
        return (
            f"CableRobot(name={self.name!r}, motion={self.motion.name!r}, n_cables={self.n_cables}, "
            f"dof={self.dof}, mass={self.mass})"
        )


def _check_pulleys_at_home(values: Mapping[str, Any]) -> None:
    """A pulley the attachment point reaches at the home pose (inside the wheel, or on the
    swivel axis) is refused, naming the cable's ``pulley`` (docs/pulleys.md)."""
    radii = values["pulley_radii"]
    if not np.any(radii > 0.0):
        return
    p, R = _home_frame(values)
    B = p[:, None, :] + np.einsum("kij,nj->kni", R, values["attachments"])
    axes = values["pulley_axes"]
    refs = swivel_references(np.where(radii[:, None] > 0.0, axes, 1.0))
    _, _, _, status = cable_paths(values["anchors"], Pulleys(radii, axes, values["length_offsets"], refs), B)
    bad = np.flatnonzero(status[0] != PULLEY_OK)
    if bad.size:
        i = int(bad[0])
        where = "the home_pose" if values["home_pose"] is not None else "the home pose (the anchors' centroid)"
        raise RobotValidationError((f"cables[{i}].pulley",), "a pulley the attachment point does not reach: at "
                                   f"{where} it is {STATUS_TEXT[int(status[0, i])].split(': ', 1)[1]}")


def _home_frame(values: Mapping[str, Any]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The platform's position (1, d) and rotation (1, d, d) at the robot's home pose (the
    anchors' centroid, unrotated, where it gives none)."""
    mp = values["motion"]
    home = values["home_pose"]
    if home is None:
        home = np.zeros(mp.dof)
        home[: mp.dim] = values["anchors"].mean(axis=0)
    p, R, _ = pose_arrays(mp, home)
    return p, R


def _check_drives_hold_weight(values: Mapping[str, Any]) -> None:
    """Winch drives whose tension limits (``torque_max G / r``) cannot hold the platform's
    weight at the home pose, where the tensions without the drives' limits could, are refused naming
    the winches' ``torque_max`` and the tensions the weight needs (docs/winches.md)."""
    winches = values["winches"]
    has = winches[:, 0] > 0.0
    if not np.any(has) or not np.any(values["gravity"]):
        return
    drive = drive_tension_max(winches)
    n = winches.shape[0]
    hi = values["tension_max"]
    if not np.any(drive <= hi):
        return  # the drives limit no cable
    mp = values["motion"]
    p, R = _home_frame(values)
    radii = values["pulley_radii"]
    refs = swivel_references(np.where(radii[:, None] > 0.0, values["pulley_axes"], 1.0))
    view = _GeometryView(values["anchors"], values["attachments"], mp, bool(np.any(radii > 0.0)),
                         values["length_offsets"], radii, values["pulley_axes"],
                         np.where(radii[:, None] > 0.0, refs, 0.0))
    try:
        AT = structure_from_geometry(view, geometry_arrays(view, p, R))[0]
    except ValueError:
        return  # no geometry at home: refused elsewhere
    d = mp.dim
    g = values["gravity"]
    m = float(values["mass"])
    rc = R[0] @ values["center_of_mass"]
    w = np.zeros(mp.dof)
    w[:d] = -m * g
    if mp.rot_dof == 1:
        w[2] = -m * (rc[0] * g[1] - rc[1] * g[0])
    elif mp.rot_dof == 3:
        w[3:] = -m * np.cross(rc, g)
    from scipy.optimize import linprog

    lo = values["tension_min"]

    def feasible(hi: NDArray[np.float64]) -> bool:
        bounds = [(float(a), None if not np.isfinite(b) else float(b)) for a, b in zip(lo, hi)]
        res = linprog(np.zeros(n), A_eq=AT, b_eq=w, bounds=bounds, method="highs")
        return bool(res.status == 0)

    if feasible(hi) or not feasible(np.where(drive <= hi, np.inf, hi)):
        return
    i = int(np.flatnonzero(drive <= hi)[0])
    raise RobotValidationError(
        ("winches", i, "torque_max"), "winch drives that hold the platform's weight at the home pose: with the "
        f"tension limits the drives give (torque_max G / r = {np.array2string(drive, precision=4)} N) no tensions "
        f"balance the weight {m * float(np.linalg.norm(g)):.4g} N there (without the drives' limits they would)",
        short_repr(float(winches[i, 5])))


class _GeometryView(NamedTuple):
    """The parts of a robot the cable geometry reads, before the robot exists."""

    anchors: NDArray[np.float64]
    attachments: NDArray[np.float64]
    motion: MotionPattern
    has_pulleys: bool
    length_offsets: NDArray[np.float64]
    pulley_radii: NDArray[np.float64]
    pulley_axes: NDArray[np.float64]
    pulley_references: NDArray[np.float64]


_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(CableRobot))
_FIELD_SET = frozenset(_FIELDS)
