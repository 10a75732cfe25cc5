"""Pose selection for a calibration: :func:`suggest_poses`, :func:`observability`.

The observability index is Borm and Menq's O1 (1991): ``O1 = (s_1 s_2 ... s_r)^(1/r) /
sqrt(P)``, the geometric mean of the r identifiable singular values of the scaled
identification Jacobian of P poses (the poses eliminated where they are unknowns, as in
:func:`cdpr.calibration.calibrate`), per pose.  At a fixed number of poses, maximising it is
maximising ``det`` of the information matrix restricted to the identifiable subspace
(D-optimality); the selection is greedy (each step adds the candidate that raises the
determinant most, by the rank-n update ``det(M + H^T H) = det(M) det(I + H M^-1 H^T)``),
then exchange passes (a chosen pose swapped for a candidate where that raises it) until none
improves.  The candidates are poses of the wrench-feasible workspace (gravity held within
the tension limits, :class:`cdpr.workspace.WrenchFeasible`, with every cable's geometry).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..robot import CableRobot
from ._model import geometry_jacobian, initial_vector, layout_of, pose_jacobian, readings, start_of
from .solve import RANK_RTOL, characteristic_length

__all__ = ["suggest_poses", "observability", "candidate_poses", "pose_information"]


def candidate_poses(robot: CableRobot, count: int = 400, *, seed: int = 0, max_rotation: float = 0.3,
                    box: ArrayLike | None = None) -> NDArray[np.float64]:
    """Up to ``count`` random poses (C, m) of ``robot``'s wrench-feasible workspace: positions
    uniform in ``box`` ((2, d) m; default :func:`cdpr.workspace.default_box`), rotations
    uniform within ``max_rotation`` rad per coordinate; the wrench-feasible ones are kept
    (:class:`cdpr.workspace.WrenchFeasible`: gravity within the tension limits)."""
    from .. import workspace as ws

    rng = np.random.default_rng(seed)
    mp = robot.motion
    if box is None:
        b = ws.default_box(robot)
        lo, hi = np.asarray(b.lower, dtype=float), np.asarray(b.upper, dtype=float)
    else:
        bb = np.asarray(box, dtype=float)
        if bb.shape != (2, mp.dim) or not np.all(np.isfinite(bb)) or np.any(bb[1] < bb[0]):
            raise ValueError(f"box: expected (2, {mp.dim}) finite numbers, the lower and the upper corner (m)")
        lo, hi = bb[0], bb[1]
    kept: list[NDArray[np.float64]] = []
    found = 0
    for _ in range(25):  # batches until there are enough (a small workspace in a large box keeps few)
        X = np.zeros((4 * count, mp.dof))
        X[:, : mp.dim] = rng.uniform(lo, hi, (4 * count, mp.dim))
        if mp.dof > mp.dim:
            X[:, mp.dim:] = rng.uniform(-max_rotation, max_rotation, (4 * count, mp.dof - mp.dim))
        kept.append(feasible_poses(robot, X))
        found += kept[-1].shape[0]
        if found >= count:
            break
    return np.concatenate(kept)[:count]


def feasible_poses(robot: CableRobot, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """The poses of X (N, m) in ``robot``'s wrench-feasible workspace."""
    from .. import workspace as ws

    if X.shape[0] == 0:
        return X
    res = ws.evaluate(robot, np.ascontiguousarray(X), [ws.WrenchFeasible()])
    return X[np.asarray(res.masks["wrench-feasible"], dtype=bool)]


def pose_information(robot: CableRobot, parameters: Any, poses: ArrayLike, *, poses_known: bool = False
                     ) -> NDArray[np.float64]:
    """Each pose's rows of the scaled identification Jacobian, the pose eliminated where it is
    unknown: (P, n, k), ``H_p = (I - J_x J_x^+) J_g`` (J_g the geometric columns, angles times
    the robot's size; J_x the pose's), so ``H_p^T H_p`` is the pose's information."""
    layout = layout_of(robot, parameters)
    start = start_of(robot, np.zeros(robot.n_cables))
    from ._model import geometry_at

    X = np.asarray(poses, dtype=float)
    if X.ndim != 2 or X.shape[1] != robot.dof or not np.all(np.isfinite(X)):
        raise ValueError(f"poses: expected a (P, {robot.dof}) array of finite {robot.motion.name} poses; got shape "
                         f"{X.shape}")
    g, daxis = geometry_at(layout, start, initial_vector(layout, start))
    rd = readings(robot, g, X)
    L = characteristic_length(robot)
    Jg = geometry_jacobian(robot, layout, rd, daxis, g)
    for b in layout.of("axis"):
        Jg[..., b.start: b.start + b.size] /= L
    if poses_known:
        return Jg
    Jx = pose_jacobian(robot, rd, X)
    Jx[..., robot.motion.dim:] /= L
    U, s, _ = np.linalg.svd(Jx, full_matrices=False)  # (P, n, m)
    tol = RANK_RTOL * s[:, :1]
    Ur = U * (s > tol)[:, None, :]
    return Jg - np.einsum("kij,klj,klc->kic", Ur, Ur, Jg)


