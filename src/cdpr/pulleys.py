"""Swivelling exit pulleys: the cable's geometry from its winch over a wheel to the platform.

The model (docs/pulleys.md, with a figure).  Per cable: the anchor A (m, base frame), where
the cable coming from its winch enters the pulley, on the swivel axis; the unit axis ``a``,
the direction the cable travels as it arrives at A; the wheel radius ``r`` (m); the
attachment point B = p + R b (m, base frame, one per pose).  With ``q = B - A``:

* ``h = q . a`` and ``rho = |q - h a|``: B's coordinates along and away from the axis;
* the swivel ``e = (q - h a) / rho``: the wheel's plane contains the axis and B, and the
  wheel lies on B's side of the axis; its centre is ``M = A + r e`` (it touches the axis at A);
* in the wheel's plane, with the free length ``lf = |B - C| = sqrt(h^2 + rho (rho - 2 r))``,
  the wrap angle is ``beta = pi + atan2(-h, rho - r) - atan2(lf, r)`` in ``[0, 2 pi)`` (the
  angle of ``B - M`` seen from M, counted from ``A - M`` about ``b = a x e``, less the angle
  ``atan2(lf, r)`` between ``C - M`` and ``B - M``);
* the exit point ``C = A + r sin(beta) a + r (1 - cos(beta)) e`` and the free segment's
  direction of travel ``t = cos(beta) a + sin(beta) e`` (from C toward B); the unit vector
  ``u = -t`` points from the platform toward the pulley, as ``u_i`` points toward the
  anchor in the point-anchor model (docs/conventions.md);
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
  ``sin(beta) / rho`` is computed as ``cos(beta/2) / (lf cos(beta/2) + r sin(beta/2))``,
  finite where B approaches the axis in front of A (limit ``1 / lf``).  Planar: the ``b``
  term is out of the plane and the in-plane block is ``-n n^T / lf``.

Poses where the model has no answer are flagged, never NaN (``status``):
``PULLEY_ON_AXIS`` (singular; B within ``PULLEY_TOL`` of the swivel axis: e is undefined,
the reference ``f`` stands in, and B is taken on the axis; in front of A, h > 0, the
length, u and du/dB are their limits, well defined; behind A, u depends on the swivel and
du/dB's ``b`` term, unbounded there, is set to 0) and ``PULLEY_INSIDE`` (invalid; B inside
or on the wheel's circle, no free segment: the values are finite and meaningless, du/dB is
0).  A radius of 0 is a point anchor, exactly (``u = (A - B) / |A - B|``, never on-axis
singular); :func:`check_pulleys`, the rule for user input, refuses it.

:func:`pulley_geometry` is the definition (batched NumPy); :mod:`cdpr._pulley_kernels`
computes the same at one pose, compiled.  This phase provides the geometry; the robot
file, kinematics, stiffness, tensions, plants and MuJoCo take it up in the next one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._files import short_repr
from ._pulley_kernels import PULLEY_INSIDE, PULLEY_OK, PULLEY_ON_AXIS, PULLEY_TOL
from ._robot_validation import RobotValidationError

__all__ = ["PULLEY_OK", "PULLEY_ON_AXIS", "PULLEY_INSIDE", "PULLEY_TOL", "Pulleys", "PulleyArrays",
           "PulleyGeometry", "check_pulleys", "swivel_references", "pulley_geometry", "kernel_arrays"]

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


def _field(cable: int, name: str) -> tuple:
    """The path of a cable's pulley field for :class:`RobotValidationError` (its label is
    the robot file's field name, e.g. ``cables[2].pulley.radius``)."""
    return (f"cables[{cable}].{name}",)


