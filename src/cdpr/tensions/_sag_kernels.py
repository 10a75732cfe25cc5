"""Compiled pieces of the tension methods with sagging cables (docs/sag.md, "Tension
distribution with sag"), built on the elastic catenary of :mod:`cdpr._catenary_kernels`
(whose kernels are called, never copied).

At a fixed pose, a sagging cable's force on the platform depends on its own tension
magnitude t only (its unstrained length L0(t) is the taut-branch catenary length that
pulls with t): ``f_i(t_i) = H e_h + V up``.  These kernels give, per cable, ``L0(t)``,
``f(t)`` and ``df/dt`` (analytic, from the flexibility matrix: along the one-parameter
family of catenaries through the fixed end points, ``d(H, V)/dL0 = -F^{-1} d(lh, h)/dL0``
and ``dT/dL0 = (H dH + V dV)/T``, so ``d(H, V)/dt = (d(H, V)/dL0) / (dT/dL0)``), the least
tension a cable's weight allows there, and the tension below which its sag exceeds a given
fraction of its chord.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._catenary_kernels import (
    CAT_BELOW_MIN,
    CAT_OK,
    cable_plane,
    catenary_ends,
    solve_unstrained_length,
    up_direction,
)


@njit(cache=True)
def _attachment(model, p, R, i):
    B = np.empty(3)
    r = np.empty(3)
    for a in range(3):
        r[a] = R[a, 0] * model.attachments[i, 0] + R[a, 1] * model.attachments[i, 1] \
            + R[a, 2] * model.attachments[i, 2]
        B[a] = p[a] + r[a]
    return B, r


@njit(cache=True)
def tension_slope(lh, h, L0, w, EA, H, V):
    """``(dH/dt, dV/dt)`` at fixed end points along the catenaries of unstrained length L0
    (end forces (H, V), tension ``t = sqrt(H^2 + V^2)`` at B).  A weightless cable (w = 0)
    or a vertical one (H = 0): the force keeps its direction, ``d(H, V)/dt = (H, V)/t``.
    NaN where ``dT/dL0`` vanishes (the least tension: no taut-branch derivative)."""
    T = np.sqrt(H * H + V * V)
    if w == 0.0 or H == 0.0:
        if T > 0.0:
            return H / T, V / T
        c = np.sqrt(lh * lh + h * h)
        return lh / c, h / c
    _, _, F11, F12, F22, a, b = catenary_ends(H, V, L0, w, EA)
    det = F11 * F22 - F12 * F12
    dH = -(F22 * a - F12 * b) / det
    dV = -(-F12 * a + F11 * b) / det
    dT = (H * dH + V * dV) / T
    if not (dT < 0.0):
        return np.nan, np.nan
    return dH / dT, dV / dT


@njit(cache=True)
def sag_forces_at_tensions(model, p, R, t, L0, F, dF, M, dM, status, tleast):
    """The sagging cables (``model.sag``) at the frame (p (3,), R (3, 3)) pulling with
    tensions t (n,) N: writes their unstrained lengths ``L0`` (n,) m, forces on the
    platform ``F`` (n, 3) N and ``dF = dF/dt`` (n, 3), the moments ``M = r x F`` and
    ``dM = r x dF`` (n, 3) about p, a ``CAT_*`` status (n,) and, for a tension below the least
    the cable's weight allows there, that least tension in ``tleast`` (n,) (NaN otherwise).
    Straight cables' entries are left untouched."""
    n = model.anchors.shape[0]
    up = up_direction(model)
    for i in range(n):
        if not model.sag[i]:
            continue
        B, r = _attachment(model, p, R, i)
        lh, h, e = cable_plane(model.anchors[i], B, up)
        w = model.cable_weights[i]
        EA = model.cable_ea[i]
        L, H, V, st, tm = solve_unstrained_length(lh, h, t[i], w, EA)
        status[i] = st
        tleast[i] = tm
        if st != CAT_OK:
            L0[i] = np.nan
            F[i, :] = np.nan
            dF[i, :] = np.nan
            M[i, :] = np.nan
            dM[i, :] = np.nan
            continue
        L0[i] = L
        dH, dV = tension_slope(lh, h, L, w, EA, H, V)
        for a in range(3):
            F[i, a] = H * e[a] + V * up[a]
            dF[i, a] = dH * e[a] + dV * up[a]
        M[i, 0] = r[1] * F[i, 2] - r[2] * F[i, 1]
        M[i, 1] = r[2] * F[i, 0] - r[0] * F[i, 2]
        M[i, 2] = r[0] * F[i, 1] - r[1] * F[i, 0]
        dM[i, 0] = r[1] * dF[i, 2] - r[2] * dF[i, 1]
        dM[i, 1] = r[2] * dF[i, 0] - r[0] * dF[i, 2]
        dM[i, 2] = r[0] * dF[i, 1] - r[1] * dF[i, 0]


