"""MJCF (MuJoCo XML) generated from a robot description: the virtual prototype.

The platform is one body whose frame origin is the reference point p; its joints are
slides along x, y (and z) and, for ``1R2T``, a hinge about z, so that the first entries of
``qpos`` are the pose's array form; ``3R3T`` uses a free joint.  Each cable is a spatial
tendon from a site at the base anchor to a site at the platform attachment, driven by a
pull-only actuator:

* ``force`` mode: ``<motor gear="-1">`` with ``ctrlrange="0 t_max"``: the tendon force is
  ``-ctrl``, a pure pull of ``ctrl`` newtons;
* ``length`` mode: ``<position kp="k_i">`` with ``forcerange="-big 0"``: the force is
  ``k_i (l0_i - l_i)`` clamped to pulls, i.e. a pull-only elastic cable with rest length
  ``l0_i = ctrl``.

A cable over a pulley (``pulley_radii[i] > 0``, docs/pulleys.md, "In the MuJoCo plant") is a
tendon that arrives along the swivel axis from a fixed site ``A - s a`` (``s = UPSTREAM r``)
and wraps the wheel, a cylinder geom of radius r centred at ``M = A + r e`` with its axis
along ``b = a x e``, on the side its side site names; MuJoCo computes the wrap.  Spatial
robots: the wheel is on a body that swivels about the axis (a hinge through A along a, zero
at the reference direction ``robot.pulley_references``, so that its angle is the model's
swivel angle) and carries a cable guide, a site on an arm that turns about the wheel's axle
(a hinge through M along b, whose angle is the wrap angle at equilibrium) at ``R = GUIDE r``
from M: the tendon goes from the wheel through the guide to the attachment (the guide is the
wheel's groove: over MuJoCo's cylinder alone the cable slides along the axle, and the
model's swivel angle is a length maximum, docs/pulleys.md).  Planar robots:
the wheel is fixed in the plane on B's side of the axis (at the home pose here; the plant moves
it over when B crosses the axis, as the model's planar pulley flips).  The tendon's length is
``l - length_offset + s``; in ``length`` mode the actuator is ``<general>`` with the bias
``k_i (s - length_offset)`` so that ``ctrl`` is still the model's rest length.  So is a
point anchor's with a nonzero ``length_offset`` (``s = 0``).

``torque`` mode (docs/winches.md) is :func:`torque_winch_mjcf` applied to the text of
either: a reel per cable on a slide joint, coupled to the cable's tendon.

Contacts are disabled (cables do not collide here), and so are the constraint solver and
the passive springs and dampers (the model has no contacts, joint limits, equality
constraints, springs or dampers: MuJoCo only skips their work); a robot with swivelling
pulleys keeps the dampers of the swivel and guide hinges.  The integrator is RK4, and geoms
are for display only (``inertiafromgeom="false"``: the inertia is the robot file's).  A
keyframe ``home`` holds the robot's home pose (``qpos`` of :func:`home_qpos`), so that a
viewer can start the platform there rather than at the origin.
"""

from __future__ import annotations

from typing import NamedTuple
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .._model import PULLEY_OK
from .._spatial import lift_inertia, lift_vectors
from ..pulleys import STATUS_TEXT, geometry_of, robot_pulleys
from ..robot import CableRobot, pose_arrays

__all__ = ["robot_to_mjcf", "home_qpos", "BIG_FORCE", "MjcfPulleys", "mjcf_pulleys", "pulley_joint_state",
           "swivel_dynamics", "UPSTREAM", "GUIDE", "SIDE_SPATIAL", "SIDE_PLANAR", "SWIVEL_OMEGA",
           "SWIVEL_MASS", "PLANAR_WRAP_MAX", "planar_wheel", "torque_winch_mjcf", "reel_offset", "TORQUE_WINCH_MARK"]

BIG_FORCE = 1e9

