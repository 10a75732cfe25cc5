"""What the viewer draws, computed apart from any server: pure NumPy functions.

Everything here is in the base frame, lifted to 3-D (planar robots lie in the plane
``z = 0``), so one drawing serves every motion pattern:

* :func:`cable_segments`: each cable's free segment, from its platform attachment to its
  anchor, or to the exit point of its pulley (the chord); :func:`cable_shapes` the free
  parts as drawn, a sagging cable's as its catenary (:func:`catenary_polyline`, from the
  unstrained lengths :func:`sag_lengths` finds for its tensions); :func:`pulley_drawing`: the pulleys' wheels,
  the cable wrapped on them (from the anchor to the exit point) and their swivel axes
  (docs/pulleys.md); :func:`wrap_segments` the wrapped parts as segments;
* :func:`tension_colors`: a colour per cable on a colour map between the tension limits,
  slack cables grey; :func:`dash_segments` splits slack cables into dashes
  (:func:`dash_polylines` along a polyline);
* :func:`stiffness_ellipsoid`: the ellipsoid of ``sym(K)`` at the platform with its
  smallest axis and the LBSC bound (see the function for what is drawn for each pattern);
* :func:`frame_edges`, :func:`platform_box`, :func:`pose_transform`, :func:`path_points`;
* :func:`robot_scene`: all of it for one pose and one set of tensions.

A cable over a pulley is drawn as the issue's model has it: from the anchor A along the
wheel by the wrap angle to the exit point C, then straight to the attachment point B; a
cable without a pulley straight from its anchor to B.  A cable with mass (docs/sag.md) is
drawn as the elastic catenary it hangs in (:data:`SAG_POINTS` points from B to A) where its
unstrained length at the frame is known; a massless cable stays the chord, exactly as
before (a robot without sag is drawn byte for byte as it was).

The server (:mod:`cdpr.viewer.server`) only sends these arrays to the browser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .._catenary_kernels import CAT_BELOW_MIN, CAT_OK, solve_unstrained_length
from .._spatial import lift_rotations, lift_vectors
from ..catenary import shape as catenary_shape
from ..catenary import solve as solve_catenary
from ..dynamics import gravity_term
from ..kinematics import cable_geometry
from ..pulleys import geometry_of, robot_pulleys
from ..robot import CableRobot, Pose, pose_arrays
from ..stiffness import stiffness

__all__ = [
    "COLORMAP", "SLACK_COLOR", "Ellipsoid", "RobotScene", "cable_segments", "colorbar_stops", "dash_segments",
    "displayed_colors", "ellipsoid_mesh", "ellipsoid_scale", "frame_edges", "frame_size", "is_slack",
    "linear_to_srgb", "path_points", "path_segments", "platform_box", "pose_transform", "robot_scene",
    "srgb_to_linear", "static_wrench", "stiffness_ellipsoid", "tension_colors", "vertex_colors", "workspace_points",
    "HOLDS_COLOR", "FAILS_COLOR", "PulleyDrawing", "pulley_drawing", "wrap_segments", "cable_polylines",
    "WHEEL_POINTS", "ARC_POINTS_PER_TURN", "AXIS_RADII", "wheel_segments",
    "SAG_POINTS", "cable_shapes", "catenary_polyline", "dash_polylines", "hanging_robot", "sag_lengths",
]

#: matplotlib colour map of the tensions, from the lower limit (dark blue) to the upper (dark red)
COLORMAP = "turbo"
#: colour of a slack cable (also drawn dashed)
SLACK_COLOR = (150, 150, 150)
#: a cable is slack when its tension is at most this fraction of its upper limit
SLACK_FRACTION = 1e-9


def frame_size(robot: CableRobot) -> float:
    """A characteristic size of the robot (m): the diagonal of the anchors' bounding box."""
    a = robot.anchors
    d = float(np.linalg.norm(a.max(axis=0) - a.min(axis=0)))
    return d if d > 0 else 1.0


def static_wrench(robot: CableRobot, pose: Pose | ArrayLike, external: ArrayLike | None = None) -> NDArray[np.float64]:
    """The wrench (m,) the cables must produce to hold the platform still at ``pose``.

    From ``M Xdd + C + g = A^T t + w_ext`` at rest: ``A^T t = g(X) - w_ext``.
    """
    w = np.asarray(gravity_term(robot, pose), dtype=float)
    if external is not None:
        w = w - np.asarray(external, dtype=float)
    return w


def is_slack(robot: CableRobot, tensions: ArrayLike) -> NDArray[np.bool_]:
    """Cables (n,) whose tension is (numerically) zero or negative."""
    t = np.asarray(tensions, dtype=float)
    return t <= SLACK_FRACTION * robot.tension_max


def tension_colors(robot: CableRobot, tensions: ArrayLike | None, slack: ArrayLike | None = None,
                   colormap: str = COLORMAP) -> NDArray[np.uint8]:
    """RGB colours (n, 3) of the cables: the colour map at ``(t - t_min) / (t_max - t_min)``.

    Each cable is placed between its own limits (clipped to them); slack cables
    (``slack``, default :func:`is_slack`) and all cables when ``tensions`` is None (no
    solution) get :data:`SLACK_COLOR`.
    """
    from matplotlib import colormaps

    n = robot.n_cables
    if tensions is None:
        return np.tile(np.array(SLACK_COLOR, dtype=np.uint8), (n, 1))
    t = np.asarray(tensions, dtype=float)
    span = np.maximum(robot.tension_max - robot.tension_min, 1e-12)
    s = np.clip((t - robot.tension_min) / span, 0.0, 1.0)
    rgb = np.asarray(colormaps[colormap](s)[:, :3] * 255.0 + 0.5, dtype=np.uint8)
    sl = is_slack(robot, t) if slack is None else np.asarray(slack, dtype=bool)
    rgb[sl] = SLACK_COLOR
    return rgb


