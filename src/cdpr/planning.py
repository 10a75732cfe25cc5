"""Time-optimal motion along a path, with tensions within their limits and, optionally, a
stiffness bound: time-optimal path parameterisation by reachability analysis (TOPP-RA,
Pham and Pham, IEEE T-RO 2018) for cable robots (docs/planning.md).

A geometric path ``q(s)``, ``s`` in [0, 1] (:class:`SplinePath` through waypoints, or a
:class:`TrajectoryPath`: the shape of a line, circle or any other reference), is followed
as ``q(s(t))``.  With ``x = sdot^2`` and ``u = sddot``, the platform's twist is ``P(s)
sdot`` and its acceleration ``P(s) u + Q(s) x`` (``P = dq/ds`` in twist coordinates,
``Q = dP/ds``), so the cable wrench the dynamics require (paper eqs. 2-3, docs/conventions.md)
is affine in ``(u, x)``::

    A^T(s) t = a(s) u + b(s) x + c(s),  a = M P,  b = M Q + C(q, P),  c = g(q) - w_ext

(the Coriolis and centrifugal term is quadratic in the twist: ``C(q, P sdot) = x C(q, P)``).
The tensions ``t`` are variables of each stage's program, within their limits (less a
margin for what happens between grid points), and the stiffness bound
``lambda_min(sym K(t)) >= sigma_min`` is a linear matrix inequality in them (``K`` is affine
in ``t``): exact, not approximated.  On a grid ``s_0 .. s_N`` with ``x_{i+1} = x_i + 2
(s_{i+1} - s_i) u_i``, the backward pass computes the controllable sets ``K_i = [lo, hi]``
(the squared path speeds at ``s_i`` from which the rest of the path can be completed, two
programs per grid point) and the forward pass takes the largest admissible ``u_i`` from the
start at rest (one per grid point); the path ends at rest.  Each stage's constraints hold at
both ends of its interval with the same ``u`` (TOPP-RA's "interpolation" discretisation),
and the tension margin covers the stretch between grid points (the tests sample the planned
motion densely and check it against a linear program of their own).

Programs: HiGHS (linear) without a stiffness bound, Clarabel (linear with one positive
semidefinite cone per end of the stage) with one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from .control.trajectories import Trajectory
from .dynamics import coriolis, gravity_term, mass_matrix
from .robot import CableRobot, MotionPattern, so3_left_jacobian
from .stiffness import structure_matrix_derivative
from .tensions._backends import clarabel_solve, highs_lp, svec
from .tensions._result import Status

__all__ = ["Path", "SplinePath", "TrajectoryPath", "PlannedTrajectory", "time_optimal", "ACTIVE_NAMES"]

#: what limits the path speed at a grid point (``PlannedTrajectory.active``)
ACTIVE_NAMES = ("tension", "stiffness", "velocity", "acceleration", "ahead", "none")


class Path(ABC):
    """A geometric path ``q(s)``, ``s`` in [0, 1], in the array coordinates of ``motion``."""

    motion: MotionPattern

    @abstractmethod
    def derivatives(self, s: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """``(q, dq/ds, d2q/ds2)``, each (K, m), at the parameters ``s`` (K,)."""

    def poses(self, s: ArrayLike) -> NDArray[np.float64]:
        """Poses (K, m) at the parameters ``s`` (K,)."""
        return self.derivatives(np.atleast_1d(np.asarray(s, dtype=float)))[0]


@dataclass
class SplinePath(Path):
    """A cubic spline through ``waypoints`` (k, m), k >= 2, parameterised by the normalised
    cumulative chord length (``s`` = 0 at the first waypoint, 1 at the last; natural end
    conditions); two waypoints give the straight line."""

    motion: MotionPattern
    waypoints: NDArray[np.float64]
    _spline: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        W = np.asarray(self.waypoints, dtype=float)
        m = self.motion.dof
        if W.ndim != 2 or W.shape[1] != m or W.shape[0] < 2:
            raise ValueError(f"waypoints: expected a (k, {m}) array with k >= 2 ({self.motion.name} poses); "
                             f"got shape {W.shape}")
        if not np.all(np.isfinite(W)):
            raise ValueError("waypoints: expected finite numbers")
        chord = np.linalg.norm(np.diff(W, axis=0), axis=1)
        if np.any(chord <= 1e-12):
            k = int(np.flatnonzero(chord <= 1e-12)[0])
            raise ValueError(f"waypoints: {k} and {k + 1} are the same pose (a path moves between waypoints)")
        knots = np.concatenate([[0.0], np.cumsum(chord)]) / chord.sum()
        self.waypoints = W
        self._spline = CubicSpline(knots, W, bc_type="natural")

    def derivatives(self, s):
        return self._spline(s), self._spline(s, 1), self._spline(s, 2)


@dataclass
class TrajectoryPath(Path):
    """The shape of a reference trajectory over ``[0, duration]`` s (its timing dropped):
    ``q(s) = q_traj(s * duration)``."""

    trajectory: Trajectory
    duration: float

    def __post_init__(self) -> None:
        if not (isinstance(self.duration, (int, float)) and np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration: expected a positive finite number (s); got {self.duration!r}")
        self.motion = self.trajectory.motion

    def derivatives(self, s):
        T = float(self.duration)
        rows = [self.trajectory.coordinates(float(v) * T) for v in np.asarray(s, dtype=float)]
        q, dq, ddq = (np.array([r[j] for r in rows]) for j in range(3))
        return q, dq * T, ddq * T * T


def path_twists(path: Path, s: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """``(q, P, Q)`` (K, m) at ``s``: poses, ``P`` the twist per unit path speed and ``Q =
    dP/ds``.  Translations and planar angles: ``P = dq/ds``, ``Q = d2q/ds2``; a 3R3T
    rotation vector theta: ``omega = J_l(theta) theta'`` sdot, and ``Q``'s rotational part by
    central differences of it in ``s`` (step 1e-6)."""
    q, dq, ddq = path.derivatives(s)
    if path.motion.name != "3R3T":
        return q, dq, ddq
    P, Q = dq.copy(), ddq.copy()

    def omega(v):
        qv, dqv, _ = path.derivatives(np.atleast_1d(v))
        return so3_left_jacobian(qv[0, 3:]) @ dqv[0, 3:]

    h = 1e-6
    for k, v in enumerate(s):
        P[k, 3:] = so3_left_jacobian(q[k, 3:]) @ dq[k, 3:]
        Q[k, 3:] = (omega(v + h) - omega(v - h)) / (2 * h)
    return q, P, Q


@dataclass
class PlannedTrajectory(Trajectory):
    """A time-optimal motion along a path (:func:`time_optimal`); a
    :class:`~cdpr.control.trajectories.Trajectory` a controller or a case can follow.

    ``grid`` (N+1,) path parameters; ``speed2`` (N+1,) the squared path speed ``x = sdot^2``
    (1/s^2) at them; ``accel`` (N,) ``u = sddot`` (1/s^2) on each interval; ``times``
    (N+1,) s; ``controllable`` (N+1, 2) the controllable sets ``[lo, hi]`` of ``x``;
    ``active`` (N+1,) what limits the speed at each grid point (:data:`ACTIVE_NAMES`:
    ``ahead`` the rest of the path, e.g. braking to stop at the end); ``tensions`` (N+1, n)
    N, the tensions the plan found at each grid point.  ``success``, ``status`` (a
    :class:`cdpr.tensions.Status`) and ``message``; on a failure ``failed_at`` is ``(s,
    pose)`` where no admissible speed exists, ``duration`` is NaN and :meth:`coordinates`
    raises ``ValueError`` with the message (a failed plan is never followed).
    """

    motion: MotionPattern
    path: Path
    grid: NDArray[np.float64]
    speed2: NDArray[np.float64]
    accel: NDArray[np.float64]
    times: NDArray[np.float64]
    controllable: NDArray[np.float64]
    active: list[str]
    tensions: NDArray[np.float64]
    success: bool
    status: Status
    message: str
    sigma_min: float | None = None
    failed_at: tuple[float, NDArray[np.float64]] | None = None

    @property
    def duration(self) -> float:
        """The planned motion's duration, s (NaN when planning failed)."""
        return float(self.times[-1]) if self.success else float("nan")

    def parameter(self, t: float) -> tuple[float, float, float]:
        """``(s, sdot, sddot)`` at time ``t`` (s): before the start at rest at s = 0, after the
        end at rest at s = 1."""
        if not self.success:
            raise ValueError(f"no planned motion to follow: {self.message}")
        t = float(t)
        if t < 0.0:
            return 0.0, 0.0, 0.0
        if t > float(self.times[-1]):
            return 1.0, 0.0, 0.0
        i = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.accel) - 1))
        tau = t - float(self.times[i])
        v0 = float(np.sqrt(max(self.speed2[i], 0.0)))
        u = float(self.accel[i])
        s = float(self.grid[i]) + v0 * tau + 0.5 * u * tau * tau
        return min(max(s, float(self.grid[i])), float(self.grid[i + 1])), max(v0 + u * tau, 0.0), u

    def coordinates(self, t):
        s, sd, sdd = self.parameter(t)
        q, dq, ddq = self.path.derivatives(np.array([s]))
        return q[0], dq[0] * sd, dq[0] * sdd + ddq[0] * sd * sd

    def samples(self, period: float = 1e-3) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """``(times (K,), poses (K, m), twists (K, m), accelerations (K, m))`` every ``period``
        s from 0 to the end (the last sample at the end)."""
        if not (isinstance(period, (int, float)) and np.isfinite(period) and period > 0):
            raise ValueError(f"period: expected a positive number of seconds; got {period!r}")
        T = self.duration
        if not self.success:
            raise ValueError(f"no planned motion to sample: {self.message}")
        times = np.arange(0.0, T, period)
        times = np.append(times, T) if times.size == 0 or times[-1] < T - 1e-12 else times
        rows = [self.evaluate(float(t)) for t in times]
        return times, np.array([r[0] for r in rows]), np.array([r[1] for r in rows]), np.array([r[2] for r in rows])

    def csv_text(self, period: float = 1e-3) -> str:
        """The motion as CSV text: ``t`` (s), then the pose, twist and acceleration columns
        (``q0..``, ``v0..``, ``a0..``; the array form of docs/conventions.md), one row per
        ``period`` s: the reference a controller reads."""
        times, q, v, a = self.samples(period)
        m = q.shape[1]
        head = ["t"] + [f"q{j}" for j in range(m)] + [f"v{j}" for j in range(m)] + [f"a{j}" for j in range(m)]
        lines = [",".join(head)]
        for k in range(len(times)):
            lines.append(",".join(f"{x:.12g}" for x in (times[k], *q[k], *v[k], *a[k])))
        return "\n".join(lines) + "\n"

    def plot(self, robot: CableRobot | None = None):
        """The profile figure: the path speed against the limit curve (the controllable set's
        upper bound, the fastest speed from which the path can still end at rest) over s, with
        what limits it, and the plan's tensions at the grid points over time (with the
        robot's limits when ``robot`` is given).  Returns the matplotlib figure."""
        if not self.success:
            raise ValueError(f"no planned motion to plot: {self.message}")
        import matplotlib.pyplot as plt

        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 6.5), constrained_layout=True)
        ax1.plot(self.grid, np.sqrt(self.controllable[:, 1]), color="0.6", lw=2.5,
                 label="limit: fastest speed that can still stop at the end")
        ax1.plot(self.grid, np.sqrt(self.speed2), color="C0", lw=1.5, label="planned path speed")
        for name, color in (("tension", "C3"), ("stiffness", "C2"), ("velocity", "C1"), ("acceleration", "C4")):
            hit = np.array([a == name for a in self.active])
            if hit.any():
                ax1.plot(self.grid[hit], np.sqrt(self.speed2[hit]), "o", ms=3, color=color,
                         label=f"limited by {name}")
        ax1.set_xlabel("path parameter s")
        ax1.set_ylabel("path speed ds/dt (1/s)")
        bound = "" if self.sigma_min is None else f", stiffness bound {self.sigma_min:g}"
        ax1.set_title(f"time-optimal motion: {self.duration:.4g} s{bound}")
        ax1.legend(fontsize=8, loc="upper right")
        ax1.set_ylim(bottom=0.0)
        for i in range(self.tensions.shape[1]):
            ax2.plot(self.times, self.tensions[:, i], lw=1.2, label=f"cable {i + 1}")
        if robot is not None:
            for limit in (robot.tension_min, robot.tension_max):
                for v in np.unique(limit[np.isfinite(limit)]):
                    ax2.axhline(v, color="k", ls="--", lw=0.8)
        ax2.set_xlabel("time (s)")
        ax2.set_ylabel("tension (N)")
        ax2.set_title("tensions the plan found at the grid points (limits dashed)")
        ax2.legend(fontsize=8, ncol=4)
        return fig


