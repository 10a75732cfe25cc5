"""Compiled kernels of the own plant: state layout, cable tensions, dynamics, RK4.

Plant state ``y``: pose coordinates then twist for 2T (4), 1R2T (6), 3T (6); for 3R3T
position (3), unit quaternion (w, x, y, z) and twist (v, omega) in the base frame (13)
(:func:`platform_size`).  In ``torque`` winch mode the n motor angles ``theta`` (rad) and
then the n motor speeds ``omega`` (rad/s) follow (positive reels cable in,
docs/winches.md), and the held ``command`` is (2n,): the motor torques N m, then each
cable's rest length at ``theta = 0`` (m), so that ``l0_i = command[n + i] - (r_i / G_i)
theta_i``.
The cable geometry and dynamics are the mechanics kernels (:mod:`cdpr._kinematics_kernels`,
:mod:`cdpr._dynamics_kernels`), evaluated into work buffers so that the integrator's
inner loop allocates nothing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .._catenary_kernels import CAT_OK, CAT_SLACK, solve_catenary, up_direction
from .._dynamics_kernels import closed_dynamics_into, dynamics_terms_into
from .._kinematics_kernels import cable_geometry, quat_rotation_into, rotation_log
from .._linalg import chol_solve, copy_segment, mat3vec
from .._model import MOTION_1R2T, MOTION_2T, MOTION_3R3T, MOTION_3T, PULLEY_OK, WINCH_FORCE, WINCH_LENGTH, WINCH_TORQUE
from .._pulley_kernels import pulley_cable_point
from ..winches import COULOMB_SPEED_FRACTION, SPEED_BAND_FRACTION


class PlantWork(NamedTuple):
    """Work buffers of :func:`plant_rhs` (allocated once per integration)."""

    p: np.ndarray    # (3,)
    R: np.ndarray    # (3, 3)
    tw: np.ndarray   # (6,)
    w6: np.ndarray   # (6,)
    M: np.ndarray    # (m, m)
    acc: np.ndarray  # (m,)
    r: np.ndarray    # (n, 3)
    u: np.ndarray    # (n, 3)
    L: np.ndarray    # (n,)
    tens: np.ndarray  # (n,) cable tensions
    rest: np.ndarray  # (n,) rest lengths (torque mode)


@njit(cache=True)
def plant_work(model):
    """Fresh work buffers for the model."""
    m, n = model.idx.shape[0], model.anchors.shape[0]
    return PlantWork(np.empty(3), np.empty((3, 3)), np.empty(6), np.empty(6), np.empty((m, m)), np.empty(m),
                     np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n))


@njit(cache=True)
def platform_size(motion):
    """The length of the platform's part of a plant state: 4 (2T), 6 (1R2T, 3T), 13 (3R3T)."""
    if motion == MOTION_2T:
        return 4
    if motion == MOTION_3R3T:
        return 13
    return 6


@njit(cache=True)
def winch_rest_lengths_into(model, y, command, rest):
    """Torque mode: the cables' rest lengths (n,) m from the motor angles of the state,
    ``l0_i = command[n + i] - (r_i / G_i) theta_i``, written into ``rest``."""
    n = model.anchors.shape[0]
    off = platform_size(model.motion)
    for i in range(n):
        rest[i] = command[n + i] - model.winches[i, 0] / model.winches[i, 1] * y[off + i]


@njit(cache=True)
def winch_acceleration(wi, tau_cmd, speed, tension):
    """The motor's angular acceleration rad/s^2 of one winch (``wi`` its row of the model's
    ``winches``) at motor speed ``speed`` rad/s under the torque command ``tau_cmd`` N m and
    the cable tension ``tension`` N (:mod:`cdpr.winches`: the saturated, speed-limited motor
    torque, the load ``(r / G) T``, viscous and smooth Coulomb friction)."""
    r, G, J, b, tc, tmax, wmax = wi[0], wi[1], wi[2], wi[3], wi[4], wi[5], wi[6]
    band = SPEED_BAND_FRACTION * wmax
    hi = tmax * min(max((wmax - speed) / band, -1.0), 1.0)
    lo = -tmax * min(max((wmax + speed) / band, -1.0), 1.0)
    tau = min(max(tau_cmd, lo), hi)
    fric = b * speed + tc * np.tanh(speed / (COULOMB_SPEED_FRACTION * wmax))
    return (tau - r / G * tension - fric) / J


