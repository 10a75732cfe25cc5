"""The calibration itself: :func:`calibrate` and :class:`CalibrationResult`.

Nonlinear least squares (``scipy.optimize.least_squares``, MINPACK's Levenberg-Marquardt,
``method="lm"``) over the geometric unknowns and the encoder offsets, with the analytic
Jacobian of :mod:`._model`; where no external measurement gives the poses they are
unknowns too (self-calibration), eliminated by variable projection: at each geometry every
pose is solved on its own, and the geometry's Jacobian is Kaufman's projection of the
geometric columns off the pose columns (:func:`eliminate_poses`).  Why that solver: after
the elimination the problem is dense and small (tens of unknowns), needs no bounds, and
MINPACK's trust region copes with the start (``benchmarks/calibration.py`` measures it
against finite differences on the joint problem).

Identifiability (docs/calibration.md): the residuals are divided by their standard
deviation and the columns scaled to metres (angles times the robot's size L, the RMS
distance of its anchors from their centroid); the singular value decomposition of that
pose-eliminated Jacobian at the initial guess gives its null space N0 (singular values at
most :data:`RANK_RTOL` times the largest): the parameter combinations the readings cannot
determine.  They are fixed by the gauge ``N0^T (y - y0) = 0`` (y the scaled geometric
unknowns, y0 the initial guess): they keep the initial robot's values (the base frame's
placement, for one, stays the nominal anchors' centroid and orientation), and the problem is
solved on the subspace that satisfies it.  Every null direction is described in words
(:func:`_null_families`); the standard deviations are those of the estimate in that gauge,
``Q (Q^T H^T H Q)^+ Q^T`` (H weighted by 1 / length_std), Q the gauge's subspace.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from ..robot import CableRobot
from ._model import (
    Geometry,
    Layout,
    Start,
    geometry_at,
    geometry_jacobian,
    initial_vector,
    layout_of,
    pose_jacobian,
    readings,
    start_of,
)
from .measurements import Measurements

__all__ = ["CalibrationResult", "calibrate", "RANK_RTOL", "X_SCALE", "characteristic_length", "Problem"]

#: a singular value at most this fraction of the largest is a null direction
RANK_RTOL = 1e-9
#: m, the scale of the (scaled) unknowns' changes given to MINPACK: its first trust region is
#: 100 times it (10 cm); from a zero start MINPACK's default would be 100 m, a step that can
#: leave the basin of a geometry a few millimetres off
X_SCALE = 1e-3
#: without ``length_std``, a self-calibration whose RMS residual is over this fraction of the robot's
#: size is taken for a possible local minimum and restarted (noise-free readings fit to ~1e-16 L)
_LOCAL_MINIMUM_RTOL = 1e-9
#: the standard deviation the first solve assumes where ``length_std`` is to be estimated, m
_PROVISIONAL_STD = 1e-4


def characteristic_length(robot: CableRobot) -> float:
    """The robot's size L (m): the RMS distance of its anchors from their centroid (angles
    times L are the column scale of rotations; 1 m where the anchors coincide)."""
    A = robot.anchors
    L = float(np.sqrt(np.mean(np.sum((A - A.mean(axis=0)) ** 2, axis=1))))
    return L if L > 0 else 1.0


@dataclass(frozen=True)
class CalibrationResult:
    """What :func:`calibrate` found.

    * ``robot``: the calibrated :class:`~cdpr.CableRobot` (saveable as a robot file);
    * ``offsets`` (n,) m: the encoders' offsets (reading minus length; 0 where not identified);
    * ``poses`` (P, m): the poses (estimated, or the measured ones where they are exact);
    * ``estimates``, ``std``: by parameter name (``anchors`` (n, d), ``attachments`` (n, d),
      ``offsets`` (n,), ``pulley_radii`` (n,), ``pulley_axes`` (n, d), ``cables[3].anchor``
      (d,), ...), the estimate and its standard deviation in the gauge (NaN for entries that
      are not parameters: a cable without a pulley);
    * ``residuals`` (P, n) m: the model's readings minus the measured ones;
    * ``singular_values``: of the scaled identification Jacobian with the poses eliminated
      (the Schur complement of the normal matrix onto the geometric unknowns), descending;
    * ``unidentifiable``: plain descriptions of the combinations the measurements cannot
      determine, each with how it was fixed (empty when everything asked for is determined);
    * ``length_std`` m: the readings' standard deviation used (given, or estimated from the
      residuals); ``rank``, ``nullity``; ``iterations`` (Jacobian evaluations),
      ``evaluations``; ``success``, ``message``; ``covariance`` of the geometric unknowns
      in ``labels`` order.
    """

    robot: CableRobot
    offsets: NDArray[np.float64]
    poses: NDArray[np.float64]
    estimates: dict[str, NDArray[np.float64]]
    std: dict[str, NDArray[np.float64]]
    residuals: NDArray[np.float64]
    singular_values: NDArray[np.float64]
    unidentifiable: list[str]
    length_std: float
    rank: int
    nullity: int
    iterations: int
    evaluations: int
    success: bool
    message: str
    labels: list[str] = field(default_factory=list)
    covariance: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))

    def summary(self) -> str:
        """A few lines in words: the fit, the noise, what could not be identified."""
        rms = float(np.sqrt(np.mean(self.residuals ** 2)))
        lines = [f"{self.message}; {self.iterations} iterations; RMS residual {rms:.3g} m; length std "
                 f"{self.length_std:.3g} m; rank {self.rank} of {self.rank + self.nullity} unknowns"]
        lines += [f"not identifiable: {u}" for u in self.unidentifiable]
        return "\n".join(lines)


def eliminate_poses(Jg: NDArray[np.float64], Jx: NDArray[np.float64], prior: NDArray[np.float64] | None = None
                    ) -> NDArray[np.float64]:
    """The identification Jacobian with each pose eliminated (variable projection, Kaufman's
    form): per pose, the geometric columns ``A = [Jg; 0]`` projected off the range of the pose
    columns ``B = [Jx; D]`` (D = diag(1 / pose_std) where the poses are measured, no rows
    else): ``H = (I - B B^+) A``.  ``Jg`` (P, n, k), ``Jx`` (P, n, m) weighted; returns
    (P, n + m or n, k).  ``H^T H`` is the normal matrix's Schur complement onto the geometry."""
    P, n, k = Jg.shape
    m = Jx.shape[2]
    if prior is not None:
        A = np.concatenate([Jg, np.zeros((P, m, k))], axis=1)
        B = np.concatenate([Jx, np.broadcast_to(np.diag(prior), (P, m, m))], axis=1)
    else:
        A, B = Jg, Jx
    U, s, _ = np.linalg.svd(B, full_matrices=False)  # (P, rows, m)
    Ur = U * (s > RANK_RTOL * np.maximum(s[:, :1], 1e-300))[:, None, :]
    return A - np.einsum("kij,klj,klc->kic", Ur, Ur, A)