def _identifiable_basis(H: NDArray[np.float64]) -> NDArray[np.float64]:
    M = np.einsum("kia,kib->ab", H, H)
    ev, V = np.linalg.eigh(0.5 * (M + M.T))
    s = np.sqrt(np.clip(ev, 0.0, None))
    keep = s > RANK_RTOL * (s.max() if s.size else 0.0)
    return V[:, keep]


def observability(robot: CableRobot, parameters: Any, poses: ArrayLike, *, poses_known: bool = False) -> float:
    """Borm and Menq's O1 of the poses (P, m): ``(prod s_i)^(1/r) / sqrt(P)`` over the r nonzero
    singular values of the scaled identification Jacobian (poses eliminated unless
    ``poses_known``); 0 where the poses determine nothing."""
    H = pose_information(robot, parameters, poses, poses_known=poses_known)
    M = np.einsum("kia,kib->ab", H, H)
    s = np.sqrt(np.clip(np.linalg.eigvalsh(0.5 * (M + M.T)), 0.0, None))
    s = s[s > RANK_RTOL * (s.max() if s.size else 0.0)]
    if s.size == 0:
        return 0.0
    return float(np.exp(np.mean(np.log(s))) / np.sqrt(H.shape[0]))


def suggest_poses(robot: CableRobot, parameters: Any, count: int, *, candidates: ArrayLike | None = None,
                  poses_known: bool = False, max_exchange_passes: int = 5, seed: int = 0) -> NDArray[np.float64]:
    """``count`` poses (count, m) for calibrating ``parameters`` of ``robot``: among the
    wrench-feasible ``candidates`` (C, m) (default :func:`candidate_poses`, 400 of them, seeded
    by ``seed``), the set that maximises the observability index O1 (greedy D-optimal
    selection, then exchange passes).  ``poses_known``: whether the calibration will have
    the poses measured (else they are eliminated as unknowns).  ``ValueError`` where fewer
    wrench-feasible candidates than ``count`` are left."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ValueError(f"count: expected a positive integer; got {count!r}")
    if candidates is None:
        C = candidate_poses(robot, 400, seed=seed)
    else:
        C = np.asarray(candidates, dtype=float)
        if C.ndim != 2 or C.shape[1] != robot.dof or not np.all(np.isfinite(C)):
            raise ValueError(f"candidates: expected a (C, {robot.dof}) array of finite {robot.motion.name} poses; got "
                             f"shape {C.shape}")
        C = feasible_poses(robot, C)
    if C.shape[0] < count:
        raise ValueError(f"candidates: {C.shape[0]} of them are in the wrench-feasible workspace; {count} poses were "
                         "asked for")
    H = pose_information(robot, parameters, C, poses_known=poses_known)
    V = _identifiable_basis(H)
    H = H @ V  # (C, n, r): the identifiable subspace
    r = V.shape[1]
    n = H.shape[1]
    if r == 0:
        return C[:count].copy()
    info = np.einsum("kia,kib->kab", H, H)
    delta = 1e-9 * float(np.trace(info.sum(axis=0))) / (r * C.shape[0])
    M = delta * np.eye(r)
    chosen: list[int] = []
    eye = np.eye(n)
    for _ in range(count):
        Minv = np.linalg.inv(M)
        G = eye + np.einsum("kia,ab,kjb->kij", H, Minv, H)
        gain = np.linalg.slogdet(G)[1]
        gain[chosen] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        M = M + info[best]
    for _ in range(max_exchange_passes):
        improved = False
        for slot in range(count):
            i = chosen[slot]
            M_less = M - info[i]
            Minv = np.linalg.inv(M_less)
            G = eye + np.einsum("kia,ab,kjb->kij", H, Minv, H)
            gain = np.linalg.slogdet(G)[1]
            gain[chosen] = -np.inf
            best = int(np.argmax(gain))
            current = np.linalg.slogdet(eye + H[i] @ Minv @ H[i].T)[1]
            if gain[best] > current + 1e-9 * max(1.0, abs(current)):
                chosen[slot] = best
                M = M_less + info[best]
                improved = True
        if not improved:
            break
    return C[chosen].copy()