def colorbar_stops(colormap: str = COLORMAP, n: int = 11, displayed: bool = False
                   ) -> list[tuple[float, tuple[int, int, int]]]:
    """``n`` stops ``(fraction, (r, g, b))`` of the colour map, for drawing a colour bar;
    ``displayed``: as the browser's scene shows them (:func:`displayed_colors`)."""
    from matplotlib import colormaps

    cm = colormaps[colormap]
    out = []
    for s in np.linspace(0.0, 1.0, n):
        rgb = np.asarray(np.asarray(cm(float(s))[:3]) * 255 + 0.5, dtype=np.uint8)
        if displayed:
            rgb = displayed_colors(vertex_colors(rgb))
        r, g, b = (int(v) for v in rgb)
        out.append((float(s), (r, g, b)))
    return out


#: points of a drawn wheel's circle (closed: the first point repeated at the end)
WHEEL_POINTS = 49
#: points of a drawn wrap arc per full turn (an arc has at least 2: its ends A and C)
ARC_POINTS_PER_TURN = 72
#: length of a drawn swivel axis, behind the anchor, in wheel radii
AXIS_RADII = 2.0


@dataclass(frozen=True)
class PulleyDrawing:
    """The pulleys at one pose, lifted to 3-D (planar robots in ``z = 0``), for the k cables
    that leave over one (docs/pulleys.md; all from :func:`cdpr.pulleys.geometry_of`).

    ``cables`` (k,): the robot's index of each; ``radii`` (k,) m; ``anchors`` A,
    ``centers`` M ``= A + r e``, ``exit_points`` C (k, 3) m; ``wheels`` (k, W, 3), m: each
    wheel's circle (radius r about M, in the plane of the swivel axis and the swivel
    direction e), closed (W = :data:`WHEEL_POINTS`, the first point repeated last), starting
    at A; ``arcs``: k arrays (P_i, 3), m, the cable wrapped on the wheel from A (first) to
    C (last), ``A + r sin(s) a + r (1 - cos s) e`` for s from 0 to the wrap angle (P_i
    from :data:`ARC_POINTS_PER_TURN`, at least 2); ``axes`` (k, 2, 3), m: the swivel axis
    from :data:`AXIS_RADII` radii behind A (where the cable comes from its winch) to A;
    ``wrap_angles`` beta (k,) rad; ``swivel_angles`` (k,) rad; ``status`` (k,) the
    ``PULLEY_*`` code (a drawing of a singular or invalid pose is finite, and meaningless
    where the status is not ``PULLEY_OK``).
    """

    cables: NDArray[np.intp]
    radii: NDArray[np.float64]
    anchors: NDArray[np.float64]
    centers: NDArray[np.float64]
    exit_points: NDArray[np.float64]
    wheels: NDArray[np.float64]
    arcs: tuple[NDArray[np.float64], ...]
    axes: NDArray[np.float64]
    wrap_angles: NDArray[np.float64]
    swivel_angles: NDArray[np.float64]
    status: NDArray[np.int64]


def _attachment_points(robot: CableRobot, pose: Pose | ArrayLike) -> NDArray[np.float64]:
    """The attachment points ``B_i = p + R b_i`` (n, d), m, base frame."""
    p, R, _ = pose_arrays(robot, pose)
    return np.asarray(p[0][None, :] + robot.attachments @ R[0].T, dtype=np.float64)


def pulley_drawing(robot: CableRobot, pose: Pose | ArrayLike) -> PulleyDrawing | None:
    """The robot's pulleys at ``pose`` (:class:`PulleyDrawing`); None without pulleys.

    Never raises for a pose where a pulley has no geometry (the attachment point inside its
    wheel, or on its swivel axis): the drawing is finite there and ``status`` says so.
    """
    if not robot.has_pulleys:
        return None
    idx = np.flatnonzero(robot.pulley_radii > 0.0)
    B = _attachment_points(robot, pose)
    g = geometry_of(robot.anchors, robot_pulleys(robot), B[None])
    r = robot.pulley_radii[idx]
    A = lift_vectors(robot.anchors[idx])
    a = lift_vectors(robot.pulley_axes[idx])
    e = lift_vectors(g.swivel[0, idx])
    beta = g.wrap_angles[0, idx]

    def on_wheel(k: int, s: NDArray[np.float64]) -> NDArray[np.float64]:
        return A[k] + r[k] * (np.sin(s)[:, None] * a[k] + (1.0 - np.cos(s))[:, None] * e[k])

    turn = np.linspace(0.0, 2.0 * np.pi, WHEEL_POINTS)[None, :, None]
    wheels = A[:, None] + r[:, None, None] * (np.sin(turn) * a[:, None] + (1.0 - np.cos(turn)) * e[:, None])
    wheels[:, -1] = wheels[:, 0]  # closed exactly
    arcs = []
    for k in range(len(idx)):
        count = max(2, int(np.ceil(ARC_POINTS_PER_TURN * beta[k] / (2.0 * np.pi))) + 1)
        arc = on_wheel(k, np.linspace(0.0, beta[k], count))
        arc[0] = A[k]
        arc[-1] = lift_vectors(g.exit_points[0, idx[k]])  # the model's exit point, exactly
        arcs.append(arc)
    axes = np.stack([A - AXIS_RADII * r[:, None] * a, A], axis=1)
    return PulleyDrawing(cables=idx, radii=r.copy(), anchors=A, centers=lift_vectors(g.centers[0, idx]),
                         exit_points=lift_vectors(g.exit_points[0, idx]), wheels=wheels, arcs=tuple(arcs),
                         axes=axes, wrap_angles=beta.copy(), swivel_angles=g.swivel_angles[0, idx].copy(),
                         status=g.status[0, idx].copy())


