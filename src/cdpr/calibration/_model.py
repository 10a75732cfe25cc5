"""The calibration's model: which parameters are unknown, the encoder readings they predict
and the analytic derivatives of those readings (pure functions on arrays).

A cable's encoder reading at a pose (docs/calibration.md) is its length over the robot's
geometry plus the encoder's constant offset: ``y_i = l_i(X; a_i, b_i, r_i, axis_i) + o_i``
(``l_i`` includes the robot file's ``length_offset``, winch to anchor, which is held fixed:
it is the same constant as ``o_i``).  The derivatives (n cables, d = 2 or 3, each checked
against finite differences in ``tests/test_calibration.py``):

* anchor ``a_i`` (m): ``dl_i/da_i = u_i``, the unit vector from the platform toward the anchor
  (over a pulley, the free segment's: ``l`` depends on the anchor and the attachment point
  only through ``B - a``, and ``dl/dB = -u``, docs/pulleys.md);
* attachment ``b_i`` (m, platform frame): ``dl_i/db_i = -R^T u_i``;
* encoder offset ``o_i`` (m): 1;
* pulley radius ``r_i`` (m): ``beta_i - sin(beta_i)`` (beta the wrap angle): in the wheel's
  plane ``l = r beta + sqrt(|B - M|^2 - r^2)`` with the centre ``M = a + r e``; differentiating
  the tangent construction gives ``dl/dr = beta - (r h + (rho - r) lf) / |B - M|^2`` and the
  fraction is ``sin(beta)`` (docs/pulleys.md's ``t``);
* pulley axis (rad): turning the whole pulley about its anchor by a small rotation ``w`` is
  turning B the other way, so ``dl = w . ((B - a) x u)``; for an axis change ``da``
  perpendicular to the axis (``w = a x da``) ``dl/da = ((B - a) x u) x a``.  The axis is
  parameterised by angles: planar ``a = rot(psi) a0``; spatial ``a = (a0 + T theta) / |...|``
  with T (3, 2) orthonormal and perpendicular to the initial axis a0;
* pose (the array form): ``dl/dp = -u``, ``dl/dw = -(R b) x u`` (w the base-frame rotation;
  docs/conventions.md's Jacobian), times the rotation vector's left Jacobian for ``3R3T``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._model import PULLEY_OK
from ..pulleys import STATUS_TEXT, Pulleys, geometry_of, swivel_references
from ..robot import CableRobot, planar_rotation, pose_arrays, so3_left_jacobian

__all__ = ["PARAMETER_GROUPS", "Block", "Layout", "layout_of", "Geometry", "readings", "pose_jacobian"]

#: the names that stand for one kind of parameter of every cable (docs/calibration.md)
PARAMETER_GROUPS = ("anchors", "attachments", "offsets", "pulleys", "pulley_radii", "pulley_axes")
#: the kinds of one cable's parameter and their robot-file spelling
_KINDS = {"anchor": "anchor", "attachment": "attachment", "offset": "offset", "radius": "pulley.radius",
          "axis": "pulley.axis"}
_CABLE_NAME = re.compile(r"^cables\[(\d+)\]\.(anchor|attachment|offset|pulley|pulley\.radius|pulley\.axis)$")


@dataclass(frozen=True)
class Block:
    """One cable's unknown parameter: ``kind`` (anchor, attachment, offset, radius, axis),
    ``cable`` its index, ``start`` and ``size`` its place among the geometric unknowns."""

    kind: str
    cable: int
    start: int
    size: int

    @property
    def label(self) -> str:
        """The robot-file spelling, ``cables[3].anchor``, ``cables[3].pulley.axis``."""
        return f"cables[{self.cable}].{_KINDS[self.kind]}"


@dataclass(frozen=True)
class Layout:
    """The unknowns of a calibration: the geometric ``blocks`` (``size`` numbers in all, in
    their order), then, where the poses are unknown, ``poses`` x m pose coordinates."""

    blocks: tuple[Block, ...]
    size: int
    names: tuple[str, ...]

    def of(self, kind: str) -> list[Block]:
        return [b for b in self.blocks if b.kind == kind]

    def coordinate_labels(self, dim: int) -> list[str]:
        """A label per geometric unknown: ``cables[3].anchor.x``, ``cables[1].pulley.axis.t1``."""
        xyz = "xyz"
        out = []
        for b in self.blocks:
            if b.kind in ("anchor", "attachment"):
                out += [f"{b.label}.{xyz[j]}" for j in range(dim)]
            elif b.kind == "axis":
                out += [f"{b.label}.angle{j + 1}" for j in range(b.size)]
            else:
                out.append(b.label)
        return out


def layout_of(robot: CableRobot, parameters: str | tuple[str, ...] | list[str]) -> Layout:
    """The unknowns that ``parameters`` name (``ValueError`` naming one that is not a parameter).

    Names: ``anchors``, ``attachments`` (rigid platforms only: a point mass has none),
    ``offsets`` (the encoders' constant offsets), ``pulleys`` (the radius and the axis of every
    cable with a pulley), ``pulley_radii``, ``pulley_axes``, or one cable's field as the robot
    file spells it: ``cables[3].anchor``, ``cables[3].attachment``, ``cables[3].offset``,
    ``cables[3].pulley`` (radius and axis), ``cables[3].pulley.radius``,
    ``cables[3].pulley.axis``.  A comma-separated string is split."""
    if isinstance(parameters, str):
        parameters = [p.strip() for p in parameters.split(",") if p.strip()]
    names = tuple(parameters)
    if not names:
        raise ValueError("parameters: name at least one parameter to identify (e.g. anchors, offsets)")
    n, d = robot.n_cables, robot.motion.dim
    pulley = robot.pulley_radii > 0.0
    wanted: set[tuple[str, int]] = set()

    def add(kind: str, cables: list[int], name: str) -> None:
        if kind == "attachment" and robot.motion.is_point:
            raise ValueError(f"parameters: {name!r}: a {robot.motion.name} robot's platform is a point; it has no "
                             "attachments to identify")
        if kind in ("radius", "axis"):
            cables = [i for i in cables if pulley[i]]
            if not cables:
                raise ValueError(f"parameters: {name!r}: " + ("the robot has no pulleys" if not np.any(pulley) else
                                                            "that cable has no pulley"))
        wanted.update((kind, i) for i in cables)

    everyone = list(range(n))
    for name in names:
        if not isinstance(name, str):
            raise ValueError(f"parameters: expected names (strings); got {name!r}")
        group = {"anchors": ["anchor"], "attachments": ["attachment"], "offsets": ["offset"],
                 "pulleys": ["radius", "axis"], "pulley_radii": ["radius"], "pulley_axes": ["axis"]}.get(name)
        if group is not None:
            for kind in group:
                add(kind, everyone, name)
            continue
        m = _CABLE_NAME.match(name)
        if m is None:
            raise ValueError(f"parameters: {name!r} is not a parameter; expected {', '.join(PARAMETER_GROUPS)} or one "
                             "cable's cables[i].anchor, .attachment, .offset, .pulley, .pulley.radius, .pulley.axis")
        i = int(m.group(1))
        if i >= n:
            raise ValueError(f"parameters: {name!r}: the robot has {n} cables (cables[0] to cables[{n - 1}])")
        field = m.group(2)
        kinds = {"pulley": ["radius", "axis"], "pulley.radius": ["radius"], "pulley.axis": ["axis"]}.get(field, [field])
        for kind in kinds:
            add(kind, [i], name)
    size = {"anchor": d, "attachment": d, "offset": 1, "radius": 1, "axis": d - 1}
    blocks = []
    start = 0
    for kind in ("anchor", "attachment", "radius", "axis", "offset"):  # a fixed order: by kind, then cable
        for i in everyone:
            if (kind, i) in wanted:
                blocks.append(Block(kind, i, start, size[kind]))
                start += size[kind]
    return Layout(tuple(blocks), start, names)


def axis_bases(axes: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n, 3, 2) orthonormal bases perpendicular to spatial unit axes (n, 3) (zero rows give
    any basis): the directions of the axis angles."""
    a = np.where(np.linalg.norm(axes, axis=1, keepdims=True) > 0.0, axes, np.array([0.0, 0.0, 1.0]))
    t1 = swivel_references(a)
    t2 = np.cross(a, t1)
    return np.stack([t1, t2], axis=-1)