@njit(cache=True)
def unpack_state(motion, y, p, R, tw):
    """Reference point, rotation and 3-D twist of a plant state, written into p, R, tw."""
    for a in range(3):
        p[a] = 0.0
        for b in range(3):
            R[a, b] = 1.0 if a == b else 0.0
    for j in range(6):
        tw[j] = 0.0
    if motion == MOTION_2T:
        p[0], p[1] = y[0], y[1]
        tw[0], tw[1] = y[2], y[3]
    elif motion == MOTION_1R2T:
        p[0], p[1] = y[0], y[1]
        c, s = np.cos(y[2]), np.sin(y[2])
        R[0, 0], R[0, 1], R[1, 0], R[1, 1] = c, -s, s, c
        tw[0], tw[1], tw[5] = y[3], y[4], y[5]
    elif motion == MOTION_3T:
        p[0], p[1], p[2] = y[0], y[1], y[2]
        tw[0], tw[1], tw[2] = y[3], y[4], y[5]
    else:
        p[0], p[1], p[2] = y[0], y[1], y[2]
        quat_rotation_into(y[3], y[4], y[5], y[6], R)
        for j in range(6):
            tw[j] = y[7 + j]


@njit(cache=True)
def state_frame(motion, y):
    """(p (3,), R (3, 3), twist6 (6,)) of a plant state."""
    p, R, tw = np.empty(3), np.empty((3, 3)), np.empty(6)
    unpack_state(motion, y, p, R, tw)
    return p, R, tw


@njit(cache=True)
def cable_tensions(mode, k, L, command):
    """Cable tensions (n,) N: ``force`` mode the (non-negative) command; ``length`` mode
    ``k (l - l0)^+`` with the command the rest lengths (a slack cable pulls nothing)."""
    n = L.shape[0]
    t = np.empty(n)
    for i in range(n):
        if mode == WINCH_FORCE:
            t[i] = max(command[i], 0.0)
        else:
            t[i] = k[i] * max(L[i] - command[i], 0.0)
    return t


@njit(cache=True)
def state_lengths(model, y):
    """Cable lengths (n,) m at a plant state."""
    p, R, tw = state_frame(model.motion, y)
    return cable_geometry(model, p, R)[2]


@njit(cache=True)
def state_tensions(model, mode, y, command):
    """Cable tensions (n,) N at a plant state under the held command (:func:`cable_tensions`;
    torque mode: the pull-only springs at the rest lengths the winches' angles give; a
    sagging cable: its catenary's tension at the attachment point, :func:`sag_force`)."""
    if model.has_sag:
        n = model.anchors.shape[0]
        p, R, tw = state_frame(model.motion, y)
        w6, tens = np.empty(6), np.empty(n)
        if mode == WINCH_TORQUE:
            rest = np.empty(n)
            winch_rest_lengths_into(model, y, command, rest)
            cable_wrench_into(model, WINCH_LENGTH, rest, p, R, w6, tens)
        else:
            cable_wrench_into(model, mode, command, p, R, w6, tens)
        return tens
    if mode == WINCH_TORQUE:
        rest = np.empty(model.anchors.shape[0])
        winch_rest_lengths_into(model, y, command, rest)
        return cable_tensions(WINCH_LENGTH, model.stiffness, state_lengths(model, y), rest)
    return cable_tensions(mode, model.stiffness, state_lengths(model, y), command)


