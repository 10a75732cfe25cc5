"""Reference trajectories: pose, twist and acceleration at time t.

All trajectories work in the array coordinates of the motion pattern (see
:mod:`cdpr.robot`).  For ``1R2T`` the angle rate is the angular velocity.  For
``3R3T`` the orientation is given as a rotation vector ``theta(t)``; the twist's angular
part is ``omega = J_l(theta) theta'`` (the exact base-frame angular velocity, with
``J_l`` the left Jacobian of SO(3)) and its derivative is taken by central differences.

Types: :class:`LinearTrajectory` (constant velocity, the paper's straight line),
:class:`QuinticTrajectory` (rest-to-rest point to point), :class:`CircleTrajectory`
and :class:`WaypointTrajectory` (piecewise quintic through waypoints, rest at each).
:func:`trajectory_from_dict` builds one from a case file's ``trajectory`` mapping.

The line and the circle move at full speed from ``t = 0``; their ``ramp_in`` (s) starts
them from rest instead, through the time warp :func:`ramp_in_warp`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._files import FieldError, number_field, numbers_field, short_repr, vector_field
from ..robot import MOTION_PATTERNS, MotionPattern, so3_left_jacobian

__all__ = [
    "Trajectory", "LinearTrajectory", "QuinticTrajectory", "CircleTrajectory", "WaypointTrajectory",
    "trajectory_from_dict", "ramp_in_warp", "so3_left_jacobian",
]


def ramp_in_warp(t: float, ramp: float) -> tuple[float, float, float]:
    """The time warp of a ramp-in of ``ramp`` s: ``(s(t), ds/dt, d2s/dt2)``.

    A trajectory ``q(t)`` followed as ``q(s(t))`` starts from rest and reaches its own speed
    after ``ramp`` s.  The warp's rate ``ds/dt`` rises from 0 to 1 along the quintic blend
    ``10 u^3 - 15 u^4 + 6 u^5`` of ``u = t / ramp`` in [0, 1], so that
    ``s(t) = ramp (5/2 u^4 - 3 u^5 + u^6)``; afterwards ``s = t - ramp / 2`` (the warped
    motion runs ``ramp / 2`` s behind the unwarped one); before ``t = 0`` it stays at 0.
    The rate and its first two derivatives are 0 at ``t = 0``; at ``t = ramp`` the rate is 1
    and its first two derivatives 0: the position, velocity, acceleration (and jerk) of
    ``q(s(t))`` are continuous, with zero velocity and acceleration at ``t = 0``.
    ``ramp = 0``: no warp, ``(t, 1, 0)``.
    """
    if ramp <= 0.0:
        return t, 1.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= ramp:
        return t - 0.5 * ramp, 1.0, 0.0
    u = t / ramp
    return (ramp * u**4 * (2.5 - 3.0 * u + u * u), u**3 * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u) ** 2 / ramp)


def _warped(coordinates, t: float, ramp: float) -> tuple[NDArray, NDArray, NDArray]:
    """``coordinates`` (a function of time giving q and its first two derivatives) followed
    through :func:`ramp_in_warp`, by the chain rule: ``dq/dt = q_s s_t``,
    ``d2q/dt2 = q_ss s_t^2 + q_s s_tt`` (subscripts: derivatives)."""
    s, ds, dds = ramp_in_warp(t, ramp)
    q, dq, ddq = coordinates(s)
    if ramp <= 0.0:
        return q, dq, ddq
    return q, dq * ds, ddq * ds * ds + dq * dds


def _check_ramp(ramp: float) -> float:
    if isinstance(ramp, bool) or not isinstance(ramp, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(ramp) and ramp >= 0):
        raise ValueError(f"ramp_in must be a finite number of s >= 0 (0: no ramp-in); got {short_repr(ramp)}")
    return float(ramp)


class Trajectory(ABC):
    """A reference: ``evaluate(t) -> (pose (m,), twist (m,), acceleration (m,))``."""

    motion: MotionPattern

    @abstractmethod
    def coordinates(self, t: float) -> tuple[NDArray, NDArray, NDArray]:
        """Coordinates and their first and second time derivatives at t."""

    def evaluate(self, t: float) -> tuple[NDArray, NDArray, NDArray]:
        """Pose (array form), twist and acceleration at time t (s)."""
        q, dq, ddq = self.coordinates(t)
        if self.motion.name != "3R3T":
            return q, dq, ddq
        th = q[3:]
        v = dq.copy()
        v[3:] = so3_left_jacobian(th) @ dq[3:]
        a = ddq.copy()
        if np.any(dq[3:]) or np.any(ddq[3:]):
            h = 1e-6
            w = []
            for s in (t - h, t + h):
                qs, dqs, _ = self.coordinates(s)
                w.append(so3_left_jacobian(qs[3:]) @ dqs[3:])
            a[3:] = (w[1] - w[0]) / (2 * h)
        return q, v, a

    def sample(self, times: ArrayLike) -> NDArray[np.float64]:
        """Poses (N, m) at the given times."""
        return np.array([self.evaluate(float(t))[0] for t in np.asarray(times, dtype=float)])


@dataclass
class LinearTrajectory(Trajectory):
    """``X(t) = start + velocity * t`` (the paper's case: x = 0.55, y = 0.5 + 0.1 t, phi = 0).

    ``ramp_in`` (s, default 0): start from rest and reach ``velocity`` after ``ramp_in`` s
    (:func:`ramp_in_warp`; the line is then followed ``ramp_in / 2`` s behind).
    """

    motion: MotionPattern
    start: NDArray[np.float64]
    velocity: NDArray[np.float64]
    ramp_in: float = 0.0

    def __post_init__(self):
        self.ramp_in = _check_ramp(self.ramp_in)

    def _line(self, t):
        return self.start + self.velocity * t, self.velocity.copy(), np.zeros_like(self.start)

    def coordinates(self, t):
        return _warped(self._line, t, self.ramp_in)


def _quintic(s: float) -> tuple[float, float, float]:
    """Rest-to-rest blend b(s), b'(s), b''(s) on s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


@dataclass
class QuinticTrajectory(Trajectory):
    """Point to point from ``start`` to ``end`` in ``duration`` s, rest to rest (quintic)."""

    motion: MotionPattern
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    duration: float
    t0: float = 0.0

    def __post_init__(self):
        if not self.duration > 0:
            raise ValueError(f"trajectory duration must be positive; got {self.duration}")

    def coordinates(self, t):
        T = self.duration
        s = (t - self.t0) / T
        inside = 0.0 <= s <= 1.0
        b, db, ddb = _quintic(s)
        d = self.end - self.start
        return self.start + b * d, (db / T * d) if inside else 0 * d, (ddb / T**2 * d) if inside else 0 * d


@dataclass
class CircleTrajectory(Trajectory):
    """A circle of ``radius`` m about ``center`` (a full pose: its other coordinates are held).

    The circle lies in the plane of coordinates ``axes`` (default the first two),
    starting at angle ``phase`` rad, one turn per ``period`` s.  ``ramp_in`` (s, default 0):
    start from rest at the starting point and reach the circle's speed after ``ramp_in`` s
    (:func:`ramp_in_warp`: position, velocity and acceleration continuous, zero velocity and
    acceleration at ``t = 0``; the turn is then ``ramp_in / 2`` s behind the unramped one).
    """

    motion: MotionPattern
    center: NDArray[np.float64]
    radius: float
    period: float
    axes: tuple[int, int] = (0, 1)
    phase: float = 0.0
    ramp_in: float = 0.0

    def __post_init__(self):
        self.ramp_in = _check_ramp(self.ramp_in)
        if not self.period > 0 or not self.radius >= 0:
            raise ValueError(f"circle needs period > 0 and radius >= 0; got {self.period}, {self.radius}")
        d = self.motion.dim
        if len(self.axes) != 2 or not all(0 <= a < d for a in self.axes) or self.axes[0] == self.axes[1]:
            raise ValueError(f"circle axes must be two different position axes below {d}; got {self.axes}")

    def coordinates(self, t):
        return _warped(self._circle, t, self.ramp_in)

    def _circle(self, t):
        w = 2 * np.pi / self.period
        a = w * t + self.phase
        q, dq, ddq = self.center.copy(), np.zeros_like(self.center), np.zeros_like(self.center)
        i, j = self.axes
        R = self.radius
        q[i] += R * np.cos(a)
        q[j] += R * np.sin(a)
        dq[i], dq[j] = -R * w * np.sin(a), R * w * np.cos(a)
        ddq[i], ddq[j] = -R * w**2 * np.cos(a), -R * w**2 * np.sin(a)
        return q, dq, ddq


@dataclass
class WaypointTrajectory(Trajectory):
    """Through ``waypoints`` (k, m) at ``times`` (k,), rest to rest on each segment (quintic)."""

    motion: MotionPattern
    times: NDArray[np.float64]
    waypoints: NDArray[np.float64]

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=float)
        self.waypoints = np.asarray(self.waypoints, dtype=float)
        if self.times.ndim != 1 or len(self.times) < 2 or np.any(np.diff(self.times) <= 0):
            raise ValueError(f"waypoint times must be at least two increasing numbers; got {self.times}")
        if self.waypoints.shape != (len(self.times), self.motion.dof):
            raise ValueError(f"waypoints must have shape ({len(self.times)}, {self.motion.dof}); "
                             f"got {self.waypoints.shape}")

    def coordinates(self, t):
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2))
        seg = QuinticTrajectory(self.motion, self.waypoints[k], self.waypoints[k + 1],
                                self.times[k + 1] - self.times[k], self.times[k])
        return seg.coordinates(t)