@dataclass
class Problem:
    """The least-squares problem of one calibration over the geometric unknowns (unscaled),
    the poses, where they are unknown, solved for at each geometry (variable projection)."""

    robot: CableRobot
    layout: Layout
    start: Start
    lengths: NDArray[np.float64]
    measured_poses: NDArray[np.float64] | None
    pose_std: NDArray[np.float64] | None
    poses_unknown: bool
    length_std: float
    scale: NDArray[np.float64]  # (k,) the geometric columns' scale (1 for m, 1/L for angles)
    poses: NDArray[np.float64]  # (P, m) the poses of the best geometry so far (the inner solve's start)
    pose_iterations: int = 0
    best_cost: float = np.inf

    @property
    def P(self) -> int:
        return int(self.lengths.shape[0])

    @property
    def prior(self) -> NDArray[np.float64] | None:
        """diag(1 / pose_std) (m,) where measured poses enter as observations."""
        return None if (not self.poses_unknown or self.pose_std is None) else 1.0 / self.pose_std

    def _residuals(self, rd: Any, X: NDArray[np.float64]) -> NDArray[np.float64]:
        r = (rd.values - self.lengths) / self.length_std
        if self.prior is not None:
            assert self.measured_poses is not None
            r = np.concatenate([r, (X - self.measured_poses) * self.prior], axis=1)
        return r

    def solve_poses(self, g: Geometry, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """The poses that fit the readings best at the geometry g (each pose on its own,
        Gauss-Newton with step halving, all poses at once), from X."""
        prior = self.prior
        rd = readings(self.robot, g, X)
        r = self._residuals(rd, X)
        cost = np.sum(r * r, axis=1)
        D = None if prior is None else np.broadcast_to(np.diag(prior), (self.P, prior.size, prior.size))
        active = np.ones(self.P, dtype=bool)
        for _ in range(50):
            Jx = pose_jacobian(self.robot, rd, X) / self.length_std
            B = Jx if D is None else np.concatenate([Jx, D], axis=1)
            step = -np.einsum("kij,kj->ki", np.linalg.pinv(B, rcond=RANK_RTOL), r)
            step[~active] = 0.0
            t = np.ones(self.P)
            for _ in range(20):
                Xn = X + t[:, None] * step
                try:
                    rdn = readings(self.robot, g, Xn)
                except ValueError:
                    t *= 0.5
                    continue
                rn = self._residuals(rdn, Xn)
                cn = np.sum(rn * rn, axis=1)
                worse = cn > cost
                if not np.any(worse):
                    break
                t = np.where(worse, 0.5 * t, t)
            else:
                t = np.where(worse, 0.0, t)
                Xn = X + t[:, None] * step
                rdn = readings(self.robot, g, Xn)
                rn = self._residuals(rdn, Xn)
                cn = np.sum(rn * rn, axis=1)
            self.pose_iterations += 1
            small = np.max(np.abs(t[:, None] * step), axis=1) <= 1e-14 * (1.0 + np.max(np.abs(X), axis=1))
            active &= ~(small | (cost - cn <= 1e-15 * cost) | (cn <= 1e-28))
            X, rd, r, cost = Xn, rdn, rn, cn
            if not np.any(active):
                break
        return X

    def evaluate(self, zg: NDArray[np.float64], jac: bool = True
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, Geometry, NDArray[np.float64]]:
        """Weighted residuals (P x (n [+ m])), flattened, and the pose-eliminated Jacobian by
        the geometric unknowns (unscaled columns), the geometry and the poses, at zg."""
        g, daxis = geometry_at(self.layout, self.start, zg)
        X = self.poses
        if self.poses_unknown:
            # from the poses of the best geometry so far (a rejected trial step's poses, which may have
            # jumped to another local solution, are not a start)
            X = self.solve_poses(g, X)
        rd = readings(self.robot, g, X)
        r = self._residuals(rd, X).ravel()
        cost = float(r @ r)
        if self.poses_unknown and cost <= self.best_cost:
            self.best_cost, self.poses = cost, X
        if not jac:
            return r, None, g, X
        Jg = geometry_jacobian(self.robot, self.layout, rd, daxis, g) / self.length_std
        if self.poses_unknown:
            Jx = pose_jacobian(self.robot, rd, X) / self.length_std
            H = eliminate_poses(Jg, Jx, self.prior)
        else:
            H = Jg
        return r, H.reshape(-1, self.layout.size), g, X


def _initial_poses(robot: CableRobot, lengths: NDArray[np.float64], offsets: NDArray[np.float64], *,
                   starts: int = 24, seed: int = 0,
                   alternatives: list[list[tuple[float, NDArray[np.float64]]]] | None = None,
                   ambiguous_cost: float = 100.0) -> NDArray[np.float64]:
    """Poses by forward kinematics of the initial robot on the readings less the initial
    offsets: per pose the best (least residual) of the solutions from the home pose, the
    previous poses' solutions and ``starts`` random poses of the robot's default box
    (forward kinematics of a redundant robot has more than one local solution).  Where
    ``alternatives`` is a list, each pose's distinct solutions (cost, pose) that fit within
    ``ambiguous_cost`` times the best are appended to it (one list per pose; a pose with
    more than one is *ambiguous*: the initial geometry cannot tell which branch is true)."""
    from ..kinematics import forward_kinematics
    from ..workspace import default_box

    rng = np.random.default_rng(seed)
    mp = robot.motion
    try:
        box = default_box(robot)
        lo, hi = np.asarray(box.lower, dtype=float), np.asarray(box.upper, dtype=float)
    except ValueError:
        lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    guesses = np.zeros((starts, mp.dof))
    guesses[:, : mp.dim] = rng.uniform(lo, hi, (starts, mp.dim))
    if mp.dof > mp.dim:
        guesses[:, mp.dim:] = rng.uniform(-0.5, 0.5, (starts, mp.dof - mp.dim))
    X = np.empty((lengths.shape[0], robot.dof))
    recent: list[NDArray[np.float64]] = []
    home = robot.home()
    for k, row in enumerate(lengths):
        found: list[tuple[float, NDArray[np.float64]]] = []
        for j, guess in enumerate([home, *recent, *guesses]):
            try:
                fk = forward_kinematics(robot, row - offsets, guess, max_nfev=100)
            except ValueError:
                continue
            if np.all(np.isfinite(fk.residual)) and np.all(np.isfinite(fk.pose)):
                found.append((float(np.sum(fk.residual ** 2)), fk.pose))
            if j > len(recent) and found and min(c for c, _ in found) <= 1e-24:
                break
        if not found:
            X[k] = home
            if alternatives is not None:
                alternatives.append([])
            continue
        # of the solutions that fit about as well as the best (a symmetric platform turned over fits
        # readings that are a little off nearly as well), the least turned from the home orientation
        least = min(c for c, _ in found)
        near = [x for c, x in found if c <= 4.0 * least + 1e-24]
        X[k] = min(near, key=lambda x: float(np.linalg.norm(x[robot.motion.dim:] - home[robot.motion.dim:])))
        recent = [X[k], *recent[:2]]
        if alternatives is not None:
            distinct: list[tuple[float, NDArray[np.float64]]] = []
            for c, x in sorted(found, key=lambda cx: cx[0]):
                if c <= ambiguous_cost * least + 1e-24 and all(np.max(np.abs(x - y)) > 0.05 for _, y in distinct):
                    distinct.append((c, x))
            alternatives.append(distinct)
    return X


def calibrate(robot: CableRobot, measurements: Measurements, parameters: Any = ("anchors", "offsets"), *,
              length_std: float | None = None, offsets: Any = None, max_iterations: int = 500) -> CalibrationResult:
    """Identify ``parameters`` of ``robot`` (the initial guess) from ``measurements``.

    ``parameters``: names (or a comma-separated string) of :func:`cdpr.calibration._model.layout_of`:
    ``anchors``, ``attachments``, ``offsets``, ``pulleys``, ``pulley_radii``, ``pulley_axes``,
    ``cables[3].anchor``, ...  Without ``offsets`` the readings are taken as the cable lengths
    themselves (offsets 0, or ``offsets`` (n,) m given).  The poses are unknowns unless the
    measurements give them exactly (``poses`` without ``pose_std``); with ``pose_std`` the
    measured poses enter as observations of that standard deviation.  ``length_std`` (m) the
    readings' standard deviation; None estimates it from the residuals (the a posteriori
    variance factor).  ``max_iterations`` bounds the Levenberg-Marquardt evaluations.
    ``ValueError`` where the measurements do not fit the robot, or give fewer equations than
    there are unknowns (naming the measurements' source)."""
    measurements.check_robot(robot)
    layout = layout_of(robot, parameters)
    where = f"{measurements.source}: " if measurements.source else ""
    n, m, P = robot.n_cables, robot.dof, measurements.n_poses
    o0 = np.zeros(n) if offsets is None else np.asarray(offsets, dtype=float)
    if o0.shape != (n,) or not np.all(np.isfinite(o0)):
        raise ValueError(f"offsets: expected {n} finite numbers (m); got shape {o0.shape}")
    if length_std is not None and not (math.isfinite(length_std) and length_std > 0):
        raise ValueError(f"length_std: expected a positive number (m) or None; got {length_std!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise ValueError(f"max_iterations: expected a positive integer; got {max_iterations!r}")
    known = measurements.poses is not None and measurements.pose_std is None
    prior = measurements.poses is not None and measurements.pose_std is not None
    unknowns = layout.size + (0 if known else P * m)
    equations = P * n + (P * m if prior else 0)
    if equations < unknowns:
        need = _poses_needed(layout.size, n, m, known, prior)
        raise ValueError(
            f"{where}fewer poses than unknowns: {P} poses give {equations} equations ({P} x {n} lengths"
            + (f" + {P} x {m} pose coordinates" if prior else "") + f") for {unknowns} unknowns ({layout.size} "
            "parameters" + ("" if known else f" + {P} x {m} pose coordinates") + "); "
            + (f"at least {need} poses are needed" if need else
               f"self-calibration needs more cables than degrees of freedom ({n} <= {m}): give measured poses"))
    start = start_of(robot, o0)
    L = characteristic_length(robot)
    scale = np.ones(layout.size)
    for b in layout.of("axis"):
        scale[b.start: b.start + b.size] = 1.0 / L
    alternatives: list[list[tuple[float, NDArray[np.float64]]]] = []
    if known:
        X0 = np.array(measurements.poses, dtype=float)
    elif measurements.poses is not None:
        X0 = np.array(measurements.poses, dtype=float)
    else:
        X0 = _initial_poses(robot, measurements.lengths, o0, alternatives=alternatives)
    problem = Problem(robot, layout, start, np.asarray(measurements.lengths), measurements.poses,
                      measurements.pose_std, not known, length_std or _PROVISIONAL_STD, scale, X0)
    z0 = initial_vector(layout, start)
    # the gauge: the null space of the scaled, pose-eliminated Jacobian at the initial guess, held there
    _, H0, _, _ = problem.evaluate(z0)
    assert H0 is not None
    Hs0 = H0 * scale
    _, s0, Vt = np.linalg.svd(Hs0, full_matrices=Hs0.shape[0] < Hs0.shape[1])  # every right singular vector
    s_pad = np.zeros(layout.size)
    s_pad[: s0.size] = s0
    smax = float(s0[0]) if s0.size else 0.0
    null0 = Vt[s_pad <= RANK_RTOL * smax].T  # (k, q)
    if null0.shape[1]:
        Qfull, _ = np.linalg.qr(null0, mode="complete")
        Q = Qfull[:, null0.shape[1]:]
    else:
        Q = np.eye(layout.size)

    def z_of(eta: NDArray[np.float64]) -> NDArray[np.float64]:
        return z0 + scale * (Q @ eta)

    counts = {"nfev": 0, "njev": 0}

    def fit(prob: Problem, eta: NDArray[np.float64], limit: int = max_iterations, reseat: bool = True
            ) -> tuple[NDArray[np.float64], Any]:
        """Levenberg-Marquardt on ``prob`` from eta (at most ``limit`` evaluations), poses re-seated
        and the fit repeated where one improved (``reseat``)."""
        def fun(e: NDArray[np.float64]) -> NDArray[np.float64]:
            return prob.evaluate(z_of(e), jac=False)[0]

        def jac(e: NDArray[np.float64]) -> NDArray[np.float64]:
            H = prob.evaluate(z_of(e))[1]
            assert H is not None
            return (H * scale) @ Q

        sol = None
        for _restart in range(4):
            if Q.shape[1]:
                sol = least_squares(fun, eta, jac=jac, method="lm", xtol=1e-13, ftol=1e-14, gtol=1e-14, x_scale=X_SCALE,
                                    max_nfev=limit)
                eta = sol.x
                counts["nfev"] += int(sol.nfev)
                counts["njev"] += int(sol.njev or 0)
            if not (reseat and prob.poses_unknown and _reseat_poses(prob, z_of(eta))):
                break
        return eta, sol

    def estimate_std(eta: NDArray[np.float64]) -> bool:
        """The readings' standard deviation from the residuals at eta (set on the problem); True where it
        changed by under 0.1 %."""
        r_len = problem.evaluate(z_of(eta), jac=False)[0].reshape(P, -1)[:, :n] * problem.length_std
        dof = max(1, equations - unknowns + null0.shape[1])
        est = max(float(np.sqrt(np.sum(r_len ** 2) / max(1.0, dof * P * n / equations))), 1e-15)
        converged = abs(est - problem.length_std) <= 1e-3 * problem.length_std
        problem.length_std = est
        problem.best_cost = np.inf
        return converged

    eta = np.zeros(Q.shape[1])
    sol = None
    for _ in range(3 if (length_std is None and prior) else 1):
        eta, sol = fit(problem, eta)
        if length_std is None and estimate_std(eta):
            break
    restarted = False
    if problem.poses_unknown and measurements.poses is None and Q.shape[1] and alternatives:
        # a local minimum? (residuals far above the noise floor): fit again from the poses whose
        # forward kinematics is unambiguous, then put the ambiguous ones on their best branch there
        floor = 3.0 * length_std if length_std is not None else _LOCAL_MINIMUM_RTOL * L
        if _rms_lengths(problem, z_of(eta)) > floor:
            found = _restart_from_unambiguous(problem, alternatives, X0, z_of, eta, fit, m, Q.shape[1])
            if found is None or _rms_lengths(found[0], z_of(found[1])) > floor:
                base = found if found is not None else (problem, eta, sol)
                flipped = _restart_by_flipping(base[0], alternatives, z_of, base[1], fit)
                found = flipped if flipped is not None else found
            if found is not None:
                problem, eta, sol = found
                restarted = True
                if length_std is None:
                    estimate_std(eta)
    nfev, njev = counts["nfev"], counts["njev"]
    z = z_of(eta)
    r, H, g, X = problem.evaluate(z)
    assert H is not None
    Hs = H * scale
    Hq = Hs @ Q
    # covariance in the gauge: Q (Hq^T Hq)^+ Q^T, scaled back (the weights hold length_std)
    _, sq, Vq = np.linalg.svd(Hq, full_matrices=False)
    keep = sq > RANK_RTOL * (sq[0] if sq.size else 0.0)
    extra_null = Q @ Vq[~keep].T
    Cq = (Vq[keep].T / sq[keep] ** 2) @ Vq[keep]
    Cg = scale[:, None] * (Q @ Cq @ Q.T) * scale[None, :]
    nullity = int(null0.shape[1] + extra_null.shape[1])
    rank = int(layout.size - nullity)
    sv0 = np.asarray(np.linalg.svd(Hs, compute_uv=False) if Hs.size else np.zeros(0), dtype=np.float64)
    sv: NDArray[np.float64] = np.concatenate([sv0, np.zeros(max(0, layout.size - sv0.size))])
    described = _null_families(problem, z, X, g, Hs, np.hstack([null0, extra_null]))
    estimates, std = _tables(robot, layout, g, z, Cg, start)
    calibrated = dataclasses.replace(robot, anchors=g.anchors, attachments=g.attachments,
                                     pulley_radii=g.radii, pulley_axes=np.where(g.radii[:, None] > 0, g.axes, 0.0))
    rd = readings(robot, g, X)
    success = sol is None or bool(sol.success)
    msg = "converged" if success else f"not converged: {sol.message if sol is not None else ''}"
    if restarted:
        msg += ("; restarted (the first fit stopped above the noise floor: a pose had started on another branch of "
                "its forward kinematics)")
    rms = float(np.sqrt(np.mean((rd.values - measurements.lengths) ** 2)))
    if success and length_std is not None and rms > 3.0 * length_std:
        success = False
        msg = (f"the residuals (RMS {rms:.3g} m) are over 3 times the readings' standard deviation "
               f"({length_std:.3g} m): "
               "the fit stopped at a local minimum, or the model lacks something (a parameter not identified)")
    return CalibrationResult(calibrated, g.offsets.copy(), X.copy(), estimates, std, rd.values - measurements.lengths,
                             sv, described, float(problem.length_std), rank, nullity, njev, nfev, success, msg,
                             layout.coordinate_labels(robot.motion.dim), Cg)


def _rms_lengths(problem: Problem, zg: NDArray[np.float64]) -> float:
    """The RMS of the readings' residuals (m) at the geometry zg and the problem's poses."""
    g, _ = geometry_at(problem.layout, problem.start, zg)
    X = problem.poses
    return float(np.sqrt(np.mean((readings(problem.robot, g, X).values - problem.lengths) ** 2)))


def _restart_from_unambiguous(problem: Problem, alternatives: list[list[tuple[float, NDArray[np.float64]]]],
                              X0: NDArray[np.float64], z_of: Any, eta: NDArray[np.float64], fit: Any, m: int,
                              free: int) -> tuple[Problem, NDArray[np.float64], Any] | None:
    """The restart of a self-calibration that stopped above its noise floor.  The usual cause
    is a pose whose forward kinematics at the initial geometry has more than one branch that
    fits (a platform turned over): started on the wrong one, the geometry bends to fit it.
    So: fit the geometry from the initial guess on the unambiguous poses alone (where they
    give enough equations, ``free`` unknowns, n - m per pose), then solve each ambiguous pose
    at that geometry from each of its branches (and its current pose), keep the best, and fit
    all poses from there.  Returns the new problem, eta and solver result where that has
    under half the current cost, else None."""
    n = problem.robot.n_cables
    ambiguous = np.array([len(a) > 1 for a in alternatives])
    if not np.any(ambiguous):
        return None
    # too few unambiguous poses: take in the ambiguous ones whose best branch fits the most
    # clearly better than the next (cost ratio), until there are a quarter more equations than unknowns
    ratio = np.array([a[1][0] / max(a[0][0], 1e-300) if len(a) > 1 else np.inf for a in alternatives])
    for k in np.argsort(-ratio):
        if np.sum(~ambiguous) * (n - m) >= 1.25 * free:
            break
        ambiguous[k] = False
    keep = np.flatnonzero(~ambiguous)
    if not np.any(ambiguous) or keep.size * (n - m) < free + (n - m):
        return None
    current = float(np.sum(problem.evaluate(z_of(eta), jac=False)[0] ** 2))
    sub = dataclasses.replace(problem, lengths=problem.lengths[keep], poses=X0[keep].copy(), best_cost=np.inf,
                              measured_poses=None)
    eta_s, _ = fit(sub, np.zeros_like(eta))
    g, _ = geometry_at(problem.layout, problem.start, z_of(eta_s))
    rows: list[int] = []
    cands: list[NDArray[np.float64]] = []
    for k in np.flatnonzero(ambiguous):
        for x in [*(x for _, x in alternatives[k]), problem.poses[k], X0[k]]:
            rows.append(int(k))
            cands.append(x)
    trial = dataclasses.replace(problem, lengths=problem.lengths[rows], poses=np.array(cands), best_cost=np.inf,
                                measured_poses=None)
    Xc = trial.solve_poses(g, trial.poses)
    cost = np.sum(trial._residuals(readings(problem.robot, g, Xc), Xc) ** 2, axis=1)
    X = problem.poses.copy()
    X[keep] = sub.poses
    rows_a = np.array(rows)
    for k in np.flatnonzero(ambiguous):
        mine = np.flatnonzero(rows_a == k)
        X[k] = Xc[mine[int(np.argmin(cost[mine]))]]
    again = dataclasses.replace(problem, poses=X, best_cost=np.inf)
    eta2, sol2 = fit(again, eta_s)
    if float(np.sum(again.evaluate(z_of(eta2), jac=False)[0] ** 2)) >= 0.5 * current:
        return None
    return again, eta2, sol2


def _restart_by_flipping(problem: Problem, alternatives: list[list[tuple[float, NDArray[np.float64]]]],
                         z_of: Any, eta: NDArray[np.float64], fit: Any, tries: int = 10, trial_evaluations: int = 40
                         ) -> tuple[Problem, NDArray[np.float64], Any] | None:
    """The second restart: one pose at a time put on another of its forward-kinematics branches
    (the ones that cost the least more at the current geometry first, ``tries`` of them), the
    geometry refitted briefly (``trial_evaluations``) from the current one; the first that
    more than halves the cost is fitted in full (and the search repeated from there while
    it keeps improving).  Returns the new problem, eta and solver result, or None."""
    current = float(np.sum(problem.evaluate(z_of(eta), jac=False)[0] ** 2))
    best: tuple[Problem, NDArray[np.float64], Any] | None = None
    for _round in range(3):
        g, _ = geometry_at(problem.layout, problem.start, z_of(eta))
        # the branches found at the initial geometry, and those at this one (many starts)
        here: list[list[tuple[float, NDArray[np.float64]]]] = []
        robot = dataclasses.replace(problem.robot, anchors=g.anchors, attachments=g.attachments, pulley_radii=g.radii,
                                    pulley_axes=np.where(g.radii[:, None] > 0, g.axes, 0.0))
        _initial_poses(robot, problem.lengths, g.offsets, starts=48, seed=1, alternatives=here,
                       ambiguous_cost=1e4)
        rows: list[int] = []
        cands: list[NDArray[np.float64]] = []
        for k, alts in enumerate(alternatives):
            for _, x in [*alts, *here[k]]:
                if np.max(np.abs(x - problem.poses[k])) > 0.05:
                    rows.append(k)
                    cands.append(x)
        if not rows:
            return best
        trial = dataclasses.replace(problem, lengths=problem.lengths[rows], poses=np.array(cands), best_cost=np.inf,
                                    measured_poses=None)
        Xc = trial.solve_poses(g, trial.poses)
        cost = np.sum(trial._residuals(readings(problem.robot, g, Xc), Xc) ** 2, axis=1)
        X = problem.poses
        own = np.sum(problem._residuals(readings(problem.robot, g, X), X) ** 2, axis=1)
        # a branch that, solved at this geometry, came back to the pose it was on is no alternative
        other = np.max(np.abs(Xc - X[rows]), axis=1) > 0.05
        order = [j for j in np.argsort(cost - own[rows]) if other[j]]
        improved = None
        for j in order[:tries]:
            k = rows[j]
            Xt = X.copy()
            Xt[k] = Xc[j]
            attempt = dataclasses.replace(problem, poses=Xt, best_cost=np.inf)
            eta_t, _ = fit(attempt, eta, limit=trial_evaluations, reseat=False)
            c = float(np.sum(attempt.evaluate(z_of(eta_t), jac=False)[0] ** 2))
            if c < 0.5 * current:
                eta_f, sol_f = fit(attempt, eta_t)
                improved = (attempt, eta_f, sol_f)
                current = float(np.sum(attempt.evaluate(z_of(eta_f), jac=False)[0] ** 2))
                break
        if improved is None:
            return best
        best = improved
        problem, eta = improved[0], improved[1]
        if current <= 1e-20 * problem.P:
            return best
    return best


def _reseat_poses(problem: Problem, zg: NDArray[np.float64]) -> bool:
    """A pose may sit at another local solution of its forward kinematics (its start came
    from a geometry and offsets that were off, and a flipped platform fitted those readings
    better): every pose whose residual is above rounding is solved again from many starts at
    the current geometry and offsets; True where one found a pose with under half its cost
    (the fit is then run again from there)."""
    g, _ = geometry_at(problem.layout, problem.start, zg)
    X = problem.poses
    r = problem._residuals(readings(problem.robot, g, X), X)
    cost = np.sum(r * r, axis=1)
    worst = np.flatnonzero(cost > 1e-20)
    if worst.size == 0:
        return False
    robot = dataclasses.replace(problem.robot, anchors=g.anchors, attachments=g.attachments, pulley_radii=g.radii,
                                pulley_axes=np.where(g.radii[:, None] > 0, g.axes, 0.0))
    fresh = _initial_poses(robot, problem.lengths[worst], g.offsets, starts=48, seed=int(worst[0]))
    X2 = X.copy()
    X2[worst] = fresh
    X2 = problem.solve_poses(g, X2)
    r2 = problem._residuals(readings(problem.robot, g, X2), X2)
    better = np.sum(r2 * r2, axis=1) < 0.5 * cost - 1e-20
    if not np.any(better[worst]):
        return False
    problem.poses = np.where(better[:, None], X2, X)
    problem.best_cost = np.inf
    return True


def _poses_needed(k: int, n: int, m: int, known: bool, prior: bool) -> int:
    """The fewest poses whose equations cover the unknowns (0: no number of poses does)."""
    per_pose = n if known else (n if prior else n - m)
    if per_pose <= 0:
        return 0
    return max(1, math.ceil(k / per_pose))


def _tables(robot: CableRobot, layout: Layout, g: Geometry, zg: NDArray[np.float64], Cg: NDArray[np.float64],
            start: Start) -> tuple[dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]:
    """The estimates and standard deviations by parameter name, shaped as the robot's fields."""
    n, d = robot.n_cables, robot.motion.dim
    var = np.clip(np.diag(Cg), 0.0, None)
    sd_anchor = np.full((n, d), np.nan)
    sd_attach = np.full((n, d), np.nan)
    sd_radius = np.full(n, np.nan)
    sd_axis = np.full((n, d), np.nan)
    sd_offset = np.full(n, np.nan)
    for b in layout.blocks:
        s = slice(b.start, b.start + b.size)
        i = b.cable
        if b.kind == "anchor":
            sd_anchor[i] = np.sqrt(var[s])
        elif b.kind == "attachment":
            sd_attach[i] = np.sqrt(var[s])
        elif b.kind == "radius":
            sd_radius[i] = math.sqrt(var[b.start])
        elif b.kind == "offset":
            sd_offset[i] = math.sqrt(var[b.start])
        else:
            from ._model import axis_of

            _, D = axis_of(start.geometry.axes[i], start.bases[i], zg[s])
            sd_axis[i] = np.sqrt(np.clip(np.diag(D @ Cg[s, s] @ D.T), 0.0, None))
    axes = np.where(g.radii[:, None] > 0, g.axes, 0.0)
    full = {"anchors": (g.anchors, sd_anchor), "attachments": (g.attachments, sd_attach),
            "offsets": (g.offsets, sd_offset), "pulley_radii": (g.radii, sd_radius), "pulley_axes": (axes, sd_axis)}
    kinds = {"anchor": "anchors", "attachment": "attachments", "offset": "offsets", "pulley.radius": "pulley_radii",
             "pulley.axis": "pulley_axes"}
    est: dict[str, NDArray[np.float64]] = {}
    sd: dict[str, NDArray[np.float64]] = {}
    for name in layout.names:
        if name in full:
            keys = [name]
        elif name == "pulleys":
            keys = ["pulley_radii", "pulley_axes"]
        else:
            keys = [name]
        for key in keys:
            if key in full:
                est[key], sd[key] = full[key][0].copy(), full[key][1].copy()
                continue
            i = int(key[len("cables["): key.index("]")])
            fieldname = key[key.index("].") + 2:]
            parts = ["pulley.radius", "pulley.axis"] if fieldname == "pulley" else [fieldname]
            for part in parts:
                label = f"cables[{i}].{part}"
                est[label] = np.array(full[kinds[part]][0][i], dtype=float)
                sd[label] = np.array(full[kinds[part]][1][i], dtype=float)
    return est, sd


def _null_families(problem: Problem, z: NDArray[np.float64], X: NDArray[np.float64], g: Geometry,
                   Hs: NDArray[np.float64], N: NDArray[np.float64]) -> list[str]:
    """Plain descriptions of the null space N (k, q) of the scaled, pose-eliminated Jacobian
    Hs: the known families (the base frame's placement, the platform frame's placement) where
    they are null directions, then what is left by its largest components.  Each says how it
    was fixed.  A family member is a change of the geometric unknowns; the poses' part of it is
    eliminated (the poses follow), so it is null where ``Hs v = 0``."""
    if N.shape[1] == 0:
        return []
    robot, layout = problem.robot, problem.layout
    mp = robot.motion
    d, n = mp.dim, robot.n_cables
    _, daxis = geometry_at(layout, problem.start, z)
    smax = float(np.linalg.norm(Hs, 2)) if Hs.size else 1.0

    def vector(anchor: Any = None, attach: Any = None, axis_w: Any = None) -> NDArray[np.float64] | None:
        """The change of the geometric unknowns, None if it moves a parameter held fixed."""
        v = np.zeros(layout.size)
        for kind, arr in (("anchor", anchor), ("attachment", attach)):
            if arr is None:
                continue
            blocks = {b.cable: b for b in layout.of(kind)}
            for i in range(n):
                if np.linalg.norm(arr[i]) > 1e-14:
                    if i not in blocks:
                        return None
                    b = blocks[i]
                    v[b.start: b.start + b.size] = arr[i]
        if axis_w is not None:
            blocks = {b.cable: b for b in layout.of("axis")}
            for i in range(n):
                if g.radii[i] <= 0.0 or np.linalg.norm(axis_w[i]) <= 1e-14:
                    continue
                if i not in blocks:
                    return None
                b = blocks[i]
                v[b.start: b.start + b.size] = np.linalg.lstsq(daxis[i], axis_w[i], rcond=None)[0]
        return v

    def is_null(v: NDArray[np.float64]) -> bool:
        vs = v / problem.scale
        return bool(np.linalg.norm(Hs @ vs) <= 1e-7 * smax * np.linalg.norm(vs))

    def turn(w: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """w x x for the rows of x (planar: w about z)."""
        if d == 2:
            return np.stack([-x[:, 1], x[:, 0]], axis=-1)
        return np.cross(w, x)

    names = "xyz"
    rot_axes = [2] if d == 2 else [0, 1, 2]
    found: list[NDArray[np.float64]] = []
    out: list[str] = []
    families = [("the base frame's placement", "no external reference fixes where the robot stands: the readings are "
                 "the same wherever it is placed; fixed: the calibrated anchors keep the initial anchors' centroid and "
                 "orientation",
                 [(f"translation along {names[j]}", vector(anchor=np.tile(np.eye(d)[j], (n, 1)))) for j in range(d)]
                 + [(f"rotation about {names[j]}", vector(anchor=turn(np.eye(3)[j], g.anchors),
                                                           axis_w=turn(np.eye(3)[j], g.axes))) for j in rot_axes])]
    if not mp.is_point:
        families.append(
            ("the platform frame's placement on the platform", "the poses are unknown, so moving the reference point "
             "(or turning the platform frame) and every attachment with it changes no reading; fixed: the calibrated "
             "attachments keep the initial ones' centroid and orientation",
             [(f"translation along {names[j]}", vector(attach=np.tile(np.eye(d)[j], (n, 1)))) for j in range(d)]
             + [(f"rotation about {names[j]}", vector(attach=turn(np.eye(3)[j], g.attachments))) for j in rot_axes]))
    offs = {b.cable: b for b in layout.of("offset")}
    if d == 2 and np.any(g.radii > 0.0) and not layout.of("axis") and len(offs) == n:
        # the frame turned with the axes held: each wheel's centre turns with it, the cable meets the wheel at
        # another point and the offsets take up the change of wrap (the wheel-centre turn below, undone)
        from ..robot import pose_arrays

        p0, R0, _ = pose_arrays(mp, X[:1])
        B0 = p0[0] + g.attachments @ R0[0].T
        centres = g.anchors.copy()
        for c in np.flatnonzero(g.radii > 0.0):
            perp = np.array([-g.axes[c][1], g.axes[c][0]])
            i = int(c)
            centres[i] += g.radii[i] * (perp if perp @ (B0[i] - g.anchors[i]) >= 0 else -perp)
        v = vector(anchor=turn(np.eye(3)[2], centres))
        if v is not None:
            cols = np.zeros((layout.size, n))
            for i, b in offs.items():
                cols[b.start, i] = 1.0
            hv, hc = Hs @ (v / problem.scale), Hs @ cols
            v = v - cols @ np.linalg.lstsq(hc, hv, rcond=None)[0]
            families[0][2].append(("rotation about z with the pulley axes held (each wheel's centre turns with the "
                                   "frame, the cable meets the wheel elsewhere, the offsets take up the wrap)", v))
    for title, why, members in families:
        null = [(label, v) for label, v in members if v is not None and is_null(v)]
        if null:
            out.append(f"{title} ({', '.join(label for label, _ in null)}): {why}")
            found += [v / problem.scale for _, v in null]
    if d == 2:  # a planar wheel turned about its centre: its anchor, axis and offset together
        from ..robot import pose_arrays

        p0, R0, _ = pose_arrays(mp, X[:1])
        B0 = p0[0] + g.attachments @ R0[0].T
        for i in (int(c) for c in np.flatnonzero(g.radii > 0.0)):
            a = g.axes[i]
            perp = np.array([-a[1], a[0]])
            e = perp if perp @ (B0[i] - g.anchors[i]) >= 0 else -perp
            dA = np.zeros((n, 2))
            dA[i] = -g.radii[i] * np.array([-e[1], e[0]])  # z x (A - M), A - M = -r e
            dW = np.zeros((n, 2))
            dW[i] = perp
            v = vector(anchor=dA, axis_w=dW)
            if v is None or i not in offs:
                continue
            col = np.zeros(layout.size)
            col[offs[i].start] = 1.0
            hv, hc = Hs @ (v / problem.scale), Hs @ col
            v[offs[i].start] = -float(hv @ hc) / float(hc @ hc)
            if is_null(v):
                out.append(f"cables[{int(i)}]'s pulley turned about its wheel's centre (its anchor, axis and offset "
                           "together): in the plane the wheel's centre and radius, not the point where the cable "
                           "meets it, set every length; fixed: the axis keeps its initial direction")
                found.append(v / problem.scale)
    left = N.shape[1]
    R = N
    if found:
        F = np.stack(found, axis=1)
        Fq, _ = np.linalg.qr(F)
        left = N.shape[1] - int(np.linalg.matrix_rank(F, tol=1e-9 * float(np.linalg.norm(F))))
        rest = N - Fq @ (Fq.T @ N)
        R = np.linalg.svd(rest, full_matrices=False)[0][:, :max(left, 0)] if left > 0 else N[:, :0]
    labels = layout.coordinate_labels(d)
    for which in range(max(left, 0)):
        v = R[:, which] * problem.scale
        v = v / np.max(np.abs(v))
        top = [t for t in np.argsort(-np.abs(v))[:4] if abs(v[t]) > 0.05]
        terms = ", ".join(f"{v[t]:+.2f} {labels[t]}" for t in top)
        out.append(f"a combination the readings do not determine ({terms}, relative sizes); fixed: it keeps its "
                   "initial value")
    return out
