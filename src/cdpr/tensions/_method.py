"""What a registered tension method is (:class:`Method`) and its compiled routes
(:class:`DirectRoute`, :class:`CompiledStep`).

Below both the registry (:mod:`cdpr.tensions`) and the batch path (:mod:`._batch`), which
take a method's description; imports nothing of the package but the robot and the result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from ..robot import CableRobot
from ._result import TensionResult

__all__ = ["CompiledStep", "DirectRoute", "Method"]


@dataclass(frozen=True)
class DirectRoute:
    """A compiled one-call route of a method.

    ``serves(robot, options)`` says whether it decides a request (array-form pose, these
    options); ``solve(robot, x, w, **options)`` takes the checked pose (m,) and wrench (m,)
    and returns the result, or None to hand the request to the general path.
    ``batch(robot, X, W, T, lam, res, codes, **options)`` runs it over poses X (N, m) in
    one compiled loop, writing tensions, eigenvalues, residuals and a code per pose
    (``OPTIMAL`` where certified, with ``message``; the other poses take the one-pose path).
    """

    serves: Callable[[CableRobot, Mapping[str, Any]], bool]
    solve: Callable[..., TensionResult | None]
    batch: Callable[..., None] | None = None
    message: str = ""


@dataclass(frozen=True)
class CompiledStep:
    """The tension step of the controller's compiled step (degree of redundancy 1).

    ``code`` a ``TENSION_STEP_*`` kernel code; ``options`` those it honours.
    """

    code: int
    options: frozenset[str]

    def serves(self, robot: CableRobot, options: Mapping[str, Any]) -> bool:
        """True for degree of redundancy 1 and options it honours (the robot's limits)."""
        return robot.redundancy == 1 and set(options) <= self.options


@dataclass(frozen=True)
class Method:
    """A registered tension method: its solver, the options it accepts, its compiled routes."""

    name: str
    solve: Callable[..., TensionResult]
    options: tuple[str, ...]
    summary: str
    direct: DirectRoute | None = None
    compiled_step: CompiledStep | None = None