@njit(cache=True)
def advance_checked(model, mode, command, wext_stages, y0, h):
    """:func:`rk4_integrate`, then the checks the plant reports: (state, finite, the index
    of the longest cable, its length m) in one call."""
    y = rk4_integrate(model, mode, command, wext_stages, y0, h)
    for j in range(y.shape[0]):
        if not np.isfinite(y[j]):
            return y, False, 0, np.nan
    L = state_lengths(model, y)
    i = 0
    for j in range(L.shape[0]):
        if L[j] > L[i]:
            i = j
    return y, True, i, L[i]


@njit(cache=True)
def cable_wrench_into(model, mode, command, p, R, w6, tens):
    """The cables' wrench on the platform (6,) at the frame (p, R) under the held command,
    written into w6: ``sum_i t_i (u_i, r_i x u_i)`` with ``t_i`` as :func:`cable_tensions`
    (the tensions written into ``tens`` (n,)); ``mode`` ``WINCH_FORCE`` or ``WINCH_LENGTH``.
    In ``WINCH_LENGTH`` a sagging cable (``model.sag``) pulls with its catenary's end force
    at the unstrained length the command gives (:func:`sag_force`; ``tens`` its tension at
    the attachment point).

    The geometry of :func:`cdpr._kinematics_kernels.cable_geometry_into` in one pass, kept
    to scalars: the integrator's inner loop calls this four times a step, and writing the
    geometry into arrays first cost a fifth of a stage (measured).  A cable over a pulley
    takes its length and direction from :func:`cdpr._pulley_kernels.pulley_cable_point`; an
    attachment point inside a wheel or on a swivel axis makes the wrench NaN (the plant
    reports a state that is not finite).  Bound to the definition through :func:`plant_rhs`
    in ``tests/test_kernels.py``."""
    anchors, attachments, k = model.anchors, model.attachments, model.stiffness
    radii, offsets = model.pulley_radii, model.length_offsets
    for j in range(6):
        w6[j] = 0.0
    p0, p1, p2 = p[0], p[1], p[2]
    sagging = model.has_sag and mode != WINCH_FORCE
    if sagging:
        up = up_direction(model)
    for i in range(anchors.shape[0]):
        b0, b1, b2 = attachments[i, 0], attachments[i, 1], attachments[i, 2]
        r0 = R[0, 0] * b0 + R[0, 1] * b1 + R[0, 2] * b2
        r1 = R[1, 0] * b0 + R[1, 1] * b1 + R[1, 2] * b2
        r2 = R[2, 0] * b0 + R[2, 1] * b1 + R[2, 2] * b2
        if sagging and model.sag[i]:
            ti, f0, f1, f2 = sag_force(model, i, command[i], p0 + r0, p1 + r1, p2 + r2, up)
            tens[i] = ti
            w6[0] += f0
            w6[1] += f1
            w6[2] += f2
            w6[3] += r1 * f2 - r2 * f1
            w6[4] += r2 * f0 - r0 * f2
            w6[5] += r0 * f1 - r1 * f0
            continue
        if radii[i] > 0.0:
            _, _, _, _, _, _, _, _, _, li, u0, u1, u2, code = pulley_cable_point(
                i, anchors, model.pulley_axes, model.pulley_references, radii, offsets, p0 + r0, p1 + r1, p2 + r2)
            if code != PULLEY_OK:
                u0 = np.nan
        else:
            c0 = anchors[i, 0] - p0 - r0
            c1 = anchors[i, 1] - p1 - r1
            c2 = anchors[i, 2] - p2 - r2
            free = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            u0, u1, u2 = c0 / free, c1 / free, c2 / free
            li = free + offsets[i]
        if mode == WINCH_FORCE:
            ti = max(command[i], 0.0)
        else:
            ti = k[i] * max(li - command[i], 0.0)
        tens[i] = ti
        f0, f1, f2 = u0 * ti, u1 * ti, u2 * ti
        w6[0] += f0
        w6[1] += f1
        w6[2] += f2
        w6[3] += r1 * f2 - r2 * f1
        w6[4] += r2 * f0 - r0 * f2
        w6[5] += r0 * f1 - r1 * f0


