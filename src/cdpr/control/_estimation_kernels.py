"""The compiled state estimator of encoder sensing (docs/sensing.md).

:class:`~cdpr.control.estimation.EncoderEstimator` is its Python face; the step-by-step loop
of :func:`cdpr.sim.simulate` calls :func:`estimate_step` once per control period, and the
fused loop (:mod:`cdpr.sim._loop_kernels`) calls it by address, so both loops estimate alike.
The tests check it against the definitions: the true pose (exact lengths), the quantisation's
bound through the Jacobian, and finite differences of the true motion.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .._kinematics_kernels import forward_kinematics_at, rotation_from_coords, rotation_log
from .._linalg import mat3
from .._model import INFEASIBLE, MOTION_3R3T, OPTIMAL
from ._step_kernels import pose_error


class EstimatorParams(NamedTuple):
    """The estimator's constants: ``home_lengths`` (n,) m, the model's cable lengths at the
    calibration pose (count 0); ``resolution`` m per count; ``alpha`` the velocity low-pass's
    weight of a new difference; ``period`` s; ``tol`` m, the length residual the
    Levenberg-Marquardt iteration stops at; ``max_iter``; ``max_residual`` m, the largest
    residual an accepted estimate may leave; ``gain`` of the pose measurement's fusion;
    ``latency`` control periods between a pose measurement's taking and its arrival;
    ``stretch``: the counts are of the cable paid out (torque winches' drums, docs/sensing.md):
    ``home_lengths`` are then the rest lengths at the calibration and each length adds the
    stretch ``t_i / k_i`` of the controller's tension estimate, the commanded tensions through a
    first-order low-pass whose weight of a new command is ``tension_alpha`` (1: the last command)."""

    home_lengths: np.ndarray
    resolution: float
    alpha: float
    period: float
    tol: float
    max_iter: int
    max_residual: float
    gain: float
    latency: int
    stretch: bool
    tension_alpha: float


class EstimatorState(NamedTuple):
    """The estimator's state, changed in place by :func:`estimate_step`: ``pose`` (m,) the
    estimate handed to the controller (``bias`` composed onto ``fk_pose``), ``twist`` (m,) its
    filtered twist, ``fk_pose`` (m,) the last forward-kinematics pose (the next call's guess;
    after a failure, the last one moved on by the twist), ``bias`` (m,) the pose measurement's
    correction (zero without one), ``history`` (latency + 1, m) the last ``fk_pose`` of each
    period, ``counters`` (int64, 3): steps done, failed steps, Levenberg-Marquardt iterations;
    ``tension`` (n,) N the low-passed tension estimate of the stretch correction (``params.stretch``)."""

    pose: np.ndarray
    twist: np.ndarray
    fk_pose: np.ndarray
    bias: np.ndarray
    history: np.ndarray
    counters: np.ndarray
    tension: np.ndarray


@njit(cache=True)
def move_pose(motion, x, d):
    """The array-form pose x (m,) moved by the local change d (m,) of docs/conventions.md:
    ``p + dp``; 3R3T ``expm(skew(dtheta)) R`` (returned as a rotation vector), the planar
    angle ``phi + dphi``."""
    out = np.empty(x.shape[0])
    for j in range(x.shape[0]):
        out[j] = x[j] + d[j]
    if motion == MOTION_3R3T:
        E = rotation_from_coords(motion, d)
        R = rotation_from_coords(motion, x)
        w = rotation_log(mat3(E, R))
        out[3], out[4], out[5] = w[0], w[1], w[2]
    return out


@njit(cache=True)
def estimate_step(model, params, state, counts, has_measurement, measurement, tensions):
    """One control period of the estimator on the controller's ``model``.

    ``counts`` (n,) int64, the encoders relative to the calibration: the lengths are
    ``home_lengths + counts * resolution`` (with ``params.stretch``: plus the stretch
    ``state.tension_i / k_i`` of the tension estimate, first moved toward ``tensions`` (n,) N,
    the controller's last commanded tensions, by ``tension_alpha`` of the difference, a value
    that is not finite taken as the cable's minimum tension; otherwise ``tensions`` is not
    read); the pose is the forward kinematics of them
    (:func:`cdpr._kinematics_kernels.forward_kinematics_at`, one call from the last pose),
    accepted when the call ends ``OPTIMAL`` or at the least-squares pose (``INFEASIBLE``: the
    quantised lengths of a redundant robot have no exact pose) with every residual at most
    ``max_residual``.  Then the twist is the low-pass of the finite difference to the previous
    pose (zero at the first step: the platform starts at rest).  Otherwise the step fails:
    the pose is the last one moved on by the twist for one period, the twist is kept, and the
    failure is counted.  ``has_measurement``: a pose measurement (``measurement`` (m,), taken
    ``latency`` periods ago) arrives; its innovation against the estimate of that time
    corrects the bias by ``gain`` of it (a complementary filter: docs/sensing.md).

    Returns (code, iterations): ``OPTIMAL`` when the pose was taken, else the forward
    kinematics' status (``INFEASIBLE`` for a residual above ``max_residual``, ``SINGULAR``,
    ``SOLVER_ERROR``).
    """
    motion = model.motion
    n = counts.shape[0]
    m = state.pose.shape[0]
    lengths = np.empty(n)
    for i in range(n):
        lengths[i] = params.home_lengths[i] + counts[i] * params.resolution
        if params.stretch:
            t = tensions[i] if np.isfinite(tensions[i]) else model.tension_min[i]
            state.tension[i] += params.tension_alpha * (t - state.tension[i])
            lengths[i] += state.tension[i] / model.stiffness[i]
    x, status, it, res = forward_kinematics_at(model, lengths, state.fk_pose, params.tol, params.max_iter)
    worst = 0.0
    for i in range(n):
        worst = max(worst, abs(res[i]))
    ok = (status == OPTIMAL or status == INFEASIBLE) and worst <= params.max_residual  # NaN fails too
    steps = state.counters[0]
    code = OPTIMAL
    if ok:
        if steps > 0:
            d = pose_error(motion, x, state.fk_pose)  # x = expm(d) fk_pose: the change over one period
            for j in range(m):
                state.twist[j] += params.alpha * (d[j] / params.period - state.twist[j])
        for j in range(m):
            state.fk_pose[j] = x[j]
    else:
        code = status if status != OPTIMAL else INFEASIBLE
        state.counters[1] += 1
        d = np.empty(m)
        for j in range(m):
            d[j] = state.twist[j] * params.period
        moved = move_pose(motion, state.fk_pose, d)
        for j in range(m):
            state.fk_pose[j] = moved[j]
    H = state.history.shape[0]
    slot = steps % H
    for j in range(m):
        state.history[slot, j] = state.fk_pose[j]
    if has_measurement and steps >= params.latency:
        then = move_pose(motion, state.history[(steps - params.latency) % H], state.bias)
        e = pose_error(motion, measurement, then)
        for j in range(m):
            e[j] *= params.gain
        b = move_pose(motion, state.bias, e)
        for j in range(m):
            state.bias[j] = b[j]
    est = move_pose(motion, state.fk_pose, state.bias)
    for j in range(m):
        state.pose[j] = est[j]
    state.counters[0] = steps + 1
    state.counters[2] += it
    return code, it