@dataclass
class _Stage:
    """The data of the programs at the grid points (K = N+1 rows each)."""

    a: NDArray          # (K, m)
    b: NDArray          # (K, m)
    c: NDArray          # (K, m)
    AT: NDArray         # (K, m, n)
    P: NDArray          # (K, m)
    Q: NDArray          # (K, m)
    x_vel: NDArray      # (K,) the velocity limits' bound on x (inf: none)
    E: NDArray | None   # (K, m, m) elastic stiffness sym(J^T K_l J)
    T: NDArray | None   # (K, n, m, m) sym of each cable's tension stiffness per newton


def _check_limits(name: str, value: Any, m: int) -> NDArray[np.float64] | None:
    if value is None:
        return None
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(m, float(v))
    if v.shape != (m,) or not np.all(v > 0) or np.any(np.isnan(v)):
        raise ValueError(f"{name}: expected a positive number or {m} positive numbers (inf: no limit); got "
                         f"{np.asarray(value).tolist()!r}")
    return v


def _stage_data(robot: CableRobot, path: Path, grid: NDArray, wrench: NDArray,
                vmax: NDArray | None, sigma: float | None) -> _Stage:
    q, P, Q = path_twists(path, grid)
    M = mass_matrix(robot, q)
    a = np.einsum("kij,kj->ki", M, P)
    b = np.einsum("kij,kj->ki", M, Q) + coriolis(robot, q, P)
    c = gravity_term(robot, q) - wrench[None, :]
    AT = robot.structure_matrix(q)
    x_vel = np.full(len(grid), np.inf)
    if vmax is not None:
        with np.errstate(divide="ignore"):
            x_vel = np.min((vmax[None, :] / np.abs(P)) ** 2, axis=1)
    E = T = None
    if sigma is not None:
        k = robot.cable_stiffness
        E = np.einsum("kai,i,kbi->kab", AT, k, AT)
        H = structure_matrix_derivative(robot, q)  # (K, m, m, n): H[r, j, i] = d(A^T)[r, i] / dX_j
        D = -np.moveaxis(H, -1, 1)  # (K, n, m, m): K = E + sum_i t_i D_i
        T = 0.5 * (D + np.swapaxes(D, -1, -2))
        E = 0.5 * (E + np.swapaxes(E, -1, -2))
    return _Stage(a, b, c, AT, P, Q, x_vel, E, T)


