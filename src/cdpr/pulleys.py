"""Swivelling exit pulleys: the cable's geometry from its winch over a wheel to the platform.

The model (docs/pulleys.md, with a figure).  Per cable: the anchor A (m, base frame), where
the cable coming from its winch enters the pulley, on the swivel axis; the unit axis ``a``,
the direction the cable travels as it arrives at A; the wheel radius ``r`` (m); the
attachment point B = p + R b (m, base frame, one per pose).  With ``q = B - A``:

* ``h = q . a`` and ``rho = |q - h a|``: B's coordinates along and away from the axis;
* the swivel ``e = (q - h a) / rho``: the wheel's plane contains the axis and B, and the
  wheel lies on B's side of the axis; its centre is ``M = A + r e`` (it touches the axis at A);
* in the wheel's plane (coordinates along a and e, ``B - M = (h, rho - r)``), the cable
  wraps the wheel from A by the wrap angle beta (about ``b = a x e``) to the exit point
  ``C = A + r sin(beta) a + r (1 - cos(beta)) e`` and leaves it along the tangent
  ``t = cos(beta) a + sin(beta) e`` (from C toward B) over the free length
  ``lf = |B - C| = sqrt(|B - M|^2 - r^2) = sqrt(h^2 + rho (rho - 2 r))``.  From
  ``B - M = r n + lf t`` (n the wheel's outward normal at C, t that normal turned by +90
  degrees): ``t = (lf (B - M) + r (B - M)') / |B - M|^2`` with ``(x, y)' = (-y, x)``, no
  trigonometry; ``beta = atan2(sin, cos)`` taken in ``[0, 2 pi)`` (a wrap beyond 270 degrees
  has h < 0; rounding below 0 in front of A is 0);
* the unit vector ``u = -t`` points from the platform toward the pulley, as ``u_i`` points
  toward the anchor in the point-anchor model (docs/conventions.md);
* the length ``l = r beta + lf + length_offset`` (``length_offset``: winch to A, default 0);
* the swivel angle ``phi = atan2((a x f) . e, f . e)``: the rotation of e about the axis
  (right hand) from the reference ``f`` of :func:`swivel_references`.

Planar robots (2-D points): the axis lies in the plane and so does the wheel; ``e`` is the
in-plane normal of the axis on B's side, ``f = (-a_y, a_x)`` and ``phi`` is 0 (B left of the
axis) or pi (right).

The derivatives, derived (the tests check both against finite differences):

* ``dl/dB = t = -u``.  With ``l = r beta + |B - C|``: ``d|B - C| = t . (dB - dC)`` and
  ``dC = r t dbeta + r (1 - cos beta) de``; ``de`` is perpendicular to e (e is a unit vector)
  and to a (e stays perpendicular to the fixed axis), so ``t . de = 0`` and
  ``d|B - C| = t . dB - r dbeta``: the wrap-angle change ``r dbeta`` cancels the exit point's
  motion along the cable, and ``dl = t . dB``.  The Jacobian keeps the point-anchor form
  ``J_i = -[u_i^T, ((R b_i) x u_i)^T]`` with u the free segment's direction.
* ``du/dB = -(n n^T / lf + sin(beta) / rho  b b^T)`` (d x d), with ``n = sin(beta) a -
  cos(beta) e`` the wheel's outward normal at C and ``b = a x e`` the normal of the wheel's
  plane.  From ``B = C + lf t``: ``dt = -n dbeta + sin(beta) de``; the component of dB
  along n gives ``n . dB = -lf dbeta`` (C moves along t, and ``n . de = 0``), the component
  along b gives ``b . dB = rho b . de`` with ``rho = r (1 - cos beta) + lf sin beta``, and
  ``de = b b^T dB / rho`` (e's derivative).  A point anchor has ``-(I - u u^T) / l =
  -(n n^T + b b^T) / l``: the pulley changes both terms (C moves with B, and the plane
  swivels about the axis, not about A); ``r -> 0`` gives back the point anchor.
  Where ``cos(beta) >= 0``, ``sin(beta) / rho`` is computed as ``(1 + cos beta) /
  (lf (1 + cos beta) + r sin beta)``, finite where B approaches the axis in front of A
  (limit ``1 / lf``).  Planar: the ``b`` term is out of the plane and the in-plane block is
  ``-n n^T / lf = -(I - u u^T) / lf``, a point anchor's at C.

Poses where the model has no answer are flagged, never NaN (``status``):
``PULLEY_ON_AXIS`` (singular; B within ``PULLEY_TOL`` of the swivel axis: e is undefined,
the reference ``f`` stands in, and B is taken on the axis; in front of A, h > 0, the
length, u and du/dB are their limits, well defined; behind A, u depends on the swivel and
du/dB's ``b`` term, unbounded there, is set to 0) and ``PULLEY_INSIDE`` (invalid; B inside
or on the wheel's circle, no free segment: the values are finite and meaningless, du/dB is
0).  Attachment points must be finite (``ValueError`` otherwise).  A radius of 0 is a point
anchor, exactly (``u = (A - B) / |A - B|``, never on-axis singular); :func:`check_pulleys`,
the rule for user input, refuses it.

:func:`pulley_geometry` is the definition (batched NumPy); :mod:`cdpr._pulley_kernels`
computes the same at one pose, compiled.  The robot takes it up: a robot file's
``pulley: {radius, axis}`` and ``length_offset`` (``CableRobot.pulley_radii``,
``pulley_axes``, ``length_offsets``), its lengths, Jacobian and structure matrix
(:func:`cable_paths`, :func:`path_lengths` through :mod:`cdpr._geometry`) and stiffness
(:func:`geometry_of`), and the compiled robot model's kinematics, stiffness and plant
kernels, and through them the tension methods and LBSC, the controller, the own plant and
the workspace analysis (docs/pulleys.md says what exists so far).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._model import PULLEY_INSIDE, PULLEY_OK, PULLEY_ON_AXIS, PULLEY_TOL
from ._robot_validation import validate_pulleys

__all__ = ["PULLEY_OK", "PULLEY_ON_AXIS", "PULLEY_INSIDE", "PULLEY_TOL", "STATUS_TEXT", "Pulleys", "PulleyArrays",
           "PulleyGeometry", "check_pulleys", "cable_paths", "path_lengths", "robot_pulleys", "geometry_of",
           "swivel_references", "pulley_geometry", "pulley_lengths_and_units", "kernel_arrays"]

#: what each status code means (docs, messages)
STATUS_TEXT = {
    PULLEY_OK: "ok",
    PULLEY_ON_AXIS: "singular: the attachment point is on the pulley's swivel axis (swivel angle undefined)",
    PULLEY_INSIDE: "invalid: the attachment point is inside or on the pulley's wheel (no free cable segment)",
}


@dataclass(frozen=True)
class Pulleys:
    """Validated pulleys of k cables (d = 2 or 3), from :func:`check_pulleys`.

    ``radii`` (k,) m, > 0; ``axes`` (k, d) unit swivel axes (the direction the cable travels
    as it arrives at its anchor); ``length_offsets`` (k,) m, >= 0 (winch to anchor);
    ``references`` (k, d) unit vectors perpendicular to the axes, where the swivel angle is 0.
    """

    radii: NDArray[np.float64]
    axes: NDArray[np.float64]
    length_offsets: NDArray[np.float64]
    references: NDArray[np.float64]


class PulleyArrays(NamedTuple):
    """Pulleys in the form the kernels take (3-D, C-contiguous float64, see
    :func:`kernel_arrays`): ``anchors``, ``axes``, ``references`` (k, 3); ``radii``,
    ``offsets`` (k,)."""

    anchors: NDArray[np.float64]
    axes: NDArray[np.float64]
    references: NDArray[np.float64]
    radii: NDArray[np.float64]
    offsets: NDArray[np.float64]


@dataclass(frozen=True)
class PulleyGeometry:
    """Pulley geometry of k cables at N poses (always batched, N >= 1; d = 2 or 3).

    ``swivel`` e, ``centers`` M, ``exit_points`` C (N, k, d), m (e unit); ``units`` u
    (N, k, d): the free segment's unit vector from B toward C (``dl/dB = -u``);
    ``normals`` n (N, k, d): the wheel's outward unit normal at C; ``unit_derivatives``
    du/dB (N, k, d, d), 1/m; ``wrap_angles`` beta (N, k) rad in [0, 2 pi); ``free_lengths``
    |B - C| (N, k) m; ``lengths`` (N, k) m, ``r beta + |B - C| + length_offset``;
    ``swivel_angles`` (N, k) rad in (-pi, pi]; ``status`` (N, k) a ``PULLEY_*`` code.
    """

    swivel: NDArray[np.float64]
    centers: NDArray[np.float64]
    exit_points: NDArray[np.float64]
    units: NDArray[np.float64]
    normals: NDArray[np.float64]
    unit_derivatives: NDArray[np.float64]
    wrap_angles: NDArray[np.float64]
    free_lengths: NDArray[np.float64]
    lengths: NDArray[np.float64]
    swivel_angles: NDArray[np.float64]
    status: NDArray[np.int64]

    @property
    def ok(self) -> NDArray[np.bool_]:
        """(N, k) True where the pose is regular for the cable (``status == PULLEY_OK``)."""
        return self.status == PULLEY_OK


def swivel_references(axes: ArrayLike) -> NDArray[np.float64]:
    """The reference directions (k, d) where the swivel angle is 0, for unit axes (k, d).

    3-D: the base axis x, y or z least parallel to the swivel axis (the smallest
    ``|a_j|``, the first of equals), projected onto the plane perpendicular to the axis and
    normalised (a vertical axis measures the swivel from x).  2-D: ``(-a_y, a_x)``, the
    axis turned by +90 degrees.
    """
    a = np.asarray(axes, dtype=float)
    if a.shape[-1] == 2:
        return np.stack([-a[..., 1], a[..., 0]], axis=-1)
    j = np.argmin(np.abs(a), axis=-1)
    basis = np.eye(3)[j]
    f = basis - np.take_along_axis(a, j[..., None], axis=-1) * a
    return f / np.linalg.norm(f, axis=-1, keepdims=True)


def check_pulleys(radii: Any, axes: Any, dim: int, *, length_offsets: Any = None,
                  cables: Sequence[int] | None = None) -> Pulleys:
    """Validate k pulleys and return them clean (float arrays, axes normalised).

    ``radii`` k numbers (m), each finite and > 0; ``axes`` (k, dim) finite, nonzero (norm
    above ``PULLEY_TOL``), normalised here; ``length_offsets`` None (zeros) or k finite
    numbers >= 0 (m); ``cables`` the robot's cable index of each pulley (default 0 .. k-1),
    used in the field names.  A value that breaks a rule is a
    :class:`~cdpr._robot_validation.RobotValidationError` (a ``ValueError``) naming the
    field as the robot file spells it: ``cables[i].pulley.radius``, ``cables[i].pulley.axis``,
    ``cables[i].length_offset``; a wrong shape names the argument.
    """
    rad, ax, off = validate_pulleys(radii, axes, dim, length_offsets, cables, point_radius=False)
    return Pulleys(rad, ax, off, swivel_references(ax))


def _lift(v: NDArray[np.float64]) -> NDArray[np.float64]:
    if v.shape[-1] == 3:
        return np.ascontiguousarray(v, dtype=np.float64)
    return np.ascontiguousarray(np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1))


def _inputs(anchors: Any, axes: Any, radii: Any, length_offsets: Any) -> tuple[NDArray[np.float64], Pulleys]:
    A = np.asarray(anchors, dtype=float)
    if A.ndim != 2 or A.shape[1] not in (2, 3):
        raise ValueError(f"anchors: expected a (k, 2) or (k, 3) array (m); got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("anchors: expected finite numbers (m)")
    rad, ax, off = validate_pulleys(radii, axes, A.shape[1], length_offsets, None, point_radius=True,
                                    count=A.shape[0])
    return A, Pulleys(rad, ax, off, swivel_references(ax))


def kernel_arrays(anchors: ArrayLike, axes: ArrayLike, radii: ArrayLike,
                  length_offsets: ArrayLike | None = None) -> PulleyArrays:
    """The pulleys of k cables in the kernels' form (3-D, unit axes, references), checked
    as :func:`pulley_geometry` checks them (radius 0: a point anchor)."""
    A, p = _inputs(anchors, axes, radii, length_offsets)
    return PulleyArrays(_lift(A), _lift(p.axes), _lift(p.references), p.radii, p.length_offsets)


def _points(points: Any, k: int, d: int) -> NDArray[np.float64]:
    B = np.asarray(points, dtype=float)
    if B.shape == (k, d):
        B = B[None]
    if B.ndim != 3 or B.shape[1:] != (k, d):
        raise ValueError(f"points: expected a ({k}, {d}) or (N, {k}, {d}) array (m); got shape {B.shape}")
    if not np.all(np.isfinite(B)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(B))[0])
        raise ValueError(f"points: expected finite numbers (m); points{list(bad)} is {float(B[bad])}")
    return B


def _dot(x: list, y: list) -> Any:
    """``x . y`` of two vectors given as lists of their components (arrays or constants),
    summed left to right as the kernels sum them."""
    out = x[0] * y[0]
    for j in range(1, len(x)):
        out += x[j] * y[j]
    return out


class _Core(NamedTuple):
    """What lengths and unit vectors need, cable-major: each array (k, N), vectors as lists
    of their d components (per-cable constants then broadcast along rows, which NumPy does
    several times faster than across the last axis)."""

    q: list
    h: NDArray[np.float64]
    rho: NDArray[np.float64]
    e: list
    free: NDArray[np.float64]
    cb: NDArray[np.float64]
    sb: NDArray[np.float64]
    beta: NDArray[np.float64]
    status: NDArray[np.int64]
    units: list


def _core(A: NDArray[np.float64], p: Pulleys, B: NDArray[np.float64], units: bool = True) -> _Core:
    """The definition, d = 2 or 3, B (N, k, d): the same operations in the same order as
    :func:`cdpr._pulley_kernels.pulley_cable_into` (which has z = 0 for planar robots);
    ``units=False`` leaves the unit vectors out (an empty list: what the lengths alone need)."""
    # in-place updates where a value is not needed again (each gives the same numbers as the
    # plain expression: the operations and their order are the kernels')
    d = A.shape[1]
    r = p.radii[:, None]
    a = [p.axes[:, j, None] for j in range(d)]
    f = [p.references[:, j, None] for j in range(d)]
    q = [B[:, :, j].T - A[:, j, None] for j in range(d)]
    h = _dot(q, a)
    w = [q[j] - h * a[j] for j in range(d)]
    c = _dot(w, a)  # projected again: e perpendicular to the axis to rounding
    for j in range(d):
        w[j] -= c * a[j]
    h += c
    rho = np.sqrt(_dot(w, w))
    status = np.zeros(h.shape, dtype=np.int64)
    far = rho > PULLEY_TOL
    if np.all(far):
        inv = 1.0 / rho
        for j in range(d):
            w[j] *= inv
        e = w
    else:
        inv = 1.0 / np.where(far, rho, 1.0)
        e = [np.where(far, w[j] * inv, f[j]) for j in range(d)]
        on_axis = ~far & (r > 0.0)
        rho = np.where(on_axis, 0.0, rho)
        status[on_axis] = PULLEY_ON_AXIS
    vr = rho - r
    hh = h * h
    free2 = rho - 2.0 * r
    free2 *= rho
    free2 += hh  # h^2 + rho (rho - 2 r)
    dist2 = vr * vr
    dist2 += hh  # |B - M|^2 = h^2 + (rho - r)^2
    inside = free2 <= PULLEY_TOL * PULLEY_TOL
    any_inside = bool(np.any(inside))
    if not any_inside:
        free = np.sqrt(free2)
        scale = dist2
    else:
        free = np.where(inside, 0.0, np.sqrt(np.where(inside, 0.0, free2)))
        scale = np.where(inside, np.sqrt(dist2) * r, dist2)
        scale = np.where(scale > 0.0, scale, 1.0)
        status[inside] = PULLEY_INSIDE
    # t = cos(beta) a + sin(beta) e = (free (B - M) + r (B - M) turned by +90 deg) / |B - M|^2
    inv_scale = 1.0 / scale
    cb = free * h
    cb -= r * vr
    cb *= inv_scale
    sb = free * vr
    sb += r * h
    sb *= inv_scale
    if any_inside:
        cb = np.where(dist2 > 0.0, cb, 1.0)  # B on the centre: any tangent; the axis's
    beta = np.arctan2(sb, cb)
    negative = beta < 0.0
    if np.any(negative):  # beyond 270 degrees (h < 0), or rounding in front of A
        beta[negative] = np.where(h[negative] < 0.0, beta[negative] + 2.0 * np.pi, 0.0)
    u = []
    if units:
        for j in range(d):
            uj = cb * a[j]
            uj += sb * e[j]
            u.append(np.negative(uj, out=uj))
    point = p.radii == 0.0
    if np.any(point):  # point anchors: u = (A - B) / |A - B|
        dist = np.sqrt(_dot(q, q))
        good = point[:, None] & (dist > PULLEY_TOL)
        if units:
            ds = np.where(good, dist, 1.0)
            u = [np.where(good, -q[j] / ds, u[j]) for j in range(d)]
        free = np.where(point[:, None], dist, free)
        status = np.where(point[:, None], np.where(good, PULLEY_OK, PULLEY_INSIDE), status)
    return _Core(q, h, rho, e, free, cb, sb, beta, status, u)


def _poses_first(x: NDArray) -> NDArray:
    """A cable-major (k, N) array as (N, k), C-contiguous."""
    return np.ascontiguousarray(x.T)


def _vectors(components: list) -> NDArray[np.float64]:
    """d cable-major (k, N) components as one (N, k, d) array."""
    k, N = components[0].shape
    out = np.empty((N, k, len(components)))
    for j, x in enumerate(components):
        out[:, :, j] = x.T
    return out


def pulley_lengths_and_units(anchors: ArrayLike, axes: ArrayLike, radii: ArrayLike, points: ArrayLike,
                             length_offsets: ArrayLike | None = None
                             ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """``(lengths (N, k) m, units (N, k, d), status (N, k))``: what the Jacobian needs, the
    same numbers as :func:`pulley_geometry`'s (arguments as there) without the rest."""
    A, p = _inputs(anchors, axes, radii, length_offsets)
    B = _points(points, A.shape[0], A.shape[1])
    core = _core(A, p, B)
    lengths = p.radii[:, None] * core.beta + core.free + p.length_offsets[:, None]
    return _poses_first(lengths), _vectors(core.units), _poses_first(core.status)


