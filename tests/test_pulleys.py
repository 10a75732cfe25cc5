"""Swivelling exit pulleys (issue 20, first phase): :mod:`cdpr.pulleys` and its kernel.

Checked against definitions, never against a second copy of the closed form: the lengths
against the shortest path from A over the wheel to B found numerically (a grid and
``scipy.optimize.minimize_scalar`` over the exit angle, in the wheel's plane); the
derivatives against central finite differences; the radius-to-zero limit against the
point-anchor model of :mod:`cdpr._geometry`; the compiled kernel against the NumPy
definition.  Seeded random anchors, axes, radii and points, planar and spatial.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from cdpr import _pulley_kernels as pk
from cdpr._geometry import geometry_arrays
from cdpr.motion import MOTION_PATTERNS
from cdpr.pulleys import (
    PULLEY_INSIDE,
    PULLEY_OK,
    PULLEY_ON_AXIS,
    PULLEY_TOL,
    STATUS_TEXT,
    check_pulleys,
    kernel_arrays,
    pulley_geometry,
    pulley_lengths_and_units,
    swivel_references,
)

FIELDS = ("swivel", "centers", "exit_points", "units", "normals", "unit_derivatives", "wrap_angles",
          "free_lengths", "lengths", "swivel_angles")


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_pulleys(rng, k, d, *, r_max=0.1):
    """k random pulleys: anchors in a 4 m box, random unit axes, radii from 3 mm to r_max."""
    anchors = rng.uniform(-2.0, 2.0, (k, d))
    axes = unit(rng.normal(size=(k, d)))
    radii = 10.0 ** rng.uniform(np.log10(0.003), np.log10(r_max), k)
    return anchors, axes, radii


def random_points(rng, anchors, count):
    """(count, k, d) attachment points 0.7 m to 3 m from the anchors, in every direction
    (behind the anchor too: wraps beyond 90 degrees)."""
    k, d = anchors.shape
    directions = unit(rng.normal(size=(count, k, d)))
    return anchors + directions * rng.uniform(0.7, 3.0, (count, k, 1))


def shortest_path(A, a, r, B):
    """The shortest path from A over the wheel to B, found numerically: (length, wrap angle,
    exit point).

    In the wheel's plane (the axis a and B; the wheel on B's side, touching the axis at A),
    the cable leaves the wheel at the angle theta: arc ``r theta``, then straight to B.  The
    straight part must not enter the wheel (it leaves outward: ``(B - P).(P - M) >= 0``);
    the shortest admissible path is found on a grid of exit angles and refined with
    ``minimize_scalar`` (the violation is penalised).  The length is flat (third order) on
    the admissible side of the optimum, so the exit angle is taken as where the admissible
    set begins (``brentq`` on the outward component).  Nothing of the closed form is used.
    """
    q = B - A
    s = float(q @ a)
    perp = q - s * a
    t_dir = perp / np.linalg.norm(perp)
    hB, vB = s, float(q @ t_dir)  # B in the plane's coordinates (along a, toward B's side)
    centre = np.array([0.0, r])

    def parts(theta):
        P = (r * np.sin(theta), r * (1.0 - np.cos(theta)))
        free = np.hypot(hB - P[0], vB - P[1])
        outward = ((hB - P[0]) * (P[0] - centre[0]) + (vB - P[1]) * (P[1] - centre[1])) / r
        return P, r * theta + free, outward

    def penalised(theta):  # theta a number or an array (the grid)
        _, length, outward = parts(theta)
        return length + 1e6 * np.maximum(0.0, -outward)

    grid = np.linspace(0.0, 2.0 * np.pi, 20001)
    j = int(np.argmin(penalised(grid)))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    sol = minimize_scalar(penalised, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
    length = parts(sol.x)[1]
    wrap = brentq(lambda theta: parts(theta)[2], lo, hi, xtol=1e-15)
    P = parts(wrap)[0]
    return length, wrap, A + P[0] * a + P[1] * t_dir


# --- lengths against the numerical shortest path ---------------------------------------

@pytest.mark.parametrize("d", [2, 3])
def test_lengths_are_the_shortest_path_over_the_wheel(d):
    rng = np.random.default_rng(200 + d)
    anchors, axes, radii = random_pulleys(rng, 5, d, r_max=0.3)
    B = random_points(rng, anchors, 12)
    g = pulley_geometry(anchors, axes, radii, B)
    assert np.all(g.status == PULLEY_OK)
    wraps = []
    for k in range(B.shape[0]):
        for i in range(anchors.shape[0]):
            A3 = np.append(anchors[i], 0.0) if d == 2 else anchors[i]
            a3 = np.append(axes[i], 0.0) if d == 2 else axes[i]
            B3 = np.append(B[k, i], 0.0) if d == 2 else B[k, i]
            length, wrap, exit_point = shortest_path(A3, a3, radii[i], B3)
            assert abs(g.lengths[k, i] - length) < 1e-10
            assert abs(g.wrap_angles[k, i] - wrap) < 1e-9
            assert np.linalg.norm(g.exit_points[k, i] - exit_point[:d]) < 1e-9 * radii[i]
            wraps.append(wrap)
    assert max(wraps) > 0.75 * np.pi and min(wraps) < 0.25 * np.pi  # behind and ahead of the anchors


@pytest.mark.parametrize("d", [2, 3])
def test_geometry_is_consistent(d):
    """C on the wheel, B - C tangent there and of the free length, M = A + r e, e unit and
    perpendicular to the axis, the length r beta + |B - C| + offset."""
    rng = np.random.default_rng(210 + d)
    anchors, axes, radii = random_pulleys(rng, 6, d)
    offsets = rng.uniform(0.0, 2.0, 6)
    B = random_points(rng, anchors, 50)
    g = pulley_geometry(anchors, axes, radii, B, offsets)
    assert np.all(g.status == PULLEY_OK)
    np.testing.assert_allclose(np.linalg.norm(g.exit_points - g.centers, axis=-1), np.broadcast_to(radii, (50, 6)),
                               rtol=1e-12)
    np.testing.assert_allclose(np.einsum("kid,kid->ki", B - g.exit_points, g.exit_points - g.centers), 0.0,
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(B - g.exit_points, axis=-1), g.free_lengths, rtol=1e-12)
    np.testing.assert_allclose(g.units, (g.exit_points - B) / g.free_lengths[..., None], atol=1e-12)
    np.testing.assert_allclose(g.centers, anchors + radii[:, None] * g.swivel, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(g.swivel, axis=-1), 1.0, rtol=1e-14)
    np.testing.assert_allclose(np.einsum("kid,id->ki", g.swivel, axes), 0.0, atol=1e-15)
    np.testing.assert_allclose(g.lengths, radii * g.wrap_angles + g.free_lengths + offsets, rtol=1e-15)
    assert np.all((g.wrap_angles >= 0) & (g.wrap_angles < 2 * np.pi))


def test_planar_is_the_spatial_model_in_the_plane():
    rng = np.random.default_rng(220)
    anchors, axes, radii = random_pulleys(rng, 4, 2)
    B = random_points(rng, anchors, 30)
    g2 = pulley_geometry(anchors, axes, radii, B)
    lift = lambda v: np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)
    g3 = pulley_geometry(lift(anchors), lift(axes), radii, lift(B))
    np.testing.assert_allclose(g2.lengths, g3.lengths, rtol=1e-14)
    np.testing.assert_allclose(g2.units, g3.units[..., :2], atol=1e-14)
    np.testing.assert_allclose(g2.unit_derivatives, g3.unit_derivatives[..., :2, :2], atol=1e-12)
    # the planar swivel angle says on which side of the axis B is: 0 left, pi right
    left = axes[:, 0] * (B - anchors)[..., 1] - axes[:, 1] * (B - anchors)[..., 0] > 0
    np.testing.assert_array_equal(g2.swivel_angles, np.where(left, 0.0, np.pi))


# --- the radius-to-zero limit: the point-anchor model -----------------------------------

@pytest.mark.parametrize("motion", ["2T", "3T"])
def test_radius_to_zero_is_the_point_anchor(motion):
    """l - |B - A| = r beta + (lf - |B - A|) is bounded by (2 pi + 1) r; at r = 1e-13 m it is
    below 1e-12 m (rounding in |B - A| is about 1e-16 m here); at r = 0 the pulley is the
    point anchor exactly."""

    class Cables:  # what _geometry reads of a robot
        def __init__(self, anchors, d):
            self.anchors, self.attachments, self.motion = anchors, np.zeros_like(anchors), MOTION_PATTERNS[motion]
            self.has_pulleys, self.length_offsets = False, np.zeros(len(anchors))

    rng = np.random.default_rng(230)
    d = MOTION_PATTERNS[motion].dim
    anchors, axes, _ = random_pulleys(rng, 6, d)
    B = random_points(rng, anchors, 40)
    cables = Cables(anchors, d)
    # a point robot has one attachment point p per pose: take one cable at a time
    point_L = np.linalg.norm(anchors - B, axis=-1)
    point_u = (anchors - B) / point_L[..., None]
    ref = geometry_arrays(cables, B[:, 0], np.broadcast_to(np.eye(d), (40, d, d)))
    np.testing.assert_allclose(ref.lengths[:, 0], point_L[:, 0], rtol=1e-15)
    eye = np.eye(d)
    point_du = -(eye - point_u[..., :, None] * point_u[..., None, :]) / point_L[..., None, None]
    for r in [1e-3, 1e-6, 1e-9, 1e-13]:
        g = pulley_geometry(anchors, axes, np.full(6, r), B)
        assert np.all(g.status == PULLEY_OK)
        assert np.max(np.abs(g.lengths - point_L)) <= (2 * np.pi + 1) * r + 1e-15
        assert np.max(np.abs(g.units - point_u)) <= 10 * r
    assert np.max(np.abs(g.lengths - point_L)) < 1e-12
    assert np.max(np.abs(g.unit_derivatives - point_du)) < 1e-11
    g0 = pulley_geometry(anchors, axes, np.zeros(6), B)
    assert np.all(g0.status == PULLEY_OK)
    np.testing.assert_allclose(g0.lengths, point_L, rtol=1e-15, atol=0)
    np.testing.assert_allclose(g0.units, point_u, rtol=0, atol=1e-15)
    np.testing.assert_allclose(g0.unit_derivatives, point_du, rtol=1e-14, atol=1e-15)


# --- derivatives against finite differences ----------------------------------------------

def central_difference(fun, B, step=1e-6):
    """d fun / dB (..., d) per coordinate of the points B (N, k, d), by central differences
    (``step`` m, a number or one per cable (k,))."""
    step = np.broadcast_to(np.asarray(step, dtype=float), B.shape[1:2])
    out = []
    for j in range(B.shape[-1]):
        dB = np.zeros_like(B)
        dB[..., j] = step
        diff = fun(B + dB) - fun(B - dB)
        out.append(diff / (2 * step).reshape(step.shape + (1,) * (diff.ndim - 2)))
    return np.stack(out, axis=-1)


@pytest.mark.parametrize("d", [2, 3])
def test_length_gradient_is_minus_the_unit_vector(d):
    """dl/dB = -u although both parts of l move: d(r beta)/dB = -r n / lf and
    d|B - C|/dB = t + r n / lf (finite differences of each part), and they cancel."""
    rng = np.random.default_rng(240 + d)
    anchors, axes, radii = random_pulleys(rng, 5, d, r_max=0.3)
    B = random_points(rng, anchors, 20)
    g = pulley_geometry(anchors, axes, radii, B)
    geo = lambda X: pulley_geometry(anchors, axes, radii, X)
    dl = central_difference(lambda X: geo(X).lengths, B)
    np.testing.assert_allclose(dl, -g.units, atol=1e-8)
    dwrap = central_difference(lambda X: radii * geo(X).wrap_angles, B)
    dfree = central_difference(lambda X: geo(X).free_lengths, B)
    expected = -radii[:, None] * g.normals / g.free_lengths[..., None]
    np.testing.assert_allclose(dwrap, expected, atol=1e-8)
    np.testing.assert_allclose(dfree, -g.units - expected, atol=1e-8)
    assert np.min(np.linalg.norm(dwrap, axis=-1) / radii) > 0.1  # each part moves; their sum is -u


@pytest.mark.parametrize("d", [2, 3])
def test_unit_vector_derivative_matches_finite_differences(d):
    rng = np.random.default_rng(250 + d)
    anchors, axes, radii = random_pulleys(rng, 5, d, r_max=0.3)
    B = random_points(rng, anchors, 20)
    g = pulley_geometry(anchors, axes, radii, B)
    du = central_difference(lambda X: pulley_geometry(anchors, axes, radii, X).units, B)
    np.testing.assert_allclose(du, g.unit_derivatives, atol=1e-7)
    np.testing.assert_allclose(g.unit_derivatives, np.swapaxes(g.unit_derivatives, -1, -2), atol=1e-15)
    # in the plane it is -(I - u u^T) / |B - C|, the free segment's as if C were fixed; in
    # space the swivel changes the out-of-plane term (sin(beta) / rho, not 1 / |B - C|)
    uu = g.units[..., :, None] * g.units[..., None, :]
    fixed_exit = -(np.eye(d) - uu) / g.free_lengths[..., None, None]
    if d == 2:
        np.testing.assert_allclose(g.unit_derivatives, fixed_exit, atol=1e-14)
    else:
        assert np.max(np.abs(g.unit_derivatives - fixed_exit)) > 1e-3


@pytest.mark.parametrize("d", [2, 3])
def test_derivatives_of_large_wraps(d):
    """B close behind the anchor, near the axis: wraps beyond 180 and 270 degrees (cos and
    sin of beta negative), where sin(beta) / rho is negative."""
    rng = np.random.default_rng(255 + d)
    anchors, axes, radii = random_pulleys(rng, 6, d)
    f = swivel_references(axes)
    side = np.cross(axes, f) if d == 3 else f
    B = []
    for _ in range(20):
        h = -radii * rng.uniform(0.5, 3.0, 6)
        rho = radii * rng.uniform(0.01, 0.05, 6)
        turn = rng.uniform(-np.pi, np.pi, 6)[:, None] if d == 3 else np.pi * rng.integers(0, 2, 6)[:, None]
        B.append(anchors + h[:, None] * axes + rho[:, None] * (np.cos(turn) * f + np.sin(turn) * side))
    B = np.array(B)
    g = pulley_geometry(anchors, axes, radii, B)
    assert np.all(g.ok)
    assert np.max(g.wrap_angles) > 1.5 * np.pi and np.min(g.wrap_angles) < 1.5 * np.pi
    step = 1e-5 * radii
    geo = lambda X: pulley_geometry(anchors, axes, radii, X)
    np.testing.assert_allclose(central_difference(lambda X: geo(X).lengths, B, step), -g.units, atol=1e-6)
    du = central_difference(lambda X: geo(X).units, B, step)
    scale = np.max(np.abs(g.unit_derivatives), axis=(-1, -2), keepdims=True)
    np.testing.assert_allclose(du / scale, g.unit_derivatives / scale, atol=1e-6)


def test_swivel_angle_and_symmetry_about_the_axis():
    """B turned about the axis by phi from the reference: swivel angle phi, the same length
    and wrap angle, the unit vector turned with it."""
    rng = np.random.default_rng(260)
    anchors, axes, radii = random_pulleys(rng, 4, 3)
    f = swivel_references(axes)
    np.testing.assert_allclose(np.einsum("id,id->i", f, axes), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(f, axis=-1), 1.0, rtol=1e-15)
    h, rho = rng.uniform(-1.0, 1.0, 4), rng.uniform(0.5, 1.5, 4)
    phis = np.linspace(-np.pi, np.pi, 13)[1:]
    g_ = np.cross(axes, f)
    B = np.stack([anchors + h[:, None] * axes + rho[:, None] * (np.cos(p) * f + np.sin(p) * g_) for p in phis])
    g = pulley_geometry(anchors, axes, radii, B)
    np.testing.assert_allclose(g.swivel_angles, np.broadcast_to(phis[:, None], (12, 4)), atol=1e-12)
    np.testing.assert_allclose(g.lengths, np.broadcast_to(g.lengths[0], (12, 4)), rtol=1e-13)
    np.testing.assert_allclose(g.wrap_angles, np.broadcast_to(g.wrap_angles[0], (12, 4)), atol=1e-13)
    # a vertical axis measures the swivel from x
    np.testing.assert_allclose(swivel_references([[0.0, 0.0, -1.0]]), [[1.0, 0.0, 0.0]])


# --- singular and invalid poses: flagged, never NaN --------------------------------------

def all_finite(g):
    return all(np.all(np.isfinite(getattr(g, name))) for name in FIELDS)


@pytest.mark.parametrize("d", [2, 3])
def test_point_on_the_axis_is_singular_with_the_limits(d):
    rng = np.random.default_rng(270 + d)
    anchors, axes, radii = random_pulleys(rng, 4, d)
    hs = np.array([0.8, 1.5, -0.9, -2.0])  # two in front of the anchor, two behind
    B = anchors + hs[:, None] * axes
    g = pulley_geometry(anchors, axes, radii, B)
    assert np.all(g.status == PULLEY_ON_AXIS) and all_finite(g)
    np.testing.assert_allclose(g.swivel[0], swivel_references(axes), atol=1e-15)
    # in front: straight along the axis; behind: beta = pi + 2 atan(r / |h|), free length |h|
    front, back = hs > 0, hs < 0
    np.testing.assert_allclose(g.lengths[0, front], hs[front], rtol=1e-15)
    np.testing.assert_allclose(g.units[0, front], -axes[front], atol=1e-15)
    wrap = np.pi + 2 * np.arctan(radii[back] / -hs[back])
    np.testing.assert_allclose(g.lengths[0, back], radii[back] * wrap - hs[back], rtol=1e-14)
    # the lengths are continuous across the axis, and in front du/dB is its limit
    off = np.stack([axes[:, 1], -axes[:, 0]], -1) if d == 2 else np.cross(axes, swivel_references(axes))
    near = pulley_geometry(anchors, axes, radii, B + 1e-9 * off)
    assert np.all(near.status == PULLEY_OK)
    np.testing.assert_allclose(near.lengths, g.lengths, atol=1e-8)
    np.testing.assert_allclose(near.unit_derivatives[0, front], g.unit_derivatives[0, front], atol=1e-7)
    limit = -(np.eye(d) - axes[front, :, None] * axes[front, None, :]) / hs[front, None, None]
    np.testing.assert_allclose(g.unit_derivatives[0, front], limit, atol=1e-14)


@pytest.mark.parametrize("d", [2, 3])
def test_point_inside_the_wheel_is_invalid(d):
    rng = np.random.default_rng(280 + d)
    anchors, axes, radii = random_pulleys(rng, 4, d)
    g0 = pulley_geometry(anchors, axes, radii, random_points(rng, anchors, 1))
    M, e = g0.centers[0], g0.swivel[0]
    cases = {
        "centre": M,
        "inside": M + 0.5 * radii[:, None] * unit(rng.normal(size=(4, d)) * 0.1 + e),
        "just inside": M + radii[:, None] * (1 - 1e-9) * e,
        "on the anchor": anchors,
    }
    for name, B in cases.items():
        g = pulley_geometry(anchors, axes, radii, B)
        assert np.all(g.status == PULLEY_INSIDE), name
        assert all_finite(g), name
        assert not np.any(g.ok), name
        np.testing.assert_array_equal(g.unit_derivatives, 0.0)
    assert np.all(pulley_geometry(anchors, axes, radii, M + radii[:, None] * (1 + 1e-6) * e).ok)
    # on the wheel, exactly (binary fractions): opposite the anchor and a quarter turn on
    A = np.zeros((2, d))
    a = np.zeros((2, d))
    a[:, 0] = 1.0
    B = np.zeros((2, d))
    B[0, 1], B[1, 0], B[1, 1] = 0.5, 0.25, 0.25
    g = pulley_geometry(A, a, [0.25, 0.25], B)
    np.testing.assert_array_equal(g.status, [[PULLEY_INSIDE, PULLEY_INSIDE]])
    assert all_finite(g)
    # a point anchor (r = 0) on its attachment: invalid as well, finite
    g = pulley_geometry(anchors, axes, np.zeros(4), anchors)
    assert np.all(g.status == PULLEY_INSIDE) and all_finite(g)


def test_status_is_per_cable_and_per_pose():
    anchors, axes, radii = np.zeros((2, 3)), np.array([[1.0, 0, 0], [0, 0, -1.0]]), np.array([0.05, 0.05])
    B = np.array([[[1.0, 0.5, 0.0], [0.3, 0.0, -1.0]],     # ok, ok
                  [[2.0, 0.0, 0.0], [0.0, 0.05, -0.05]],   # on the axis, inside
                  [[0.0, 0.1, 0.0], [0.0, 0.0, -3.0]]])    # on the wheel, on the axis
    g = pulley_geometry(anchors, axes, radii, B)
    np.testing.assert_array_equal(g.status, [[PULLEY_OK, PULLEY_OK], [PULLEY_ON_AXIS, PULLEY_INSIDE],
                                             [PULLEY_INSIDE, PULLEY_ON_AXIS]])
    assert all_finite(g)


# --- bad input, refused by name -----------------------------------------------------------

GOOD_AXES = [[0.0, 0.0, 2.0], [1.0, 1.0, 0.0]]


@pytest.mark.parametrize("radii, field", [
    ([0.05, 0.0], r"cables\[1\]\.pulley\.radius"),
    ([-0.05, 0.05], r"cables\[0\]\.pulley\.radius"),
    ([0.05, np.nan], r"cables\[1\]\.pulley\.radius"),
    ([np.inf, 0.05], r"cables\[0\]\.pulley\.radius"),
    ("abc", "radii"),
    ([0.05], "axes"),  # one radius, two axes
    ([[0.05, 0.05]], "radii"),
    ([True, 0.05], "radii"),
    (None, "radii"),
])
def test_bad_radius_refused_by_name(radii, field):
    with pytest.raises(ValueError, match=field):
        check_pulleys(radii, GOOD_AXES, 3)


@pytest.mark.parametrize("axes, field", [
    ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], r"cables\[0\]\.pulley\.axis.*nonzero"),
    ([[0.0, 0.0, 1.0], [np.nan, 0.0, 0.0]], r"cables\[1\]\.pulley\.axis.*finite"),
    ([[0.0, 0.0, 1.0], [np.inf, 0.0, 0.0]], r"cables\[1\]\.pulley\.axis.*finite"),
    ([[0.0, 0.0, 1.0], [1e-14, 0.0, 0.0]], r"cables\[1\]\.pulley\.axis"),
    ([[0.0, 1.0], [1.0, 0.0]], "axes"),
    ([[0.0, 0.0, 1.0]], "axes"),
    ([["x", 0.0, 1.0], [1.0, 0.0, 0.0]], "axes"),
    ([[False, 0.0, True], [1.0, 0.0, 0.0]], "axes"),
])
def test_bad_axis_refused_by_name(axes, field):
    with pytest.raises(ValueError, match=field):
        check_pulleys([0.05, 0.05], axes, 3)


def test_bad_offset_and_cable_indices():
    with pytest.raises(ValueError, match=r"cables\[1\]\.length_offset.*got -0\.1"):
        check_pulleys([0.05, 0.05], GOOD_AXES, 3, length_offsets=[0.0, -0.1])
    with pytest.raises(ValueError, match=r"cables\[0\]\.length_offset"):
        check_pulleys([0.05, 0.05], GOOD_AXES, 3, length_offsets=[np.nan, 0.0])
    with pytest.raises(ValueError, match="length_offsets"):
        check_pulleys([0.05, 0.05], GOOD_AXES, 3, length_offsets=[0.0])
    # the robot's cable index names the field
    with pytest.raises(ValueError, match=r"cables\[5\]\.pulley\.radius.*got -1\.0"):
        check_pulleys([0.05, -1.0], GOOD_AXES, 3, cables=[3, 5])
    with pytest.raises(ValueError, match="dim"):
        check_pulleys([0.05, 0.05], GOOD_AXES, 4)


def test_check_returns_clean_arrays():
    p = check_pulleys([0.05, 1], GOOD_AXES, 3, length_offsets=[0, 2])
    np.testing.assert_allclose(p.axes, [[0, 0, 1], [2 ** -0.5, 2 ** -0.5, 0]], rtol=1e-15)
    assert p.radii.dtype == np.float64 and p.radii.tolist() == [0.05, 1.0]
    assert p.length_offsets.tolist() == [0.0, 2.0]
    np.testing.assert_allclose(np.einsum("id,id->i", p.references, p.axes), 0.0, atol=1e-15)
    p2 = check_pulleys([0.05], [[0.0, -3.0]], 2)
    np.testing.assert_allclose(p2.axes, [[0.0, -1.0]])
    np.testing.assert_allclose(p2.references, [[1.0, 0.0]])


def test_geometry_refuses_bad_input_by_name():
    A = np.zeros((2, 3))
    B = np.ones((2, 3))
    with pytest.raises(ValueError, match=r"cables\[1\]\.pulley\.radius"):
        pulley_geometry(A, GOOD_AXES, [0.05, -0.01], B)
    with pytest.raises(ValueError, match=r"cables\[0\]\.pulley\.axis"):
        pulley_geometry(A, [[0, 0, 0], [1, 0, 0]], [0.05, 0.05], B)
    with pytest.raises(ValueError, match="points"):
        pulley_geometry(A, GOOD_AXES, [0.05, 0.05], np.ones((4, 3, 3)))
    with pytest.raises(ValueError, match="anchors"):
        pulley_geometry(np.zeros((2, 4)), GOOD_AXES, [0.05, 0.05], B)
    with pytest.raises(ValueError, match="anchors"):
        pulley_geometry([[np.nan, 0, 0], [0, 0, 0]], GOOD_AXES, [0.05, 0.05], B)
    with pytest.raises(ValueError, match="radii"):
        pulley_geometry(A, GOOD_AXES, [0.05, 0.05, 0.05], B)
    with pytest.raises(ValueError, match=r"points: expected finite numbers.*points\[0, 1, 2\] is nan"):
        pulley_geometry(A, GOOD_AXES, [0.05, 0.05], np.array([[[1.0, 1, 1], [1, 1, np.nan]]]))
    with pytest.raises(ValueError, match="points: expected finite"):
        pulley_lengths_and_units(A, GOOD_AXES, [0.05, 0.05], np.array([[1.0, 1, 1], [np.inf, 1, 1]]))
    # unnormalised axes are normalised; a radius of 0 is a point anchor
    g = pulley_geometry(A, [[0, 0, 5.0], [2.0, 2.0, 0]], [0.0, 0.05], B)
    assert g.lengths.shape == (1, 2) and np.all(g.status == PULLEY_OK)
    assert g.lengths[0, 0] == pytest.approx(np.sqrt(3.0), rel=1e-15)


# --- the compiled kernel against the NumPy definition ------------------------------------

def kernel_geometry(anchors, axes, radii, points, offsets=None):
    """The kernel's outputs over a batch, pose by pose (3-D form)."""
    P = kernel_arrays(anchors, axes, radii, offsets)
    k = P.radii.shape[0]
    out = {name: [] for name in FIELDS + ("status",)}
    lift = lambda v: np.ascontiguousarray(np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)
                                          if v.shape[-1] == 2 else v, dtype=np.float64)
    for Bk in lift(np.asarray(points, dtype=float)):
        vec = {name: np.empty((k, 3)) for name in ("swivel", "centers", "exit_points", "units", "normals")}
        du, sc, st = np.empty((k, 3, 3)), np.empty((k, 4)), np.empty(k, dtype=np.int64)
        pk.pulley_geometry_into(P.anchors, P.axes, P.references, P.radii, P.offsets, Bk, vec["swivel"],
                                vec["centers"], vec["exit_points"], vec["units"], vec["normals"], du, sc, st)
        for name, v in vec.items():
            out[name].append(v)
        out["unit_derivatives"].append(du)
        for j, name in enumerate(("wrap_angles", "free_lengths", "lengths", "swivel_angles")):
            out[name].append(sc[:, j])
        out["status"].append(st)
    return {name: np.array(v) for name, v in out.items()}


