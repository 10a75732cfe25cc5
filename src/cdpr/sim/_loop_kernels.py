"""The fused closed loop: the compiled controller step and the own plant in one kernel.

The runner's step-by-step loop (:func:`cdpr.sim.simulate` with ``compiled=False``) is the
definition; this kernel runs the same steps, and the tests compare the logs to 1e-9 for
every motion pattern.  The loop calls the controller step and the plant's step through
their addresses (:mod:`cdpr._address`): compiling it does not compile them again.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, typeof, types

from .._address import MAT, TENSOR3, VEC, AddressCalls
from .._linalg import copy_segment
from .._model import OPTIMAL, PLANT_ESCAPED, PLANT_NAN, PLANT_OK, WINCH_FORCE, WINCH_TORQUE
from ..control._estimation_kernels import estimate_step, move_pose
from ..control._step_kernels import control_step_1d, winch_torques
from ._plant_kernels import advance_checked, platform_size, state_coords, state_tensions, winch_rest_lengths_into
from ._sensor_kernels import encoder_counts_at, quantised_counts


class LoopLog(NamedTuple):
    """Per-step log arrays filled in place: ``poses``, ``twists`` (steps, m); ``commanded``,
    ``actual`` tensions (steps, n) N; ``lam_min``, ``lam_max`` of sym K (steps,); torque mode
    (:func:`log_winches`): the motors' ``winch_angle`` rad and ``winch_speed`` rad/s at the
    step's start and the commanded ``winch_torque`` N m (steps, n) (other modes: (0, n), not
    written)."""

    poses: np.ndarray
    twists: np.ndarray
    commanded: np.ndarray
    actual: np.ndarray
    lam_min: np.ndarray
    lam_max: np.ndarray
    winch_angle: np.ndarray
    winch_speed: np.ndarray
    winch_torque: np.ndarray


class EstimateLog(NamedTuple):
    """Per-step estimator log filled in place: ``poses``, ``twists`` (steps, m) the estimate
    the controller stepped from; ``codes`` (steps,) int64 the estimator's code (0: taken)."""

    poses: np.ndarray
    twists: np.ndarray
    codes: np.ndarray


@njit(cache=True)
def held_command(model, params, mode, x, v, ref, t, Ld, cmd):
    """The command the plant holds after a controller step that gave tensions ``t`` (n,) N and
    the rest lengths' base ``Ld`` (n,) m at the pose ``x`` and twist ``v`` the controller knows
    (``ref`` (3, m) the reference's pose, twist, acceleration): ``force`` the tensions;
    ``length`` the rest lengths ``Ld - t / k``; ``torque`` the motor torques that hold ``t``
    plus the feed-forward (:func:`~cdpr.control._step_kernels.winch_torques`) in the first n
    entries of ``cmd``, the rest left as they are.  Returns the new command array."""
    n = t.shape[0]
    if mode == WINCH_FORCE:
        return t.copy()
    out = cmd.copy()
    if mode == WINCH_TORQUE:
        tau = winch_torques(model, params.kp, params.kd, x, v, ref[0], ref[1], ref[2], t)
        for i in range(n):
            out[i] = tau[i]
    else:
        for i in range(n):
            out[i] = Ld[i] - t[i] / model.stiffness[i]
    return out


@njit(cache=True)
def log_winches(model, mode, log, s, y, cmd):
    """Torque mode: the motors' angles and speeds of the state ``y`` (the start of step ``s``)
    and the commanded torques (the first n entries of ``cmd``) into row ``s`` of the log's
    winch arrays; nothing in the other modes."""
    if mode != WINCH_TORQUE:
        return
    n = model.anchors.shape[0]
    off = platform_size(model.motion)
    for i in range(n):
        log.winch_angle[s, i] = y[off + i]
        log.winch_speed[s, i] = y[off + n + i]
        log.winch_torque[s, i] = cmd[i]


