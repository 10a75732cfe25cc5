"""Compiled elastic catenary (Irvine, *Cable Structures*, 1981): end-point relations, their
derivatives (the flexibility matrix), the Newton solve for the end forces, the inverse solve
for the unstrained length, and a robot's sagging cables at a pose (docs/sag.md).

One cable, in its vertical plane, from the platform's attachment point B (Lagrangian
coordinate s = 0) to the anchor A (s = L0), unstrained length L0 (m), weight w (N per
unstrained metre), axial rigidity EA (N).  ``H >= 0`` (N) is the horizontal and ``V`` (N)
the vertical (positive up) component of the force the cable exerts on the platform at B,
horizontal toward A; the anchor pulls the cable with ``(H, V + W)``, ``W = w L0``.  With
``T_B = sqrt(H^2 + V^2)`` and ``T_A = sqrt(H^2 + (V + W)^2)`` (the tensions at B and A):

    lh = H L0 / EA + (H / w) (asinh((V + W) / H) - asinh(V / H))      horizontal span B -> A
    h  = (V L0 + W L0 / 2) / EA + (T_A - T_B) / w                       rise of A above B

Evaluated in forms that stay exact as w -> 0 (the straight elastic cable) and as H -> 0 (a
vertical cable); see :func:`catenary_ends`.  :mod:`cdpr.catenary` is the Python face.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._model import MOTION_1R2T, MOTION_2T

#: solve outcomes (``cdpr.catenary.SOLVE_STATUS`` names them)
CAT_OK = 0          #: converged
CAT_SLACK = 1       #: weightless cable (w = 0) shorter than its unstrained length: no force
CAT_NO_CONVERGE = 2  #: Newton stopped without meeting the tolerance
CAT_BELOW_MIN = 3    #: inverse solve: the tension asked for at B is below the least any L0 gives
CAT_BAD_INPUT = 4    #: L0 <= 0, EA <= 0, w < 0 or a value not finite

#: relative tolerance of the Newton solves on the end-point residual (of the span scale)
CAT_TOL = 1e-12
_MAXIT = 100


@njit(cache=True)
def asinhc(y):
    """``asinh(y) / y`` for y >= 0 (1 at 0), accurate for small y."""
    if y < 1e-4:
        y2 = y * y
        return 1.0 - y2 / 6.0 + 3.0 * y2 * y2 / 40.0
    return np.arcsinh(y) / y


@njit(cache=True)
def catenary_ends(H, V, L0, w, EA):
    """End-point relations and derivatives of the elastic catenary at end forces (H, V).

    Returns ``(lh, h, F11, F12, F22, lh_L0, h_L0)``: the horizontal span and the rise (m)
    (module docstring), the flexibility matrix ``F = d(lh, h)/d(H, V)`` (m/N, symmetric)
    and ``d(lh, h)/dL0`` at fixed (H, V).  With ``D = T_B - V (2V + W)/(T_A + T_B)`` (exact
    forms below; ``D = H^2 / T`` for w = 0) and ``q = D / H^2``, ``y = W q``:

        lh  = H L0 / EA + H L0 q asinhc(y)            ((H/w) asinh(y) for y not small)
        h   = (V L0 + W L0 / 2) / EA + L0 (2V + W) / (T_A + T_B)
        F11 = L0 / EA + L0 q asinhc(y) - L0 D / (T_A T_B)
        F12 = -H L0 (2V + W) / ((T_A + T_B) T_A T_B)
        F22 = L0 / EA + L0 D / (T_A T_B)
        lh_L0 = H (1/EA + 1/T_A),   h_L0 = (V + W)(1/EA + 1/T_A)

    H = 0 (a vertical cable) gives lh = 0 and F12 = 0; F11 is then infinite where the cable
    hangs in a loop below B (V < 0 < V + W: no lateral stiffness).
    """
    W = w * L0
    VW = V + W
    TB = np.sqrt(H * H + V * V)
    TA = np.sqrt(H * H + VW * VW)
    S = TA + TB
    H2 = H * H
    if V * VW >= 0.0:
        den = TA * TB + V * VW
        q = ((H2 + V * V + VW * VW) / den + 1.0) / S
        D = H2 * q
    else:
        D = (TA * TB - V * VW + H2) / S
        q = D / H2 if H2 > 0.0 else np.inf
    y = W * q
    if H == 0.0:
        lh_cat = 0.0
    elif y > 1e-3:
        lh_cat = H / w * np.arcsinh(y)
    else:
        lh_cat = H * L0 * q * asinhc(y)
    if y > 1e-3:
        f11_cat = np.arcsinh(y) / w
    else:
        f11_cat = L0 * q * asinhc(y)
    e = L0 / EA
    lh = H * e + lh_cat
    h = (V * L0 + 0.5 * W * L0) / EA + L0 * (2.0 * V + W) / S
    TT = TA * TB
    F11 = e + f11_cat - L0 * D / TT
    F12 = -H * L0 * (2.0 * V + W) / (S * TT)
    F22 = e + L0 * D / TT
    lh_L0 = H * (1.0 / EA + 1.0 / TA)
    h_L0 = VW * (1.0 / EA + 1.0 / TA)
    return lh, h, F11, F12, F22, lh_L0, h_L0


@njit(cache=True)
def straight_forces(lh, h, L0, EA):
    """The weightless elastic cable: ``(H, V, taut)``, ``T = EA (c - L0) / L0`` along the
    chord when taut, no force when slack (c <= L0)."""
    c = np.sqrt(lh * lh + h * h)
    if c <= L0 or c == 0.0:
        return 0.0, 0.0, False
    T = EA * (c - L0) / L0
    return T * lh / c, T * h / c, True


@njit(cache=True)
def vertical_forces(h, L0, w, EA):
    """The vertical cable (no horizontal span): V from the piecewise-linear
    ``h(V) = (V L0 + W L0/2)/EA + (|V + W| - |V|)/w`` (increasing in V; exact), H = 0.
    ``V >= 0``: taut along its whole length; ``-W < V < 0``: a loop hangs below B (the cable
    goes down from B and back up to A); ``V <= -W``: A below B and the cable taut downward."""
    W = w * L0
    base = 0.5 * W * L0 / EA
    V = (h - L0 - base) * EA / L0
    if V >= 0.0:
        return V
    if W > 0.0:
        V = (h - L0 - base) / (L0 / EA + 2.0 / w)
        if V >= -W:
            return V
    return (h + L0 - base) * EA / L0


@njit(cache=True)
def _guess(lh, h, L0, w, EA):
    """A cold initial guess (H, V): the best (smallest end-point residual) of the straight
    elastic cable with half its weight at B, Peyrot & Goulois's (1979) inextensible guess and,
    for a nearly vertical cable (span below 5 % of the chord), the vertical cable's V with H
    from its lateral flexibility (``H = lh / F11``)."""
    W = w * L0
    c = np.sqrt(lh * lh + h * h)
    # Peyrot & Goulois: lambda from the inextensible sag, 0.2 when taut
    if L0 * L0 > c * c:
        lam = np.sqrt(3.0 * ((L0 * L0 - h * h) / (lh * lh) - 1.0))
    else:
        lam = 0.2
    lam = max(lam, 1e-6)
    H1 = w * lh / (2.0 * lam)
    V1 = 0.5 * w * (h / np.tanh(lam) - L0)
    best_H, best_V = H1, V1
    if H1 > 0.0 and np.isfinite(H1) and np.isfinite(V1):
        a, b, _, _, _, _, _ = catenary_ends(H1, V1, L0, w, EA)
        best = (a - lh) ** 2 + (b - h) ** 2
    else:
        best = np.inf
    if c > L0:
        T = EA * (c - L0) / L0
        H2 = T * lh / c
        V2 = T * h / c - 0.5 * W
        if H2 > 0.0:
            a, b, _, _, _, _, _ = catenary_ends(H2, V2, L0, w, EA)
            r = (a - lh) ** 2 + (b - h) ** 2
            if not (r >= best):
                best, best_H, best_V = r, H2, V2
    if lh < 0.05 * c:  # nearly vertical: the vertical cable's V, H from its lateral flexibility
        V3 = vertical_forces(h, L0, w, EA)
        _, _, F11v, _, _, _, _ = catenary_ends(0.0, V3, L0, w, EA)
        H3 = lh / F11v if np.isfinite(F11v) and F11v > 0.0 else lh * w
        if H3 > 0.0 and np.isfinite(V3):
            a, b, _, _, _, _, _ = catenary_ends(H3, V3, L0, w, EA)
            r = (a - lh) ** 2 + (b - h) ** 2
            if not (r >= best):
                best, best_H, best_V = r, H3, V3
    if not (best_H > 0.0 and np.isfinite(best_H) and np.isfinite(best_V)):
        best_H, best_V = max(W, EA * 1e-9, 1e-9), -0.5 * W
    return best_H, best_V


@njit(cache=True)
def solve_catenary(lh, h, L0, w, EA, H0, V0):
    """End forces (H, V) of the elastic catenary with span ``lh`` >= 0 and rise ``h`` (m),
    unstrained length ``L0`` (m), weight ``w`` (N/m), ``EA`` (N).

    Newton on ``(lh(H, V) - lh, h(H, V) - h) = 0`` with the flexibility matrix, a backtracking
    line search on the residual and H kept positive, from ``(H0, V0)`` when ``H0 > 0`` and
    finite (a warm start) else from :func:`_guess`; restarted once from the cold guess if the
    warm start does not converge.  ``lh`` at most 1e-12 of the span scale: the exact
    vertical cable (:func:`vertical_forces`).  ``w = 0``: the straight elastic cable, slack
    when the chord is not longer than L0.  Returns ``(H, V, status, iterations)``, status a
    ``CAT_*`` code; every w > 0 has a solution (no slack: a long cable hangs with its
    catenary force, lying on nothing).
    """
    if not (L0 > 0.0 and EA > 0.0 and w >= 0.0 and np.isfinite(L0) and np.isfinite(EA) and np.isfinite(w)
            and np.isfinite(lh) and np.isfinite(h) and lh >= 0.0):
        return np.nan, np.nan, CAT_BAD_INPUT, 0
    scale = max(lh + abs(h), L0)
    if w == 0.0:
        H, V, taut = straight_forces(lh, h, L0, EA)
        return H, V, CAT_OK if taut else CAT_SLACK, 0
    if lh <= 1e-12 * scale:
        return 0.0, vertical_forces(h, L0, w, EA), CAT_OK, 0
    tol = CAT_TOL * scale
    total = 0
    for attempt in range(2):
        if attempt == 0 and H0 > 0.0 and np.isfinite(H0) and np.isfinite(V0):
            H, V = H0, V0
        else:
            if attempt == 1 and not (H0 > 0.0 and np.isfinite(H0) and np.isfinite(V0)):
                break
            H, V = _guess(lh, h, L0, w, EA)
        a, b, F11, F12, F22, _, _ = catenary_ends(H, V, L0, w, EA)
        r1, r2 = a - lh, b - h
        res = np.sqrt(r1 * r1 + r2 * r2)
        polished = False
        for it in range(_MAXIT):
            total += 1
            if res <= tol:
                if polished or res <= 1e-4 * tol:
                    return H, V, CAT_OK, total
                polished = True  # one more Newton step, kept where it lowers the residual
            det = F11 * F22 - F12 * F12
            if not (det > 0.0) or not np.isfinite(det):
                break
            dH = -(F22 * r1 - F12 * r2) / det
            dV = -(-F12 * r1 + F11 * r2) / det
            step = 1.0
            if H + dH <= 0.0:  # keep H positive: at most a tenfold decrease
                step = 0.9 * H / (-dH)
            accepted = False
            for _ in range(1 if polished else 60):
                Hn, Vn = H + step * dH, V + step * dV
                an, bn, G11, G12, G22, _, _ = catenary_ends(Hn, Vn, L0, w, EA)
                s1, s2 = an - lh, bn - h
                rn = np.sqrt(s1 * s1 + s2 * s2)
                if rn < res or (rn <= tol and not polished):
                    H, V, r1, r2, res = Hn, Vn, s1, s2, rn
                    F11, F12, F22 = G11, G12, G22
                    accepted = True
                    break
                step *= 0.5
            if not accepted:
                if polished:
                    return H, V, CAT_OK, total
                break
        if res <= tol:
            return H, V, CAT_OK, total
    # Newton failed (an end at nearly zero tension, where T_A or T_B has its kink): the nested
    # monotone solve, then Newton's polish from there
    H, V, ok, n_eval = _solve_nested(lh, h, L0, w, EA)
    total += n_eval
    if ok:
        a, b, F11, F12, F22, _, _ = catenary_ends(H, V, L0, w, EA)
        r1, r2 = a - lh, b - h
        res = np.sqrt(r1 * r1 + r2 * r2)
        det = F11 * F22 - F12 * F12
        if det > 0.0 and np.isfinite(det):
            Hn = H - (F22 * r1 - F12 * r2) / det
            Vn = V - (-F12 * r1 + F11 * r2) / det
            if Hn > 0.0:
                an, bn, _, _, _, _, _ = catenary_ends(Hn, Vn, L0, w, EA)
                if np.sqrt((an - lh) ** 2 + (bn - h) ** 2) < res:
                    H, V = Hn, Vn
                    res = np.sqrt((an - lh) ** 2 + (bn - h) ** 2)
        if res <= tol:
            return H, V, CAT_OK, total
    return np.nan, np.nan, CAT_NO_CONVERGE, total


@njit(cache=True)
def _rise_root(H, h, L0, w, EA):
    """V with ``h(H, V) = h`` at fixed H (h strictly increasing in V, ``dh/dV = F22 > 0``):
    bracket by doubling, then bisection to the last bit.  Returns (V, evaluations)."""
    W = w * L0
    s = max(W, 1e-12 * EA, 1e-300)
    lo, hi = -W - s, s
    n = 0
    for _ in range(2100):
        n += 1
        if catenary_ends(H, lo, L0, w, EA)[1] <= h:
            break
        lo = -W - 2.0 * (-W - lo) - s
    for _ in range(2100):
        n += 1
        if catenary_ends(H, hi, L0, w, EA)[1] >= h:
            break
        hi = 2.0 * hi + s
    for _ in range(2200):
        mid = 0.5 * (lo + hi)
        if not (lo < mid < hi):
            break
        n += 1
        if catenary_ends(H, mid, L0, w, EA)[1] < h:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi), n


@njit(cache=True)
def _solve_nested(lh, h, L0, w, EA):
    """The end forces by two nested monotone bisections, globally convergent: the rise fixes V
    at each H (:func:`_rise_root`), and along that curve the span ``lh(H, V(H))`` increases
    with H (its slope is ``det F / F22 > 0``) from 0 at H = 0.  Bisection on log H.  Returns
    (H, V, ok, evaluations)."""
    n = 0
    W = w * L0
    Hhi = max(W, 1e-12 * EA, 1e-300)
    V, k = _rise_root(Hhi, h, L0, w, EA)
    n += k
    for _ in range(2100):
        if catenary_ends(Hhi, V, L0, w, EA)[0] >= lh:
            break
        Hhi *= 2.0
        V, k = _rise_root(Hhi, h, L0, w, EA)
        n += k
    Hlo = Hhi
    for _ in range(2100):
        Hlo *= 0.5
        V, k = _rise_root(Hlo, h, L0, w, EA)
        n += k
        if catenary_ends(Hlo, V, L0, w, EA)[0] < lh:
            break
    if not (catenary_ends(Hhi, _rise_root(Hhi, h, L0, w, EA)[0], L0, w, EA)[0] >= lh > 0.0):
        return np.nan, np.nan, False, n
    for _ in range(200):
        mid = np.sqrt(Hlo * Hhi)
        if not (Hlo < mid < Hhi):
            break
        V, k = _rise_root(mid, h, L0, w, EA)
        n += k
        if catenary_ends(mid, V, L0, w, EA)[0] < lh:
            Hlo = mid
        else:
            Hhi = mid
    H = np.sqrt(Hlo * Hhi)
    V, k = _rise_root(H, h, L0, w, EA)
    return H, V, True, n + k


@njit(cache=True)
def _tension_and_slope(lh, h, L0, w, EA, H0, V0):
    """``(T_B, dT_B/dL0, H, V, status)`` at fixed geometry: T_B the tension at B for the
    unstrained length L0 and its derivative ``(H dH + V dV)/T_B`` with
    ``(dH, dV) = -F^{-1} d(lh, h)/dL0``."""
    H, V, st, _ = solve_catenary(lh, h, L0, w, EA, H0, V0)
    if st != CAT_OK:
        return np.nan, np.nan, H, V, st
    TB = np.sqrt(H * H + V * V)
    if H == 0.0:  # vertical: h(V) piecewise linear, dV/dL0 = -(dh/dL0) / (dh/dV)
        W = w * L0
        if V >= 0.0 or V <= -W:
            dh_dV = L0 / EA
        else:
            dh_dV = L0 / EA + 2.0 / w
        sgn = 1.0 if V + W >= 0.0 else -1.0
        sv = 1.0 if V >= 0.0 else -1.0
        dh_dL0 = (V + w * L0) / EA + sgn  # d/dL0 of (V L0 + w L0^2/2)/EA + (|V+W| - |V|)/w
        dV = -dh_dL0 / dh_dV
        return TB, sv * dV, H, V, CAT_OK
    _, _, F11, F12, F22, a, b = catenary_ends(H, V, L0, w, EA)
    det = F11 * F22 - F12 * F12
    dH = -(F22 * a - F12 * b) / det
    dV = -(-F12 * a + F11 * b) / det
    return TB, (H * dH + V * dV) / TB, H, V, CAT_OK


@njit(cache=True)
def solve_unstrained_length(lh, h, t, w, EA):
    """The unstrained length L0 (m) whose cable pulls on B with tension ``t`` (N) at span
    ``lh`` and rise ``h``: ``(L0, H, V, status, t_min)``.

    The taut branch (the shortest L0; T_B decreases as L0 grows there), from the straight
    cable's ``c / (1 + t/EA)``: safeguarded Newton on ``T_B(L0) - t`` (bisection within a
    bracket once one is found).  A tension below the least T_B any L0 gives (found by
    bisection on the sign of ``dT_B/dL0``) is ``CAT_BELOW_MIN`` with that least tension in
    ``t_min`` (NaN otherwise)."""
    c = np.sqrt(lh * lh + h * h)
    if not (t >= 0.0 and np.isfinite(t) and EA > 0.0 and w >= 0.0 and c > 0.0 and np.isfinite(c)):
        return np.nan, np.nan, np.nan, CAT_BAD_INPUT, np.nan
    if w == 0.0:
        L0 = c / (1.0 + t / EA)
        T = t
        return L0, T * lh / c, T * h / c, CAT_OK, np.nan
    scale = max(t, w * c, 1e-12)
    tol = 1e-12 * scale
    L = c / (1.0 + t / EA)
    TB, d, H, V, st = _tension_and_slope(lh, h, L, w, EA, -1.0, 0.0)
    # a point on the taut branch with T_B > t
    k = 0
    while (st != CAT_OK or not (TB > t) or not (d < 0.0)) and k < 200:
        L *= 0.9
        TB, d, H, V, st = _tension_and_slope(lh, h, L, w, EA, H, V)
        k += 1
    if st != CAT_OK or not (TB > t and d < 0.0):
        return np.nan, np.nan, np.nan, CAT_NO_CONVERGE, np.nan
    lo, H_lo, V_lo = L, H, V
    hi = np.inf
    for it in range(_MAXIT):
        if np.isfinite(hi):
            Ln = L - (TB - t) / d if d < 0.0 else 0.5 * (lo + hi)
            if not (lo < Ln < hi):
                Ln = 0.5 * (lo + hi)
        else:
            Ln = L - (TB - t) / d
            if not (Ln > lo):
                Ln = 2.0 * lo
        TBn, dn, Hn, Vn, st = _tension_and_slope(lh, h, Ln, w, EA, H, V)
        if st != CAT_OK:
            return np.nan, np.nan, np.nan, CAT_NO_CONVERGE, np.nan
        # the tension to 1e-12, or to what a few roundings of L0 and of the (polished) geometry
        # change it by
        if abs(TBn - t) <= max(tol, abs(dn) * 16e-16 * max(lh + abs(h), Ln)):
            return Ln, Hn, Vn, CAT_OK, np.nan
        if Ln == L and abs(TBn - t) <= 1e-9 * scale:  # no further progress in double precision
            return Ln, Hn, Vn, CAT_OK, np.nan
        if TBn < t:
            hi = Ln
        elif dn < 0.0:
            lo, H_lo, V_lo = Ln, Hn, Vn
        else:
            # T_B > t past its minimum: find the minimum in [lo, Ln] by the sign of the slope
            a, b = lo, Ln
            Ha, Va = H_lo, V_lo
            for _ in range(200):
                mid = 0.5 * (a + b)
                Tm, dm, Hm, Vm, st = _tension_and_slope(lh, h, mid, w, EA, Ha, Va)
                if st != CAT_OK:
                    return np.nan, np.nan, np.nan, CAT_NO_CONVERGE, np.nan
                if Tm < t:
                    break
                if dm < 0.0:
                    a, Ha, Va = mid, Hm, Vm
                else:
                    b = mid
                if b - a <= 1e-15 * b:
                    break
            if Tm >= t:
                return np.nan, np.nan, np.nan, CAT_BELOW_MIN, Tm
            hi = mid
            TBn, dn, Hn, Vn = Tm, dm, Hm, Vm
            Ln = mid
        L, TB, d, H, V = Ln, TBn, dn, Hn, Vn
        if np.isfinite(hi) and hi - lo <= 1e-15 * hi:
            return L, H, V, CAT_OK, np.nan
    return np.nan, np.nan, np.nan, CAT_NO_CONVERGE, np.nan


# --- a robot's sagging cables at a pose -------------------------------------------------

@njit(cache=True)
def up_direction(model):
    """(3,) unit vector against gravity; without gravity, +y (planar) or +z (spatial): a
    weightless cable is straight, so any plane through its chord serves."""
    g = model.gravity
    n = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    up = np.zeros(3)
    if n > 0.0:
        up[0], up[1], up[2] = -g[0] / n, -g[1] / n, -g[2] / n
    elif model.motion == MOTION_2T or model.motion == MOTION_1R2T:
        up[1] = 1.0
    else:
        up[2] = 1.0
    return up


@njit(cache=True)
def cable_plane(A, B, up):
    """``(lh, h, e_h)`` of the cable from B to A: the horizontal span (m), the rise of A
    above B (m) and the horizontal unit vector from B toward A (zero when lh = 0)."""
    d0, d1, d2 = A[0] - B[0], A[1] - B[1], A[2] - B[2]
    h = d0 * up[0] + d1 * up[1] + d2 * up[2]
    e = np.empty(3)
    e[0], e[1], e[2] = d0 - h * up[0], d1 - h * up[1], d2 - h * up[2]
    lh = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    if lh > 0.0:
        e /= lh
    else:
        e[:] = 0.0
    return lh, h, e


@njit(cache=True)
def sag_cable_into(model, i, B, L0, up, HV, F, C, dF):
    """Cable i as an elastic catenary from its attachment point B (3,) (base frame) to its
    anchor, unstrained length L0 (m): writes the force on the platform into ``F`` (3,) N,
    ``C`` (3, 3) N/m with ``dF/dB = -C`` (at fixed L0), ``dF`` (3,) N/m the force's
    derivative in L0 at fixed B (``E d(H, V)/dL0``, ``d(H, V)/dL0 = -G d(lh, h)/dL0``), and
    the end forces into ``HV`` (2,) (read first as the warm start).  Returns the ``CAT_*``
    status.

    ``C = E G E^T + (H / lh) Q``: G the inverse flexibility in the plane ``E = [e_h, up]``
    and ``Q = I - e_h e_h^T - up up^T`` the plane's rotation about the vertical through A
    (the out-of-plane stiffness of the horizontal force).  A vertical cable (lh = 0) has the
    lateral stiffness ``1 / F11`` in every horizontal direction (the limit of ``H / lh``)."""
    A = model.anchors[i]
    lh, h, e = cable_plane(A, B, up)
    w = model.cable_weights[i]
    EA = model.cable_ea[i]
    H, V, st, _ = solve_catenary(lh, h, L0, w, EA, HV[0], HV[1])
    F[:] = 0.0
    C[:, :] = 0.0
    dF[:] = 0.0
    if st == CAT_SLACK:
        HV[0], HV[1] = 0.0, 0.0
        return st
    if st != CAT_OK:
        HV[0], HV[1] = np.nan, np.nan
        F[:] = np.nan
        C[:, :] = np.nan
        dF[:] = np.nan
        return st
    HV[0], HV[1] = H, V
    for a in range(3):
        F[a] = H * e[a] + V * up[a]
    if w == 0.0:  # straight: C = k u u^T + (T / c)(I - u u^T), the elastic law's
        c = np.sqrt(lh * lh + h * h)
        T = np.sqrt(H * H + V * V)
        k = EA / L0
        for a in range(3):
            ua = (lh * e[a] + h * up[a]) / c
            for b in range(3):
                ub = (lh * e[b] + h * up[b]) / c
                C[a, b] = (k - T / c) * ua * ub + (T / c) * (1.0 if a == b else 0.0)
            dF[a] = -EA * c / (L0 * L0) * ua  # dT/dL0 along u
        return st
    _, _, F11, F12, F22, lh_L0, h_L0 = catenary_ends(H, V, L0, w, EA)
    if lh == 0.0:
        lat = 1.0 / F11 if np.isfinite(F11) and F11 > 0.0 else 0.0
        W = w * L0
        dh_dV = L0 / EA if (V >= 0.0 or V <= -W) else L0 / EA + 2.0 / w
        dV = -((V + W) / EA + (1.0 if V + W >= 0.0 else -1.0)) / dh_dV
        for a in range(3):
            dF[a] = dV * up[a]
            for b in range(3):
                C[a, b] = lat * ((1.0 if a == b else 0.0) - up[a] * up[b]) + up[a] * up[b] / F22
        return st
    det = F11 * F22 - F12 * F12
    G11, G12, G22 = F22 / det, -F12 / det, F11 / det
    dH = -(G11 * lh_L0 + G12 * h_L0)
    dV = -(G12 * lh_L0 + G22 * h_L0)
    for a in range(3):
        dF[a] = dH * e[a] + dV * up[a]
    lat = H / lh
    for a in range(3):
        for b in range(3):
            C[a, b] = (G11 * e[a] * e[b] + G12 * (e[a] * up[b] + up[a] * e[b]) + G22 * up[a] * up[b]
                       + lat * ((1.0 if a == b else 0.0) - e[a] * e[b] - up[a] * up[b]))
    return st


@njit(cache=True)
def sag_wrench_stiffness(model, p, R, L0, HV, F, dF, w6, K6, with_stiffness):
    """The sagging cables' (``model.sag``) part of the wrench and stiffness at the frame
    (p (3,), R (3, 3)): forces ``F`` (n, 3) N written for those cables (others untouched),
    their wrench added into ``w6`` (6,) ``(f, m about p)``, and with ``with_stiffness``
    their ``K = -dw/dX`` added into ``K6`` (6, 6) (spatial coordinates ``(dp, dtheta)``), and
    each force's derivative in its unstrained length into ``dF`` (n, 3) N/m:

        K_ff = C,  K_ft = -C [r]x,  K_tf = [r]x C,  K_tt = -[F]x [r]x - [r]x C [r]x

    with ``r = R b_i`` and ``C`` of :func:`sag_cable_into`.  ``HV`` (n, 2): warm start in,
    end forces out.  Returns the worst ``CAT_*`` status (CAT_SLACK is not an error)."""
    n = model.anchors.shape[0]
    up = up_direction(model)
    B = np.empty(3)
    r = np.empty(3)
    C = np.empty((3, 3))
    Fi = np.empty(3)
    dFi = np.empty(3)
    worst = CAT_OK
    for i in range(n):
        if not model.sag[i]:
            continue
        for a in range(3):
            r[a] = R[a, 0] * model.attachments[i, 0] + R[a, 1] * model.attachments[i, 1] \
                + R[a, 2] * model.attachments[i, 2]
            B[a] = p[a] + r[a]
        st = sag_cable_into(model, i, B, L0[i], up, HV[i], Fi, C, dFi)
        if st != CAT_OK and st != CAT_SLACK:
            worst = st
        for a in range(3):
            F[i, a] = Fi[a]
            dF[i, a] = dFi[a]
            w6[a] += Fi[a]
        w6[3] += r[1] * Fi[2] - r[2] * Fi[1]
        w6[4] += r[2] * Fi[0] - r[0] * Fi[2]
        w6[5] += r[0] * Fi[1] - r[1] * Fi[0]
        if not with_stiffness:
            continue
        Sr = np.zeros((3, 3))
        Sr[0, 1], Sr[0, 2], Sr[1, 0], Sr[1, 2], Sr[2, 0], Sr[2, 1] = -r[2], r[1], r[2], -r[0], -r[1], r[0]
        SF = np.zeros((3, 3))
        SF[0, 1], SF[0, 2], SF[1, 0], SF[1, 2], SF[2, 0], SF[2, 1] = -Fi[2], Fi[1], Fi[2], -Fi[0], -Fi[1], Fi[0]
        CSr = C @ Sr
        SrC = Sr @ C
        SrCSr = Sr @ CSr
        SFSr = SF @ Sr
        for a in range(3):
            for b in range(3):
                K6[a, b] += C[a, b]
                K6[a, 3 + b] += -CSr[a, b]
                K6[3 + a, b] += SrC[a, b]
                K6[3 + a, 3 + b] += -SFSr[a, b] - SrCSr[a, b]
    return worst