@pytest.mark.parametrize("d", [2, 3])
def test_kernel_matches_the_definition(d):
    rng = np.random.default_rng(290 + d)
    k = 8
    anchors, axes, radii = random_pulleys(rng, k, d, r_max=0.3)
    radii[0] = 0.0  # a point anchor
    offsets = rng.uniform(0.0, 1.0, k)
    B = random_points(rng, anchors, 30)
    B[3, 1] = anchors[1] + 1.2 * axes[1]          # on the axis, in front
    B[4, 2] = anchors[2] - 0.7 * axes[2]          # on the axis, behind
    B[5, 3] = anchors[3]                          # on the anchor
    B[6, 0] = anchors[0]                          # a point anchor on its attachment
    B[7, 0] = anchors[0] + 0.5 * axes[0]          # a point anchor on its axis: regular
    side = swivel_references(axes)[4]
    B[8, 4] = anchors[4] + radii[4] * (-0.8 * axes[4] + 0.02 * side)  # wrapped beyond 270 degrees
    g = pulley_geometry(anchors, axes, radii, B, offsets)
    kern = kernel_geometry(anchors, axes, radii, B, offsets)
    np.testing.assert_array_equal(kern["status"], g.status)
    assert {PULLEY_OK, PULLEY_ON_AXIS, PULLEY_INSIDE} <= set(g.status.ravel().tolist())
    assert g.status[7, 0] == PULLEY_OK
    assert g.status[8, 4] == PULLEY_OK and g.wrap_angles[8, 4] > 1.5 * np.pi
    for name in FIELDS:
        ours = getattr(g, name)
        theirs = kern[name][..., :d] if ours.ndim == 3 else kern[name]
        if name == "unit_derivatives":
            theirs = kern[name][..., :d, :d]
        np.testing.assert_allclose(theirs, ours, rtol=1e-13, atol=1e-13, err_msg=name)