@dataclass(frozen=True)
class Geometry:
    """A robot's geometry as the calibration varies it: ``anchors``, ``attachments`` (n, d) m;
    ``radii`` (n,) m; ``axes`` (n, d) unit (zero rows without a pulley); ``length_offsets``
    (n,) m (the robot file's, fixed); ``offsets`` (n,) m, the encoders'."""

    anchors: NDArray[np.float64]
    attachments: NDArray[np.float64]
    radii: NDArray[np.float64]
    axes: NDArray[np.float64]
    length_offsets: NDArray[np.float64]
    offsets: NDArray[np.float64]


@dataclass(frozen=True)
class Start:
    """Where the unknowns start: the initial geometry and the bases of the axis angles."""

    geometry: Geometry
    bases: NDArray[np.float64]  # (n, 3, 2) spatial; unused for planar robots


def start_of(robot: CableRobot, offsets: NDArray[np.float64]) -> Start:
    g = Geometry(robot.anchors.copy(), robot.attachments.copy(), robot.pulley_radii.copy(), robot.pulley_axes.copy(),
                 robot.length_offsets.copy(), np.asarray(offsets, dtype=float).copy())
    bases = axis_bases(robot.pulley_axes) if robot.motion.dim == 3 else np.zeros((robot.n_cables, 3, 2))
    return Start(g, bases)