def _closed_loop_1d(step, advance, model, params, mode, h, max_len, y0, k0, k1, refs, wext, log, prevN, cmd0):
    """Control steps k0 .. k1-1 of the controller (r = 1 compiled step) and the own plant.

    ``mode`` the winch code, ``h`` the plant step s, ``max_len`` the longest physically
    possible cable m; ``y0`` the plant state, ``refs`` (steps, 3, m) reference pose, twist
    and acceleration per step, ``wext`` (k1 - k0, substeps, 3, m) the disturbance at the RK
    stages of steps k0 .. k1-1, ``prevN`` (n, 1) the last null-space basis, ``cmd0`` the held
    command as the plant's kernels take it ((n,); torque mode (2n,): the motor torques, then
    the rest lengths at motor angle 0; the torques are
    :func:`~cdpr.control._step_kernels.winch_torques` of the step's tensions).
    Returns (next step, state, basis, held command, step code, plant code): the step code
    is ``OPTIMAL`` when the steps ran, else the controller step's code at ``next step``
    (the general path must do that step); the plant code ``PLANT_OK``, ``PLANT_NAN`` or
    ``PLANT_ESCAPED`` (the step before ``next step`` ended there).
    The previous commanded tensions the step takes (tie-break, tension-step bound) are the
    log's row before step s (NaN at step 0: the controller, reset at the start of a run, has
    none).  ``step`` and
    ``advance`` are :func:`~cdpr.control._step_kernels.control_step_1d` and
    :func:`~._plant_kernels.advance_checked`, passed by address (:data:`closed_loop_1d`).
    """
    y = y0.copy()
    N = prevN.copy()
    cmd = cmd0.copy()
    n = model.anchors.shape[0]
    none = np.full(n, np.nan)
    for s in range(k0, k1):
        x, v = state_coords(model.motion, y)
        copy_segment(log.poses[s], 0, x)
        copy_segment(log.twists[s], 0, v)
        copy_segment(log.actual[s], 0, state_tensions(model, mode, y, cmd))
        prevT = log.commanded[s - 1] if s > 0 else none
        code, t, Nn, lo, hi, Ld = step(model, params, x, v, refs[s, 0], refs[s, 1], refs[s, 2], N, prevT)
        if code != OPTIMAL:
            return s, y, N, cmd, code, PLANT_OK
        N = Nn
        copy_segment(log.commanded[s], 0, t)
        log.lam_min[s] = lo
        log.lam_max[s] = hi
        cmd = held_command(model, params, mode, x, v, refs[s], t, Ld, cmd)
        log_winches(model, mode, log, s, y, cmd)
        y, finite, _, longest = advance(model, mode, cmd, wext[s - k0], y, h)
        if not finite:
            return s + 1, y, N, cmd, OPTIMAL, PLANT_NAN
        if longest > max_len:
            return s + 1, y, N, cmd, OPTIMAL, PLANT_ESCAPED
    return k1, y, N, cmd, OPTIMAL, PLANT_OK


def _step_types(model, params, *_rest):
    """The argument types of the controller step inside the loop."""
    return typeof(model), typeof(params), VEC, VEC, VEC, VEC, VEC, MAT, VEC


def _advance_types(model, *_rest):
    """The argument types of the plant's step inside the loop."""
    return typeof(model), types.int64, VEC, TENSOR3, VEC, types.float64


#: :func:`_closed_loop_1d` with the controller step and the plant's step passed by address:
#: ``closed_loop_1d(model, params, mode, h, max_len, y0, k0, k1, refs, wext, log, prevN, cmd0)``
closed_loop_1d = AddressCalls(_closed_loop_1d, (control_step_1d, _step_types), (advance_checked, _advance_types))


