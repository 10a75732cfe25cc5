"""External disturbance wrenches, functions of time, at the platform reference point.

A disturbance returns the wrench (m,) in the base frame, force and moment about the
platform reference point p, in the robot's coordinates (planar: ``(fx, fy, mz)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._files import FieldError, number_field, vector_field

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
    return vector_field(where, x, m, " (a wrench in the robot's coordinates)", unit=" (N or N m)")


_ALLOWED = {"sinusoid": {"type", "amplitude", "frequency", "start", "end", "phase"},
            "constant": {"type", "wrench", "start", "end"}, "none": {"type"}}
_REQUIRED = {"sinusoid": {"amplitude", "frequency"}, "constant": {"wrench"}, "none": set()}


def disturbance_from_dict(spec: dict | None, dof: int, where: str = "disturbance") -> Disturbance:
    """``{type: sinusoid, amplitude, frequency, start, end, phase}`` or ``{type: constant, wrench, start, end}``.

    ``amplitude`` / ``wrench``: ``dof`` numbers (N, N m); ``frequency`` Hz; ``start``, ``end``
    s (``end`` may be ``.inf``, default: never), ``start < end``; ``phase`` rad.  Every field is
    checked (numbers are numbers, not booleans); a refusal is a
    :class:`~cdpr._files.FieldError` (a ``ValueError``) naming the field.
    """
    if spec is None:
        return NoDisturbance(dof)
    if not isinstance(spec, dict):
        raise FieldError(where, "a mapping with a 'type' (sinusoid, constant or none), or null", spec)
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in _ALLOWED:
        raise FieldError(f"{where}.type", "sinusoid, constant or none", kind)
    extra = sorted(str(k) for k in set(spec) - _ALLOWED[kind])
    if extra:
        raise FieldError(f"{where}.{extra[0]}", f"no such key (allowed: {', '.join(sorted(_ALLOWED[kind]))})")
    missing = sorted(_REQUIRED[kind] - set(spec))
    if missing:
        raise FieldError(f"{where}.{missing[0]}", f"a value (required for a {kind} disturbance)")
    if kind == "none":
        return NoDisturbance(dof)
    f = f"{where}."
    start = number_field(f + "start", spec["start"], unit=" (s)") if "start" in spec else 0.0
    end = number_field(f + "end", spec["end"], infinite=True, unit=" (s)") if "end" in spec else np.inf
    if not start < end:
        raise FieldError(f + "end", f"a time after start ({start:g} s)", spec.get("end"))
    if kind == "sinusoid":
        return SinusoidDisturbance(_vec(f + "amplitude", spec["amplitude"], dof),
                                   number_field(f + "frequency", spec["frequency"], minimum=0.0, unit=" (Hz)"),
                                   start, end,
                                   number_field(f + "phase", spec["phase"], unit=" (rad)") if "phase" in spec else 0.0)
    return ConstantDisturbance(_vec(f + "wrench", spec["wrench"], dof), start, end)
