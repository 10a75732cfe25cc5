"""Compiled pulley geometry at one pose: the swivelling exit pulley of docs/pulleys.md.

The batched NumPy function :func:`cdpr.pulleys.pulley_geometry` is the definition; the
kernel :func:`pulley_geometry_into` computes the same quantities for one pose (every
cable), in 3-D form (planar robots embedded with z = 0, their axes in the plane), with the
same floating-point operations in the same order, and ``tests/test_pulleys.py`` binds the
two.  Loops and scalars only (no array expressions, slices or ``np.linalg``: see
docs/architecture.md, "Compile time").

The status codes and the tolerance live in :mod:`cdpr._model` (re-exported here), so that
the kernels, :mod:`cdpr.pulleys` and the robot's validation share one definition.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._model import PULLEY_INSIDE, PULLEY_OK, PULLEY_ON_AXIS, PULLEY_TOL

__all__ = ["PULLEY_OK", "PULLEY_ON_AXIS", "PULLEY_INSIDE", "PULLEY_TOL", "pulley_cable", "pulley_cable_point",
           "pulley_unit_derivative", "pulley_lengths_into", "pulley_cable_into", "pulley_geometry_into",
           "pulley_exit_point"]


@njit(cache=True)
def pulley_cable(i, anchors, axes, references, radii, offsets, points):
    """What lengths and unit vectors need, for cable i at one pose (scalars only).

    Inputs (3-D form): ``anchors``, ``axes`` (unit), ``references`` (unit, perpendicular to
    the axes), ``points`` (n, 3) m; ``radii``, ``offsets`` (n,) m.  Returns ``(h, rho, e0,
    e1, e2, free, cb, sb, beta, length, u0, u1, u2, code)``: B's coordinates along and away
    from the axis (m), the swivel e, the free length |B - C| (m), cos and sin of the wrap
    angle beta (rad), the cable length (m), the unit vector u toward the pulley and the
    ``PULLEY_*`` code.
    """
    return pulley_cable_point(i, anchors, axes, references, radii, offsets, points[i, 0], points[i, 1],
                              points[i, 2])


@njit(cache=True)
def pulley_cable_point(i, anchors, axes, references, radii, offsets, B0, B1, B2):
    """:func:`pulley_cable` with the attachment point B of cable i given as its three
    coordinates (m, base frame): the form the robot's kernels call (they hold B as scalars)."""
    a0, a1, a2 = axes[i, 0], axes[i, 1], axes[i, 2]
    q0 = B0 - anchors[i, 0]
    q1 = B1 - anchors[i, 1]
    q2 = B2 - anchors[i, 2]
    r = radii[i]
    h = q0 * a0 + q1 * a1 + q2 * a2
    w0, w1, w2 = q0 - h * a0, q1 - h * a1, q2 - h * a2
    c = w0 * a0 + w1 * a1 + w2 * a2  # projected again: e perpendicular to the axis to rounding
    w0, w1, w2 = w0 - c * a0, w1 - c * a1, w2 - c * a2
    h = h + c
    rho = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    code = PULLEY_OK
    if rho > PULLEY_TOL:
        inv = 1.0 / rho
        e0, e1, e2 = w0 * inv, w1 * inv, w2 * inv
    else:
        e0, e1, e2 = references[i, 0], references[i, 1], references[i, 2]
        if r > 0.0:
            code = PULLEY_ON_AXIS
            rho = 0.0
    vr = rho - r
    free2 = h * h + rho * (rho - 2.0 * r)
    dist2 = h * h + vr * vr  # |B - M|^2
    if free2 <= PULLEY_TOL * PULLEY_TOL:
        code = PULLEY_INSIDE
        free = 0.0
        scale = np.sqrt(dist2) * r
        if not scale > 0.0:
            scale = 1.0
    else:
        free = np.sqrt(free2)
        scale = dist2
    # t = cos(beta) a + sin(beta) e = (free (B - M) + r (B - M) turned by +90 deg) / |B - M|^2
    inv_scale = 1.0 / scale
    cb = (free * h - r * vr) * inv_scale
    sb = (free * vr + r * h) * inv_scale
    if code == PULLEY_INSIDE and not dist2 > 0.0:
        cb = 1.0  # B on the centre: any tangent; the axis's
    beta = np.arctan2(sb, cb)
    if beta < 0.0:  # beyond 270 degrees (h < 0), or rounding in front of A
        beta = beta + 2.0 * np.pi if h < 0.0 else 0.0
    u0, u1, u2 = -(cb * a0 + sb * e0), -(cb * a1 + sb * e1), -(cb * a2 + sb * e2)
    if r == 0.0:  # a point anchor: u = (A - B) / |A - B|
        free = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        if free > PULLEY_TOL:
            code = PULLEY_OK
            u0, u1, u2 = -q0 / free, -q1 / free, -q2 / free
        else:
            code = PULLEY_INSIDE
    return h, rho, e0, e1, e2, free, cb, sb, beta, r * beta + free + offsets[i], u0, u1, u2, code


