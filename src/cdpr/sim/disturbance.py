"""External disturbance wrenches, functions of time, at the platform reference point.

A disturbance returns the wrench (m,) in the base frame, force and moment about the
platform reference point p, in the robot's coordinates (planar: ``(fx, fy, mz)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Disturbance", "NoDisturbance", "SinusoidDisturbance", "ConstantDisturbance", "disturbance_from_dict"]


class Disturbance:
    """Base class: ``__call__(t) -> (m,)`` and ``at(times) -> (k, m)``."""

    def __call__(self, t: float) -> NDArray[np.float64]:
        return self.at(np.array([t]))[0]

    def at(self, times: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass
class NoDisturbance(Disturbance):
    """Zero wrench."""

    dof: int

    def at(self, times):
        return np.zeros((len(times), self.dof))


@dataclass
class SinusoidDisturbance(Disturbance):
    """``amplitude * sin(2 pi frequency (t - start) + phase)`` for ``start < t < end``, else 0.

    The paper's case: amplitude (0, 5, 0) N, frequency 2 Hz (``sin(4 pi t)``), 0.5 s to 1.5 s
    (with start 0.5 s the phase is 0 at t = 0: ``sin(4 pi t)`` and ``sin(4 pi (t - 0.5))``
    coincide for 2 Hz).
    """

    amplitude: NDArray[np.float64]
    frequency: float
    start: float = 0.0
    end: float = np.inf
    phase: float = 0.0

    def at(self, times):
        times = np.asarray(times, dtype=float)
        on = (times > self.start) & (times < self.end)
        s = np.sin(2 * np.pi * self.frequency * (times - self.start) + self.phase) * on
        return s[:, None] * self.amplitude[None, :]


@dataclass
class ConstantDisturbance(Disturbance):
    """A constant wrench for ``start < t < end``."""

    wrench: NDArray[np.float64]
    start: float = 0.0
    end: float = np.inf

    def at(self, times):
        times = np.asarray(times, dtype=float)
        on = ((times > self.start) & (times < self.end)).astype(float)
        return on[:, None] * self.wrench[None, :]


def _vec(where: str, x: ArrayLike, m: int) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.shape != (m,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: expected {m} finite numbers (a wrench in the robot's coordinates); got {x!r}")
    return a


def disturbance_from_dict(spec: dict | None, dof: int, where: str = "disturbance") -> Disturbance:
    """``{type: sinusoid, amplitude, frequency, start, end, phase}`` or ``{type: constant, wrench, start, end}``."""
    if spec is None:
        return NoDisturbance(dof)
    if not isinstance(spec, dict) or spec.get("type") not in ("sinusoid", "constant", "none"):
        raise ValueError(f"{where}.type: expected sinusoid, constant or none; got {spec!r}")
    allowed = {"sinusoid": {"type", "amplitude", "frequency", "start", "end", "phase"},
               "constant": {"type", "wrench", "start", "end"}, "none": {"type"}}[spec["type"]]
    extra = sorted(set(spec) - allowed)
    if extra:
        raise ValueError(f"{where}.{extra[0]}: no such key (allowed: {', '.join(sorted(allowed))})")
    try:
        if spec["type"] == "none":
            return NoDisturbance(dof)
        start, end = float(spec.get("start", 0.0)), float(spec.get("end", np.inf))
        if spec["type"] == "sinusoid":
            return SinusoidDisturbance(_vec(f"{where}.amplitude", spec["amplitude"], dof),
                                       float(spec["frequency"]), start, end, float(spec.get("phase", 0.0)))
        return ConstantDisturbance(_vec(f"{where}.wrench", spec["wrench"], dof), start, end)
    except KeyError as exc:
        raise ValueError(f"{where}.{exc.args[0]}: missing") from None