def _closed_loop_encoders_1d(step, advance, estimate, model, params, eparams, estate, home, resolution, mode, h,
                             max_len, y0, k0, k1, refs, wext, log, elog, lnoise, pnoise, every, prevN, cmd0):
    """:func:`_closed_loop_1d` under encoder sensing (docs/sensing.md): at each step the
    plant's encoders are read (:func:`~._sensor_kernels.encoder_counts_at`, ``home`` (n,) m
    the plant's lengths at the calibration pose, ``resolution`` m per count, ``lnoise``
    (k1 - k0, n) m the length errors of the steps; torque mode: the drums', the rest lengths
    the motor angles give, ``home`` the rest lengths at the calibration), a pose measurement arrives when one was
    taken ``eparams.latency`` steps before (taken every ``every`` steps from step 0, ``every``
    0: none; the true pose is the log's, its error ``pnoise`` (k1 - k0, m) indexed by the
    arrival step), the estimator (``estimate`` =
    :func:`~cdpr.control._estimation_kernels.estimate_step`, by address, on ``estate``) gives
    the pose and twist the controller steps from, logged in ``elog``.  A step handed to the
    general path (step code not ``OPTIMAL``) returns after its estimate: ``elog`` holds it.
    The estimator's tension estimate (read where ``eparams.stretch``: the counts are of the cable
    paid out) is the last commanded tensions, the minimum tensions at step 0.
    The model serves plant and controller (the compiled loop runs one robot)."""
    y = y0.copy()
    N = prevN.copy()
    cmd = cmd0.copy()
    n = model.anchors.shape[0]
    m = model.idx.shape[0]
    none = np.full(n, np.nan)
    z = np.zeros(m)
    L = eparams.latency
    rest = np.empty(n)
    for s in range(k0, k1):
        x, v = state_coords(model.motion, y)
        copy_segment(log.poses[s], 0, x)
        copy_segment(log.twists[s], 0, v)
        copy_segment(log.actual[s], 0, state_tensions(model, mode, y, cmd))
        if mode == WINCH_TORQUE:  # the drums' encoders: the cable paid out
            winch_rest_lengths_into(model, y, cmd, rest)
            counts = quantised_counts(rest, home, resolution, lnoise[s - k0])
        else:
            counts = encoder_counts_at(model, x, home, resolution, lnoise[s - k0])
        j = s - L
        has = every > 0 and j >= 0 and j % every == 0
        if has:
            z = move_pose(model.motion, log.poses[j], pnoise[s - k0])
        tens = log.commanded[s - 1] if s > 0 else model.tension_min  # the tension estimate: the last command
        ecode, _ = estimate(model, eparams, estate, counts, has, z, tens)
        copy_segment(elog.poses[s], 0, estate.pose)
        copy_segment(elog.twists[s], 0, estate.twist)
        elog.codes[s] = ecode
        prevT = log.commanded[s - 1] if s > 0 else none
        code, t, Nn, lo, hi, Ld = step(model, params, estate.pose, estate.twist, refs[s, 0], refs[s, 1], refs[s, 2],
                                       N, prevT)
        if code != OPTIMAL:
            return s, y, N, cmd, code, PLANT_OK
        N = Nn
        copy_segment(log.commanded[s], 0, t)
        log.lam_min[s] = lo
        log.lam_max[s] = hi
        cmd = held_command(model, params, mode, estate.pose, estate.twist, refs[s], t, Ld, cmd)
        log_winches(model, mode, log, s, y, cmd)
        y, finite, _, longest = advance(model, mode, cmd, wext[s - k0], y, h)
        if not finite:
            return s + 1, y, N, cmd, OPTIMAL, PLANT_NAN
        if longest > max_len:
            return s + 1, y, N, cmd, OPTIMAL, PLANT_ESCAPED
    return k1, y, N, cmd, OPTIMAL, PLANT_OK


def _estimate_types(model, params, eparams, estate, *_rest):
    """The argument types of the estimator step inside the loop."""
    return typeof(model), typeof(eparams), typeof(estate), types.int64[::1], types.boolean, VEC, VEC


#: :func:`_closed_loop_encoders_1d` with the controller step, the plant's step and the estimator
#: passed by address: ``closed_loop_encoders_1d(model, params, eparams, estate, home, resolution, mode, h,
#: max_len, y0, k0, k1, refs, wext, log, elog, lnoise, pnoise, every, prevN, cmd0)``
closed_loop_encoders_1d = AddressCalls(_closed_loop_encoders_1d, (control_step_1d, _step_types),
                                       (advance_checked, _advance_types), (estimate_step, _estimate_types))