def cable_segments(robot: CableRobot, pose: Pose | ArrayLike,
                   pulleys: PulleyDrawing | None = None) -> NDArray[np.float64]:
    """The cables' free segments (n, 2, 3): from the platform point ``B_i = p + R b_i`` to the
    anchor ``a_i``, or, for a cable over a pulley, to the pulley's exit point ``C_i``.

    ``pulleys``: the :func:`pulley_drawing` at ``pose`` when the caller has it (else
    computed).  ``ValueError`` where a cable has no geometry (zero length, an attachment
    point inside a wheel or on a swivel axis), as :func:`cdpr.kinematics.cable_geometry`.
    """
    p, R, _ = pose_arrays(robot, pose)
    g = cable_geometry(robot, Pose(p[0], R[0]))
    start = lift_vectors(p[0][None, :] + g.r[0])
    end = lift_vectors(robot.anchors).copy()
    if robot.has_pulleys:
        drawn = pulley_drawing(robot, Pose(p[0], R[0])) if pulleys is None else pulleys
        assert drawn is not None
        end[drawn.cables] = drawn.exit_points
    return np.stack([start, end], axis=1)


def cable_polylines(robot: CableRobot, pose: Pose | ArrayLike, pulleys: PulleyDrawing | None = None,
                    unstrained_lengths: ArrayLike | None = None) -> list[NDArray[np.float64]]:
    """Each cable as one polyline (P_i, 3), m, from its attachment point B to its anchor A:
    ``[B, A]``, or over a pulley ``[B, C, ..., A]`` (the free segment, then the wrap arc
    from the exit point back to the anchor).  ``unstrained_lengths`` (n,) m, for a robot
    with sagging cables: each sagging cable with a finite length is its catenary
    (:func:`cable_shapes`; NaN, a straight cable, or None: the chord).  ``pulleys`` and
    errors as :func:`cable_segments`."""
    if robot.has_pulleys and pulleys is None:
        pulleys = pulley_drawing(robot, pose)
    segs = cable_segments(robot, pose, pulleys)
    if unstrained_lengths is not None and robot.has_sag:
        lines = cable_shapes(robot, pose, unstrained_lengths, segs)
    else:
        lines = [s.copy() for s in segs]
    if pulleys is not None:
        for k, i in enumerate(pulleys.cables):
            lines[int(i)] = np.concatenate([segs[i, :1], pulleys.arcs[k][::-1]])
    return lines


#: points of a sagging cable's drawn catenary, its ends included (24 segments, one point at
#: the middle of the unstrained length): a chord of a parabola of sag f over 1/24 of the
#: span departs from it by f / 24^2 = 0.17 % of f, below a pixel for any sag a picture shows
SAG_POINTS = 25