@njit(cache=True)
def least_tension(lh, h, w, EA):
    """The least tension (N) at B of any catenary of weight w (N/m) and rigidity EA (N)
    through end points with span lh and rise h (m), over all unstrained lengths (the
    minimum of ``T_B(L0)``, found by the inverse solve asked for zero tension); 0 for a
    weightless cable or where some L0 gives no tension at B."""
    if w == 0.0:
        return 0.0
    _, _, _, st, tm = solve_unstrained_length(lh, h, 0.0, w, EA)
    if st == CAT_BELOW_MIN:
        return tm
    return 0.0


@njit(cache=True)
def chord_sag(lh, h, L0, w, EA, H, V):
    """The sag (m) of a catenary (span lh, rise h, unstrained length L0, end forces (H, V)
    at B): the largest distance of the cable from its chord, in its plane.  The cable is
    convex, so that distance is largest where its tangent ``(H, V + w s)`` is parallel to the
    chord: ``s* = (H h / lh - V) / w`` (clipped to [0, L0]).  0 for a vertical or weightless
    cable (it lies on its chord)."""
    if w == 0.0 or lh <= 0.0 or H <= 0.0:
        return 0.0
    s = (H * h / lh - V) / w
    s = min(max(s, 0.0), L0)
    x = H * s / EA + H / w * (np.arcsinh((V + w * s) / H) - np.arcsinh(V / H))
    z = (V * s + 0.5 * w * s * s) / EA + (np.sqrt(H * H + (V + w * s) ** 2) - np.sqrt(H * H + V * V)) / w
    c = np.sqrt(lh * lh + h * h)
    return max((h * x - lh * z) / c, 0.0)


@njit(cache=True)
def sag_at_tension(lh, h, t, w, EA):
    """The chord sag (m, :func:`chord_sag`) of the taut-branch catenary pulling with t (N)
    at B; NaN where no catenary gives t."""
    L, H, V, st, _ = solve_unstrained_length(lh, h, t, w, EA)
    if st != CAT_OK:
        return np.nan
    return chord_sag(lh, h, L, w, EA, H, V)


@njit(cache=True)
def sag_ratio_tension(lh, h, w, EA, ratio, t_low):
    """The least tension t >= ``t_low`` (N) whose catenary sags at most ``ratio`` times its
    chord (the sag decreases as the tension grows on the taut branch): ``t_low`` if it
    already does, else found by bisection to 1e-10 relative (the value returned meets it)."""
    if w == 0.0:
        return t_low
    c = np.sqrt(lh * lh + h * h)
    target = ratio * c
    lo = t_low
    s_lo = sag_at_tension(lh, h, lo, w, EA)
    if s_lo <= target:
        return lo
    hi = max(2.0 * lo, w * c, 1e-9)
    k = 0
    while not (sag_at_tension(lh, h, hi, w, EA) <= target) and k < 200:
        lo = hi
        hi *= 2.0
        k += 1
    for _ in range(200):
        if hi - lo <= 1e-10 * hi:
            break
        mid = 0.5 * (lo + hi)
        if sag_at_tension(lh, h, mid, w, EA) <= target:
            hi = mid
        else:
            lo = mid
    return hi


@njit(cache=True)
def sag_limits(model, p, R, ratio, tleast, tsag):
    """Per sagging cable at the frame (p, R): the least tension its weight allows
    (``tleast`` (n,) N) and, with ``ratio`` > 0, the least tension whose sag is at most
    ``ratio`` times the chord (``tsag`` (n,) N; 0 without).  Straight cables get 0."""
    n = model.anchors.shape[0]
    up = up_direction(model)
    for i in range(n):
        tleast[i] = 0.0
        tsag[i] = 0.0
        if not model.sag[i]:
            continue
        B, _ = _attachment(model, p, R, i)
        lh, h, _ = cable_plane(model.anchors[i], B, up)
        w = model.cable_weights[i]
        EA = model.cable_ea[i]
        tl = least_tension(lh, h, w, EA)
        tleast[i] = tl
        if ratio > 0.0:
            tsag[i] = sag_ratio_tension(lh, h, w, EA, ratio, tl * (1.0 + 1e-9) + 1e-12)
