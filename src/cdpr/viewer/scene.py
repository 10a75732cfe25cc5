"""What the viewer draws, computed apart from any server: pure NumPy functions.

Everything here is in the base frame, lifted to 3-D (planar robots lie in the plane
``z = 0``), so one drawing serves every motion pattern:

* :func:`cable_segments`: each cable's free segment, from its platform attachment to its
  anchor, or to the exit point of its pulley; :func:`pulley_drawing`: the pulleys' wheels,
  the cable wrapped on them (from the anchor to the exit point) and their swivel axes
  (docs/pulleys.md); :func:`wrap_segments` the wrapped parts as segments;
* :func:`tension_colors`: a colour per cable on a colour map between the tension limits,
  slack cables grey; :func:`dash_segments` splits slack cables into dashes;
* :func:`stiffness_ellipsoid`: the ellipsoid of ``sym(K)`` at the platform with its
  smallest axis and the LBSC bound (see the function for what is drawn for each pattern);
* :func:`frame_edges`, :func:`platform_box`, :func:`pose_transform`, :func:`path_points`;
* :func:`robot_scene`: all of it for one pose and one set of tensions.

A cable over a pulley is drawn as the issue's model has it: from the anchor A along the
wheel by the wrap angle to the exit point C, then straight to the attachment point B; a
cable without a pulley straight from its anchor to B.

The server (:mod:`cdpr.viewer.server`) only sends these arrays to the browser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .._spatial import lift_rotations, lift_vectors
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


def cable_polylines(robot: CableRobot, pose: Pose | ArrayLike,
                    pulleys: PulleyDrawing | None = None) -> list[NDArray[np.float64]]:
    """Each cable as one polyline (P_i, 3), m, from its attachment point B to its anchor A:
    ``[B, A]``, or over a pulley ``[B, C, ..., A]`` (the free segment, then the wrap arc
    from the exit point back to the anchor).  ``pulleys`` and errors as
    :func:`cable_segments`."""
    if robot.has_pulleys and pulleys is None:
        pulleys = pulley_drawing(robot, pose)
    segs = cable_segments(robot, pose, pulleys)
    lines = [s.copy() for s in segs]
    if pulleys is not None:
        for k, i in enumerate(pulleys.cables):
            lines[int(i)] = np.concatenate([segs[i, :1], pulleys.arcs[k][::-1]])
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
    """Everything drawn for one pose: the cables' free segments (n, 2, 3) and their colours
    (n, 3), which are slack (n,), the platform's position (3,) and quaternion (4,), the
    ellipsoid, and the pulleys (their wheels and the cables wrapped on them; None without)."""

    cables: NDArray[np.float64]
    colors: NDArray[np.uint8]
    slack: NDArray[np.bool_]
    position: NDArray[np.float64]
    wxyz: NDArray[np.float64]
    ellipsoid: Ellipsoid | None
    pulleys: PulleyDrawing | None = None


def robot_scene(robot: CableRobot, pose: Pose | ArrayLike, tensions: ArrayLike | None, *, scale: float,
                slack: ArrayLike | None = None, sigma_min: float | None = None) -> RobotScene:
    """The scene at ``pose`` with ``tensions`` (None: no solution, cables grey, no ellipsoid).

    ``slack`` (n,) overrides :func:`is_slack` (a simulation's plant knows which cables went
    slack).  Cables at zero tension are drawn grey and dashed; the ellipsoid is the
    library's ``sym(K)`` (:func:`cdpr.stiffness`, every cable taut, as ``cdpr info`` and the
    tension methods count it) unless the plant said which cables were slack (``slack``
    given), whose stiffness it then leaves out.
    """
    pulleys = pulley_drawing(robot, pose)
    segs = cable_segments(robot, pose, pulleys)
    position, wxyz = pose_transform(robot, pose)
    if tensions is None:
        sl = np.ones(robot.n_cables, dtype=bool)
        return RobotScene(segs, tension_colors(robot, None), sl, position, wxyz, None, pulleys)
    t = np.asarray(tensions, dtype=float)
    sl = is_slack(robot, t) if slack is None else np.asarray(slack, dtype=bool)
    ell = stiffness_ellipsoid(robot, pose, t, scale, sigma_min, slack=None if slack is None else sl)
    return RobotScene(segs, tension_colors(robot, t, sl), sl, position, wxyz, ell, pulleys)