#: the fixed site upstream on the swivel axis, at ``A - s a`` with ``s = UPSTREAM r``
UPSTREAM = 1.5
#: the cable guide's distance from the wheel's centre, ``R = GUIDE r`` (spatial robots): the
#: guide sits on the free segment ``sqrt(GUIDE^2 - 1) r = 0.75 r`` from the exit point
GUIDE = 1.25
#: the side site's direction at the wheel's centre M, rad, measured from ``-e`` (toward A)
#: toward ``+a``: swivelling wheel with guide, fixed planar wheel (measured windows in
#: docs/pulleys.md)
SIDE_SPATIAL = 1.9
SIDE_PLANAR = 2.0
#: the largest wrap angle a fixed planar wheel represents, rad: with the side site at
#: :data:`SIDE_PLANAR` MuJoCo wraps the wrong way from 4.10 rad on (B close behind the wheel);
#: the swivelling wheels with their guide were measured right up to 4.17 rad, the most sampled
PLANAR_WRAP_MAX = 4.0
#: the highest natural frequency of a swivel or a guide, rad/s, at the cable's tension cap
#: (``tension_max``); at most ``SWIVEL_STEP / timestep``
SWIVEL_OMEGA = 10000.0
#: the most a swivel or guide turns its phase by in one RK4 step at the tension cap, rad (RK4 is
#: stable to 2.8; at 1 it damps an undamped oscillation by 0.6 % a step)
SWIVEL_STEP = 1.0
#: the damping ratio of a swivel and a guide at the tension cap (it is ``sqrt(cap / T)`` times
#: that at the tension T)
SWIVEL_ZETA = 0.01
#: the mass of a swivel body and of a guide, kg, at their hinge axes: small enough that
#: gravity does not turn them (their inertia is what :data:`SWIVEL_OMEGA` asks)
SWIVEL_MASS = 1e-9


def _v(x) -> str:
    return " ".join(f"{float(v):.12g}" for v in np.ravel(x))


def _f(x) -> str:
    """Numbers as MJCF text to full double precision (the pulley parts)."""
    return " ".join(repr(float(v)) for v in np.ravel(x))


class MjcfPulleys(NamedTuple):
    """How a robot's pulleys are laid out in its MJCF (:func:`mjcf_pulleys`).

    ``cables`` (k,) the cables over a pulley, in order; ``upstream`` (n,) m, the straight
    part ``s_i`` of each tendon before its anchor (0 without a pulley): the tendon's length
    is the cable's length ``- length_offsets + upstream``; ``swivelling``: the pulleys have
    swivel and guide hinges (spatial robots), two ``qpos`` and ``qvel`` entries per pulley
    after the platform's (swivel angle, guide angle, cable by cable), none for planar ones.
    """

    cables: NDArray[np.int64]
    upstream: NDArray[np.float64]
    swivelling: bool

    @property
    def n_joints(self) -> int:
        """Hinges the pulleys add (``2 k`` spatial, 0 planar)."""
        return 2 * len(self.cables) if self.swivelling else 0


def mjcf_pulleys(robot: CableRobot) -> MjcfPulleys:
    """The pulley layout of ``robot``'s MJCF (see :class:`MjcfPulleys`)."""
    radii = robot.pulley_radii
    return MjcfPulleys(np.flatnonzero(radii > 0.0), UPSTREAM * radii, robot.motion.dim == 3 and robot.has_pulleys)


def _pulley_geometry(robot: CableRobot, pose: ArrayLike):
    p, R, _ = pose_arrays(robot, pose)
    B = p[0] + robot.attachments @ R[0].T
    return geometry_of(robot.anchors, robot_pulleys(robot), B[None]), B