def pulley_geometry(anchors: ArrayLike, axes: ArrayLike, radii: ArrayLike, points: ArrayLike,
                    length_offsets: ArrayLike | None = None) -> PulleyGeometry:
    """Pulley geometry of k cables at a batch of N poses (module docstring, docs/pulleys.md).

    ``anchors`` (k, d) m and ``axes`` (k, d) (normalised here; zero refused) in the base
    frame, d = 2 or 3; ``radii`` (k,) m, >= 0 (0: a point anchor); ``points`` the
    attachment points B, (N, k, d) or (k, d) (one pose, N = 1), m, base frame;
    ``length_offsets`` None or (k,) m.  Returns a :class:`PulleyGeometry` (always batched).
    Bad pulley values are ``ValueError``\\ s naming the field, and so are points that are not
    finite; singular and invalid poses are flagged in ``status``, never NaN.
    """
    A, p = _inputs(anchors, axes, radii, length_offsets)
    return geometry_of(A, p, _points(points, A.shape[0], A.shape[1]))


#: cable entries (poses x cables) per slice of a batch in :func:`cable_paths` and
#: :func:`path_lengths`: their few dozen array operations then work on arrays that stay in
#: the processor's cache (about twice as fast as whole-batch arrays of 10^5 poses)
CHUNK_ENTRIES = 16_384


