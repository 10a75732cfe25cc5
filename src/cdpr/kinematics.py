"""Cable kinematics: vectors, lengths, Jacobian, structure matrix, IK/FK, wrench closure.

All functions accept one pose or a batch (leading axis) and are vectorised.
Cable i runs from the platform point ``p + R b_i`` to the base anchor ``a_i``;
``u_i`` points from the platform toward the anchor.  ``J = dl/dX`` has rows
``-[u_i^T, ((R b_i) x u_i)^T]`` (paper eq. 1 with the opposite unit vector) and the
structure matrix is ``A^T = -J^T`` (paper eq. 6, ``S``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares, linprog

# re-exported (``dynamics``, ``stiffness`` and users import them from here)
from ._geometry import CableGeometry as CableGeometry
from ._geometry import cross2 as cross2
from ._geometry import cross3 as cross3
from ._geometry import geometry_arrays as _geometry_arrays
from ._geometry import lengths_arrays as _lengths_arrays
from ._geometry import structure_from_geometry as structure_from_geometry
from ._kinematics_kernels import forward_kinematics_at
from ._model import INFEASIBLE, OPTIMAL, SINGULAR, SOLVER_ERROR, kernel_array, robot_model
from .robot import CableRobot, Pose, perturb_pose, pose_arrays, pose_coordinates, so3_left_jacobian

__all__ = [
    "CableGeometry",
    "cable_geometry",
    "cable_vectors",
    "cable_lengths",
    "unit_vectors",
    "jacobian",
    "structure_matrix",
    "inverse_kinematics",
    "forward_kinematics",
    "ForwardKinematicsResult",
    "wrench_closure",
    "WrenchClosureResult",
]


def cable_geometry(robot: CableRobot, pose: Pose | ArrayLike) -> CableGeometry:
    """Cable geometry for a batch of poses (always batched, N >= 1)."""
    p, R, _ = pose_arrays(robot, pose)
    return _geometry_arrays(robot, p, R)


def _unbatch(x: NDArray, batched: bool) -> NDArray:
    return x if batched else x[0]


def cable_vectors(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Cable vectors ``a_i - p - R b_i`` (n, d) or (N, n, d), m."""
    p, R, batched = pose_arrays(robot, pose)
    return _unbatch(_geometry_arrays(robot, p, R).vectors, batched)


