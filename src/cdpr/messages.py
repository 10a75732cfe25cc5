"""The signals between controller and plant: what a real system exchanges.

Below both :mod:`cdpr.control` and :mod:`cdpr.sim` (each imports this, neither the
other): the measured state goes from the plant to the controller, the command from the
controller to the winches.  Winch modes: ``force`` (ideal tension sources, the paper's
eq. 3 assumption), ``length`` (the winch holds a rest length; the cable is a pull-only
spring) and ``torque`` (the command is each winch motor's torque; the drum pays the cable,
the pull-only spring of ``length`` mode, out or in: docs/winches.md).  Their integer codes
for the kernels are ``cdpr._model.WINCH_CODES``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._model import WINCH_CODES, kernel_array

__all__ = ["Command", "MeasuredState", "WINCH_MODES", "check_winch_mode", "winch_code"]

WINCH_MODES = tuple(WINCH_CODES)  # ("force", "length", "torque")


def check_winch_mode(mode: str) -> str:
    """``mode`` if it is a winch mode; ``ValueError`` naming the modes otherwise."""
    if mode not in WINCH_CODES:
        raise ValueError(f"winch_mode must be one of {WINCH_MODES}; got {mode!r}")
    return mode


def winch_code(mode: str) -> int:
    """The kernels' integer code of a winch mode."""
    return WINCH_CODES[check_winch_mode(mode)]


@dataclass(frozen=True)
class MeasuredState:
    """What the controller receives: pose (array form, m) and twist (m) of the platform."""

    pose: NDArray[np.float64]
    twist: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", kernel_array(self.pose))
        object.__setattr__(self, "twist", kernel_array(self.twist))


@dataclass(frozen=True)
class Command:
    """What the controller sends: tensions (n,) N and, in ``length`` mode, rest lengths (n,) m;
    in ``torque`` mode, the motor torques (n,) N m (the tensions are those it wants)."""

    tensions: NDArray[np.float64]
    rest_lengths: NDArray[np.float64] | None
    mode: str
    torques: NDArray[np.float64] | None = None
