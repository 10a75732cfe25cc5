"""Forward statics: the pose at which given unstrained lengths hold the platform at rest.

For fixed unstrained lengths ``L0`` (what the winches hold) the platform rests where the
cables' wrench balances the load, ``F(X) = wrench(X, L0) + w_ext - g(X) = 0`` (paper eqs. 2-3
at rest; ``g`` the gravity term of :func:`cdpr.gravity_term`, COM offset included). Every cable
model answers through :mod:`cdpr._cable_statics` (straight elastic, over pulleys, sagging
catenary; docs/sag.md), so one solver serves them all: MINPACK's hybrid method (SciPy's
``root``, Powell's dogleg) from the initial pose, then Newton on ``F`` with the Jacobian
``dF/dX = -(K + dg/dX)`` (``K`` the cables' stiffness at fixed ``L0``, ``dg/dX`` by central
differences of the analytic gravity term), Levenberg-Marquardt damping where that matrix is
singular or the step does not lower ``|F|``, steps capped in length (a far Newton step can
leave the equilibrium's basin on a sagging robot), and steps on the motion's manifold
(:func:`cdpr.robot.perturb_pose`). The equilibrium is stable when ``sym(K + dg/dX)`` is
positive definite (the potential energy has a minimum there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._cable_statics import CableStatics, cable_statics
from ._files import short_repr
from .dynamics import gravity_term
from .robot import CableRobot, Pose, perturb_pose, pose_arrays, pose_coordinates
from .tensions import Status

__all__ = ["RestingPose", "resting_pose"]

#: the residual |F| (N, N m) below which the pose is an equilibrium, relative to max(1 N, |g|)
TOLERANCE = 1e-10
#: central-difference step of dg/dX (m, rad)
GRAVITY_STEP = 1e-6


@dataclass(frozen=True)
class RestingPose:
    """The outcome of :func:`resting_pose`.

    ``pose`` (m,) array form, the last iterate; ``success``: ``|F| <= tolerance``;
    ``status`` (:class:`~cdpr.Status`: ``OPTIMAL`` found, ``SOLVER_ERROR`` not within the
    iterations), ``message``; ``residual`` ``|F|`` (N, N m); ``iterations``; ``tensions``
    (n,) N the cables' pulls at their attachments there; ``stiffness`` (m, m) ``K + dg/dX``, the
    restoring stiffness of the load and the cables at fixed lengths; ``stable`` whether its
    symmetric part is positive definite (smallest eigenvalue ``min_eigenvalue``).
    """

    pose: NDArray[np.float64]
    success: bool
    status: Status
    message: str
    residual: float
    iterations: int
    tensions: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    stable: bool
    min_eigenvalue: float


def _array_pose(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    p, R, batched = pose_arrays(robot.motion, pose)
    if batched:
        raise ValueError("initial_pose: resting_pose takes one pose, not a batch")
    return pose_coordinates(robot.motion, p, R)[0]


def _gravity_jacobian(robot: CableRobot, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """dg/dX (m, m) by central differences along the motion's coordinates."""
    m = robot.dof
    J = np.empty((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = GRAVITY_STEP
        J[:, j] = (gravity_term(robot, perturb_pose(robot.motion, x, e))
                   - gravity_term(robot, perturb_pose(robot.motion, x, -e))) / (2 * GRAVITY_STEP)
    return J


#: the largest step, as a fraction of the frame's size (translation) and in rad (rotation): far
#: steps of Newton on a sagging robot can leave the basin of the equilibrium sought
STEP_FRACTION, STEP_ROTATION = 0.02, 0.05


def _capped(robot: CableRobot, dx: NDArray[np.float64], reach: float) -> NDArray[np.float64]:
    """``dx`` shortened (its direction kept) to at most STEP_FRACTION ``reach`` m in translation
    and STEP_ROTATION rad in rotation."""
    d = robot.motion.dim
    worst = max(float(np.linalg.norm(dx[:d])) / (STEP_FRACTION * max(reach, 1e-9)),
                float(np.linalg.norm(dx[d:])) / STEP_ROTATION if dx.shape[0] > d else 0.0)
    return dx / worst if worst > 1.0 else dx


def _hybrid_start(robot: CableRobot, residual, x, F, st, max_iterations: int):
    """MINPACK's hybrid method (Powell's dogleg, ``scipy.optimize.root``) on ``F`` in the array
    form's coordinates, from ``x``: the globalised first stage; its answer is kept where it
    lowers ``|F|`` (the Newton stage then finishes or confirms it)."""
    from scipy.optimize import root

    def f(z: NDArray[np.float64]) -> NDArray[np.float64]:
        try:
            return residual(z)[0]
        except ValueError:  # a catenary without a solution there
            return np.full(robot.dof, 1e12)

    sol = root(f, x, method="hybr", options={"xtol": 1e-14, "maxfev": 200 * max_iterations})
    z = np.asarray(sol.x, dtype=float)
    try:
        Fz, stz = residual(z)
    except ValueError:
        return x, F, st
    if np.all(np.isfinite(Fz)) and np.linalg.norm(Fz) < np.linalg.norm(F):
        return z, Fz, stz
    return x, F, st


def resting_pose(robot: CableRobot, unstrained_lengths: ArrayLike, initial_pose: Pose | ArrayLike | None = None, *,
                 external_wrench: ArrayLike | None = None, max_iterations: int = 100) -> RestingPose:
    """The pose where the cables of ``unstrained_lengths`` (n,) m hold ``robot``'s platform at
    rest (the forward statics of issue 23: for sagging cables the catenaries', for straight
    ones the elastic springs'), found from ``initial_pose`` (default the home pose), with
    ``external_wrench`` (m,) N, N m applied to the platform (default none).

    A result, not an exception, where no equilibrium is found (lengths too long to hold the
    load: the platform would fall; ``success`` False, with the last iterate); ``ValueError``
    for lengths that are not n positive finite numbers or a pose that does not fit the motion.
    """
    if not isinstance(robot, CableRobot):
        raise ValueError(f"robot: expected a cdpr.CableRobot; got {short_repr(robot)}")
    n, m = robot.n_cables, robot.dof
    try:
        L0 = np.array(unstrained_lengths, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"unstrained_lengths: expected {n} lengths (m); "
                         f"got {short_repr(unstrained_lengths)}") from None
    if L0.shape != (n,) or not np.all(np.isfinite(L0)) or np.any(L0 <= 0.0):
        raise ValueError(f"unstrained_lengths: expected {n} positive finite lengths (m); got {short_repr(L0.tolist())}")
    w_ext = np.zeros(m)
    if external_wrench is not None:
        w_ext = np.array(external_wrench, dtype=np.float64).reshape(-1)
        if w_ext.shape != (m,) or not np.all(np.isfinite(w_ext)):
            raise ValueError(f"external_wrench: expected {m} finite numbers (N, N m); "
                             f"got {short_repr(external_wrench)}")
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise ValueError(f"max_iterations: expected a whole number >= 1; got {short_repr(max_iterations)}")
    x = _array_pose(robot, robot.home() if initial_pose is None else initial_pose)
    scale = max(1.0, float(np.linalg.norm(gravity_term(robot, x))), float(np.linalg.norm(w_ext)))

    def residual(pose: NDArray[np.float64]) -> tuple[NDArray[np.float64], CableStatics]:
        st = cable_statics(robot, pose, L0, with_stiffness=True)
        assert st.K is not None
        return st.wrench + w_ext - gravity_term(robot, pose), st

    try:
        F, st = residual(x)
    except ValueError as exc:
        raise ValueError(f"initial_pose: the cables have no statics there: {exc}") from None
    x, F, st = _hybrid_start(robot, residual, x, F, st, max_iterations)
    reach = float(np.ptp(robot.anchors, axis=0).max())
    mu = 0.0
    it = 0
    while it < max_iterations and float(np.linalg.norm(F)) > TOLERANCE * scale:
        it += 1
        assert st.K is not None
        A = st.K + _gravity_jacobian(robot, x)  # -dF/dX
        size = max(1.0, float(np.abs(A).max()))
        moved = False
        for _ in range(30):  # Newton where it lowers |F|, else more damping (Levenberg-Marquardt)
            dx = _capped(robot, np.linalg.lstsq(A + mu * size * np.eye(m), F, rcond=None)[0], reach)
            trial = pose_coordinates(robot.motion, *pose_arrays(robot.motion, perturb_pose(robot.motion, x, dx))[:2])[0]
            try:
                F_trial, st_trial = residual(trial)
            except ValueError:  # a catenary without a solution there: a shorter step
                F_trial, st_trial = None, None
            if F_trial is not None and st_trial is not None and np.linalg.norm(F_trial) < np.linalg.norm(F):
                x, F, st = trial, F_trial, st_trial
                mu = 0.0 if mu < 1e-12 else mu / 10.0
                moved = True
                break
            mu = max(1e-9, 10.0 * mu)
        if not moved:
            break
    res = float(np.linalg.norm(F))
    assert st.K is not None
    A = st.K + _gravity_jacobian(robot, x)
    lam = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])
    tensions = np.array(st.tensions, dtype=float)
    ok = res <= TOLERANCE * scale
    if ok:
        kind = "stable" if lam > 0 else f"unstable: the smallest eigenvalue of sym(K + dg/dX) is {lam:.3g}"
        message = f"the cables hold the platform at rest here ({it} iterations; {kind})"
    else:
        slack = int(np.count_nonzero(tensions <= 0.0))
        why = f"; {slack} of {n} cables slack at the last iterate" if slack else ""
        message = (f"no equilibrium found from the initial pose within {it} iterations (residual {res:.3g} "
                   f"N, N m{why}): the lengths may be too long to hold the load")
    return RestingPose(pose=x, success=ok, status=Status.OPTIMAL if ok else Status.SOLVER_ERROR, message=message,
                       residual=res, iterations=it, tensions=tensions, stiffness=A, stable=lam > 0,
                       min_eigenvalue=lam)