def pulley_joint_state(robot: CableRobot, pose: ArrayLike, twist: ArrayLike | None = None
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The pulley hinges' ``qpos`` and ``qvel`` (2k,) at the model's equilibrium at ``pose``
    (array form) moving with ``twist`` (default rest): per pulley the swivel angle ``phi``
    (rad, from ``robot.pulley_references``) and the guide angle, the wrap angle ``beta``;
    their rates ``b . dB/dt / rho`` and ``-n . dB/dt / |B - C|`` (docs/pulleys.md), rad/s.
    Empty for planar robots (fixed wheels) and robots without pulleys.

    A pose the MuJoCo model's pulleys cannot take is a ``ValueError`` naming the cable: one
    where a pulley is singular or invalid (docs/pulleys.md), where an attachment point is
    within twice the guide distance (``0.75 r``) of its exit point (spatial), or where it is
    wrapped by more than :data:`PLANAR_WRAP_MAX` around a planar wheel (which the plant
    keeps fixed on B's side of the axis, :func:`planar_wheel`)."""
    layout = mjcf_pulleys(robot)
    if not robot.has_pulleys:
        return np.zeros(0), np.zeros(0)
    x = np.asarray(pose, dtype=float).reshape(robot.dof)
    geo, B = _pulley_geometry(robot, x)
    k = layout.cables
    for i in k:
        status = int(geo.status[0, i])
        if status != PULLEY_OK:
            raise ValueError(f"MuJoCo pulleys: cable {i}'s pulley: {STATUS_TEXT[status]}")
    if not layout.swivelling:
        wrapped = [i for i in k if geo.wrap_angles[0, i] > PLANAR_WRAP_MAX]
        if wrapped:
            raise ValueError(f"MuJoCo pulleys: cable {wrapped[0]}'s wrap angle {geo.wrap_angles[0, wrapped[0]]:.4g} "
                             f"rad is more than a fixed planar wheel represents ({PLANAR_WRAP_MAX} rad, "
                             "docs/pulleys.md)")
        return np.zeros(0), np.zeros(0)
    guide = np.sqrt(GUIDE ** 2 - 1.0) * robot.pulley_radii
    for i in k:
        if not geo.free_lengths[0, i] > 2.0 * guide[i]:
            raise ValueError(f"MuJoCo pulleys: cable {i}'s free length {geo.free_lengths[0, i]:.6g} m is not more "
                             f"than twice the distance of the model's cable guide ({guide[i]:.6g} m, docs/pulleys.md)")
    q = np.empty(2 * len(k))
    q[0::2] = geo.swivel_angles[0, k]
    q[1::2] = geo.wrap_angles[0, k]
    qd = np.zeros(2 * len(k))
    if twist is not None:
        v = np.asarray(twist, dtype=float).reshape(robot.dof)
        Bdot = np.broadcast_to(v[:3], B.shape).copy()
        if robot.motion.rot_dof == 3:
            Bdot += np.cross(v[3:6], B - x[:3])
        a, e, n = robot.pulley_axes[k], geo.swivel[0, k], geo.normals[0, k]
        b = np.cross(a, e)
        rho = np.einsum("ij,ij->i", B[k] - robot.anchors[k], e)
        qd[0::2] = np.einsum("ij,ij->i", b, Bdot[k]) / rho
        qd[1::2] = -np.einsum("ij,ij->i", n, Bdot[k]) / geo.free_lengths[0, k]
    return q, qd


def planar_wheel(anchor: NDArray[np.float64], axis: NDArray[np.float64], side: NDArray[np.float64],
                 radius: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """A fixed planar wheel on the side ``side`` (unit, 3-D, perpendicular to the axis, in the
    plane) of its axis: (the wheel's centre ``M = A + r e`` (3,), its ``quat`` (w x y z, 4,)
    for the frame ``(a, e, a x e)``, its side site's position (3,)), m, in the base frame."""
    M = anchor + radius * side
    qx, qy, qz, qw = Rotation.from_matrix(np.stack([axis, side, np.cross(axis, side)], axis=1)).as_quat()
    site = M + 2.0 * radius * (np.sin(SIDE_PLANAR) * axis - np.cos(SIDE_PLANAR) * side)
    return M, np.array([qw, qx, qy, qz]), site


def _frame(x: NDArray[np.float64], y: NDArray[np.float64]) -> str:
    """MJCF ``quat`` (w x y z) of the frame with axes x, y and ``x cross y``."""
    qx, qy, qz, qw = Rotation.from_matrix(np.stack([x, y, np.cross(x, y)], axis=1)).as_quat()
    return _f([qw, qx, qy, qz])


def _tension_cap(robot: CableRobot) -> NDArray[np.float64]:
    """Each cable's largest tension, N: ``tension_max``, or where that is not finite the larger
    of 1000 N and ten times the platform's weight."""
    fallback = max(1000.0, 10.0 * robot.mass * float(np.linalg.norm(robot.gravity)))
    t = robot.tension_max
    return np.where(np.isfinite(t) & (t > 0.0), t, fallback)


def swivel_dynamics(robot: CableRobot, timestep: float) -> tuple[NDArray[np.float64], ...]:
    """Inertias (kg m^2) and dampings (N m s/rad) of the swivels and guides, (k,) each:
    ``(I_swivel, c_swivel, I_guide, c_guide)``.

    The cable's tension T turns the guide back to the free segment with the stiffness
    ``T g (1 + g / |B - S|)`` (g the guide distance, S the guide) and the swivel back to B
    with ``T rho_B rho_S / |B - S|`` (rho the distances from the swivel axis): at most
    ``2 T g`` and ``2 T (2 r + g)`` while B is more than ``2 r + g`` from the guide.  The
    inertias put those highest stiffnesses, at the tension cap T_c (:func:`_tension_cap`), at
    the frequency ``omega = min(SWIVEL_OMEGA, SWIVEL_STEP / timestep)``: an RK4 step turns
    their phase by at most ``SWIVEL_STEP`` = 1 rad there (stable to 2.8, so up to about 8 T_c).
    The dampings ``c = 2 SWIVEL_ZETA omega I`` give the damping ratio ``SWIVEL_ZETA`` = 0.01 at
    T_c (``0.01 sqrt(T_c / T)`` at T); the amplitude decays as ``exp(-c t / (2 I))`` =
    ``exp(-100 t)`` at any tension.  The swivel's damping covers the guide's inertia too (the
    guide turns with it).  Measured effect: docs/pulleys.md, "In the MuJoCo plant"."""
    k = robot.pulley_radii > 0.0
    r = robot.pulley_radii[k]
    g = np.sqrt(GUIDE ** 2 - 1.0) * r
    T = _tension_cap(robot)[k]
    omega = min(SWIVEL_OMEGA, SWIVEL_STEP / timestep)
    I_guide = 2.0 * T * g / omega ** 2
    I_swivel = 2.0 * T * (2.0 * r + g) / omega ** 2
    c = 2.0 * SWIVEL_ZETA * omega
    return I_swivel, c * (I_swivel + I_guide), I_guide, c * I_guide


def _pulley_parts(robot: CableRobot, timestep: float) -> tuple[list[str], list[str], dict[int, list[str]]]:
    """(world sites, pulley bodies or fixed wheels, tendon path per pulley cable) as MJCF lines."""
    layout = mjcf_pulleys(robot)
    anchors, axes = lift_vectors(robot.anchors), lift_vectors(robot.pulley_axes)
    refs = lift_vectors(robot.pulley_references)
    pulley_joint_state(robot, robot.home())  # refuses a home pose the pulleys cannot take
    geo, _ = _pulley_geometry(robot, robot.home())
    home_e = lift_vectors(geo.swivel[0])
    sites: list[str] = []
    bodies: list[str] = []
    paths: dict[int, list[str]] = {}
    if layout.swivelling:
        I_s, c_s, I_g, c_g = swivel_dynamics(robot, timestep)
    for j, i in enumerate(layout.cables):
        r = float(robot.pulley_radii[i])
        A, a = anchors[i], axes[i]
        width = f"{0.15 * r:.6g}"
        sites.append(f'    <site name="upstream{i}" pos="{_f(A - layout.upstream[i] * a)}" size="{0.1 * r:.6g}" '
                     'rgba="0.2 0.2 0.8 1"/>')
        wheel = (f'type="cylinder" size="{_f([r])} {width}" rgba="0.3 0.6 0.9 0.8" contype="0" conaffinity="0"')
        if layout.swivelling:
            side = SIDE_SPATIAL
            g = np.sqrt(GUIDE ** 2 - 1.0) * r
            bodies += [
                f'    <body name="swivel{i}" pos="{_f(A)}" quat="{_frame(a, refs[i])}">',
                f'      <joint name="swivel{i}" type="hinge" axis="1 0 0" damping="{_f([c_s[j]])}" armature="0"/>',
                f'      <inertial pos="0 0 0" mass="{_f([SWIVEL_MASS])}" diaginertia="{_f([I_s[j]] * 3)}"/>',
                f'      <geom name="wheel{i}" pos="0 {_f([r])} 0" {wheel}/>',
                f'      <site name="side{i}" pos="{_f([2 * r * np.sin(side), r - 2 * r * np.cos(side), 0.0])}" '
                f'size="{0.05 * r:.6g}" rgba="0.5 0.5 0.5 0.3"/>',
                f'      <body name="guide{i}" pos="0 {_f([r])} 0">',
                f'        <joint name="guide{i}" type="hinge" axis="0 0 1" damping="{_f([c_g[j]])}" armature="0"/>',
                f'        <inertial pos="0 0 0" mass="{_f([SWIVEL_MASS])}" diaginertia="{_f([I_g[j]] * 3)}"/>',
                f'        <site name="guide{i}" pos="{_f([g, -r, 0.0])}" size="{0.1 * r:.6g}" rgba="0.9 0.5 0.1 1"/>',
                "      </body>",
                "    </body>",
            ]
            paths[i] = [f'<site site="upstream{i}"/>', f'<geom geom="wheel{i}" sidesite="side{i}"/>',
                        f'<site site="guide{i}"/>', f'<site site="attach{i}"/>']
        else:
            M, quat, side_site = planar_wheel(A, a, home_e[i], r)
            bodies += [
                f'    <geom name="wheel{i}" pos="{_f(M)}" quat="{_f(quat)}" {wheel}/>',
                f'    <site name="side{i}" pos="{_f(side_site)}" size="{0.05 * r:.6g}" rgba="0.5 0.5 0.5 0.3"/>',
            ]
            paths[i] = [f'<site site="upstream{i}"/>', f'<geom geom="wheel{i}" sidesite="side{i}"/>',
                        f'<site site="attach{i}"/>']
    return sites, bodies, paths


def robot_to_mjcf(robot: CableRobot, winch_mode: str = "force", timestep: float = 1e-4) -> str:
    """The MJCF text of ``robot`` with actuators for ``winch_mode`` and plant ``timestep`` s
    (``torque``: :func:`torque_winch_mjcf` of the ``force`` text; every cable needs a winch).

    A robot with pulleys gets them (module docstring); its home pose must be one they can
    take (:func:`pulley_joint_state`'s rules), else ``ValueError``."""
    if not timestep > 0:
        raise ValueError(f"timestep must be positive; got {timestep}")
    if winch_mode == "torque":
        if not robot.has_winches:
            raise ValueError(f"torque winches: robot {robot.name!r} has a cable without a winch (docs/winches.md)")
        return torque_winch_mjcf(robot, robot_to_mjcf(robot, "force", timestep))
    if winch_mode not in ("force", "length"):
        raise ValueError(f"winch_mode must be 'force', 'length' or 'torque'; got {winch_mode!r}")
    mp = robot.motion
    anchors = lift_vectors(robot.anchors)
    attach = lift_vectors(robot.attachments)
    g = lift_vectors(robot.gravity)
    com = lift_vectors(robot.center_of_mass)
    span = float(np.ptp(anchors, axis=0).max()) or 1.0
    size = max(0.01 * span, 1e-3)
    inertia = lift_inertia(robot)
    layout = mjcf_pulleys(robot)
    if mp.is_point:
        inertial = f'<inertial pos="0 0 0" mass="{robot.mass:.12g}" diaginertia="1e-6 1e-6 1e-6"/>'
    elif mp.rot_dof == 1:
        izz = float(inertia[2, 2])
        inertial = (f'<inertial pos="{_v(com)}" mass="{robot.mass:.12g}" '
                    f'diaginertia="{izz:.12g} {izz:.12g} {izz:.12g}"/>')
    else:
        full = " ".join(f"{inertia[i, j]:.12g}" for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
        inertial = f'<inertial pos="{_v(com)}" mass="{robot.mass:.12g}" fullinertia="{full}"/>'
    if mp.name == "3R3T":
        joints = ['<freejoint name="platform"/>']
    else:
        axes = ["1 0 0", "0 1 0"] + (["0 0 1"] if mp.dim == 3 else [])
        joints = [f'<joint name="{n}" type="slide" axis="{a}" damping="0" armature="0"/>'
                  for n, a in zip("xyz"[: len(axes)], axes, strict=True)]
        if mp.rot_dof == 1:
            joints.append('<joint name="phi" type="hinge" axis="0 0 1" damping="0" armature="0"/>')
    ext = np.abs(attach).max(axis=0) if robot.n_cables else np.zeros(3)
    half = np.maximum(ext, size)
    damper = "" if layout.swivelling else ' damper="disable"'
    lines = [
        f"<mujoco model={quoteattr(robot.name)}>",
        "  <!-- generated by cdpr from the robot description; SI units -->",
        '  <compiler angle="radian" inertiafromgeom="false"/>',
        f'  <option timestep="{timestep:.12g}" gravity="{_v(g)}" integrator="RK4">',
        f'    <flag contact="disable" constraint="disable" spring="disable"{damper}/>',
        "  </option>",
        '  <visual><global offwidth="1280" offheight="960"/></visual>',
        "  <worldbody>",
        f'    <light pos="{_v(anchors.mean(0) + np.array([0, 0, 2 * span]))}" dir="0 0 -1"/>',
    ]
    for i, a in enumerate(anchors):
        lines.append(f'    <site name="anchor{i}" pos="{_v(a)}" size="{size:.6g}" rgba="0.2 0.2 0.8 1"/>')
    sites, bodies, paths = _pulley_parts(robot, timestep) if robot.has_pulleys else ([], [], {})
    lines += sites
    lines.append('    <body name="platform" pos="0 0 0">')  # the first body: its joints come first in qpos
    for j in joints:
        lines.append(f"      {j}")
    lines.append(f"      {inertial}")
    if mp.is_point:
        lines.append(f'      <geom type="sphere" size="{2 * size:.6g}" rgba="0.8 0.3 0.2 1" '
                     'contype="0" conaffinity="0"/>')
    else:
        lines.append(f'      <geom type="box" size="{_v(half)}" rgba="0.8 0.3 0.2 0.6" contype="0" conaffinity="0"/>')
    for i, b in enumerate(attach):
        lines.append(f'      <site name="attach{i}" pos="{_v(b)}" size="{0.5 * size:.6g}" rgba="0.9 0.9 0.1 1"/>')
    lines.append("    </body>")
    lines += bodies
    lines += ["  </worldbody>", "  <tendon>"]
    for i in range(robot.n_cables):
        lines.append(f'    <spatial name="cable{i}" width="{0.3 * size:.6g}" rgba="0.1 0.1 0.1 1">')
        lines.append("      " + "".join(paths.get(i, [f'<site site="anchor{i}"/>', f'<site site="attach{i}"/>'])))
        lines.append("    </spatial>")
    lines += ["  </tendon>", "  <actuator>"]
    shift = layout.upstream - robot.length_offsets  # tendon length minus cable length
    for i in range(robot.n_cables):
        tmax = robot.tension_max[i]
        k = robot.cable_stiffness[i]
        if winch_mode == "force":
            hi = tmax if np.isfinite(tmax) else BIG_FORCE
            lines.append(f'    <motor name="winch{i}" tendon="cable{i}" gear="-1" ctrllimited="true" '
                         f'ctrlrange="0 {hi:.12g}"/>')
        elif shift[i] == 0.0:
            lines.append(f'    <position name="winch{i}" tendon="cable{i}" kp="{k:.12g}" '
                         f'ctrllimited="false" forcelimited="true" forcerange="{-BIG_FORCE:.6g} 0"/>')
        else:  # force k (ctrl - (tendon length - shift)): ctrl is the model's rest length
            lines.append(f'    <general name="winch{i}" tendon="cable{i}" gainprm="{_f([k])}" biastype="affine" '
                         f'biasprm="{_f([k * shift[i], -k])} 0" ctrllimited="false" forcelimited="true" '
                         f'forcerange="{-BIG_FORCE:.6g} 0"/>')
    lines += ["  </actuator>", "  <keyframe>", f'    <key name="home" qpos="{home_qpos_text(robot)}"/>',
              "  </keyframe>", "</mujoco>", ""]
    return "\n".join(lines)


def home_qpos(robot: CableRobot) -> np.ndarray:
    """``qpos`` of the robot's home pose in the layout of :func:`robot_to_mjcf`.

    Slides and hinge (``2T``, ``1R2T``, ``3T``): the pose's array form, (m,) m and rad;
    free joint (``3R3T``): position (3,) m then the unit quaternion ``(w, x, y, z)`` of the
    rotation vector, (7,).  Then, for swivelling pulleys, each pulley's swivel and guide
    angles at the model's equilibrium (:func:`pulley_joint_state`), rad.
    """
    x = robot.home()
    pulleys = pulley_joint_state(robot, x)[0]
    if robot.motion.name != "3R3T":
        return np.concatenate([x, pulleys])
    qx, qy, qz, qw = Rotation.from_rotvec(x[3:6]).as_quat()
    return np.concatenate([x[:3], [qw, qx, qy, qz], pulleys])


def home_qpos_text(robot: CableRobot) -> str:
    """:func:`home_qpos` as MJCF text, to full double precision."""
    return " ".join(repr(float(v)) for v in home_qpos(robot))


# --- torque winches (docs/winches.md): a reel per cable, coupled to its tendon ----------------

#: the first number of the ``cdpr_winches`` custom numeric: marks a model with torque winches
TORQUE_WINCH_MARK = 2121.0


def reel_offset(robot: CableRobot) -> float:
    """m: how far from its anchor each reel's site starts (the segment the reel's travel
    lengthens; far longer than any cable the reel pays out: ten times the frame's span)."""
    a = lift_vectors(robot.anchors)
    span = float(np.max(np.linalg.norm(a[:, None] - a[None], axis=-1))) if len(a) > 1 else 1.0
    return 10.0 * (span + 1.0)


def torque_winch_mjcf(robot: CableRobot, xml: str) -> str:
    """The MJCF text ``xml`` of :func:`robot_to_mjcf` (any winch mode) turned into the
    torque-winch construction (docs/winches.md):

    * per cable i a body ``winch{i}`` with a slide joint ``reel{i}`` whose coordinate is the
      cable reeled in, ``q = (r / G) theta`` m, its mass the winch's inertia along the cable
      ``J (G / r)^2`` (gravity compensated), its damping the viscous friction along the cable
      ``b (G / r)^2``, with a site ``drum{i}``; the body starts :func:`reel_offset` ``d0`` from
      where the tendon started, moving away from it as ``q`` grows: a point anchor's reel from
      the anchor along ``e`` = +z, slide axis ``e``; a pulley cable's (docs/pulleys.md: its
      tendon starts at the fixed site ``upstream{i}``, ``A - s a``, and arrives along the
      swivel axis ``a``) from the upstream site back along the axis, at ``A - (s + d0) a``,
      slide axis ``-a``: its segment is collinear with the cable's arrival and touches no
      swivel, wheel or guide;
    * the cable's spatial tendon starts at ``drum{i}``, then its path as before (from the
      anchor or the upstream site): its length is the other modes' ``+ d0 + q`` exactly (the
      site moves along the segment's own line); a tendon spring of the cable's stiffness
      with the dead band ``springlength="0 U"`` makes it the pull-only cable, ``U`` set by
      the plant at reset (``tendon_lengthspring``);
    * no actuators: the motor torque (command in ``userdata``), its saturation and speed
      limiter and the smooth Coulomb friction are generalised forces on the reels, from the
      plant's passive-force callback (:mod:`.mujoco_plant`); the winch parameters are the
      custom numeric ``cdpr_winches``: ``[TORQUE_WINCH_MARK, n, first reel dof, n x 8]``.

    Passive springs and dampers are enabled (the platform's joints have none)."""
    import xml.etree.ElementTree as ET

    n = robot.n_cables
    root = ET.fromstring(xml)
    flag = root.find("option/flag")
    if flag is not None:
        flag.set("spring", "enable")
        flag.set("damper", "enable")
    ET.SubElement(root, "size", nuserdata=str(n))
    # the reels' dofs come last: after the platform's and the swivelling pulleys' hinges
    first_reel = (6 if robot.motion.name == "3R3T" else robot.dof) + mjcf_pulleys(robot).n_joints
    custom = ET.SubElement(root, "custom")
    data = [TORQUE_WINCH_MARK, float(n), float(first_reel)] + [float(v) for v in robot.winches.reshape(-1)]
    ET.SubElement(custom, "numeric", name="cdpr_winches", size=str(len(data)), data=_v(data))
    world = root.find("worldbody")
    tendon = root.find("tendon")
    assert world is not None and tendon is not None  # robot_to_mjcf writes both
    anchors, axes = lift_vectors(robot.anchors), lift_vectors(robot.pulley_axes)
    upstream = mjcf_pulleys(robot).upstream
    d0 = reel_offset(robot)
    w = robot.winches
    for i in range(n):
        ratio = w[i, 1] / w[i, 0]
        mass = w[i, 2] * ratio ** 2
        if robot.pulley_radii[i] > 0.0:  # back along the swivel axis from the upstream site
            e = -axes[i] / np.linalg.norm(axes[i])
            start = anchors[i] - upstream[i] * axes[i] + d0 * e  # the upstream site's position, then d0 on
        else:
            e = np.array([0.0, 0.0, 1.0])
            start = anchors[i] + d0 * e
        body = ET.SubElement(world, "body", name=f"winch{i}", pos=_v(start), gravcomp="1")
        ET.SubElement(body, "joint", name=f"reel{i}", type="slide", axis=_v(e), damping=f"{w[i, 3] * ratio ** 2:.12g}",
                      armature="0")
        ET.SubElement(body, "inertial", pos="0 0 0", mass=f"{mass:.12g}", diaginertia=_v([mass * 1e-4] * 3))
        ET.SubElement(body, "site", name=f"drum{i}", pos="0 0 0", size="0.001")
    for i, spatial in enumerate(tendon.findall("spatial")):
        first = spatial[0] if len(spatial) else None
        start_site = f"upstream{i}" if robot.pulley_radii[i] > 0.0 else f"anchor{i}"
        if first is None or first.get("site") != start_site:
            raise ValueError(f"torque winches: the tendon of cable {i} does not start at its site {start_site!r}")
        spatial.insert(0, ET.Element("site", site=f"drum{i}"))
        spatial.set("stiffness", f"{robot.cable_stiffness[i]:.12g}")
        spatial.set("springlength", f"0 {BIG_FORCE:.6g}")
    actuator = root.find("actuator")
    if actuator is not None:
        root.remove(actuator)
    key = root.find("keyframe/key")
    if key is not None:
        key.set("qpos", key.get("qpos", "") + " 0" * n)
    return ET.tostring(root, encoding="unicode")