@njit(cache=True)
def sag_force(model, i, L0, B0, B1, B2, up):
    """Sagging cable i's tension at the attachment point B (N) and force on the platform
    (3 floats, N, base frame) for the unstrained length ``L0`` (m): the elastic catenary
    (:func:`cdpr._catenary_kernels.solve_catenary`), warm-started from and written back to
    ``model.sag_state[i]`` (H, V, anchor tension).  A rest length that is not finite (a
    broken cable, or no command yet) pulls nothing; a solve that fails gives NaN (the plant
    reports a state that is not finite)."""
    st_i = model.sag_state[i]
    if not np.isfinite(L0):
        st_i[0], st_i[1], st_i[2] = -1.0, 0.0, 0.0
        return 0.0, 0.0, 0.0, 0.0
    A = model.anchors[i]
    d0, d1, d2 = A[0] - B0, A[1] - B1, A[2] - B2
    h = d0 * up[0] + d1 * up[1] + d2 * up[2]
    e0, e1, e2 = d0 - h * up[0], d1 - h * up[1], d2 - h * up[2]
    lh = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    if lh > 0.0:
        e0, e1, e2 = e0 / lh, e1 / lh, e2 / lh
    w = model.cable_weights[i]
    H, V, st, _ = solve_catenary(lh, h, L0, w, model.cable_ea[i], st_i[0], st_i[1])
    if st != CAT_OK:
        if st == CAT_SLACK:  # weightless and slack
            st_i[0], st_i[1], st_i[2] = -1.0, 0.0, 0.0
            return 0.0, 0.0, 0.0, 0.0
        st_i[0] = -1.0
        return np.nan, np.nan, np.nan, np.nan
    VW = V + w * L0
    st_i[0], st_i[1], st_i[2] = H, V, np.sqrt(H * H + VW * VW)
    return np.sqrt(H * H + V * V), H * e0 + V * up[0], H * e1 + V * up[1], H * e2 + V * up[2]


@njit(cache=True)
def plant_rhs(model, mode, command, wext, y, dy, work):
    """Time derivative ``dy`` of the plant state ``y`` under the held command (rest lengths or
    tensions, by ``mode``) and the external wrench ``wext`` (m,), written into ``dy``:
    ``M Xdd = A^T t + w_ext - (C + g)`` (paper eqs. 2-3); ``work`` a :class:`PlantWork`."""
    p, R, tw, w6, M, acc, r, u, L, tens, rest = work
    plant_rhs_into(model, mode, command, wext, y, dy, p, R, tw, w6, M, acc, tens, rest)


@njit(cache=True)
def plant_rhs_into(model, mode, command, wext, y, dy, p, R, tw, w6, M, acc, tens, rest):
    """:func:`plant_rhs` with the work buffers apart: the integrator's inner loop calls this
    (unpacking the buffers' tuple at every call costs about a fifth of an RK4 stage).
    Torque mode: the winches' angles and speeds too (:func:`winch_acceleration`)."""
    idx = model.idx
    m = idx.shape[0]
    unpack_state(model.motion, y, p, R, tw)
    if mode == WINCH_TORQUE:
        winch_rest_lengths_into(model, y, command, rest)
        cable_wrench_into(model, WINCH_LENGTH, rest, p, R, w6, tens)
        n = model.anchors.shape[0]
        off = platform_size(model.motion)
        for i in range(n):
            speed = y[off + n + i]
            dy[off + i] = speed
            # the drum carries the tension at the anchor: a sagging cable's is T_A, not T_B
            load = model.sag_state[i, 2] if model.has_sag and model.sag[i] else tens[i]
            dy[off + n + i] = winch_acceleration(model.winches[i], command[i], speed, load)
    else:
        cable_wrench_into(model, mode, command, p, R, w6, tens)
    if model.motion == MOTION_3R3T:
        dynamics_terms_into(model, R, tw, M, acc)
    else:
        closed_dynamics_into(model.motion, model.mass, model.com, model.inertia, model.gravity, R, tw, M, acc)
    for j in range(m):
        acc[j] = w6[idx[j]] + wext[j] - acc[j]
    chol_solve(M, acc)
    if model.motion == MOTION_3R3T:
        dy[0], dy[1], dy[2] = tw[0], tw[1], tw[2]
        w0, w1, w2 = tw[3], tw[4], tw[5]
        qw, qx, qy, qz = y[3], y[4], y[5], y[6]
        dy[3] = 0.5 * (-w0 * qx - w1 * qy - w2 * qz)
        dy[4] = 0.5 * (w0 * qw + w1 * qz - w2 * qy)
        dy[5] = 0.5 * (-w0 * qz + w1 * qw + w2 * qx)
        dy[6] = 0.5 * (w0 * qy - w1 * qx + w2 * qw)
        for j in range(6):
            dy[7 + j] = acc[j]
    else:
        for j in range(m):
            dy[j] = y[m + j]
            dy[m + j] = acc[j]