def _sag_frame(robot: CableRobot, pose: Pose | ArrayLike
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(B (n, 3), A (n, 3), up (3,))``: attachment points and anchors lifted to 3-D and the
    unit vector against gravity (docs/sag.md: the catenary's vertical)."""
    B = lift_vectors(_attachment_points(robot, pose))
    A = lift_vectors(np.asarray(robot.anchors, dtype=np.float64))
    g = np.zeros(3) if robot.gravity is None else lift_vectors(np.asarray(robot.gravity, dtype=np.float64))
    norm = float(np.linalg.norm(g))
    up = -g / norm if norm > 0 else np.array([0.0, 1.0, 0.0] if robot.motion.dim == 2 else [0.0, 0.0, 1.0])
    return B, A, up


def _span(A: NDArray[np.float64], B: NDArray[np.float64], up: NDArray[np.float64]
          ) -> tuple[float, float, NDArray[np.float64]]:
    """``(lh, h, e_h)``: the horizontal span (m) from B to A, the rise of A above B (m) and
    the horizontal unit vector from B toward A (zero for a vertical cable)."""
    d = A - B
    h = float(d @ up)
    e = d - h * up
    lh = float(np.linalg.norm(e))
    return lh, h, (e / lh if lh > 0 else np.zeros(3))


def catenary_polyline(anchor: ArrayLike, attachment: ArrayLike, up: ArrayLike, unstrained_length: float,
                      weight: float, EA: float, points: int = SAG_POINTS) -> NDArray[np.float64]:
    """The elastic catenary (docs/sag.md) from the attachment point B (first row) to the anchor
    A (last row) as ``points`` (>= 2) points (points, 3), m: the points at equal steps of the
    unstrained coordinate s, ``B + x(s) e_h + z(s) up`` with ``x, z`` of
    :func:`cdpr.catenary.shape` at the end forces :func:`cdpr.catenary.solve` finds for the
    span and rise of A from B.  ``anchor``, ``attachment`` (3,) m, ``up`` (3,) the unit vector
    against gravity, ``unstrained_length`` L0 (m, > 0), ``weight`` w (N per unstrained m),
    ``EA`` (N).  The first and last rows are B and A exactly (the solve's end lands on A to its
    tolerance, 1e-12 of the span).  ``ValueError`` where the catenary cannot be solved."""
    A = np.asarray(anchor, dtype=np.float64)
    B = np.asarray(attachment, dtype=np.float64)
    u = np.asarray(up, dtype=np.float64)
    if int(points) < 2:
        raise ValueError(f"points {points!r}: a polyline needs at least 2")
    lh, h, e = _span(A, B, u)
    sol = solve_catenary(lh, h, float(unstrained_length), float(weight), float(EA))
    if not (sol.success and np.isfinite(sol.H) and np.isfinite(sol.V)):
        raise ValueError(f"the catenary of unstrained length {unstrained_length:g} m over span {lh:g} m, rise "
                         f"{h:g} m could not be solved (status {sol.status})")
    sxz = catenary_shape(sol.H, sol.V, float(unstrained_length), float(weight), float(EA), int(points))
    out = B[None, :] + sxz[:, 1:2] * e[None, :] + sxz[:, 2:3] * u[None, :]
    out[0], out[-1] = B, A
    return np.asarray(out, dtype=np.float64)


def sag_lengths(robot: CableRobot, pose: Pose | ArrayLike, tensions: ArrayLike | None,
                slack: ArrayLike | None = None) -> NDArray[np.float64]:
    """The unstrained lengths (n,) m a drawing gives the sagging cables from their tension
    magnitudes at the attachment points (N, as the tension methods return them and as a
    simulation logs the plant's): each sagging cable's taut-branch length
    (:func:`cdpr.statics.unstrained_lengths`'s), the catenary that pulls on the platform with
    that tension at ``pose``; a tension below the least its weight allows there: the length
    of that least tension (the most a catenary of that span can sag on its taut branch).
    NaN (drawn as the chord) for a straight cable, a slack one (``slack``, default
    :func:`is_slack`: no tension, no length to draw: a plant's cable with no rest length, a
    broken one), a tension that is not finite, or one whose length cannot be found;
    ``tensions`` None: all NaN.

    A simulation does not log its rest lengths: from a run's tensions this is the plant's
    own catenary wherever its cable is on the taut branch (every taut cable; a cable paid
    out so far that its tension rises again as it hangs lower would be drawn on the taut
    branch of that tension, sagging less than it does)."""
    n = robot.n_cables
    out = np.full(n, np.nan)
    if tensions is None or not robot.has_sag:
        return out
    t = np.asarray(tensions, dtype=np.float64)
    finite = np.isfinite(t)
    sl = is_slack(robot, np.where(finite, t, 0.0)) if slack is None else np.asarray(slack, dtype=bool)
    sl = sl | ~finite
    B, A, up = _sag_frame(robot, pose)
    w, EA = robot.cable_weights, robot.axial_rigidity
    for i in np.flatnonzero((robot.cable_mass_per_length > 0.0) & (w > 0.0) & ~sl):
        lh, h, _ = _span(A[i], B[i], up)
        L0, _, _, st, tmin = solve_unstrained_length(lh, h, float(t[i]), float(w[i]), float(EA[i]))
        if st == CAT_BELOW_MIN and np.isfinite(tmin):
            L0, _, _, st, _ = solve_unstrained_length(lh, h, float(tmin) * (1.0 + 1e-9), float(w[i]), float(EA[i]))
        if st == CAT_OK and np.isfinite(L0) and L0 > 0:
            out[i] = L0
    return out


def cable_shapes(robot: CableRobot, pose: Pose | ArrayLike, unstrained_lengths: ArrayLike | None,
                 segments: NDArray[np.float64] | None = None, points: int = SAG_POINTS
                 ) -> list[NDArray[np.float64]]:
    """Each cable's free part as drawn, a polyline (P_i, 3), m, from its attachment point B to
    its anchor (or its pulley's exit point): a sagging cable (``mass_per_length > 0`` and a
    weight) with a finite positive length in ``unstrained_lengths`` (n,) m is its catenary
    (:func:`catenary_polyline`, ``points`` points); every other cable (massless, a NaN
    length, or ``unstrained_lengths`` None) its chord ``[B, A]`` (2 points, the rows of
    :func:`cable_segments`, which ``segments`` gives when the caller has them).  A catenary
    that cannot be solved is drawn as the chord."""
    segs = cable_segments(robot, pose) if segments is None else segments
    lines = [s.copy() for s in segs]
    if unstrained_lengths is None or not robot.has_sag:
        return lines
    L0 = np.asarray(unstrained_lengths, dtype=np.float64)
    if L0.shape != (robot.n_cables,):
        raise ValueError(f"unstrained_lengths: expected {robot.n_cables} lengths (m), one per cable; got shape "
                         f"{L0.shape}")
    B, A, up = _sag_frame(robot, pose)
    w, EA = robot.cable_weights, robot.axial_rigidity
    for i in np.flatnonzero(robot.cable_mass_per_length > 0.0):
        if not (w[i] > 0.0 and np.isfinite(L0[i]) and L0[i] > 0.0):
            continue
        try:
            line = catenary_polyline(A[i], B[i], up, float(L0[i]), float(w[i]), float(EA[i]), points)
        except ValueError:
            continue
        line[0], line[-1] = segs[i, 0], segs[i, 1]
        lines[int(i)] = line
    return lines


def wrap_segments(pulleys: PulleyDrawing | None, colors: ArrayLike | None = None
                  ) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """The wrapped parts of the cables as segments (s, 2, 3), m, and their colours (s, 2, 3):
    ``colors`` (n, 3) uint8 are the robot's cables' (each arc gets its cable's; default
    black).  No pulleys: empty arrays."""
    if pulleys is None or not len(pulleys.cables):
        return np.zeros((0, 2, 3)), np.zeros((0, 2, 3), dtype=np.uint8)
    segs, cols = [], []
    for k, i in enumerate(pulleys.cables):
        arc = pulleys.arcs[k]
        segs.append(np.stack([arc[:-1], arc[1:]], axis=1))
        c = np.zeros(3, dtype=np.uint8) if colors is None else np.asarray(colors, dtype=np.uint8)[int(i)]
        cols.append(np.tile(c, (len(arc) - 1, 2, 1)))
    return np.concatenate(segs), np.concatenate(cols).astype(np.uint8)


def wheel_segments(pulleys: PulleyDrawing | None) -> NDArray[np.float64]:
    """The wheels' circles as segments (k (W - 1), 2, 3), m (empty without pulleys)."""
    if pulleys is None or not len(pulleys.cables):
        return np.zeros((0, 2, 3))
    w = pulleys.wheels
    return np.stack([w[:, :-1], w[:, 1:]], axis=2).reshape(-1, 2, 3)


def dash_segments(segments: ArrayLike, colors: ArrayLike, dashed: ArrayLike, dash: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """Segments (k, 2, 3) and colours (k, 2, 3) with the ``dashed`` ones cut into dashes.

    A dashed segment becomes pieces of length ``dash`` (m) with gaps of the same length
    (at least one piece); the others are kept whole.
    """
    seg = np.asarray(segments, dtype=float)
    col = np.asarray(colors, dtype=np.uint8)
    dashed = np.asarray(dashed, dtype=bool)
    out_s: list[NDArray[np.float64]] = []
    out_c: list[NDArray[np.uint8]] = []
    for s, c, d in zip(seg, col, dashed):
        if not d:
            out_s.append(s[None])
            out_c.append(np.tile(c, (1, 2, 1)))
            continue
        length = float(np.linalg.norm(s[1] - s[0]))
        k = max(1, int(length / (2 * dash)))
        f0 = np.arange(k) * 2.0 / (2 * k - 1)
        f1 = f0 + 1.0 / (2 * k - 1)
        pieces = np.stack([s[0] + f0[:, None] * (s[1] - s[0]), s[0] + np.minimum(f1, 1.0)[:, None] * (s[1] - s[0])],
                          axis=1)
        out_s.append(pieces)
        out_c.append(np.tile(c, (k, 2, 1)))
    return np.concatenate(out_s), np.concatenate(out_c).astype(np.uint8)


def dash_polylines(lines: list[NDArray[np.float64]] | tuple[NDArray[np.float64], ...], colors: ArrayLike,
                   dashed: ArrayLike, dash: float) -> tuple[NDArray[np.float64], NDArray[np.uint8]]:
    """Polylines (each (P_i, 3), m) as segments (k, 2, 3) and their colours (k, 2, 3): the
    consecutive points of each, the ``dashed`` ones cut into dashes along their length
    (``colors`` (n, 3) uint8, one per polyline).  A dashed polyline of length ``L`` gets
    ``k = max(1, int(L / (2 dash)))`` dashes of length ``L / (2k - 1)`` with gaps of that
    length, measured along it (a 2-point polyline is dashed as :func:`dash_segments` dashes
    its segment)."""
    col = np.asarray(colors, dtype=np.uint8)
    dashed = np.asarray(dashed, dtype=bool)
    out_s: list[NDArray[np.float64]] = []
    out_c: list[NDArray[np.uint8]] = []
    for line, c, d in zip(lines, col, dashed):
        pts = np.asarray(line, dtype=np.float64)
        if not d:
            out_s.append(np.stack([pts[:-1], pts[1:]], axis=1))
            out_c.append(np.tile(c, (len(pts) - 1, 2, 1)))
            continue
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        total = float(arc[-1])
        k = max(1, int(total / (2 * dash)))
        piece = total / (2 * k - 1)

        def at(s: float) -> NDArray[np.float64]:
            return np.array([np.interp(s, arc, pts[:, j]) for j in range(3)])

        for j in range(k):
            a, b = 2 * j * piece, min((2 * j + 1) * piece, total)
            inner = pts[(arc > a) & (arc < b)]
            chain = np.vstack([at(a)[None], inner, at(b)[None]])
            out_s.append(np.stack([chain[:-1], chain[1:]], axis=1))
            out_c.append(np.tile(c, (len(chain) - 1, 2, 1)))
    return np.concatenate(out_s), np.concatenate(out_c).astype(np.uint8)


def frame_edges(robot: CableRobot) -> NDArray[np.float64]:
    """Edges (k, 2, 3) of the anchors' bounding box (a rectangle for planar robots)."""
    a = lift_vectors(robot.anchors)
    lo, hi = a.min(axis=0), a.max(axis=0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            diff = np.abs(corners[i] - corners[j]) > 0
            if diff.sum() == 1:
                edges.append((corners[i], corners[j]))
    if not edges:
        return np.zeros((0, 2, 3))
    return np.unique(np.round(np.array(edges), 12), axis=0)


def platform_box(robot: CableRobot) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
    """The platform as a box around its attachment points, in the platform frame.

    Returns ``(vertices (8, 3), faces (12, 3))``; None for point masses (drawn as a ball).
    Every side is at least 2% of :func:`frame_size` (a planar plate gets that thickness).
    """
    if robot.motion.is_point:
        return None
    b = lift_vectors(robot.attachments)
    lo, hi = b.min(axis=0), b.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    half = np.maximum(half, 0.01 * frame_size(robot))
    v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    vertices = centre + v * half
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], dtype=np.int64)
    return vertices, faces


def pose_transform(robot: CableRobot, pose: Pose | ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The platform's position (3,) and orientation as a quaternion ``(w, x, y, z)`` (4,)."""
    p, R, _ = pose_arrays(robot, pose)
    R3 = lift_rotations(R[0])
    x, y, z, w = Rotation.from_matrix(R3).as_quat()
    return lift_vectors(p[0]), np.array([w, x, y, z])


def path_points(robot: CableRobot, poses: ArrayLike) -> NDArray[np.float64]:
    """Positions (N, 3) of a path of array-form poses (N, m)."""
    x = np.asarray(poses, dtype=float).reshape(-1, robot.dof)
    return lift_vectors(x[:, : robot.motion.dim])


def path_segments(points: ArrayLike) -> NDArray[np.float64]:
    """Consecutive points (N, 3) as segments (N - 1, 2, 3)."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return np.zeros((0, 2, 3))
    return np.stack([pts[:-1], pts[1:]], axis=1)


# --- colours in the browser ------------------------------------------------------------
# viser's client (three.js through react-three-fiber) takes per-vertex colours as linear
# RGB and tone-maps the picture (ACES filmic, exposure 1) before the sRGB encoding, as it
# does for colours given as one value.  The viewer sends the colour map's colours
# linearised (so both paths agree) and shows in its panel the colour a cable will have on
# the screen, :func:`displayed_colors`, so the colour bar and the scene match.
_ACES_IN = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]])
_ACES_OUT = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]])


def srgb_to_linear(c: ArrayLike) -> NDArray[np.float64]:
    """sRGB components in [0, 1] to linear ones."""
    x = np.asarray(c, dtype=np.float64)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: ArrayLike) -> NDArray[np.float64]:
    """Linear components in [0, 1] to sRGB ones."""
    x = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def vertex_colors(rgb: ArrayLike) -> NDArray[np.uint8]:
    """The per-vertex colours (uint8, linear) to send for sRGB colours ``rgb`` (..., 3) uint8."""
    lin = srgb_to_linear(np.asarray(rgb, dtype=float) / 255.0)
    return np.asarray(np.round(lin * 255.0), dtype=np.uint8)


def displayed_colors(vertex: ArrayLike) -> NDArray[np.uint8]:
    """The sRGB colour (..., 3) uint8 on the screen of per-vertex colours ``vertex`` (uint8):
    three.js's ACES filmic tone mapping, then the sRGB encoding."""
    v = np.asarray(vertex, dtype=float) / 255.0 / 0.6
    v = v @ _ACES_IN.T
    v = (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081)
    v = np.clip(v @ _ACES_OUT.T, 0.0, 1.0)
    return np.asarray(np.round(linear_to_srgb(v) * 255.0), dtype=np.uint8)


@dataclass(frozen=True)
class Ellipsoid:
    """The stiffness ellipsoid drawn at the platform.

    ``center`` (3,); ``axes`` (3, 3) unit directions as columns; ``radii`` (3,) drawn
    semi-axes (m of the scene): ``scale / sqrt(lambda)`` for each eigenvalue ``lambda``
    of the drawn matrix, the surface ``dX^T sym(K) dX = scale^2`` (equal elastic energy),
    so the *longest* axis is the *least stiff* direction.  ``eigenvalues`` (3,) of the
    drawn matrix (a planar ``2T`` ellipse has 2 and a flat third axis, eigenvalue inf).
    ``min_axis`` (3,): the direction of the smallest eigenvalue of the drawn matrix.
    ``lam_min``: the smallest eigenvalue of the whole ``sym(K)`` (what LBSC bounds).
    ``bound_radius``: ``scale / sqrt(sigma_min)`` (the LBSC bound as a sphere: the bound
    holds when the ellipsoid lies within it), None without a positive bound;
    ``meets_bound``: ``lam_min >= sigma_min`` (None without a bound).  ``drawn``: which
    matrix is drawn, in words.  ``definite``: every eigenvalue of the drawn matrix is
    positive (otherwise there is no ellipsoid: the radii along the others are capped).
    """

    center: NDArray[np.float64]
    axes: NDArray[np.float64]
    radii: NDArray[np.float64]
    eigenvalues: NDArray[np.float64]
    min_axis: NDArray[np.float64]
    lam_min: float
    bound_radius: float | None
    meets_bound: bool | None
    drawn: str
    definite: bool = True


def ellipsoid_scale(robot: CableRobot, reference: float, fraction: float = 0.12) -> float:
    """The scale that draws a stiffness ``reference`` (> 0) as a radius of ``fraction`` of the frame."""
    ref = reference if np.isfinite(reference) and reference > 0 else 1.0
    return fraction * frame_size(robot) * float(np.sqrt(ref))


def stiffness_ellipsoid(robot: CableRobot, pose: Pose | ArrayLike, tensions: ArrayLike, scale: float,
                        sigma_min: float | None = None, cap: float | None = None,
                        slack: ArrayLike | None = None) -> Ellipsoid:
    """The ellipsoid of ``sym(K)`` (physical sign, :func:`cdpr.stiffness`) at ``pose``.

    What is drawn, per motion pattern (the base frame's axes):

    * ``2T``: the ellipse of the 2x2 ``sym(K)`` (N/m) in the plane;
    * ``3T``: the ellipsoid of the 3x3 ``sym(K)`` (N/m);
    * ``1R2T``: the ellipsoid of the whole 3x3 ``sym(K)`` in the coordinates
      ``(x, y, phi)``, the rotation ``phi`` drawn along the plane's normal (unweighted,
      as the LBSC bound is);
    * ``3R3T``: the ellipsoid of the translational 3x3 block (N/m); the 6x6 matrix has
      no picture in space, and its smallest eigenvalue ``lam_min`` is reported apart.

    Radii are ``scale / sqrt(lambda)``, capped at ``cap`` (default half the frame size)
    for eigenvalues near zero or negative (unstable).  ``slack`` (n,) cables count with
    zero tension and zero stiffness.
    """
    t = np.asarray(tensions, dtype=float)
    k = robot.cable_stiffness
    if slack is not None:
        sl = np.asarray(slack, dtype=bool)
        t, k = np.where(sl, 0.0, t), np.where(sl, 0.0, k)
    S = stiffness(robot, pose, t, cable_stiffness=k).symmetric
    lam_full = np.linalg.eigvalsh(S)
    lam_min = float(lam_full[0])
    name = robot.motion.name
    if name == "3R3T":
        D = S[:3, :3]
        drawn = "translational block of sym(K) (N/m)"
    else:
        D = S
        drawn = {"2T": "sym(K) (N/m), an ellipse in the plane", "3T": "sym(K) (N/m)",
                 "1R2T": "sym(K) in (x, y, phi): phi along the plane's normal"}[name]
    lam, vec = np.linalg.eigh(D)
    if D.shape[0] == 2:  # a flat third axis along z
        lam = np.append(lam, np.inf)
        vec = np.block([[vec, np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]])
    cap = 0.5 * frame_size(robot) if cap is None else cap
    with np.errstate(divide="ignore", invalid="ignore"):
        radii = np.where(lam > 0, scale / np.sqrt(np.where(lam > 0, lam, 1.0)), cap)
    radii = np.minimum(radii, cap)
    if D.shape[0] == 2:
        radii[2] = 0.004 * frame_size(robot)
    p, _, _ = pose_arrays(robot, pose)
    bound = float(sigma_min) if sigma_min is not None and sigma_min > 0 else None
    return Ellipsoid(center=lift_vectors(p[0]), axes=vec, radii=radii, eigenvalues=lam, min_axis=vec[:, 0].copy(),
                     lam_min=lam_min, bound_radius=None if bound is None else scale / np.sqrt(bound),
                     meets_bound=None if bound is None else bool(lam_min >= bound * (1 - 1e-9)), drawn=drawn,
                     definite=bool(np.all(lam > 0)))


def ellipsoid_mesh(ell: Ellipsoid, resolution: int = 24) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """A triangle mesh ``(vertices (V, 3), faces (F, 3))`` of the ellipsoid's surface."""
    u = np.linspace(0.0, np.pi, resolution // 2 + 1)
    v = np.linspace(0.0, 2 * np.pi, resolution, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    unit = np.stack([np.sin(uu) * np.cos(vv), np.sin(uu) * np.sin(vv), np.cos(uu)], axis=-1).reshape(-1, 3)
    vertices = ell.center + (unit * ell.radii) @ ell.axes.T
    nu, nv = len(u), len(v)
    faces = []
    for i in range(nu - 1):
        for j in range(nv):
            a, b = i * nv + j, i * nv + (j + 1) % nv
            c, d = (i + 1) * nv + j, (i + 1) * nv + (j + 1) % nv
            faces.append((a, c, b))
            faces.append((b, c, d))
    return vertices, np.asarray(faces, dtype=np.int64)


#: colours of a workspace mask: where the condition holds, where it fails
HOLDS_COLOR = (30, 160, 60)
FAILS_COLOR = (215, 70, 70)


def workspace_points(robot: CableRobot, positions: ArrayLike, values: ArrayLike, *, only_holding: bool = False,
                     max_points: int = 200_000, colormap: str = COLORMAP
                     ) -> tuple[NDArray[np.float64], NDArray[np.uint8], tuple[float, float] | None]:
    """A workspace result as a point cloud: ``(points (k, 3), colours (k, 3), range)``.

    ``positions`` (N, d) m; ``values`` (N,) a mask (bool: :data:`HOLDS_COLOR` where it
    holds, :data:`FAILS_COLOR` where not) or a metric (float: the colour map over its
    finite values, whose ``(min, max)`` is returned as ``range``; not finite: grey).
    ``only_holding`` keeps only the points where the mask holds (the metric is finite).
    More than ``max_points`` points are thinned by an even stride.
    """
    pos = lift_vectors(np.asarray(positions, dtype=np.float64).reshape(-1, robot.motion.dim))
    v = np.asarray(values)
    if v.shape != (pos.shape[0],):
        raise ValueError(f"values must have shape ({pos.shape[0]},), one per position; got {v.shape}")
    rng: tuple[float, float] | None = None
    if v.dtype == bool:
        keep = v if only_holding else np.ones(len(v), dtype=bool)
        colors = np.where(v[:, None], np.array(HOLDS_COLOR, np.uint8), np.array(FAILS_COLOR, np.uint8))
    else:
        from matplotlib import colormaps

        f = v.astype(np.float64)
        fin = np.isfinite(f)
        keep = fin if only_holding else np.ones(len(f), dtype=bool)
        colors = np.tile(np.array(SLACK_COLOR, np.uint8), (len(f), 1))
        if fin.any():
            lo, hi = float(f[fin].min()), float(f[fin].max())
            rng = (lo, hi)
            s = (f[fin] - lo) / (hi - lo) if hi > lo else np.full(int(fin.sum()), 0.5)
            colors[fin] = np.asarray(colormaps[colormap](s)[:, :3] * 255.0 + 0.5, dtype=np.uint8)
    idx = np.flatnonzero(keep)
    if len(idx) > max_points:
        idx = idx[:: int(np.ceil(len(idx) / max_points))]
    return pos[idx], np.asarray(colors[idx], dtype=np.uint8), rng


@dataclass(frozen=True)
class RobotScene:
    """Everything drawn for one pose: the cables' free segments (n, 2, 3) (the chords) and
    their colours (n, 3), which are slack (n,), the platform's position (3,) and quaternion
    (4,), the ellipsoid, and the pulleys (their wheels and the cables wrapped on them; None
    without).  For a robot with sagging cables (``robot.has_sag``): ``shapes``, each cable's
    free part as drawn (:func:`cable_shapes`: a sagging cable's catenary, the others' chord),
    and ``unstrained_lengths`` (n,) m those catenaries were drawn with (NaN: drawn as the
    chord); both None for a robot without sag, which is drawn by its chords."""

    cables: NDArray[np.float64]
    colors: NDArray[np.uint8]
    slack: NDArray[np.bool_]
    position: NDArray[np.float64]
    wxyz: NDArray[np.float64]
    ellipsoid: Ellipsoid | None
    pulleys: PulleyDrawing | None = None
    shapes: tuple[NDArray[np.float64], ...] | None = None
    unstrained_lengths: NDArray[np.float64] | None = None


def hanging_robot(robot: CableRobot, plant_robot: CableRobot | None) -> CableRobot:
    """The robot whose cables a run's drawing hangs (their mass and EA): a run's plant robot
    (``SimulationResult.plant_robot``, the real robot a controller's straight twin drove)
    where it has sagging cables and the very anchors and attachment points of ``robot`` (the
    one drawn), else ``robot``."""
    if (plant_robot is None or not plant_robot.has_sag or plant_robot.n_cables != robot.n_cables
            or plant_robot.motion.name != robot.motion.name):
        return robot
    same = (np.array_equal(plant_robot.anchors, robot.anchors)
            and np.array_equal(plant_robot.attachments, robot.attachments))
    return plant_robot if same else robot


def robot_scene(robot: CableRobot, pose: Pose | ArrayLike, tensions: ArrayLike | None, *, scale: float,
                slack: ArrayLike | None = None, sigma_min: float | None = None,
                unstrained_lengths: ArrayLike | None = None, cable_robot: CableRobot | None = None) -> RobotScene:
    """The scene at ``pose`` with ``tensions`` (None: no solution, cables grey, no ellipsoid).

    ``slack`` (n,) overrides :func:`is_slack` (a simulation's plant knows which cables went
    slack).  Cables at zero tension are drawn grey and dashed; the ellipsoid is the
    library's ``sym(K)`` (:func:`cdpr.stiffness`, every cable taut, as ``cdpr info`` and the
    tension methods count it) unless the plant said which cables were slack (``slack``
    given), whose stiffness it then leaves out.

    A robot with sagging cables draws each as its catenary (``shapes``): of
    ``unstrained_lengths`` (n,) m when given (a tension method's
    ``TensionResult.unstrained_lengths``; NaN: the chord), else of the lengths
    :func:`sag_lengths` finds for ``tensions`` at ``pose`` (none without tensions: chords).
    ``cable_robot``: the robot whose cables' mass and EA hang them (:func:`hanging_robot`:
    a run's plant robot), default ``robot``.
    """
    hung = robot if cable_robot is None else cable_robot
    pulleys = pulley_drawing(robot, pose)
    segs = cable_segments(robot, pose, pulleys)
    position, wxyz = pose_transform(robot, pose)
    shapes: tuple[NDArray[np.float64], ...] | None = None
    lengths: NDArray[np.float64] | None = None
    if tensions is None:
        sl = np.ones(robot.n_cables, dtype=bool)
        if hung.has_sag:
            lengths = (np.full(robot.n_cables, np.nan) if unstrained_lengths is None
                       else np.array(unstrained_lengths, dtype=np.float64))
            shapes = tuple(cable_shapes(hung, pose, lengths, segs))
        return RobotScene(segs, tension_colors(robot, None), sl, position, wxyz, None, pulleys, shapes, lengths)
    t = np.asarray(tensions, dtype=float)
    sl = is_slack(robot, t) if slack is None else np.asarray(slack, dtype=bool)
    ell = stiffness_ellipsoid(robot, pose, t, scale, sigma_min, slack=None if slack is None else sl)
    if hung.has_sag:
        lengths = (sag_lengths(hung, pose, t, sl) if unstrained_lengths is None
                   else np.array(unstrained_lengths, dtype=np.float64))
        shapes = tuple(cable_shapes(hung, pose, lengths, segs))
    return RobotScene(segs, tension_colors(robot, t, sl), sl, position, wxyz, ell, pulleys, shapes, lengths)