@njit(cache=True)
def pulley_lengths_into(anchors, axes, references, radii, offsets, points, units, lengths, status):
    """Lengths (n,) m, unit vectors (n, 3) and codes (n,) of every cable at one pose: what the
    Jacobian and the cable forces need (arguments as :func:`pulley_cable`)."""
    for i in range(anchors.shape[0]):
        _, _, _, _, _, _, _, _, _, length, u0, u1, u2, code = pulley_cable(i, anchors, axes, references, radii,
                                                                           offsets, points)
        units[i, 0], units[i, 1], units[i, 2] = u0, u1, u2
        lengths[i] = length
        status[i] = code


@njit(cache=True)
def pulley_cable_into(i, anchors, axes, references, radii, offsets, points, swivel, centers, exit_points,
                      units, normals, unit_derivatives, scalars, status):
    """The whole pulley geometry of cable i at one pose, written into row i of the outputs.

    Inputs as :func:`pulley_cable`.  Outputs: ``swivel`` e, ``centers`` M, ``exit_points``
    C, ``units`` u (toward the pulley), ``normals`` n (n, 3); ``unit_derivatives`` du/dB
    (n, 3, 3) 1/m; ``scalars`` (n, 4): wrap angle beta rad, free length |B - C| m, cable
    length m, swivel angle rad; ``status`` (n,) a ``PULLEY_*`` code.
    """
    h, rho, e0, e1, e2, free, cb, sb, beta, length, u0, u1, u2, code = pulley_cable(
        i, anchors, axes, references, radii, offsets, points)
    a0, a1, a2 = axes[i, 0], axes[i, 1], axes[i, 2]
    r = radii[i]
    n0, n1, n2 = sb * a0 - cb * e0, sb * a1 - cb * e1, sb * a2 - cb * e2
    lift = r * (1.0 - cb)
    swivel[i, 0], swivel[i, 1], swivel[i, 2] = e0, e1, e2
    centers[i, 0], centers[i, 1], centers[i, 2] = anchors[i, 0] + r * e0, anchors[i, 1] + r * e1, anchors[i, 2] + r * e2
    exit_points[i, 0] = anchors[i, 0] + r * sb * a0 + lift * e0
    exit_points[i, 1] = anchors[i, 1] + r * sb * a1 + lift * e1
    exit_points[i, 2] = anchors[i, 2] + r * sb * a2 + lift * e2
    normals[i, 0], normals[i, 1], normals[i, 2] = n0, n1, n2
    units[i, 0], units[i, 1], units[i, 2] = u0, u1, u2
    pulley_unit_derivative(r, h, rho, e0, e1, e2, free, cb, sb, u0, u1, u2, code, a0, a1, a2,
                           unit_derivatives[i])
    # swivel angle: e from the reference f about the axis (right hand): atan2((a x f).e, f.e)
    f0, f1, f2 = references[i, 0], references[i, 1], references[i, 2]
    g0, g1, g2 = a1 * f2 - a2 * f1, a2 * f0 - a0 * f2, a0 * f1 - a1 * f0
    scalars[i, 0] = beta
    scalars[i, 1] = free
    scalars[i, 2] = length
    scalars[i, 3] = np.arctan2(g0 * e0 + g1 * e1 + g2 * e2, f0 * e0 + f1 * e1 + f2 * e2)
    status[i] = code