def _has_bool(value: Any, depth: int = 0) -> bool:
    """True when a (nested) list holds a bool (``np.asarray`` would read it as 0 or 1)."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, (list, tuple)) and depth < 3:
        return any(_has_bool(v, depth + 1) for v in value)
    return isinstance(value, np.ndarray) and value.dtype.kind == "b"


def _numbers(name: str, value: Any, shape: tuple[int, ...], what: str) -> NDArray[np.float64]:
    """``value`` as a float array of ``shape``; anything else is a ``ValueError`` naming ``name``."""
    err = RobotValidationError((name,), what, short_repr(value))
    if value is None or isinstance(value, (str, bytes)) or _has_bool(value):
        raise err
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise err from None
    if arr.dtype.kind not in "iuf":
        raise err
    if arr.shape != shape:
        raise RobotValidationError((name,), what, f"shape {arr.shape}")
    return np.array(arr, dtype=float)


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


def _validated(radii: Any, axes: Any, dim: int, length_offsets: Any, cables: Sequence[int] | None,
               point_radius: bool, count: int | None = None) -> Pulleys:
    """The rules of :func:`check_pulleys`; ``point_radius``: a radius of 0 is allowed (a point
    anchor); ``count``: the number of pulleys (default: the number of radii)."""
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3; got {short_repr(dim)}")
    if count is None:
        shape: tuple[int, ...] = ()
        try:
            if radii is not None and not isinstance(radii, (str, bytes)):
                shape = np.shape(radii)
        except ValueError:  # ragged
            pass
        if len(shape) != 1:
            raise RobotValidationError(("radii",), "one radius per pulley (a 1-D list of numbers, m)",
                                       short_repr(radii))
        count = shape[0]
    k = count
    index = list(range(k)) if cables is None else [int(i) for i in cables]
    if len(index) != k:
        raise ValueError(f"cables: expected {k} cable indices, one per pulley; got {len(index)}")
    rad = _numbers("radii", radii, (k,), f"{k} radii, one per pulley (m)")
    ax = _numbers("axes", axes, (k, dim), f"a ({k}, {dim}) array: one {dim}-vector swivel axis per pulley")
    off = (np.zeros(k) if length_offsets is None else
           _numbers("length_offsets", length_offsets, (k,), f"{k} length offsets, one per pulley (m)"))
    least = "a finite number >= 0 (m; 0: a point anchor)" if point_radius else "a positive finite number (m)"
    for p, i in enumerate(index):
        ok_radius = np.isfinite(rad[p]) and (rad[p] >= 0 if point_radius else rad[p] > 0)
        if not ok_radius:
            raise RobotValidationError(_field(i, "pulley.radius"), least, short_repr(float(rad[p])))
        if not np.all(np.isfinite(ax[p])):
            raise RobotValidationError(_field(i, "pulley.axis"), f"{dim} finite numbers",
                                       short_repr(ax[p].tolist()))
        norm = float(np.sqrt(np.sum(ax[p] * ax[p])))
        if not norm > PULLEY_TOL:
            raise RobotValidationError(_field(i, "pulley.axis"), f"a nonzero {dim}-vector (norm > {PULLEY_TOL:g})",
                                       short_repr(ax[p].tolist()))
        ax[p] = ax[p] / norm
        if not (np.isfinite(off[p]) and off[p] >= 0):
            raise RobotValidationError(_field(i, "length_offset"), "a finite number >= 0 (m)",
                                       short_repr(float(off[p])))
    return Pulleys(rad, ax, off, swivel_references(ax))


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
    return _validated(radii, axes, dim, length_offsets, cables, point_radius=False)


def _lift(v: NDArray[np.float64]) -> NDArray[np.float64]:
    if v.shape[-1] == 3:
        return np.ascontiguousarray(v, dtype=np.float64)
    return np.ascontiguousarray(np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1))


def _inputs(anchors: Any, axes: Any, radii: Any, length_offsets: Any) -> tuple[PulleyArrays, int]:
    A = np.asarray(anchors, dtype=float)
    if A.ndim != 2 or A.shape[1] not in (2, 3):
        raise ValueError(f"anchors: expected a (k, 2) or (k, 3) array (m); got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("anchors: expected finite numbers (m)")
    d = A.shape[1]
    p = _validated(radii, axes, d, length_offsets, None, point_radius=True, count=A.shape[0])
    return PulleyArrays(_lift(A), _lift(p.axes), _lift(p.references), p.radii, p.length_offsets), d


def kernel_arrays(anchors: ArrayLike, axes: ArrayLike, radii: ArrayLike,
                  length_offsets: ArrayLike | None = None) -> PulleyArrays:
    """The pulleys of k cables in the kernels' form (3-D, unit axes, references), checked
    as :func:`pulley_geometry` checks them (radius 0: a point anchor)."""
    return _inputs(anchors, axes, radii, length_offsets)[0]


def _geometry3(P: PulleyArrays, B: NDArray[np.float64]) -> tuple[NDArray, ...]:
    """The definition on 3-D arrays: ``B`` (N, k, 3); the same operations, in the same order,
    as :func:`cdpr._pulley_kernels.pulley_cable_into`."""
    A, a, f, r, off = P.anchors, P.axes, P.references, P.radii, P.offsets
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    q0, q1, q2 = B[..., 0] - A[:, 0], B[..., 1] - A[:, 1], B[..., 2] - A[:, 2]
    h = q0 * a0 + q1 * a1 + q2 * a2
    w0, w1, w2 = q0 - h * a0, q1 - h * a1, q2 - h * a2
    c = w0 * a0 + w1 * a1 + w2 * a2  # projected again: e perpendicular to the axis to rounding
    w0, w1, w2 = w0 - c * a0, w1 - c * a1, w2 - c * a2
    h = h + c
    rho = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    far = rho > PULLEY_TOL
    safe = np.where(far, rho, 1.0)
    e0 = np.where(far, w0 / safe, f[:, 0])
    e1 = np.where(far, w1 / safe, f[:, 1])
    e2 = np.where(far, w2 / safe, f[:, 2])
    on_axis = ~far & (r > 0.0)
    rho = np.where(on_axis, 0.0, rho)
    free2 = h * h + rho * (rho - 2.0 * r)
    inside = free2 <= PULLEY_TOL * PULLEY_TOL
    free = np.where(inside, 0.0, np.sqrt(np.where(inside, 0.0, free2)))
    beta = np.pi + np.arctan2(-h, rho - r) - np.arctan2(free, r)
    beta = np.where(beta < 0.0, 0.0, beta)
    cb, sb = np.cos(beta), np.sin(beta)
    c2, s2 = np.cos(0.5 * beta), np.sin(0.5 * beta)
    lift = 2.0 * r * s2 * s2
    t = np.stack([cb * a0 + sb * e0, cb * a1 + sb * e1, cb * a2 + sb * e2], axis=-1)
    n = np.stack([sb * a0 - cb * e0, sb * a1 - cb * e1, sb * a2 - cb * e2], axis=-1)
    b = np.stack([a1 * e2 - a2 * e1, a2 * e0 - a0 * e2, a0 * e1 - a1 * e0], axis=-1)
    e = np.stack([e0, e1, e2], axis=-1)
    centers = np.stack([A[:, 0] + r * e0, A[:, 1] + r * e1, A[:, 2] + r * e2], axis=-1)
    exits = np.stack([A[:, 0] + r * sb * a0 + lift * e0, A[:, 1] + r * sb * a1 + lift * e1,
                      A[:, 2] + r * sb * a2 + lift * e2], axis=-1)
    status = np.where(inside, PULLEY_INSIDE, np.where(on_axis, PULLEY_ON_AXIS, PULLEY_OK))
    kn = np.where(inside, 0.0, 1.0 / np.where(inside, 1.0, free))
    den = free * c2 + r * s2
    use_b = ((status == PULLEY_OK) | ((status == PULLEY_ON_AXIS) & (h > 0.0))) & (den > 0.0)
    kb = np.where(use_b, c2 / np.where(use_b, den, 1.0), 0.0)
    units = -t
    dudB = -(kn[..., None, None] * n[..., :, None] * n[..., None, :]
             + kb[..., None, None] * b[..., :, None] * b[..., None, :])
    point = r == 0.0
    if np.any(point):  # point anchors: u = (A - B) / |A - B|, du/dB = -(I - u u^T) / |A - B|
        dist = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        good = point & (dist > PULLEY_TOL)
        ds = np.where(good, dist, 1.0)
        up = np.stack([-q0 / ds, -q1 / ds, -q2 / ds], axis=-1)
        units = np.where(good[..., None], up, units)
        dp = up[..., :, None] * up[..., None, :] / ds[..., None, None] - np.eye(3) * (1.0 / ds)[..., None, None]
        dudB = np.where(good[..., None, None], dp, np.where(point[..., None, None], 0.0, dudB))
        free = np.where(point, dist, free)
        status = np.where(point, np.where(good, PULLEY_OK, PULLEY_INSIDE), status)
    g = np.stack([a1 * f[:, 2] - a2 * f[:, 1], a2 * f[:, 0] - a0 * f[:, 2], a0 * f[:, 1] - a1 * f[:, 0]], axis=-1)
    swivel_angle = np.arctan2(g[:, 0] * e0 + g[:, 1] * e1 + g[:, 2] * e2, f[:, 0] * e0 + f[:, 1] * e1 + f[:, 2] * e2)
    lengths = r * beta + free + off
    return e, centers, exits, units, n, dudB, beta, free, lengths, swivel_angle, status.astype(np.int64)


def pulley_geometry(anchors: ArrayLike, axes: ArrayLike, radii: ArrayLike, points: ArrayLike,
                    length_offsets: ArrayLike | None = None) -> PulleyGeometry:
    """Pulley geometry of k cables at a batch of N poses (module docstring, docs/pulleys.md).

    ``anchors`` (k, d) m and ``axes`` (k, d) (normalised here; zero refused) in the base
    frame, d = 2 or 3; ``radii`` (k,) m, >= 0 (0: a point anchor); ``points`` the
    attachment points B, (N, k, d) or (k, d) (one pose, N = 1), m, base frame;
    ``length_offsets`` None or (k,) m.  Returns a :class:`PulleyGeometry` (always batched).
    Bad pulley values are ``ValueError``\\ s naming the field; singular and invalid poses are
    flagged in ``status``, never NaN.
    """
    P, d = _inputs(anchors, axes, radii, length_offsets)
    B = np.asarray(points, dtype=float)
    k = P.radii.shape[0]
    if B.shape == (k, d):
        B = B[None]
    if B.ndim != 3 or B.shape[1:] != (k, d):
        raise ValueError(f"points: expected a ({k}, {d}) or (N, {k}, {d}) array (m); got shape {B.shape}")
    e, M, C, u, n, dudB, beta, free, lengths, phi, status = _geometry3(P, _lift(B))
    if d == 2:
        e, M, C, u, n, dudB = e[..., :2], M[..., :2], C[..., :2], u[..., :2], n[..., :2], dudB[..., :2, :2]
    return PulleyGeometry(e, M, C, u, n, dudB, beta, free, lengths, phi, status)