@njit(cache=True)
def rk4_integrate(model, mode, command, wext_stages, y0, h):
    """Classical RK4 from ``y0`` over ``wext_stages.shape[0]`` steps of ``h`` s.

    ``wext_stages`` (steps, 3, m): the external wrench at each step's start, midpoint and
    end.  3R3T quaternions are renormalised after each step.  Returns the final state;
    it stops at the first step whose state is not finite (the caller reports it).
    """
    y = y0.copy()
    nY = y.shape[0]
    k1 = np.empty(nY)
    k2 = np.empty(nY)
    k3 = np.empty(nY)
    k4 = np.empty(nY)
    tmp = np.empty(nY)
    p, R, tw, w6, M, acc, r, u, L, tens, rest = plant_work(model)
    for s in range(wext_stages.shape[0]):
        plant_rhs_into(model, mode, command, wext_stages[s, 0], y, k1, p, R, tw, w6, M, acc, tens, rest)
        for j in range(nY):
            tmp[j] = y[j] + 0.5 * h * k1[j]
        plant_rhs_into(model, mode, command, wext_stages[s, 1], tmp, k2, p, R, tw, w6, M, acc, tens, rest)
        for j in range(nY):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        plant_rhs_into(model, mode, command, wext_stages[s, 1], tmp, k3, p, R, tw, w6, M, acc, tens, rest)
        for j in range(nY):
            tmp[j] = y[j] + h * k3[j]
        plant_rhs_into(model, mode, command, wext_stages[s, 2], tmp, k4, p, R, tw, w6, M, acc, tens, rest)
        finite = True
        for j in range(nY):
            y[j] += (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not np.isfinite(y[j]):
                finite = False
        if model.motion == MOTION_3R3T:
            nq = np.sqrt(y[3] ** 2 + y[4] ** 2 + y[5] ** 2 + y[6] ** 2)
            for j in range(3, 7):
                y[j] /= nq
        if not finite:
            break
    return y


@njit(cache=True)
def com_wrench(motion, idx, com, qpos, w):
    """A wrench about the reference point, (m,) in robot coordinates, as MuJoCo's
    ``xfrc_applied`` (6,): the same force and the moment about the centre of mass,
    ``tau_c = tau_p - r_c x F`` with ``r_c = R c`` (``qpos`` in MuJoCo's layout).

    Takes the three fields of the :class:`~cdpr._model.RobotModel` it needs (``motion``,
    ``idx``, ``com``), not the model: it is called from Python at every MuJoCo step, where
    passing the whole model costs more than the computation."""
    R = np.eye(3)
    if motion == MOTION_1R2T:
        c, s = np.cos(qpos[2]), np.sin(qpos[2])
        R[0, 0], R[0, 1], R[1, 0], R[1, 1] = c, -s, s, c
    elif motion == MOTION_3R3T:
        quat_rotation_into(qpos[3], qpos[4], qpos[5], qpos[6], R)
    rc = mat3vec(R, com)
    out = np.zeros(6)
    for j in range(idx.shape[0]):
        out[idx[j]] = w[j]
    F = out[:3].copy()
    out[3] -= rc[1] * F[2] - rc[2] * F[1]
    out[4] -= rc[2] * F[0] - rc[0] * F[2]
    out[5] -= rc[0] * F[1] - rc[1] * F[0]
    return out


@njit(cache=True)
def state_coords(motion, y):
    """Array-form pose (m,) and twist (m,) of a plant state (3R3T: rotation vector; the
    winches' states of torque mode, after the platform's, are not part of them)."""
    if motion == MOTION_3R3T:
        p, R, tw = state_frame(motion, y)
        x = np.empty(6)
        copy_segment(x, 0, y[:3])
        copy_segment(x, 3, rotation_log(R))
        return x, y[7:13].copy()
    m = platform_size(motion) // 2
    return y[:m].copy(), y[m:2 * m].copy()


@njit(cache=True)
def command_fault(values, lo, hi, tol, zero_ok, start):
    """The first entry ``i >= start`` of a command's values (n,) a plant must not apply:
    ``(code, i)``, code 0 (none, i = -1), 1 (not finite), 2 (outside ``[lo_i, hi_i]`` by more
    than ``tol max(1, |limit|)``).  ``zero_ok``: an exact 0 is accepted too (a winch off)."""
    for i in range(start, values.shape[0]):
        v = values[i]
        if not np.isfinite(v):
            return 1, i
        if zero_ok and v == 0.0:
            continue
        if v < lo[i] - tol * max(1.0, abs(lo[i])) or v > hi[i] + tol * max(1.0, abs(hi[i])):
            return 2, i
    return 0, -1


@njit(cache=True)
def mujoco_state_fault(qpos, qvel, lengths):
    """After MuJoCo steps: (state finite, index of the longest tendon, its length m)."""
    finite = True
    for v in qpos:
        if not np.isfinite(v):
            finite = False
    for v in qvel:
        if not np.isfinite(v):
            finite = False
    i_max, longest = -1, -np.inf
    for i in range(lengths.shape[0]):
        if lengths[i] > longest or not np.isfinite(lengths[i]):
            i_max, longest = i, lengths[i]
            if not np.isfinite(longest):
                break
    return finite, i_max, longest


@njit(cache=True)
def mujoco_reel_forces_into(numeric, torques, qvel, qfrc_passive):
    """The MuJoCo plant's torque winches (docs/winches.md): add to ``qfrc_passive`` the
    generalised force ``(G / r) (tau_m(tau_cmd, omega) - tau_c tanh(omega / omega_s))`` on
    each reel (slide joint, ``omega = (G / r) q'``, ``q'`` in ``qvel``; the torque command
    ``tau_cmd`` N m in ``torques``), as :func:`cdpr.winches.motor_torque` and
    :func:`cdpr.winches.coulomb_speed` give them.  ``numeric``: the model's ``cdpr_winches``
    numeric ``[mark, n, first reel dof, n x (r, G, J, b, tau_c, tau_max, omega_max, counts)]``."""
    n, first = int(numeric[1]), int(numeric[2])
    for i in range(n):
        row = 3 + 8 * i
        r, G, tc, tmax, wmax = numeric[row], numeric[row + 1], numeric[row + 4], numeric[row + 5], numeric[row + 6]
        ratio = G / r
        omega = ratio * qvel[first + i]
        band = SPEED_BAND_FRACTION * wmax
        hi = tmax * min(max((wmax - omega) / band, -1.0), 1.0)
        lo = -tmax * min(max((wmax + omega) / band, -1.0), 1.0)
        tau = min(max(torques[i], lo), hi) - tc * np.tanh(omega / (COULOMB_SPEED_FRACTION * wmax))
        qfrc_passive[first + i] += ratio * tau
