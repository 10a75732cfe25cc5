"""The result type and status vocabulary shared by every tension method."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from .. import _model

__all__ = ["Status", "TensionResult"]


class Status(IntEnum):
    """Outcome of a tension computation (one vocabulary for all methods; the integer codes
    are the kernels' own, defined once in ``cdpr._model``).

    ``OPTIMAL`` (0): the request is met. ``INFEASIBLE`` (1): no tensions within the
    limits meet it (the wrench, the stiffness bound or the desired stiffness is out of
    reach); the result carries the best effort the method defines. ``SINGULAR`` (2): the
    structure matrix is rank-deficient at this pose. ``UNBOUNDED`` (3): the objective
    has no minimum (infinite upper limits with a cost that rewards tension).
    ``SOLVER_ERROR`` (4): the numerical solver stopped without an answer.
    """

    OPTIMAL = _model.OPTIMAL
    INFEASIBLE = _model.INFEASIBLE
    SINGULAR = _model.SINGULAR
    UNBOUNDED = _model.UNBOUNDED
    SOLVER_ERROR = _model.SOLVER_ERROR

    def __str__(self) -> str:
        """The status in words, lower case (``optimal``, ``infeasible``, ..., ``solver_error``):
        ``print(result.status)`` says what happened; ``int(status)`` is the code that result
        files store."""
        return self.name.lower()

    def __format__(self, spec: str) -> str:
        """``f"{status}"`` reads as :meth:`__str__`; a numeric spec (``f"{status:d}"``) gives the code."""
        return str(self) if spec == "" else format(int(self), spec)

    @classmethod
    def from_code(cls, code: int) -> "Status":
        """The status of a kernel's outcome code (the one place codes become statuses):
        ``BOUND_UNREACHABLE`` is ``INFEASIBLE``; ``HAND_OVER`` is not an outcome."""
        if code == _model.BOUND_UNREACHABLE:
            return cls.INFEASIBLE
        if code == _model.HAND_OVER:
            raise ValueError("HAND_OVER is not an outcome: the general path decides the request")
        return cls(code)


@dataclass
class TensionResult:
    """Cable tensions for a requested wrench, in the manner of ``scipy.optimize.OptimizeResult``.

    * ``tensions`` (n,) N: the answer when ``success``; otherwise the method's best
      effort (always within the limits where the method can guarantee it; ``None`` for a
      singular pose).
    * ``success``, ``status`` (:class:`Status`), ``message``, ``method``.
    * ``alpha`` (r,): null-space coordinates ``t = t_p + N alpha`` (paper eq. 8).
    * ``null_space`` (n, r), ``particular`` (n,) the minimum-norm solution (eq. 7).
    * ``min_eigenvalue``: smallest eigenvalue of the (weighted) symmetric stiffness
      at the returned tensions, where the method involves stiffness.
    * ``wrench_residual``: ``|A^T t - w|`` at the returned tensions, N.
    * ``iterations``: solver iterations (or cables fixed, for the closed forms; the
      linearisations for a robot with sagging cables).
    * ``unstrained_lengths`` (n,) m and ``forces`` (n, d) N (base frame, on the platform at
      the attachment points): for a robot with sagging cables only (``robot.has_sag``;
      None otherwise), the lengths whose cables pull with ``tensions`` and the forces they
      exert, ``statics.wrench(robot, pose, unstrained_lengths)`` the wrench (docs/sag.md).
    """

    tensions: NDArray[np.float64] | None
    success: bool
    status: Status
    message: str
    method: str
    alpha: NDArray[np.float64] | None = None
    null_space: NDArray[np.float64] | None = None
    particular: NDArray[np.float64] | None = None
    min_eigenvalue: float | None = None
    wrench_residual: float | None = None
    iterations: int = 0
    extra: dict = field(default_factory=dict)
    unstrained_lengths: NDArray[np.float64] | None = None
    forces: NDArray[np.float64] | None = None

    def __repr__(self) -> str:
        t = None if self.tensions is None else np.array2string(self.tensions, precision=4)
        return (f"TensionResult(method={self.method!r}, success={self.success}, "
                f"status={self.status.name}, tensions={t}, message={self.message!r})")
