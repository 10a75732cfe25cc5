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
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..robot import MOTION_PATTERNS, MotionPattern, so3_left_jacobian

__all__ = [
    "Trajectory", "LinearTrajectory", "QuinticTrajectory", "CircleTrajectory", "WaypointTrajectory",
    "trajectory_from_dict", "so3_left_jacobian",
]


def _vec(name: str, x: ArrayLike, size: int) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.shape != (size,) or not np.all(np.isfinite(a)):
        raise ValueError(f"trajectory {name} must be {size} finite numbers; got {x!r}")
    return a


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
    """``X(t) = start + velocity * t`` (the paper's case: x = 0.55, y = 0.5 + 0.1 t, phi = 0)."""

    motion: MotionPattern
    start: NDArray[np.float64]
    velocity: NDArray[np.float64]

    def coordinates(self, t):
        return self.start + self.velocity * t, self.velocity.copy(), np.zeros_like(self.start)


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
    starting at angle ``phase`` rad, one turn per ``period`` s.
    """

    motion: MotionPattern
    center: NDArray[np.float64]
    radius: float
    period: float
    axes: tuple[int, int] = (0, 1)
    phase: float = 0.0

    def __post_init__(self):
        if not self.period > 0 or not self.radius >= 0:
            raise ValueError(f"circle needs period > 0 and radius >= 0; got {self.period}, {self.radius}")
        d = self.motion.dim
        if len(self.axes) != 2 or not all(0 <= a < d for a in self.axes) or self.axes[0] == self.axes[1]:
            raise ValueError(f"circle axes must be two different position axes below {d}; got {self.axes}")

    def coordinates(self, t):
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


def trajectory_from_dict(motion: MotionPattern | str, spec: dict, where: str = "trajectory") -> Trajectory:
    """Build a trajectory from a mapping with ``type`` line | quintic | circle | waypoints."""
    mp = MOTION_PATTERNS[motion] if isinstance(motion, str) else motion
    if not isinstance(spec, dict) or "type" not in spec:
        raise ValueError(f"{where}: expected a mapping with a 'type' (line, quintic, circle, waypoints)")
    kind = spec["type"]
    m = mp.dof
    allowed = {"line": {"start", "velocity"}, "quintic": {"start", "end", "duration"},
               "circle": {"center", "radius", "period", "axes", "phase"}, "waypoints": {"times", "poses"}}
    if kind not in allowed:
        raise ValueError(f"{where}.type: expected one of {', '.join(allowed)}; got {kind!r}")
    extra = sorted(set(spec) - allowed[kind] - {"type"})
    if extra:
        raise ValueError(f"{where}.{extra[0]}: no such key for a {kind} trajectory "
                         f"(allowed: {', '.join(sorted(allowed[kind]))})")
    try:
        if kind == "line":
            return LinearTrajectory(mp, _vec("start", spec["start"], m), _vec("velocity", spec["velocity"], m))
        if kind == "quintic":
            return QuinticTrajectory(mp, _vec("start", spec["start"], m), _vec("end", spec["end"], m),
                                     float(spec["duration"]))
        if kind == "circle":
            return CircleTrajectory(mp, _vec("center", spec["center"], m), float(spec["radius"]),
                                    float(spec["period"]), tuple(spec.get("axes", (0, 1))),
                                    float(spec.get("phase", 0.0)))
        return WaypointTrajectory(mp, np.asarray(spec["times"], float), np.asarray(spec["poses"], float))
    except KeyError as exc:
        raise ValueError(f"{where}.{exc.args[0]}: missing for a {kind} trajectory") from None
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None