@njit(cache=True)
def pulley_geometry_into(anchors, axes, references, radii, offsets, points, swivel, centers, exit_points,
                         units, normals, unit_derivatives, scalars, status):
    """The whole pulley geometry of every cable at one pose (see :func:`pulley_cable_into`)."""
    for i in range(anchors.shape[0]):
        pulley_cable_into(i, anchors, axes, references, radii, offsets, points, swivel, centers, exit_points,
                          units, normals, unit_derivatives, scalars, status)


@njit(cache=True)
def pulley_unit_derivative(r, h, rho, e0, e1, e2, free, cb, sb, u0, u1, u2, code, a0, a1, a2, out):
    """du/dB (3, 3) of one cable, 1/m, written into ``out``, from the values of
    :func:`pulley_cable_point` (its ``h, rho, e, free, cb, sb, u, code``), the radius ``r``
    and the unit axis ``a``: ``-(n n^T / free + sin(beta) / rho  b b^T)`` (docs/pulleys.md);
    a point anchor (r = 0) ``-(I - u u^T) / |A - B|``; 0 where the pose is invalid."""
    if r == 0.0:
        for j in range(3):
            for k in range(3):
                out[j, k] = 0.0
        if code == PULLEY_OK:
            uv = (u0, u1, u2)
            for j in range(3):
                for k in range(3):
                    out[j, k] = uv[j] * uv[k] / free
                out[j, j] = out[j, j] - 1.0 / free
        return
    # sin(beta) / rho as (1 + cb) / (free (1 + cb) + r sb) where cos(beta) >= 0 (finite as B nears
    # the axis in front of A)
    n0, n1, n2 = sb * a0 - cb * e0, sb * a1 - cb * e1, sb * a2 - cb * e2
    b0, b1, b2 = a1 * e2 - a2 * e1, a2 * e0 - a0 * e2, a0 * e1 - a1 * e0
    kn = 0.0 if code == PULLEY_INSIDE else 1.0 / free
    if cb >= 0.0:
        num, den = 1.0 + cb, free * (1.0 + cb) + r * sb
    else:
        num, den = sb, rho
    kb = 0.0
    if (code == PULLEY_OK or (code == PULLEY_ON_AXIS and h > 0.0)) and den != 0.0:
        kb = num / den
    nv = (n0, n1, n2)
    bv = (b0, b1, b2)
    for j in range(3):
        for k in range(3):
            out[j, k] = -(kn * nv[j] * nv[k] + kb * bv[j] * bv[k])


@njit(cache=True)
def pulley_exit_point(i, anchors, axes, radii, e0, e1, e2, cb, sb):
    """The exit point C of cable i (three scalars, m, base frame), where the free segment
    leaves the wheel toward the attachment point, from the swivel ``e`` and the cos and sin
    of the wrap angle ``cb``, ``sb`` that :func:`pulley_cable_point` returns:
    ``C = A + r sin(beta) a + r (1 - cos(beta)) e`` (the same operations as
    :func:`pulley_cable_into`'s ``exit_points``); a point anchor (r = 0) gives A exactly."""
    r = radii[i]
    lift = r * (1.0 - cb)
    return (anchors[i, 0] + r * sb * axes[i, 0] + lift * e0,
            anchors[i, 1] + r * sb * axes[i, 1] + lift * e1,
            anchors[i, 2] + r * sb * axes[i, 2] + lift * e2)
