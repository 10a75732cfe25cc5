"""Tension distribution over a batch of poses: one result with arrays.

A batch is poses ``(N, m)`` (array form) or a batched :class:`~cdpr.robot.Pose`, with one
wrench ``(m,)`` for all or one per pose ``(N, m)``.  Where the method's compiled route
serves the request, one compiled loop decides every pose (``DirectRoute.batch``); the
poses it does not certify, and every pose of a method without such a route, go through
the one-pose path, which gives each its honest status and message.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _model
from .._model import kernel_array
from ..robot import CableRobot, Pose
from ._method import Method
from ._result import Status

__all__ = ["TensionBatchResult", "is_batch", "distribute_batch"]


@dataclass
class TensionBatchResult:
    """Tensions for N poses, in the manner of :class:`~cdpr.tensions.TensionResult`.

    * ``tensions`` (N, n) N: each pose's answer, or its best effort (NaN where there is none).
    * ``success`` (N,) bool; ``status`` (N,) the :class:`Status` codes; ``messages`` N strings.
    * ``min_eigenvalue`` (N,): smallest eigenvalue of the (weighted) symmetric stiffness where
      the method computes it, else NaN; ``wrench_residual`` (N,) ``|A^T t - w|`` (NaN: no tensions).
    * ``unstrained_lengths`` (N, n) m and ``forces`` (N, n, d) N (base frame, on the platform at
      the attachments) on a robot with sagging cables (docs/sag.md): each pose's
      ``TensionResult.unstrained_lengths`` and ``forces``, i.e. those of its answer or best-effort
      tensions, NaN where the pose has no tensions (as ``tensions``); None on a robot without
      cable mass, as the one-pose result.
    """

    method: str
    tensions: NDArray[np.float64]
    success: NDArray[np.bool_]
    status: NDArray[np.int8]
    messages: list[str]
    min_eigenvalue: NDArray[np.float64]
    wrench_residual: NDArray[np.float64]
    unstrained_lengths: NDArray[np.float64] | None = None
    forces: NDArray[np.float64] | None = None

    def __len__(self) -> int:
        return len(self.messages)

    @property
    def all_success(self) -> bool:
        return bool(np.all(self.success))

    def statuses(self) -> list[Status]:
        """Each pose's status as a :class:`Status`."""
        return [Status(int(c)) for c in self.status]

    def count(self, status: Status) -> int:
        """How many poses ended with ``status``."""
        return int(np.sum(self.status == int(status)))

    def __repr__(self) -> str:
        counts = ", ".join(f"{s.name}={self.count(s)}" for s in Status if self.count(s))
        return f"TensionBatchResult(method={self.method!r}, poses={len(self)}, {counts})"


def is_batch(robot: CableRobot, pose: Any) -> bool:
    """True for a batch of poses: a 2-D array-form pose, or a Pose with an (N, d) position."""
    if isinstance(pose, Pose):
        return np.ndim(pose.position) == 2
    return np.ndim(pose) == 2


def _batch_poses(robot: CableRobot, pose: Any) -> tuple[list[Any], NDArray[np.float64] | None]:
    """The poses one by one, and as one (N, m) kernel array when they are array-form."""
    m = robot.dof
    if isinstance(pose, Pose):
        k = np.shape(pose.position)[0]
        R = pose.rotation
        single = [Pose(pose.position[i], None if R is None else (R[i] if np.ndim(R) == 3 else R)) for i in range(k)]
        return single, None
    X = kernel_array(pose)
    if X.shape[1:] != (m,):
        raise ValueError(f"a batch of {robot.motion.name} poses must have shape (N, {m}); got {X.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(X), axis=1))
    if bad.size:
        raise ValueError(f"pose {int(bad[0])} of the batch contains NaN or infinite values: {X[bad[0]]}")
    return list(X), X


def _batch_wrenches(robot: CableRobot, wrench: ArrayLike, count: int) -> NDArray[np.float64]:
    m = robot.dof
    W = np.asarray(wrench, dtype=float)
    if W.shape == (m,):
        W = np.broadcast_to(W, (count, m))
    if W.shape != (count, m):
        raise ValueError(f"wrench must have shape ({m},) (one for all poses) or ({count}, {m}); got {W.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(W), axis=1))
    if bad.size:
        raise ValueError(f"wrench {int(bad[0])} of the batch contains NaN or infinite values: {W[bad[0]]}")
    return kernel_array(W)


def distribute_batch(robot: CableRobot, pose: Any, wrench: ArrayLike, spec: Method, direct: bool,
                     options: dict[str, Any], one_pose: Any) -> TensionBatchResult:
    """Tensions for a batch of poses by method ``spec`` (see the module); ``one_pose(pose, w)``
    is the one-pose path (``distribute_tensions`` with the same method and options)."""
    if "tracker" in options:
        raise ValueError("a tracker follows one pose after another: call distribute_tensions pose by pose")
    poses, X = _batch_poses(robot, pose)
    k, n = len(poses), robot.n_cables
    W = _batch_wrenches(robot, wrench, k)
    T = np.full((k, n), np.nan)
    lam = np.full(k, np.nan)
    res = np.full(k, np.nan)
    codes = np.full(k, _model.HAND_OVER, dtype=np.int64)
    messages = [""] * k
    sag = robot.has_sag
    L0 = np.full((k, n), np.nan) if sag else None
    F = np.full((k, n, robot.motion.dim), np.nan) if sag else None
    route = spec.direct
    if direct and X is not None and route is not None and route.batch is not None and route.serves(robot, options):
        route.batch(robot, X, W, T, lam, res, codes, **options)
        for i in np.flatnonzero(codes == _model.OPTIMAL):
            messages[i] = route.message
    for i in np.flatnonzero(codes != _model.OPTIMAL):
        r = one_pose(poses[i], W[i])
        codes[i] = int(r.status)
        T[i] = np.nan if r.tensions is None else r.tensions
        lam[i] = np.nan if r.min_eigenvalue is None else r.min_eigenvalue
        res[i] = np.nan if r.wrench_residual is None else r.wrench_residual
        messages[i] = r.message
        if L0 is not None and F is not None and r.unstrained_lengths is not None and r.forces is not None:
            L0[i] = r.unstrained_lengths
            F[i] = r.forces
    return TensionBatchResult(spec.name, T, codes == _model.OPTIMAL, codes.astype(np.int8), messages, lam, res,
                              unstrained_lengths=L0, forces=F)