def test_lengths_kernel_matches_the_definition():
    """The lean kernel (lengths, unit vectors, codes: the Jacobian's) against the NumPy
    definition and its own light NumPy form, singular and invalid poses included."""
    rng = np.random.default_rng(299)
    anchors, axes, radii = random_pulleys(rng, 8, 3)
    radii[0] = 0.0
    offsets = rng.uniform(0.0, 1.0, 8)
    B = random_points(rng, anchors, 25)
    B[1, 1] = anchors[1] - 0.7 * axes[1]
    B[2, 2] = anchors[2]
    P = kernel_arrays(anchors, axes, radii, offsets)
    g = pulley_geometry(anchors, axes, radii, B, offsets)
    lengths, units, status = pulley_lengths_and_units(anchors, axes, radii, B, offsets)
    np.testing.assert_array_equal(lengths, g.lengths)
    np.testing.assert_array_equal(units, g.units)
    np.testing.assert_array_equal(status, g.status)
    for k in range(B.shape[0]):
        u, L, st = np.empty((8, 3)), np.empty(8), np.empty(8, dtype=np.int64)
        pk.pulley_lengths_into(P.anchors, P.axes, P.references, P.radii, P.offsets, np.ascontiguousarray(B[k]),
                               u, L, st)
        np.testing.assert_allclose(L, g.lengths[k], rtol=1e-14)
        np.testing.assert_allclose(u, g.units[k], atol=1e-14)
        np.testing.assert_array_equal(st, g.status[k])
    assert {PULLEY_ON_AXIS, PULLEY_INSIDE} <= set(g.status.ravel().tolist())


def test_every_status_has_its_text():
    assert set(STATUS_TEXT) == {PULLEY_OK, PULLEY_ON_AXIS, PULLEY_INSIDE}


def test_tolerance_is_the_documented_one():
    assert PULLEY_TOL == 1e-12
    anchors, axes, radii = np.zeros((1, 3)), np.array([[1.0, 0, 0]]), np.array([0.05])
    g = pulley_geometry(anchors, axes, radii, np.array([[[1.0, 0.5e-12, 0.0]], [[1.0, 2e-12, 0.0]]]))
    np.testing.assert_array_equal(g.status[:, 0], [PULLEY_ON_AXIS, PULLEY_OK])
