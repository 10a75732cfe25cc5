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

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

__all__ = [
    "MotionPattern",
    "MOTION_PATTERNS",
    "Pose",
    "CableRobot",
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
            object.__setattr__(self, "rotation", np.asarray(self.rotation, dtype=float))

    def __len__(self) -> int:
        if self.position.ndim == 1:
            raise TypeError("a single Pose has no length; it is not a batch")
        return self.position.shape[0]


def _motion(obj: Any) -> MotionPattern:
    if isinstance(obj, MotionPattern):
        return obj
    if isinstance(obj, str):
        try:
            return MOTION_PATTERNS[obj]
        except KeyError:
            raise ValueError(
                f"unknown motion pattern {obj!r}; expected one of {sorted(MOTION_PATTERNS)}"
            ) from None
    return obj.motion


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
        self.motion = _motion(self.motion)
        d, n = self.motion.dim, len(self.anchors)
        self.anchors = np.asarray(self.anchors, dtype=float).reshape(n, d)
        self.attachments = np.asarray(self.attachments, dtype=float).reshape(n, d)
        self.cable_stiffness = np.broadcast_to(np.asarray(self.cable_stiffness, float), (n,)).copy()
        self.tension_min = np.broadcast_to(np.asarray(self.tension_min, float), (n,)).copy()
        self.tension_max = np.broadcast_to(np.asarray(self.tension_max, float), (n,)).copy()
        r = self.motion.rot_dof
        self.inertia = np.asarray(self.inertia, dtype=float).reshape(r, r)
        self.center_of_mass = np.asarray(self.center_of_mass, dtype=float).reshape(d)
        self.gravity = np.asarray(self.gravity, dtype=float).reshape(d)
        if not self.cable_names:
            self.cable_names = [f"cable {i + 1}" for i in range(n)]
        if self.home_pose is not None:
            self.home_pose = np.asarray(self.home_pose, dtype=float).reshape(self.motion.dof)
        if n < self.motion.dof:
            raise ValueError(
                f"robot {self.name!r}: {n} cables cannot control {self.motion.dof} degrees of "
                f"freedom ({self.motion.name}); at least {self.motion.dof} are needed"
            )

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