def initial_vector(layout: Layout, start: Start) -> NDArray[np.float64]:
    """The geometric unknowns (layout.size,) at the start (axis angles 0)."""
    g = start.geometry
    z = np.zeros(layout.size)
    for b in layout.blocks:
        s = slice(b.start, b.start + b.size)
        if b.kind == "anchor":
            z[s] = g.anchors[b.cable]
        elif b.kind == "attachment":
            z[s] = g.attachments[b.cable]
        elif b.kind == "radius":
            z[s] = g.radii[b.cable]
        elif b.kind == "offset":
            z[s] = g.offsets[b.cable]
    return z


def axis_of(a0: NDArray[np.float64], basis: NDArray[np.float64], angles: NDArray[np.float64]
            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The unit axis (d,) at the angles from the initial axis ``a0``, and its derivative (d, d-1)."""
    if a0.shape[0] == 2:
        a = planar_rotation(angles[0]) @ a0
        return a, np.array([[-a[1]], [a[0]]])
    v = a0 + basis @ angles
    norm = float(np.linalg.norm(v))
    a = v / norm
    return a, (np.eye(3) - np.outer(a, a)) @ basis / norm


def geometry_at(layout: Layout, start: Start, z: NDArray[np.float64]
                ) -> tuple[Geometry, dict[int, NDArray[np.float64]]]:
    """The geometry at the geometric unknowns ``z``, and each pulley axis's derivative by its
    angles (cable -> (d, d-1))."""
    g = start.geometry
    A, b, r, ax, o = g.anchors.copy(), g.attachments.copy(), g.radii.copy(), g.axes.copy(), g.offsets.copy()
    daxis = {}
    for blk in layout.blocks:
        v = z[blk.start: blk.start + blk.size]
        i = blk.cable
        if blk.kind == "anchor":
            A[i] = v
        elif blk.kind == "attachment":
            b[i] = v
        elif blk.kind == "radius":
            r[i] = v[0]
        elif blk.kind == "offset":
            o[i] = v[0]
        else:
            ax[i], daxis[i] = axis_of(g.axes[i], start.bases[i], v)
    return Geometry(A, b, r, ax, g.length_offsets, o), daxis


def _cross(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """x x y over the last axis: a (...,) scalar for 2-vectors (the z component), (..., 3) else."""
    if x.shape[-1] == 2:
        return x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]
    return np.cross(x, y)


@dataclass(frozen=True)
class Readings:
    """What the model predicts at P poses: ``values`` (P, n) m, the readings ``l + o``;
    ``units`` u (P, n, d); ``lever`` R b (P, n, d) m; ``rotations`` R (P, d, d);
    ``to_anchor`` B - a (P, n, d) m; ``wrap`` beta (P, n) rad (0 without pulleys)."""

    values: NDArray[np.float64]
    units: NDArray[np.float64]
    lever: NDArray[np.float64]
    rotations: NDArray[np.float64]
    to_anchor: NDArray[np.float64]
    wrap: NDArray[np.float64]


def readings(robot: CableRobot, g: Geometry, X: NDArray[np.float64]) -> Readings:
    """The encoder readings the geometry ``g`` predicts at the array-form poses X (P, m).

    ``ValueError`` naming the pose and the cable where a pulley has no geometry (the
    attachment point inside its wheel or on its swivel axis) or a cable has length 0."""
    p, R, _ = pose_arrays(robot.motion, X)
    Rb = np.einsum("kij,nj->kni", R, g.attachments)
    B = p[:, None, :] + Rb
    q = B - g.anchors[None]
    if np.any(g.radii > 0.0):
        has = g.radii[:, None] > 0.0
        refs = np.where(has, swivel_references(np.where(has, g.axes, 1.0)), 0.0)
        geo = geometry_of(g.anchors, Pulleys(g.radii, np.where(has, g.axes, 0.0), g.length_offsets, refs), B)
        bad = np.argwhere(geo.status != PULLEY_OK)
        if bad.size:
            k, i = (int(v) for v in bad[0])
            raise ValueError(f"pose {k}, cable {i}: {STATUS_TEXT[int(geo.status[k, i])]}")
        lengths, u, beta = geo.lengths, geo.units, np.where(has.T, geo.wrap_angles, 0.0)
    else:
        c = -q
        free = np.sqrt(np.einsum("kni,kni->kn", c, c))
        bad = np.argwhere(free <= 1e-12)
        if bad.size:
            k, i = (int(v) for v in bad[0])
            raise ValueError(f"pose {k}, cable {i}: the cable has length 0 (attachment point on its anchor)")
        u = c / free[..., None]
        lengths, beta = free + g.length_offsets, np.zeros_like(free)
    return Readings(lengths + g.offsets, u, Rb, R, q, beta)


def pose_jacobian(robot: CableRobot, rd: Readings, X: NDArray[np.float64]) -> NDArray[np.float64]:
    """d reading / d pose (P, n, m) in the array-form coordinates."""
    mp = robot.motion
    u = rd.units
    if mp.is_point:
        return -u
    m = mp.dof
    d = mp.dim
    out = np.empty(u.shape[:2] + (m,))
    out[..., :d] = -u
    turn = -_cross(rd.lever, u)
    if d == 2:
        out[..., 2] = turn
    else:
        Jl = np.stack([so3_left_jacobian(x[3:6]) for x in X])  # (P, 3, 3): w = Jl d(rotvec)
        out[..., 3:] = np.einsum("kni,kij->knj", turn, Jl)
    return out


def geometry_jacobian(robot: CableRobot, layout: Layout, rd: Readings, daxis: dict[int, NDArray[np.float64]],
                      g: Geometry) -> NDArray[np.float64]:
    """d reading / d geometric unknowns (P, n, layout.size)."""
    P, n, d = rd.units.shape
    out = np.zeros((P, n, layout.size))
    for blk in layout.blocks:
        i, s = blk.cable, slice(blk.start, blk.start + blk.size)
        ui = rd.units[:, i, :]
        if blk.kind == "anchor":
            out[:, i, s] = ui
        elif blk.kind == "attachment":
            out[:, i, s] = -np.einsum("kji,kj->ki", rd.rotations, ui)
        elif blk.kind == "offset":
            out[:, i, s] = 1.0
        elif blk.kind == "radius":
            beta = rd.wrap[:, i]
            out[:, i, s] = (beta - np.sin(beta))[:, None]
        else:
            w = _cross(rd.to_anchor[:, i, :], ui)  # (P,) planar, (P, 3) spatial
            if d == 2:
                out[:, i, s] = w[:, None]  # the axis angle is a rotation about z
            else:
                grad = np.cross(w, g.axes[i])  # ((B - a) x u) x a
                out[:, i, s] = grad @ daxis[i]
    return out