_ALLOWED = {"line": {"start", "velocity", "ramp_in"}, "quintic": {"start", "end", "duration"},
            "circle": {"center", "radius", "period", "axes", "phase", "ramp_in"}, "waypoints": {"times", "poses"}}
_REQUIRED = {"line": {"start", "velocity"}, "quintic": {"start", "end", "duration"},
             "circle": {"center", "radius", "period"}, "waypoints": {"times", "poses"}}


def _axes(field: str, value, dim: int) -> tuple[int, int]:
    what = f"two different position axes, integers from 0 to {dim - 1}"
    if not isinstance(value, list) or len(value) != 2:
        raise FieldError(field, what, value)
    for i, a in enumerate(value):
        if isinstance(a, bool) or not isinstance(a, int) or not 0 <= a < dim:
            raise FieldError(f"{field}[{i}]", f"a position axis, an integer from 0 to {dim - 1}", a)
    if value[0] == value[1]:
        raise FieldError(field, what, value)
    return int(value[0]), int(value[1])


def trajectory_from_dict(motion: MotionPattern | str, spec: dict, where: str = "trajectory") -> Trajectory:
    """Build a trajectory from a mapping with ``type`` line | quintic | circle | waypoints.

    Every field is checked (numbers are numbers, not booleans; sizes; ``axes`` integers);
    a refusal is a :class:`~cdpr._files.FieldError` (a ``ValueError``) naming the field,
    e.g. ``field 'trajectory.center[1]': expected a number, finite; got nan``.  ``line`` and
    ``circle`` take an optional ``ramp_in`` (s >= 0, :func:`ramp_in_warp`).
    """
    mp = MOTION_PATTERNS[motion] if isinstance(motion, str) else motion
    kinds = ", ".join(_ALLOWED)
    if not isinstance(spec, dict):
        raise FieldError(where, f"a mapping with a 'type' ({kinds})", spec)
    if "type" not in spec:
        raise FieldError(f"{where}.type", f"one of {kinds} (required key is missing)")
    kind = spec["type"]
    if not isinstance(kind, str) or kind not in _ALLOWED:
        raise FieldError(f"{where}.type", f"one of {kinds}", kind)
    extra = sorted(str(k) for k in set(spec) - _ALLOWED[kind] - {"type"})
    if extra:
        raise FieldError(f"{where}.{extra[0]}", f"no such key for a {kind} trajectory "
                         f"(allowed: {', '.join(sorted(_ALLOWED[kind]))})")
    missing = sorted(_REQUIRED[kind] - set(spec))
    if missing:
        raise FieldError(f"{where}.{missing[0]}", f"a value (required for a {kind} trajectory)")
    m = mp.dof
    f = f"{where}."
    ramp = number_field(f + "ramp_in", spec["ramp_in"], minimum=0.0, unit=" (s)") if "ramp_in" in spec else 0.0
    if kind == "line":
        return LinearTrajectory(mp, vector_field(f + "start", spec["start"], m),
                                vector_field(f + "velocity", spec["velocity"], m), ramp)
    if kind == "quintic":
        return QuinticTrajectory(mp, vector_field(f + "start", spec["start"], m),
                                 vector_field(f + "end", spec["end"], m),
                                 number_field(f + "duration", spec["duration"], positive=True, unit=" (s)"))
    if kind == "circle":
        axes = _axes(f + "axes", spec["axes"], mp.dim) if "axes" in spec else (0, 1)
        phase = number_field(f + "phase", spec["phase"], unit=" (rad)") if "phase" in spec else 0.0
        return CircleTrajectory(mp, vector_field(f + "center", spec["center"], m),
                                number_field(f + "radius", spec["radius"], minimum=0.0, unit=" (m)"),
                                number_field(f + "period", spec["period"], positive=True, unit=" (s)"),
                                axes, phase, ramp)
    times = numbers_field(f + "times", spec["times"])
    poses = spec["poses"]
    if not isinstance(poses, list) or len(poses) != len(times):
        raise FieldError(f + "poses", f"a list of {len(times)} poses, one per time", poses)
    rows = [numbers_field(f"{f}poses[{k}]", p, m) for k, p in enumerate(poses)]
    if len(times) < 2 or any(b <= a for a, b in zip(times, times[1:])):
        raise FieldError(f + "times", "at least two increasing times (s)", times)
    return WaypointTrajectory(mp, np.array(times), np.array(rows))