def cable_lengths(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Cable lengths (n,) or (N, n), m (the same as ``robot.cable_lengths``)."""
    return robot.cable_lengths(pose)


def unit_vectors(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Unit cable vectors toward the anchors (n, d) or (N, n, d)."""
    p, R, batched = pose_arrays(robot, pose)
    return _unbatch(_geometry_arrays(robot, p, R).units, batched)


def structure_matrix(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Structure matrix ``A^T = -J^T`` (m, n) or (N, m, n); the cable wrench is ``A^T t``
    (the same as ``robot.structure_matrix``)."""
    return robot.structure_matrix(pose)


def jacobian(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """Jacobian ``J = dl/dX`` (n, m) or (N, n, m), paper eq. (1) (the same as ``robot.jacobian``)."""
    return robot.jacobian(pose)


def inverse_kinematics(robot: CableRobot, poses: Pose | ArrayLike) -> NDArray[np.float64]:
    """Cable lengths along a trajectory: poses (N, m) or a batched Pose -> lengths (N, n)."""
    p, R, _ = pose_arrays(robot, poses)
    return _lengths_arrays(robot, p, R)


#: ``ForwardKinematicsResult.status`` codes (the shared vocabulary of ``cdpr._model``)
FK_STATUS_TEXT = {OPTIMAL: "converged", INFEASIBLE: "lengths not reproduced (no pose has them)",
                  SINGULAR: "singular", SOLVER_ERROR: "not converged"}
FK_METHODS = ("levenberg-marquardt", "least-squares")


@dataclass(frozen=True)
class ForwardKinematicsResult:
    """Result of :func:`forward_kinematics`.

    ``pose`` (m,) array form; ``success``; ``status`` 0 converged to the lengths, 1 lengths
    not reproduced (the least-squares pose), 2 singular (a cable without geometry at the
    guess, or a singular Jacobian), 4 not converged (the codes of
    :class:`cdpr.tensions.Status`); ``residual`` (n,) m, lengths minus measured;
    ``message``; ``nfev`` function evaluations (iterations for ``levenberg-marquardt``).
    """

    pose: NDArray[np.float64]
    success: bool
    residual: NDArray[np.float64]
    message: str
    nfev: int
    status: int = OPTIMAL


def forward_kinematics(
    robot: CableRobot,
    lengths: ArrayLike,
    guess: Pose | ArrayLike | None = None,
    *,
    tol: float = 1e-9,
    max_nfev: int = 200,
    method: str = "levenberg-marquardt",
) -> ForwardKinematicsResult:
    """Pose from cable lengths (n,) m, from ``guess`` (default the home pose).

    The search moves in the local coordinates of docs/conventions.md (rotations
    ``expm(skew(dtheta)) R``) with the analytic Jacobian (pulleys included).  ``method``:
    ``"levenberg-marquardt"`` (default) one compiled call
    (:func:`cdpr._kinematics_kernels.forward_kinematics_at`, microseconds: the form a
    controller calls every control period), ``"least-squares"``
    ``scipy.optimize.least_squares`` (the baseline).  ``success`` is True when the largest
    length residual is at most ``tol`` * 1e3 m (consistent lengths were reproduced); an
    inconsistent set of lengths gives ``success=False``, status 1 and the least-squares
    pose; ``max_nfev`` bounds the evaluations (iterations).  ``levenberg-marquardt`` iterates
    until the largest residual is below ``tol`` / 1e3 or the step below 1e-15.
    """
    if method not in FK_METHODS:
        raise ValueError(f"method: expected one of {', '.join(FK_METHODS)}; got {method!r}")
    L = np.asarray(lengths, dtype=float)
    if L.shape != (robot.n_cables,) or not np.all(np.isfinite(L)):
        raise ValueError(f"lengths must be {robot.n_cables} finite numbers; got shape {L.shape}")
    if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive finite number (m); got {tol!r}")
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, (int, np.integer)) or max_nfev < 1:
        raise ValueError(f"max_nfev must be a positive integer; got {max_nfev!r}")
    if guess is None:
        x0 = robot.home()
    elif isinstance(guess, Pose):
        x0 = pose_coordinates(robot.motion, *pose_arrays(robot, guess)[:2])[0]
    else:  # an array-form pose: checked here, not converted twice
        x0 = np.asarray(guess, dtype=float)
        if x0.shape != (robot.dof,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"guess: a {robot.motion.name} pose array must be {robot.dof} finite numbers; got "
                             f"shape {x0.shape}" + ("" if x0.shape != (robot.dof,) else " with NaN or inf"))
    if method == "levenberg-marquardt":
        # iterate to tol / 1e3 (full precision: the step converges quadratically), judge at tol * 1e3
        x, status, iterations, res = forward_kinematics_at(robot_model(robot), kernel_array(L), kernel_array(x0),
                                                           1e-3 * tol, int(max_nfev))
        reproduced = bool(np.max(np.abs(res)) <= 1e3 * tol)
        status = OPTIMAL if reproduced else (INFEASIBLE if status == OPTIMAL else int(status))
        msg = FK_STATUS_TEXT[status]
        if status == INFEASIBLE:
            msg += f" (max residual {np.max(np.abs(res)):.3g} m)"
        elif status == SOLVER_ERROR:
            msg += f" in {iterations} iterations (max residual {np.max(np.abs(res)):.3g} m)"
        elif status == SINGULAR:
            msg += ": a cable without geometry at the guess, or a singular Jacobian"
        return ForwardKinematicsResult(x, status == OPTIMAL, res, msg, int(iterations), status)
    base = Pose(*[a[0] for a in pose_arrays(robot, x0)[:2]])

    def pose_of(dx: NDArray) -> Pose:
        return perturb_pose(robot.motion, base, dx)

    def fun(dx: NDArray) -> NDArray:
        return cable_lengths(robot, pose_of(dx)) - L

    def jac(dx: NDArray) -> NDArray:
        J = jacobian(robot, pose_of(dx))
        if robot.motion.name == "3R3T":
            # rotations compose as expm(skew(theta)) R0: chain rule through the left
            # Jacobian of SO(3), omega = J_l(theta) dtheta.
            J = J.copy()
            J[:, 3:] = J[:, 3:] @ so3_left_jacobian(dx[3:])
        return J

    sol = least_squares(fun, np.zeros(robot.dof), jac=jac, xtol=tol, ftol=tol, gtol=tol, max_nfev=max_nfev)
    final = pose_of(sol.x)
    res = fun(sol.x)
    ok = bool(sol.success and np.max(np.abs(res)) < 1e3 * tol)
    msg = sol.message if ok else f"lengths not reproduced (max residual {np.max(np.abs(res)):.3g} m): {sol.message}"
    R_final = np.eye(robot.motion.dim) if final.rotation is None else final.rotation
    coords = pose_coordinates(robot.motion, final.position, R_final)[0]
    return ForwardKinematicsResult(coords, ok, res, msg, int(sol.nfev), OPTIMAL if ok else INFEASIBLE)


@dataclass(frozen=True)
class WrenchClosureResult:
    """Result of :func:`wrench_closure`.

    ``closure``: the pose is wrench-closure (``A^T`` has rank m and a strictly positive
    null vector); ``rank``; ``null_vector`` (n,) the positive null vector found, scaled
    to ``sum = 1`` (None if none); ``margin`` its smallest entry (> 0 for closure).
    """

    closure: bool
    rank: int
    null_vector: NDArray[np.float64] | None
    margin: float
    message: str


def wrench_closure(robot: CableRobot, pose: Pose | ArrayLike, *, tol: float = 1e-9) -> WrenchClosureResult:
    """Wrench closure test at one pose: maximise ``s`` s.t. ``A^T t = 0, t >= s, sum t = 1``."""
    AT = structure_matrix(robot, pose)
    if AT.ndim != 2:
        raise ValueError("wrench_closure takes one pose, not a batch")
    m, n = AT.shape
    rank = int(np.linalg.matrix_rank(AT, tol=1e-10 * max(1.0, np.abs(AT).max())))
    if rank < m:
        return WrenchClosureResult(False, rank, None, 0.0, f"structure matrix has rank {rank} < {m}: singular pose")
    if n == m:
        return WrenchClosureResult(False, rank, None, 0.0, "n = m: no redundancy, no positive null vector")
    # variables (t_1..t_n, s); maximise s
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.zeros((m + 1, n + 1))
    A_eq[:m, :n] = AT
    A_eq[m, :n] = 1.0
    b_eq = np.zeros(m + 1)
    b_eq[m] = 1.0
    A_ub = np.hstack([-np.eye(n), np.ones((n, 1))])  # s - t_i <= 0
    sol = linprog(c, A_ub=A_ub, b_ub=np.zeros(n), A_eq=A_eq, b_eq=b_eq,
                  bounds=[(0, None)] * n + [(None, None)], method="highs")
    if sol.status == 2:  # infeasible: no non-negative null vector at all
        return WrenchClosureResult(False, rank, None, 0.0, "no non-negative null vector: not wrench closure")
    if not sol.success:
        return WrenchClosureResult(False, rank, None, 0.0, f"LP failed: {sol.message}")
    t = sol.x[:n]
    s = float(sol.x[-1])
    ok = s > tol
    msg = "wrench closure" if ok else "no strictly positive null vector: not wrench closure"
    return WrenchClosureResult(ok, rank, t if ok else None, s, msg)