def _paths_into(anchors: NDArray[np.float64], pulleys: Pulleys, points: NDArray[np.float64],
                lengths: NDArray[np.float64], status: NDArray[np.int64], units: NDArray[np.float64] | None,
                free: NDArray[np.float64] | None) -> None:
    """:func:`_core` over slices of the poses of ``points`` (N, k, d), written pose-major
    into ``lengths``, ``status`` (N, k) and, when given, ``units`` (N, k, d) and ``free``
    (N, k).  Each pose is computed alone, so the numbers do not depend on the slicing."""
    N, k, d = points.shape
    step = max(1, CHUNK_ENTRIES // max(k, 1))
    r, off = pulleys.radii[:, None], pulleys.length_offsets[:, None]
    for s in range(0, N, step):
        e = min(N, s + step)
        core = _core(anchors, pulleys, points[s:e], units=units is not None)
        lengths[s:e] = (r * core.beta + core.free + off).T
        status[s:e] = core.status.T
        if free is not None:
            free[s:e] = core.free.T
        if units is not None:
            for j in range(d):
                units[s:e, :, j] = core.units[j].T


def cable_paths(anchors: NDArray[np.float64], pulleys: Pulleys, points: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """``(lengths (N, k) m, units (N, k, d), free lengths (N, k) m, status (N, k))`` of
    validated pulleys (a robot's: no check here) at attachment points (N, k, d), m: what a
    robot's lengths, Jacobian and structure matrix take (:mod:`cdpr._geometry`); computed
    over slices of :data:`CHUNK_ENTRIES` entries."""
    N, k, d = points.shape
    lengths, free, status = np.empty((N, k)), np.empty((N, k)), np.empty((N, k), dtype=np.int64)
    units = np.empty((N, k, d))
    _paths_into(anchors, pulleys, points, lengths, status, units, free)
    return lengths, units, free, status


def path_lengths(anchors: NDArray[np.float64], pulleys: Pulleys, points: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """``(lengths (N, k) m, status (N, k))``: :func:`cable_paths`' lengths without the unit
    vectors (what a robot's ``cable_lengths`` takes)."""
    N, k, _ = points.shape
    lengths, status = np.empty((N, k)), np.empty((N, k), dtype=np.int64)
    _paths_into(anchors, pulleys, points, lengths, status, None, None)
    return lengths, status


def robot_pulleys(robot: Any) -> Pulleys:
    """A robot's pulleys (its validated ``pulley_radii``, ``pulley_axes``, ``length_offsets``
    and ``pulley_references``) as :class:`Pulleys`, unchecked (the robot checked them)."""
    return Pulleys(robot.pulley_radii, robot.pulley_axes, robot.length_offsets, robot.pulley_references)


def geometry_of(A: NDArray[np.float64], p: Pulleys, B: NDArray[np.float64]) -> PulleyGeometry:
    """:func:`pulley_geometry` of validated pulleys and points (no check here)."""
    d = A.shape[1]
    core = _core(A, p, B)
    e, cb, sb, status = core.e, core.cb, core.sb, core.status
    r = p.radii[:, None]
    a = [p.axes[:, j, None] for j in range(d)]
    f = [p.references[:, j, None] for j in range(d)]
    n = [sb * a[j] - cb * e[j] for j in range(d)]
    centers = [A[:, j, None] + r * e[j] for j in range(d)]
    lift = r * (1.0 - cb)
    exits = [A[:, j, None] + r * sb * a[j] + lift * e[j] for j in range(d)]
    # du/dB = -(n n^T / free + sin(beta) / rho  b b^T); sin(beta) / rho as (1 + cb) / (free (1 + cb) + r sb)
    # where cos(beta) >= 0 (finite as B nears the axis in front of A)
    inside = status == PULLEY_INSIDE
    kn = np.where(inside, 0.0, 1.0 / np.where(inside, 1.0, core.free))
    den = np.where(cb >= 0.0, core.free * (1.0 + cb) + r * sb, core.rho)
    num = np.where(cb >= 0.0, 1.0 + cb, sb)
    use_b = ((status == PULLEY_OK) | ((status == PULLEY_ON_AXIS) & (core.h > 0.0))) & (den != 0.0)
    kb = np.where(use_b, num / np.where(use_b, den, 1.0), 0.0)
    N = B.shape[0]
    dudB = np.empty((N, A.shape[0], d, d))
    if d == 3:
        b = [a[1] * e[2] - a[2] * e[1], a[2] * e[0] - a[0] * e[2], a[0] * e[1] - a[1] * e[0]]
        for j in range(d):
            for m in range(d):
                dudB[:, :, j, m] = (-(kn * n[j] * n[m] + kb * b[j] * b[m])).T
        g = [a[1] * f[2] - a[2] * f[1], a[2] * f[0] - a[0] * f[2], a[0] * f[1] - a[1] * f[0]]
        phi = np.arctan2(_dot(g, e), _dot(f, e))
    else:  # b = a x e is normal to the plane: no in-plane term
        for j in range(d):
            for m in range(d):
                dudB[:, :, j, m] = (-(kn * n[j] * n[m])).T
        phi = np.arctan2(np.zeros_like(cb), _dot(f, e))
    point = p.radii == 0.0
    if np.any(point):  # point anchors: du/dB = -(I - u u^T) / |A - B|
        good = _poses_first(point[:, None] & (status == PULLEY_OK))
        u = _vectors(core.units)
        ds = np.where(good, _poses_first(core.free), 1.0)
        dp = u[..., :, None] * u[..., None, :] / ds[..., None, None] - np.eye(d) * (1.0 / ds)[..., None, None]
        dudB = np.where(good[..., None, None], dp, np.where(point[:, None, None], 0.0, dudB))
    lengths = r * core.beta + core.free + p.length_offsets[:, None]
    return PulleyGeometry(_vectors(e), _vectors(centers), _vectors(exits), _vectors(core.units), _vectors(n), dudB,
                          _poses_first(core.beta), _poses_first(core.free), _poses_first(lengths),
                          _poses_first(phi), _poses_first(status))
