"""The compiled feedback-linearisation step (paper eqs. 4-5) with an r = 1 tension step.

:class:`~cdpr.control.FeedbackLinearizationController` is the definition; this kernel is
its step for degree of redundancy 1 with ``lp`` or ``lbsc`` in one call (and the step of
the fused loop in :mod:`cdpr.sim._loop_kernels`).  The tests bind it to the Python path.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .._dynamics_kernels import dynamics_terms
from .._kinematics_kernels import (
    cable_geometry,
    cable_lengths_at,
    position_from_coords,
    rotation_from_coords,
    rotation_log,
    structure,
)
from .._linalg import copy_segment, mat3, mat3_abt, matvec, sym_eig_extremes
from .._model import (
    CERT_OK,
    HAND_OVER,
    INFEASIBLE,
    MOTION_1R2T,
    MOTION_3R3T,
    OPTIMAL,
    SINGULAR,
    TENSION_STEP_LP,
    UNBOUNDED,
)
from .._stiffness_kernels import derivative_blocks, stiffness_matrix
from ..tensions._lbsc_kernels import lbsc_1d
from ..tensions._problem_kernels import (
    alpha_interval,
    certify,
    cost_slope,
    factor_structure,
    interval_is_empty,
    is_singular,
    pick_alpha,
    step_limits,
)
from ..winches import COULOMB_SPEED_FRACTION


class StepParams(NamedTuple):
    """The controller's constants for the compiled step.

    ``kp``, ``kd`` (m,) 1/s^2, 1/s; ``tension_step`` a ``TENSION_STEP_*`` code (``lp`` or
    ``lbsc``); ``sigma`` the LBSC bound; ``weights`` (m,) LBSC weights; ``cost`` (n,) the
    tension cost; ``max_step`` the tension-step bound N per control period (inf: none).
    """

    kp: np.ndarray
    kd: np.ndarray
    tension_step: int
    sigma: float
    weights: np.ndarray
    cost: np.ndarray
    max_step: float = np.inf


@njit(cache=True)
def pose_error(motion, xd, x):
    """e = X_d - X (m,): angles wrapped (1R2T), rotations as the rotation vector of R_d R^T (3R3T)."""
    e = np.empty(x.shape[0])
    for j in range(x.shape[0]):
        e[j] = xd[j] - x[j]
    if motion == MOTION_1R2T:
        e[2] = (e[2] + np.pi) % (2.0 * np.pi) - np.pi
    elif motion == MOTION_3R3T:
        Rd = rotation_from_coords(motion, xd)
        R = rotation_from_coords(motion, x)
        copy_segment(e, 3, rotation_log(mat3_abt(Rd, R)))
    return e


@njit(cache=True)
def pose_errors(motion, refs, poses):
    """:func:`pose_error` for each row of ``refs`` and ``poses`` (k, m): (k, m)."""
    out = np.empty_like(poses)
    for k in range(poses.shape[0]):
        copy_segment(out[k], 0, pose_error(motion, refs[k], poses[k]))
    return out


@njit(cache=True)
def control_step_1d(model, params, x, v, xd, vd, ad, prevN, prevT):
    """One controller step at the measured pose x and twist v (m,) for the reference
    (xd, vd, ad); ``prevN`` (n, 1) the last null-space basis (sign continuity); ``prevT``
    (n,) the previous commanded tensions N (NaN before the first): the tie-break's reference
    and, with ``params.max_step`` finite, the centre of the tension-step bound (as
    ``distribute_tensions(..., previous=prevT, max_tension_step=params.max_step)``).

    Returns (code, tensions (n,), N (n, 1), lambda_min, lambda_max of sym K, cable lengths
    (n,) m at the reference pose xd (for the rest lengths of length winches; valid with
    ``OPTIMAL`` only)).  ``OPTIMAL`` means done; ``SINGULAR``, ``INFEASIBLE``, ``BOUND_UNREACHABLE``, ``UNBOUNDED`` or
    ``HAND_OVER`` ask the caller to redo the step on the general path (its message and
    best effort).
    """
    idx = model.idx
    m = idx.shape[0]
    e = pose_error(model.motion, xd, x)
    a = np.empty(m)
    for j in range(m):
        a[j] = ad[j] + params.kd[j] * (vd[j] - v[j]) + params.kp[j] * e[j]
    R = rotation_from_coords(model.motion, x)
    tw = np.zeros(6)
    for j in range(m):
        tw[idx[j]] = v[j]
    M, bias = dynamics_terms(model, R, tw)
    w = matvec(M, a)  # M a + bias
    for j in range(m):
        w[j] += bias[j]
    p = position_from_coords(model.motion, x)
    r, u, L = cable_geometry(model, p, R)
    AT = structure(model, r, u)
    n = AT.shape[1]
    t = np.zeros(n)
    for i in range(n):
        if not L[i] > 1e-12:  # a cable of zero length: the general path says so
            return HAND_OVER, t, prevN.copy(), 0.0, 0.0, t
    tp, N, s = factor_structure(AT, w)
    if is_singular(s):
        return SINGULAR, t, N, 0.0, 0.0, t
    dot = 0.0
    for i in range(n):
        dot += prevN[i, 0] * N[i, 0]
    if dot < 0:
        for i in range(n):
            N[i, 0] = -N[i, 0]
    slope, cost_norm = cost_slope(N, params.cost)
    D = derivative_blocks(model, p, r, u, L)
    tmin, tmax = model.tension_min, model.tension_max
    aref = 0.0  # the tie-break's reference: the previous tensions' alpha, else the least-norm tensions'
    if not np.isnan(prevT[0]):
        prev = np.empty(n)
        for i in range(n):
            prev[i] = min(max(prevT[i], tmin[i]), tmax[i])
            aref += N[i, 0] * (prev[i] - tp[i])
        if np.isfinite(params.max_step):
            tmin, tmax = step_limits(tmin, tmax, prev, params.max_step)
    if params.tension_step == TENSION_STEP_LP:
        lo, hi = alpha_interval(tp, N[:, 0], tmin, tmax)
        if interval_is_empty(lo, hi):
            return INFEASIBLE, t, N, 0.0, 0.0, t
        hi = max(lo, hi)
        al, ok = pick_alpha(lo, hi, slope, cost_norm, aref)
        if not ok:
            return UNBOUNDED, t, N, 0.0, 0.0, t
    else:
        code, al, lam = lbsc_1d(AT, D, model.stiffness, tp, N, tmin, tmax, params.weights, params.sigma, slope,
                                cost_norm, aref)
        if code != OPTIMAL:
            return code, t, N, 0.0, 0.0, t
    for i in range(n):
        t[i] = min(max(tp[i] + al * N[i, 0], tmin[i]), tmax[i])
    cert, _, _ = certify(AT, t, w, tmin, tmax)
    if cert != CERT_OK:  # not certified (tensions.certified): the general path gives the honest status
        return HAND_OVER, t, N, 0.0, 0.0, t
    lo_e, hi_e = sym_eig_extremes(stiffness_matrix(AT, D, model.stiffness, t))
    return OPTIMAL, t, N, lo_e, hi_e, cable_lengths_at(model, xd)


#: s: the time step of the central differences of the cable lengths along the commanded
#: motion (torque mode, :func:`winch_torques`)
FEEDFORWARD_STEP = 1e-4


@njit(cache=True)
def cable_rates(model, x, v, a, h):
    """Cable lengths' rates ``l'`` (n,) m/s and ``l''`` (n,) m/s^2 of a platform at pose x
    with twist v and acceleration a (m,): central differences over the poses
    ``X(+-h) = X +- v h + a h^2 / 2`` (rotations: ``R(+-h) = expm(skew(+-omega h + alpha h^2
    / 2)) R``), exact to O(h^2)."""
    idx = model.idx
    m = idx.shape[0]
    R = rotation_from_coords(model.motion, x)
    p = position_from_coords(model.motion, x)
    L0 = cable_geometry(model, p, R)[2]
    out = []
    for sgn in (-1.0, 1.0):
        d6 = np.zeros(6)
        for j in range(m):
            d6[idx[j]] = sgn * v[j] * h + 0.5 * a[j] * h * h
        ps = np.empty(3)
        for k in range(3):
            ps[k] = p[k] + d6[k]
        x6 = np.zeros(6)
        x6[3], x6[4], x6[5] = d6[3], d6[4], d6[5]
        Rs = mat3(rotation_from_coords(MOTION_3R3T, x6), R)
        out.append(cable_geometry(model, ps, Rs)[2])
    Lm, Lp = out[0], out[1]
    n = L0.shape[0]
    rate = np.empty(n)
    acc = np.empty(n)
    for i in range(n):
        rate[i] = (Lp[i] - Lm[i]) / (2.0 * h)
        acc[i] = (Lp[i] - 2.0 * L0[i] + Lm[i]) / (h * h)
    return rate, acc


@njit(cache=True)
def winch_torques(model, kp, kd, x, v, xd, vd, ad, t):
    """Torque mode: the motor torques (n,) N m for the cable tensions t (n,) N at the
    measured pose x and twist v, reference (xd, vd, ad), gains kp, kd (m,):

    ``tau_i = (r_i / G_i) t_i + J_i alpha_i + b_i omega_i + tau_c,i tanh(omega_i / omega_s,i)``
    with ``omega_i = -(G_i / r_i) l_i'`` and ``alpha_i = -(G_i / r_i) l_i''`` the motor speed
    and acceleration that follow the cable lengths' rates along the commanded motion (the
    measured twist and the commanded acceleration ``a = Xdd_d + Kd (Xd_d - Xd) + Kp e`` of
    the feedback-linearising step, :func:`cable_rates`): the torque that holds the tension,
    plus the feed-forward of the drum's inertia and friction (docs/winches.md)."""
    m = x.shape[0]
    e = pose_error(model.motion, xd, x)
    a = np.empty(m)
    for j in range(m):
        a[j] = ad[j] + kd[j] * (vd[j] - v[j]) + kp[j] * e[j]
    rate, acc = cable_rates(model, x, v, a, FEEDFORWARD_STEP)
    n = t.shape[0]
    tau = np.empty(n)
    W = model.winches
    for i in range(n):
        r, G, J, b, tc, wmax = W[i, 0], W[i, 1], W[i, 2], W[i, 3], W[i, 4], W[i, 6]
        omega = -(G / r) * rate[i]
        alpha = -(G / r) * acc[i]
        tau[i] = r / G * t[i] + J * alpha + b * omega + tc * np.tanh(omega / (COULOMB_SPEED_FRACTION * wmax))
    return tau