class _Programs:
    """The stage programs over ``z = (u, x, t_i, t_{i+1})`` (2 + 2n variables)."""

    def __init__(self, st: _Stage, grid: NDArray, lo: NDArray, hi: NDArray, amax: NDArray | None,
                 sigma: float | None) -> None:
        self.st, self.grid, self.lo, self.hi, self.amax, self.sigma = st, grid, lo, hi, amax, sigma
        self.n = st.AT.shape[2]
        self.m = st.AT.shape[1]

    def solve(self, i: int, objective: NDArray, x_fixed: float | None, reach: tuple[float, float]
              ) -> tuple[Status, NDArray | None]:
        """Optimise ``objective . z`` at stage i (interval [s_i, s_i+1]) with ``x_{i+1} = x +
        2 d u`` in ``reach``; ``x_fixed`` fixes x (the forward pass)."""
        st, n, m = self.st, self.n, self.m
        d = float(self.grid[i + 1] - self.grid[i])
        nz = 2 + 2 * n
        eq = np.zeros((2 * m, nz))
        eq_rhs = np.concatenate([-st.c[i], -st.c[i + 1]])
        eq[:m, 0], eq[:m, 1], eq[:m, 2:2 + n] = st.a[i], st.b[i], -st.AT[i]
        eq[m:, 0] = st.a[i + 1] + 2 * d * st.b[i + 1]
        eq[m:, 1], eq[m:, 2 + n:] = st.b[i + 1], -st.AT[i + 1]
        rows, rlo, rhi = [eq], [eq_rhs], [eq_rhs]
        nxt = np.zeros((1, nz))
        nxt[0, 0], nxt[0, 1] = 2 * d, 1.0  # x_{i+1}
        rows.append(nxt)
        rlo.append(np.array([reach[0]]))
        rhi.append(np.array([min(reach[1], st.x_vel[i + 1])]))
        if self.amax is not None:
            for j, (P, Q) in enumerate(((st.P[i], st.Q[i]), (st.P[i + 1], st.Q[i + 1]))):
                A = np.zeros((m, nz))
                A[:, 0] = P + (2 * d * Q if j else 0.0)
                A[:, 1] = Q
                rows.append(A)
                rlo.append(-self.amax)
                rhi.append(self.amax)
        A_all = np.vstack(rows)
        r_lo, r_hi = np.concatenate(rlo), np.concatenate(rhi)
        col_lo = np.concatenate([[-np.inf, 0.0], self.lo, self.lo])
        col_hi = np.concatenate([[np.inf, st.x_vel[i]], self.hi, self.hi])
        if x_fixed is not None:
            col_lo[1] = col_hi[1] = x_fixed
        if self.sigma is None:
            status, z, _, _ = highs_lp(objective, A_all, r_lo, r_hi, col_lo, col_hi)
            return status, z
        return self._conic(i, objective, A_all, r_lo, r_hi, col_lo, col_hi)

    def held_at_rest(self, k: int) -> bool:
        """Whether tensions within the (narrowed) limits, and the bound, hold the platform at
        rest at grid point k (``A^T t = c``: the start and the end of a rest-to-rest motion)."""
        st, n = self.st, self.n
        if self.sigma is None:
            status, _, _, _ = highs_lp(np.zeros(n), st.AT[k], st.c[k], st.c[k], self.lo, self.hi)
            return status == Status.OPTIMAL
        # as a stage program with u = x = 0 whose other end is the same grid point
        i = k if k + 1 < len(self.grid) else k - 1
        nz = 2 + 2 * n
        eq = np.zeros((st.AT.shape[1], nz))
        eq[:, 2 + (0 if i == k else n):2 + (n if i == k else 2 * n)] = -st.AT[k]
        col_lo = np.concatenate([[0.0, 0.0], self.lo, self.lo])
        col_hi = np.concatenate([[0.0, 0.0], self.hi, self.hi])
        status, _ = self._conic(i, np.zeros(nz), eq, -st.c[k], -st.c[k], col_lo, col_hi)
        return status == Status.OPTIMAL

    def _conic(self, i, objective, A_all, r_lo, r_hi, col_lo, col_hi):
        """The stage program with the stiffness LMIs (Clarabel).  Tensions enter scaled to
        order 1 (by their largest finite limit) and every row is scaled to order 1: the same
        program, better conditioned (the interior-point method stalls otherwise on IPAnema 2's
        kilonewtons against path speeds of order 1)."""
        import clarabel

        st, n, m = self.st, self.n, self.m
        nz = A_all.shape[1]
        ts = max(1.0, float(np.abs(np.concatenate([self.hi[np.isfinite(self.hi)], self.lo])).max()))
        cs = np.ones(nz)
        cs[2:] = ts  # z = cs * y: y's tension entries are t / ts
        A_all = A_all * cs[None, :]
        col_lo, col_hi = col_lo / cs, col_hi / cs
        row = np.maximum(np.abs(A_all).max(axis=1), 1e-300)
        A_all, r_lo, r_hi = A_all / row[:, None], r_lo / row, r_hi / row
        objective = objective * cs
        eye = np.eye(nz)
        blocks, rhs = [], []
        is_eq = r_lo == r_hi
        blocks.append(A_all[is_eq])
        rhs.append(r_hi[is_eq])
        n_eq = int(is_eq.sum())
        ineq, ineq_b = [], []
        for A, lo, hi in ((A_all[~is_eq], r_lo[~is_eq], r_hi[~is_eq]), (eye, col_lo, col_hi)):
            up, dn = np.isfinite(hi), np.isfinite(lo)
            ineq += [A[up], -A[dn]]
            ineq_b += [hi[up], -lo[dn]]
        blocks += ineq
        rhs += ineq_b
        n_ineq = sum(len(b) for b in ineq_b)
        cones = [clarabel.ZeroConeT(n_eq), clarabel.NonnegativeConeT(n_ineq)]
        for k, off in ((i, 2), (i + 1, 2 + n)):  # sym K(t) - sigma I >= 0 at both ends
            scale = 1.0 / max(1.0, float(np.abs(st.E[k]).max()))  # the same cone, rows of order 1
            A = np.zeros((m * (m + 1) // 2, nz))
            A[:, off:off + n] = -scale * ts * np.array([svec(T) for T in st.T[k]]).T
            blocks.append(A)
            rhs.append(scale * svec(st.E[k] - self.sigma * np.eye(m)))
            cones.append(clarabel.PSDTriangleConeT(m))
        A, b = np.vstack(blocks), np.concatenate(rhs)
        for tol in (1e-10, 1e-8, 1e-6):  # a tighter tolerance can stall on a degenerate stage: loosen it
            status, z, _, _ = clarabel_solve(np.zeros((nz, nz)), objective, A, b, cones, tol=tol)
            if status != Status.SOLVER_ERROR:
                break
        return status, (None if z is None else z * cs)


def _default_margin(lo: NDArray, hi: NDArray) -> NDArray[np.float64]:
    span = np.where(np.isfinite(hi), hi - lo, np.maximum(lo, 1.0))
    return 1e-3 * span


def time_optimal(
    robot: CableRobot,
    path: Path | ArrayLike,
    *,
    tension_limits: tuple[ArrayLike, ArrayLike] | None = None,
    sigma_min: float | None = None,
    velocity_limits: ArrayLike | None = None,
    acceleration_limits: ArrayLike | None = None,
    wrench: ArrayLike | None = None,
    gridpoints: int | None = None,
    tension_margin: ArrayLike | None = None,
) -> PlannedTrajectory:
    """The fastest rest-to-rest motion along ``path`` that the cables can produce.

    ``path``: a :class:`Path`, or waypoints (k, m) (a :class:`SplinePath` through them).
    ``tension_limits``: ``(t_min, t_max)`` N (each a number or n numbers; default the
    robot's, e.g. a drive's where it is lower); ``sigma_min``: the stiffness bound
    ``lambda_min(sym K(t)) >= sigma_min`` (N/m, N m/rad unweighted, as LBSC's) at every grid
    point; ``velocity_limits``, ``acceleration_limits``: per coordinate of the twist and its
    derivative (m/s, rad/s; m/s^2, rad/s^2; a number or m numbers; inf: none); ``wrench``
    (m,) N, N m: an external wrench on the platform along the whole path (default none);
    ``gridpoints`` the grid's points, at least 3 (default 201, uniform in ``s``);
    ``tension_margin`` N (a number or n numbers, default 1e-3 of each cable's tension range):
    the planner keeps the tensions this far inside their limits, for the stretch between grid
    points.  The result says whether it succeeded; where no admissible speed exists (the path
    leaves the wrench-feasible workspace, or cannot start or stop at rest), it fails naming
    the path parameter and the pose there.
    """
    if not isinstance(robot, CableRobot):
        raise TypeError(f"robot: expected a CableRobot; got {type(robot).__name__}")
    if not isinstance(path, Path):
        path = SplinePath(robot.motion, np.asarray(path, dtype=float))
    if path.motion.name != robot.motion.name:
        raise ValueError(f"path: a {path.motion.name} path for a {robot.motion.name} robot")
    m, n = robot.dof, robot.n_cables
    count = 201 if gridpoints is None else gridpoints
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 3:
        raise ValueError(f"gridpoints: expected an integer >= 3; got {gridpoints!r}")
    lo, hi = robot.tension_min, robot.tension_max
    if tension_limits is not None:
        lo, hi = (np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for v in tension_limits)
        if np.any(~np.isfinite(lo)) or np.any(lo < 0) or np.any(np.isnan(hi)) or np.any(hi < lo):
            raise ValueError(f"tension_limits: expected 0 <= t_min <= t_max (N); got {lo.tolist()}, {hi.tolist()}")
    margin = _default_margin(lo, hi) if tension_margin is None else np.broadcast_to(
        np.asarray(tension_margin, dtype=float), (n,))
    if np.any(~np.isfinite(margin)) or np.any(margin < 0) or np.any(lo + 2 * margin > hi):
        raise ValueError(f"tension_margin: expected numbers >= 0 that leave room within the limits; got "
                         f"{np.asarray(margin).tolist()}")
    sigma = None if sigma_min is None else float(sigma_min)
    if sigma is not None and not np.isfinite(sigma):
        raise ValueError(f"sigma_min: expected a finite number; got {sigma_min!r}")
    vmax = _check_limits("velocity_limits", velocity_limits, m)
    amax = _check_limits("acceleration_limits", acceleration_limits, m)
    w_ext = np.zeros(m) if wrench is None else np.asarray(wrench, dtype=float)
    if w_ext.shape != (m,) or not np.all(np.isfinite(w_ext)):
        raise ValueError(f"wrench: expected {m} finite numbers (N, N m); got {np.asarray(wrench).tolist()!r}")

    grid = np.linspace(0.0, 1.0, int(count))
    st = _stage_data(robot, path, grid, w_ext, vmax, sigma)
    progs = _Programs(st, grid, lo + margin, hi - margin, amax, sigma)
    N = len(grid) - 1
    K = np.full((N + 1, 2), np.nan)
    K[N] = (0.0, 0.0)
    nz = 2 + 2 * n
    obj_x = np.zeros(nz)
    obj_x[1] = 1.0
    obj_u = np.zeros(nz)
    obj_u[0] = -1.0
    tensions = np.full((N + 1, n), np.nan)
    active = ["none"] * (N + 1)

    def failure(i: int, why: str) -> PlannedTrajectory:
        pose = path.poses([grid[i]])[0]
        where = f"s = {grid[i]:.4g} (pose {np.array2string(pose, precision=4)})"
        msg = f"no admissible motion: {why} at {where}"
        return PlannedTrajectory(robot.motion, path, grid, np.full(N + 1, np.nan), np.full(N, np.nan),
                                 np.full(N + 1, np.nan), K, active, tensions, False, Status.INFEASIBLE, msg, sigma,
                                 (float(grid[i]), pose))

    for k, where in ((0, "start"), (N, "end")):
        if not progs.held_at_rest(k):
            return failure(k, f"the cables cannot hold the platform at rest at the {where} (tensions within the "
                           "limits" + (", the stiffness bound" if sigma is not None else "") + ")")
    # backward pass: the controllable sets
    for i in range(N - 1, -1, -1):
        reach = (K[i + 1, 0], K[i + 1, 1])
        s_lo, z_lo = progs.solve(i, obj_x, None, reach)
        if s_lo != Status.OPTIMAL:
            return failure(i, "the cables cannot produce the wrench the path needs there, even at rest"
                           if s_lo == Status.INFEASIBLE else f"the program failed ({s_lo.name.lower()})")
        s_hi, z_hi = progs.solve(i, -obj_x, None, reach)
        if s_hi != Status.OPTIMAL or z_lo is None or z_hi is None:
            return failure(i, f"the program failed ({s_hi.name.lower()})")
        K[i] = (max(z_lo[1], 0.0), max(z_hi[1], 0.0))
    if K[0, 0] > 1e-9 * max(1.0, K[0, 1]):
        return failure(0, "the motion cannot start from rest")
    # forward pass: the largest admissible acceleration from rest
    x = np.zeros(N + 1)
    u = np.zeros(N)
    for i in range(N):
        xi = min(max(x[i], K[i, 0]), K[i, 1])
        status, z = progs.solve(i, obj_u, xi, (K[i + 1, 0], K[i + 1, 1]))
        if status != Status.OPTIMAL:
            # rounding can leave x_i a hair outside the set the backward pass found
            status, z = progs.solve(i, obj_u, xi * (1 - 1e-9), (K[i + 1, 0], K[i + 1, 1]))
            if status != Status.OPTIMAL or z is None:
                return failure(i, f"the forward pass found no admissible acceleration ({status.name.lower()})")
        assert z is not None
        d = grid[i + 1] - grid[i]
        u[i] = z[0]
        x[i] = xi
        x[i + 1] = max(xi + 2 * d * u[i], 0.0)
        tensions[i] = z[2:2 + n]
        if i == N - 1:
            tensions[N] = z[2 + n:]
        active[i] = _active(z, i, progs, K)
    x[N] = 0.0
    active[N] = "ahead"
    sd = np.sqrt(x)
    dt = 2 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-300)
    if not np.all(np.isfinite(dt)):
        k = int(np.flatnonzero(~np.isfinite(dt))[0])
        return failure(k, "the path speed stays zero (the platform cannot accelerate there)")
    times = np.concatenate([[0.0], np.cumsum(dt)])
    msg = f"optimal: {times[-1]:.4g} s over {N} intervals"
    return PlannedTrajectory(robot.motion, path, grid, x, u, times, K, active, tensions, True, Status.OPTIMAL, msg,
                             sigma)


def _active(z: NDArray, i: int, progs: _Programs, K: NDArray) -> str:
    """What limits the largest acceleration at grid point i (the forward pass's solution z):
    the first that binds of a velocity limit (now or at the next grid point), an
    acceleration limit, the stiffness bound, a tension limit, the controllable set ahead."""
    st, n = progs.st, progs.n
    x, u = z[1], z[0]
    d = progs.grid[i + 1] - progs.grid[i]
    x_next = x + 2 * d * u
    if (np.isfinite(st.x_vel[i]) and x >= st.x_vel[i] * (1 - 1e-7)) or \
            (np.isfinite(st.x_vel[i + 1]) and x_next >= st.x_vel[i + 1] * (1 - 1e-7)):
        return "velocity"
    if progs.amax is not None and np.any(np.abs(st.P[i] * u + st.Q[i] * x) >= progs.amax * (1 - 1e-7)):
        return "acceleration"
    ends = ((i, z[2:2 + n]), (i + 1, z[2 + n:]))  # the stage's constraints hold at both ends
    if progs.sigma is not None and st.E is not None and st.T is not None:
        for k, t in ends:
            S = st.E[k] + np.einsum("i,iab->ab", t, st.T[k])
            if np.linalg.eigvalsh(S)[0] <= progs.sigma + 1e-6 * max(1.0, abs(progs.sigma)):
                return "stiffness"
    tol = 1e-6 * max(1.0, float(np.abs(progs.hi[np.isfinite(progs.hi)]).max(initial=1.0)))
    for _, t in ends:
        if np.any(t <= progs.lo + tol) or np.any(t >= progs.hi - tol):
            return "tension"
    if x_next >= K[i + 1, 1] * (1 - 1e-9):
        return "ahead"
    return "none"


#: the keys of a case file's ``trajectory: {type: time_optimal, ...}``
PLANNED_KEYS = {"type", "waypoints", "sigma_min", "tension_limits", "velocity_limits", "acceleration_limits",
                "gridpoints", "tension_margin"}


def planned_from_dict(robot: CableRobot, spec: Any, where: str = "trajectory") -> PlannedTrajectory:
    """A case file's planned reference, ``{type: time_optimal, waypoints: [[...], ...],
    sigma_min: S, tension_limits: [LO, HI], velocity_limits: [...], acceleration_limits:
    [...], gridpoints: N, tension_margin: M}`` (all but ``waypoints`` optional; arguments of
    :func:`time_optimal`), planned for ``robot``.  Every field is checked
    (:class:`~cdpr._files.FieldError` naming it); a path with no admissible motion is refused
    with the planner's message (``where`` names the field)."""
    from ._files import FieldError, number_field, numbers_field

    if not isinstance(spec, dict) or spec.get("type") != "time_optimal":
        raise FieldError(where, "a mapping with type: time_optimal", spec)
    extra = sorted(str(k) for k in set(spec) - PLANNED_KEYS)
    if extra:
        raise FieldError(f"{where}.{extra[0]}", f"no such key for a time_optimal trajectory (allowed: "
                         f"{', '.join(sorted(PLANNED_KEYS - {'type'}))})")
    if "waypoints" not in spec:
        raise FieldError(f"{where}.waypoints", "a value (required for a time_optimal trajectory)")
    m = robot.dof
    poses = spec["waypoints"]
    if not isinstance(poses, list) or len(poses) < 2:
        raise FieldError(f"{where}.waypoints", f"a list of at least two poses ({m} numbers each)", poses)
    W = np.array([numbers_field(f"{where}.waypoints[{k}]", p, m) for k, p in enumerate(poses)])
    kw: dict[str, Any] = {}
    if "sigma_min" in spec:
        kw["sigma_min"] = number_field(f"{where}.sigma_min", spec["sigma_min"], unit=" (N/m)")
    if "tension_limits" in spec:
        lo, hi = numbers_field(f"{where}.tension_limits", spec["tension_limits"], 2, minimum=0.0, infinite=True)
        if not (np.isfinite(lo) and lo <= hi):
            raise FieldError(f"{where}.tension_limits", "[min, max] N with a finite min <= max", spec["tension_limits"])
        kw["tension_limits"] = (lo, hi)
    for key in ("velocity_limits", "acceleration_limits"):
        if key in spec:
            kw[key] = numbers_field(f"{where}.{key}", spec[key], m, positive=True, infinite=True)
    if "gridpoints" in spec:
        g = spec["gridpoints"]
        if isinstance(g, bool) or not isinstance(g, int) or g < 3:
            raise FieldError(f"{where}.gridpoints", "an integer >= 3", g)
        kw["gridpoints"] = g
    if "tension_margin" in spec:
        kw["tension_margin"] = number_field(f"{where}.tension_margin", spec["tension_margin"], minimum=0.0,
                                            unit=" (N)")
    key = _plan_key(robot, W, kw)
    plan = _PLANS.get(key)
    if plan is None:
        try:
            plan = time_optimal(robot, SplinePath(robot.motion, W), **kw)
        except ValueError as exc:
            raise FieldError(where, f"a time_optimal trajectory that can be planned ({exc})") from None
        if len(_PLANS) >= _PLANS_KEPT:
            _PLANS.pop(next(iter(_PLANS)))
        _PLANS[key] = plan
    if not plan.success:
        raise FieldError(where, f"a path with an admissible motion ({plan.message})")
    return plan


#: the plans of case files already loaded in this process (a case loaded again, or in each
#: worker of a sweep, is not planned again): (robot, waypoints, options) -> plan
_PLANS: dict[str, PlannedTrajectory] = {}
_PLANS_KEPT = 64


def _plan_key(robot: CableRobot, waypoints: NDArray[np.float64], options: dict[str, Any]) -> str:
    """What a plan depends on, exactly: the robot's file form (every field, pulleys included),
    the waypoints and the options, as text (floats by their repr: equal only if bit-equal)."""
    import json

    from .robot_file import robot_to_dict

    def plain(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return [plain(x) for x in v.tolist()]
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        return v

    parts = [robot_to_dict(robot), plain(waypoints), {k: plain(v) for k, v in sorted(options.items())}]
    return json.dumps(parts, sort_keys=True, default=repr)
