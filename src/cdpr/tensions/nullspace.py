"""A null-space basis kept continuous along a trajectory (paper Section III.A).

An SVD gives an orthonormal basis N (n x r) of the null space of ``A^T`` at each pose,
but its signs and, for r > 1, its rotation within the null space are arbitrary and may
jump between consecutive poses.  :class:`NullSpaceTracker` removes the jumps: each new
basis is rotated by the orthogonal r x r matrix closest to the previous one
(orthogonal Procrustes), which for r = 1 is a sign choice.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["NullSpaceTracker", "null_space_basis"]


def null_space_basis(structure: ArrayLike) -> NDArray[np.float64]:
    """Orthonormal null-space basis (n, n - m) of a structure matrix ``A^T`` (m, n) by SVD."""
    AT = np.asarray(structure, dtype=float)
    m = AT.shape[0]
    return np.linalg.svd(AT)[2][m:].T


class NullSpaceTracker:
    """Stateful null-space basis: ``align(N)`` returns N rotated to follow the last one.

    The controller carries one tracker and passes it to
    :func:`cdpr.distribute_tensions` (``tracker=``) at every step.
    """

    def __init__(self) -> None:
        self.previous: NDArray[np.float64] | None = None

    def reset(self) -> None:
        """Forget the previous basis (start of a new trajectory)."""
        self.previous = None

    def align(self, N: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rotate the basis N (n, r) to be closest to the previous basis; remember it."""
        N = np.asarray(N, dtype=float)
        prev = self.previous
        if prev is not None and prev.shape == N.shape and N.shape[1] > 0:
            if N.shape[1] == 1:
                if float(N[:, 0] @ prev[:, 0]) < 0:
                    N = -N
            else:
                U, _, Vt = np.linalg.svd(N.T @ prev)
                N = N @ (U @ Vt)
        self.previous = N
        return N

    def align_1d(self, N: NDArray[np.float64], alpha: float) -> tuple[NDArray[np.float64], float]:
        """:meth:`align` for one null-space direction, with ``alpha`` (the coordinate of a
        tension in ``N``) carried into the aligned basis (its sign follows the basis')."""
        aligned = self.align(N)
        if float(aligned[:, 0] @ N[:, 0]) < 0:
            return aligned, -alpha
        return aligned, alpha

    def accept(self, N: NDArray[np.float64]) -> None:
        """Remember a basis (n, r) already aligned by the caller (a compiled step aligns its
        own against :meth:`last`)."""
        self.previous = np.asarray(N, dtype=float)

    def last(self, default: NDArray[np.float64]) -> NDArray[np.float64]:
        """The previous basis, or ``default`` before the first."""
        return default if self.previous is None else self.previous

