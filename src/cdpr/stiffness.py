"""Cartesian stiffness by the conservative congruence transformation (paper eqs. 11-21).

Physical sign (docs/conventions.md): ``K = -dw/dX`` with the cable rest lengths held
fixed, where ``w = A^T t`` is the cable wrench and ``t_i = k_i (l_i - l0_i)``.  It splits
as ``K = J^T K_l J + K_t(t)`` with ``K_t = -sum_i t_i d(a_i)/dX`` (``a_i`` column i of
``A^T``).  The paper's ``K_X = K_g + K_c`` equals ``-K``: its ``K_c = -J^T K_l J`` and
``K_g = -K_t``.  ``K`` is not symmetric in general; eigenvalue bounds use ``sym(K)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._spatial import lift_vectors, select, skew
from .kinematics import CableGeometry, _geometry_arrays, structure_from_geometry
from .pulleys import geometry_of, robot_pulleys
from .robot import CableRobot, Pose, pose_arrays

__all__ = [
    "StiffnessResult",
    "stiffness",
    "structure_matrix_derivative",
    "AffineStiffness",
    "affine_stiffness",
    "symmetric_eigenvalues",
    "taut_stiffness_minimum",
    "rotation_weights",
]


def _unit_derivatives(robot: CableRobot, p: NDArray, g: CableGeometry) -> NDArray[np.float64]:
    """``du_i/dB_i`` (N, n, 3, 3), 1/m: how each free segment's unit vector turns as its
    attachment point B moves.  A point anchor: ``-(I - u u^T) / l`` (l the free length); a
    pulley: ``-(n n^T / |B - C| + sin(beta) / rho  b b^T)`` (docs/pulleys.md, "The
    derivatives"; :func:`cdpr.pulleys.pulley_geometry` computes it)."""
    u3 = lift_vectors(g.units)
    if robot.has_pulleys:
        B = p[:, None, :] + g.r
        D = geometry_of(robot.anchors, robot_pulleys(robot), B).unit_derivatives
        if D.shape[-1] == 3:
            return D
        out = np.zeros(D.shape[:-2] + (3, 3))
        out[..., :2, :2] = D
        return out
    P = np.eye(3) - u3[..., :, None] * u3[..., None, :]
    return -P / g.free_lengths[..., None, None]


def _derivative_blocks(robot: CableRobot, p: NDArray, R: NDArray) -> tuple[NDArray, NDArray]:
    """``d a_i / dX`` for all cables: returns (AT (N, m, n), D (N, n, m, m)).

    Derived in 3-D with the free segment's unit vector ``u`` (toward the anchor or the
    pulley), ``D_B = du/dB`` (:func:`_unit_derivatives`; ``-(I - u u^T) / l`` for a point
    anchor) and rotations ``R <- expm(skew(dtheta)) R`` (so ``dB = dp - [r]x dtheta``):
    ``du/dp = D_B``, ``du/dtheta = -D_B [r]x``, ``d(r x u)/dp = [r]x D_B``,
    ``d(r x u)/dtheta = [u]x [r]x - [r]x D_B [r]x``.
    """
    g = _geometry_arrays(robot, p, R)
    AT = structure_from_geometry(robot, g)
    r3 = lift_vectors(g.r)
    u3 = lift_vectors(g.units)
    DB = _unit_derivatives(robot, p, g)
    idx = select(robot)
    if robot.motion.is_point:
        D = DB[..., idx[:, None], idx[None, :]] if robot.motion.dim == 2 else DB
        return AT, D
    Sr = skew(r3)
    Su = skew(u3)
    top = np.concatenate([DB, -DB @ Sr], axis=-1)
    bottom = np.concatenate([Sr @ DB, Su @ Sr - Sr @ DB @ Sr], axis=-1)
    D6 = np.concatenate([top, bottom], axis=-2)
    return AT, D6[..., idx[:, None], idx[None, :]]


def structure_matrix_derivative(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """The paper's tensor H (eq. 19): ``H[..., r, j, i] = d(A^T)[r, i] / dX_j``, shape (…, m, m, n)."""
    p, R, batched = pose_arrays(robot, pose)
    _, D = _derivative_blocks(robot, p, R)
    H = np.moveaxis(D, -3, -1)
    return H if batched else H[0]


def symmetric_eigenvalues(K: ArrayLike, weights: ArrayLike | None = None) -> NDArray[np.float64]:
    """Ascending eigenvalues of ``sym(W K W)``, ``W = diag(weights)``; K (…, m, m)."""
    Km: NDArray[np.float64] = np.asarray(K, dtype=np.float64)
    if weights is not None:
        w: NDArray[np.float64] = np.asarray(weights, dtype=np.float64)
        Km = w[:, None] * Km * w[None, :]
    return np.asarray(np.linalg.eigvalsh(0.5 * (Km + np.swapaxes(Km, -1, -2))), dtype=np.float64)


def taut_stiffness_minimum(robot: CableRobot, poses: ArrayLike, tensions: ArrayLike) -> NDArray[np.float64]:
    """The smallest eigenvalue of sym(K) (k,) N/m | N m/rad at each of ``poses`` (k, m) under
    ``tensions`` (k, n) N, a cable without tension (``<= 0``: slack or broken) adding no
    elastic stiffness: ``K = A^T diag(k_i [t_i > 0]) A + K_t(t)`` (docs/conventions.md, the
    stiffness; K_t the tension term of :func:`stiffness`).  The LBSC bound as a plant's
    tensions actually achieve it, where the controller's ``lam_min`` is its model at the
    commanded tensions."""
    X = np.asarray(poses, dtype=np.float64).reshape(-1, robot.dof)
    T = np.asarray(tensions, dtype=np.float64).reshape(len(X), robot.n_cables)
    if len(X) == 0:
        return np.zeros(0)
    taut = (T > 0.0).astype(np.float64)
    AT = robot.structure_matrix(X).reshape(len(X), robot.dof, robot.n_cables)
    elastic = np.einsum("kri,ki,ksi->krs", AT, taut * robot.cable_stiffness, AT)
    Kt = stiffness(robot, X, T, cable_stiffness=np.zeros(robot.n_cables)).tension
    return symmetric_eigenvalues(elastic + Kt)[:, 0]


def rotation_weights(robot: CableRobot, length: float) -> NDArray[np.float64]:
    """Weights that express rotational stiffness per characteristic ``length`` (m).

    With these, ``sym(W K W)`` has N/m units throughout: rotational entries are
    divided by ``length**2`` (a rotation ``theta`` moves a point at ``length`` by
    ``length * theta``).
    """
    if not length > 0:
        raise ValueError(f"characteristic length must be positive; got {length}")
    w = np.ones(robot.dof)
    w[robot.motion.dim :] = 1.0 / length
    return w


@dataclass(frozen=True)
class StiffnessResult:
    """Cartesian stiffness at a pose (or batch), physical sign ``K = -dw/dX``.

    ``K`` (…, m, m) N/m, N/rad, N m/rad; ``elastic = J^T K_l J``; ``tension = K_t(t)``.
    """

    K: NDArray[np.float64]
    elastic: NDArray[np.float64]
    tension: NDArray[np.float64]

    @cached_property
    def symmetric(self) -> NDArray[np.float64]:
        """Symmetric part ``(K + K^T)/2``."""
        return 0.5 * (self.K + np.swapaxes(self.K, -1, -2))

    @cached_property
    def _eigh(self) -> tuple[NDArray, NDArray]:
        return np.linalg.eigh(self.symmetric)

    @property
    def eigenvalues(self) -> NDArray[np.float64]:
        """Ascending eigenvalues of the symmetric part (…, m)."""
        return self._eigh[0]

    @property
    def principal_directions(self) -> NDArray[np.float64]:
        """Unit eigenvectors of the symmetric part as columns (…, m, m)."""
        return self._eigh[1]

    @property
    def min_eigenvalue(self) -> NDArray[np.float64] | float:
        """Smallest eigenvalue of ``sym(K)``."""
        return self.eigenvalues[..., 0]

    @property
    def max_eigenvalue(self) -> NDArray[np.float64] | float:
        """Largest eigenvalue of ``sym(K)``."""
        return self.eigenvalues[..., -1]


def _check_tensions(robot: CableRobot, tensions: ArrayLike, N: int) -> NDArray[np.float64]:
    t = np.asarray(tensions, dtype=float)
    n = robot.n_cables
    if t.shape not in ((n,), (N, n)):
        raise ValueError(f"tensions must have shape ({n},) or ({N}, {n}); got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("tensions contain NaN or infinite values")
    return np.broadcast_to(t, (N, n))


def stiffness(
    robot: CableRobot,
    pose: Pose | ArrayLike,
    tensions: ArrayLike,
    *,
    cable_stiffness: ArrayLike | None = None,
) -> StiffnessResult:
    """Cartesian stiffness ``K = J^T K_l J + K_t(t)`` (paper eqs. 16-18, physical sign).

    ``tensions`` (n,) or (N, n) N; ``cable_stiffness`` overrides the robot's ``k_i``
    (N/m).  A slack cable should be given with tension 0 and stiffness 0.
    """
    p, R, batched = pose_arrays(robot, pose)
    t = _check_tensions(robot, tensions, p.shape[0])
    k = robot.cable_stiffness if cable_stiffness is None else np.broadcast_to(
        np.asarray(cable_stiffness, float), (robot.n_cables,))
    AT, D = _derivative_blocks(robot, p, R)
    elastic = np.einsum("kri,i,ksi->krs", AT, k, AT)
    Kt = -np.einsum("kn,knrs->krs", t, D)
    K = elastic + Kt
    if not batched:
        K, elastic, Kt = K[0], elastic[0], Kt[0]
    return StiffnessResult(K, elastic, Kt)


@dataclass(frozen=True)
class AffineStiffness:
    """``K(alpha) = K0 + sum_k alpha_k Kk[k]`` for tensions ``t = t_p + N alpha``.

    ``K0`` (m, m); ``Kk`` (r, m, m) with r = number of null-space directions.
    """

    K0: NDArray[np.float64]
    Kk: NDArray[np.float64]

    def __call__(self, alpha: ArrayLike) -> NDArray[np.float64]:
        a = np.asarray(alpha, dtype=float).reshape(-1)
        return self.K0 + np.tensordot(a, self.Kk, axes=1)


def affine_stiffness(
    robot: CableRobot, pose: Pose | ArrayLike, particular: ArrayLike, null_space: ArrayLike
) -> AffineStiffness:
    """Affine form of the stiffness in the null-space coordinates (paper eqs. 20-21).

    ``particular`` (n,) N, the particular tensions; ``null_space`` (n, r) basis.
    """
    p, R, batched = pose_arrays(robot, pose)
    if batched and p.shape[0] != 1:
        raise ValueError("affine_stiffness takes one pose")
    Nn = np.asarray(null_space, dtype=float)
    if Nn.ndim != 2 or Nn.shape[0] != robot.n_cables:
        raise ValueError(f"null_space must have shape ({robot.n_cables}, r); got {Nn.shape}")
    tp = _check_tensions(robot, particular, 1)[0]
    AT, D = _derivative_blocks(robot, p, R)
    AT, D = AT[0], D[0]
    elastic = (AT * robot.cable_stiffness) @ AT.T
    K0 = elastic - np.einsum("n,nrs->rs", tp, D)
    Kk = -np.einsum("nk,nrs->krs", Nn, D)
    return AffineStiffness(K0, Kk)
