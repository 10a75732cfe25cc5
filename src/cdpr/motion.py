"""Motion patterns: ``2T``, ``1R2T``, ``3T``, ``3R3T`` (docs/conventions.md, "Frames, poses, units")."""

from __future__ import annotations

from typing import Any

from ._files import short_repr
from ._model import MOTION_CODES

__all__ = ["MotionPattern", "MOTION_PATTERNS", "motion_of"]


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


def motion_of(obj: Any) -> MotionPattern:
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
        return motion_of(motion)
    raise ValueError(
        f"expected a motion pattern (one of {', '.join(MOTION_PATTERNS)}) or a robot; got {short_repr(obj)}"
    )
