"""The MuJoCo plant with sagging cables: each cable with mass a lumped-mass chain (docs/sag.md,
"The MuJoCo plant with sagging cables").

The own plant's sagging cable is the quasi-static elastic catenary the controller also uses;
this plant checks the sag-aware controller against physics instead.  The platform is the
MuJoCo plant's (:func:`~.mjcf.robot_to_mjcf`: the same joints for the motion pattern, the
same mass, inertia, centre of mass and gravity).  Each cable with ``mass_per_length > 0`` of
unstrained length ``L0`` becomes a chain of ``N = segments`` elastic segments between the
platform's attachment site B and the fixed anchor site A:

* ``N - 1`` point masses ("nodes"), each a body with slide joints along the base axes (x, y,
  z; x, y for a planar robot, whose gravity lies in its plane), of mass ``mu L0 / N``; the two
  end halves ``mu L0 / (2 N)``: the anchor's is fixed (carried by the frame), the attachment's
  is a point mass welded to the platform at B (so that the chain's whole weight is carried as
  the continuous cable's is);
* consecutive points joined by a spatial tendon (B - node 1 - ... - node N-1 - A) with a
  pull-only spring, MuJoCo's dead band ``springlength="0 L0/N"`` (no force up to the
  segment's rest length), stiffness ``EA N / L0`` (the segment's ``EA / L_seg``: stretched to
  ``L_seg (1 + T / EA)`` at tension T, the catenary's Hooke law), and the damping
  ``b = sqrt(EA mu) / 2`` N s/m: stiffness-proportional (``b = k / omega_max``, ``omega_max =
  2 (N / L0) sqrt(EA / mu)`` the chain's highest axial frequency), a damping ratio of 0.5 on
  that fastest mode, ``omega / (2 omega_max)`` on slower ones (under 1 % on the platform's
  10-30 Hz modes on CoGiRo); a damper does nothing at rest, so the static shape is the
  springs' alone.  MuJoCo's damper acts on the segment's rate of change of length: a motor on
  each segment adds back ``b dL_seg/dt`` so that it damps the strain rate;
* a light drag on each node, joint damping ``m_node / drag_time`` (``drag_time`` s, default
  :data:`DRAG_TIME`): it damps the chain's slow transverse swinging (which the axial damping
  does not touch) with the time constant ``2 drag_time``; again nothing at rest.

``length`` winches only: the command's rest lengths are the chains' unstrained lengths ``L0``:
the segments' rest lengths ``L0 / N`` and stiffnesses, the nodes' masses and drags and the
welded half masses are set from them (``model.tendon_lengthspring``, ``tendon_stiffness``,
``body_mass``, ``dof_damping`` at run time) at every plant step, the length moving over the
control period at the command's rate centred on the command (:meth:`MujocoChainPlant.advance`):
a winch that pays cable out stretches the chain's material uniformly (the lumped form of new
cable entering at the anchor; fine while ``L0`` changes slowly against the chain's axial waves).  ``force`` winches are
refused (as the own plant refuses them with sag) and so are ``torque`` winches (not done).
Cables without mass in the same robot stay the MuJoCo plant's straight tendons with their
pull-only length actuators.  Robots with pulleys or length offsets cannot have sagging cables
(the robot file refuses them), so neither appears here.

MuJoCo's time step is the plant step divided into ``substeps`` so that the fastest chain mode
turns by at most :data:`CHAIN_STEP` rad per RK4 step (``substeps`` recomputed from each
command's shortest ``L0``); the disturbance is held over each MuJoCo step.

:meth:`MujocoChainPlant.reset` puts each chain on the elastic catenary of the rest lengths that
hold the platform's weight at the pose (the ``qp`` tensions of ``gravity_term``, their
``unstrained_lengths``): nodes at ``s_k = k L0 / N`` of :func:`cdpr.catenary.shape`, at rest.
Those rest lengths are held until the first command.  A broken cable (``cable_break``): its
segment at the platform goes slack, the rest of the chain hangs from its anchor.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .. import catenary
from .._model import robot_model
from .._spatial import lift_vectors
from ..messages import Command, MeasuredState, check_winch_mode
from ..robot import CableRobot, pose_arrays
from ._plant_kernels import com_wrench, mujoco_state_fault
from .disturbance import Disturbance, NoDisturbance
from .mjcf import home_qpos, robot_to_mjcf
from .mujoco_plant import FATAL_WARNINGS, WARNING_NAMES, _capture_mujoco_warnings, mujoco_messages, spatial_state
from .plant import Plant, PlantDiverged, _steps

__all__ = ["MujocoChainPlant", "DEFAULT_SEGMENTS", "DRAG_TIME", "CHAIN_STEP", "chain_nodes", "hanging_chain_mjcf",
           "ChainCables"]

#: segments per sagging cable unless asked otherwise (docs/sag.md: the shape's error against
#: the catenary is a few 1e-3 of the sag at 10)
DEFAULT_SEGMENTS = 10
#: s: a node's mass over its drag (joint damping): the chain's swinging decays as exp(-t / (2 DRAG_TIME))
DRAG_TIME = 2.0
#: the damping ratio of the chain's fastest axial mode (stiffness-proportional: ``omega / omega_max``
#: times that on a slower one); the segments' damping ``b = AXIAL_ZETA sqrt(EA mu)`` N s/m
AXIAL_ZETA = 0.5
#: the most the fastest chain mode turns its phase by in one RK4 step, rad (stable to 2.8)
CHAIN_STEP = 1.0
#: the shortest unstrained length a chain is given, m
_TINY_LENGTH = 1e-6
#: a segment's rest length that is never reached (a broken cable's segment at the platform), m
_NEVER = 1e9


def _f(x) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


def chain_nodes(anchor: ArrayLike, attachment: ArrayLike, L0: float, w: float, EA: float, gravity: ArrayLike,
                segments: int) -> NDArray[np.float64]:
    """(segments - 1, 3) m: the points at ``s_k = k L0 / segments`` (k = 1 .. segments-1, from
    the attachment B) of the elastic catenary of unstrained length ``L0`` (m), weight ``w``
    (N/m), rigidity ``EA`` (N) from B to the anchor A (3-D points, base frame) under
    ``gravity`` (3,) m/s^2.  Where the catenary cannot be solved (or there is no gravity),
    the points of the chord at the same fractions."""
    A, B, g = (np.asarray(v, dtype=float).reshape(3) for v in (anchor, attachment, gravity))
    frac = np.arange(1, segments) / segments
    chord = B + frac[:, None] * (A - B)
    gn = float(np.linalg.norm(g))
    if not gn > 0.0 or not w > 0.0:
        return chord
    up = -g / gn
    d = A - B
    h = float(d @ up)
    horiz = d - h * up
    lh = float(np.linalg.norm(horiz))
    e_h = horiz / lh if lh > 0.0 else np.zeros(3)
    sol = catenary.solve(lh, h, L0, w, EA)
    if not sol.success or not np.isfinite(sol.H):
        return chord
    pts = catenary.shape(sol.H, sol.V, L0, w, EA, points=segments + 1)[1:-1]
    return B + pts[:, 1:2] * e_h + pts[:, 2:3] * up


class ChainCables:
    """The chains of a compiled MuJoCo model (made by :func:`_add_chains`): their addresses,
    their run-time parameters from the unstrained lengths, and their end forces.

    ``cables`` (c,) the robot's cable indices with chains; ``mu`` (c,) kg/m, ``EA`` (c,) N;
    ``segments`` N; ``gravity`` (3,) m/s^2; ``drag_time`` s."""

    def __init__(self, model, cables: NDArray[np.int64], mu: NDArray[np.float64], EA: NDArray[np.float64],
                 segments: int, gravity: NDArray[np.float64], drag_time: float, planar: bool) -> None:
        self.cables = np.asarray(cables, dtype=np.int64)
        self.mu, self.EA = np.asarray(mu, dtype=float), np.asarray(EA, dtype=float)
        self.segments = int(segments)
        self.gravity = np.asarray(gravity, dtype=float)
        self.drag_time = float(drag_time)
        N = self.segments
        c = len(self.cables)
        # tendon j of chain c runs from point j to point j+1 (point 0 is B, point N is A)
        self.tendons = np.array([[model.tendon(f"chain{i}_seg{j}").id for j in range(N)] for i in self.cables],
                                dtype=np.int64).reshape(c, N)
        self.nodes = np.array([[model.body(f"chain{i}_node{k}").id for k in range(1, N)] for i in self.cables],
                              dtype=np.int64).reshape(c, N - 1)
        self.halves = np.array([model.body(f"chain{i}_half").id for i in self.cables], dtype=np.int64)
        # the sites of each chain's points 0..N, for the segments' directions
        self.sites = np.array([[model.site(f"attach{i}").id]
                               + [model.site(f"chain{i}_node{k}").id for k in range(1, N)]
                               + [model.site(f"anchor{i}").id] for i in self.cables], dtype=np.int64).reshape(c, N + 1)
        dofs_per_node = 2 if planar else 3
        self.dofs = np.array([[model.jnt_dofadr[model.body_jntadr[b]] + a for b in row for a in range(dofs_per_node)]
                              for row in self.nodes], dtype=np.int64).reshape(c, (N - 1) * dofs_per_node)
        self.dofs_per_node = dofs_per_node
        # the motors that cancel the damper's pull on the segments' mean rate of change (see set_rates)
        names = {model.actuator(a).name for a in range(model.nu)}
        self.rate_actuators = np.array([[model.actuator(f"chain{i}_seg{j}_rate").id for j in range(N)]
                                        for i in self.cables], dtype=np.int64).reshape(c, N) \
            if c and f"chain{int(self.cables[0])}_seg0_rate" in names else None
        self.L0 = np.full(c, np.nan)
        self.broken = np.zeros(c, dtype=bool)

    def set_rates(self, model, data, rate: NDArray[np.float64]) -> None:
        """The damper acts on each segment's rate of change of length, not on its rate of
        strain: with the winch paying out at ``rate`` (c,) m/s (the command's mean over the
        control period) it would resist the cable's following; the segment's motor adds back
        ``b rate / N`` so that the damping is ``-b (dl/dt - dL_seg/dt)``."""
        if self.rate_actuators is None:
            return
        b = model.tendon_damping[self.tendons]  # (c, N); 0 on a broken chain's first segment
        data.ctrl[self.rate_actuators] = b * (np.asarray(rate, dtype=float) / self.segments)[:, None]

    def omega_max(self, L0: NDArray[np.float64]) -> float:
        """rad/s: the chains' highest axial frequency bound ``2 (N / L0) sqrt(EA / mu)`` at ``L0`` (c,)."""
        if not len(L0):
            return 0.0
        return float(np.max(2.0 * self.segments / L0 * np.sqrt(self.EA / self.mu)))

    def set_lengths(self, model, L0: NDArray[np.float64], broken: NDArray[np.bool_] | None = None) -> None:
        """Set the chains' unstrained lengths ``L0`` (c,) m: the segments' rest lengths,
        stiffnesses and dampings, the nodes' masses and drags, the welded half masses; a
        ``broken`` chain's segment at the platform never taut."""
        N = self.segments
        L0 = np.asarray(L0, dtype=float)
        brk = np.zeros(len(L0), dtype=bool) if broken is None else np.asarray(broken, dtype=bool)
        if np.array_equal(L0, self.L0) and np.array_equal(brk, self.broken):
            return
        seg = L0 / N
        k = self.EA / seg
        model.tendon_lengthspring[self.tendons, 0] = 0.0
        model.tendon_lengthspring[self.tendons, 1] = seg[:, None]
        model.tendon_stiffness[self.tendons] = k[:, None]
        model.tendon_damping[self.tendons] = (AXIAL_ZETA * np.sqrt(self.EA * self.mu))[:, None]
        if np.any(brk):
            model.tendon_lengthspring[self.tendons[brk, 0], 1] = _NEVER
            model.tendon_stiffness[self.tendons[brk, 0]] = 0.0
            model.tendon_damping[self.tendons[brk, 0]] = 0.0
        m_node = self.mu * seg
        model.body_mass[self.nodes] = m_node[:, None]
        model.body_mass[self.halves] = np.where(brk, 0.0, 0.5 * m_node)  # a broken cable's end falls away
        model.dof_damping[self.dofs] = (m_node / self.drag_time)[:, None]
        self.L0 = L0.copy()
        self.broken = brk.copy()

    def segment_tensions(self, model, data) -> NDArray[np.float64]:
        """(c, N) N: each segment's spring tension ``k max(l - L_seg, 0)`` from B to A (the
        damper's part, zero at rest, left out); ``data``'s tendon lengths must be current."""
        ten = data.ten_length[self.tendons]
        rest = model.tendon_lengthspring[self.tendons, 1]
        return model.tendon_stiffness[self.tendons] * np.maximum(ten - rest, 0.0)

    def end_forces(self, model, data) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """((c, 3), (c, 3)) N, base frame: the force each chain exerts on the platform at B
        (its first segment's pull plus the weight of the half mass welded there) and the force
        the anchor exerts on the chain at A (the last segment's pull back toward A plus the
        anchor's half mass's weight carried: the negated force the chain pulls A with)."""
        T = self.segment_tensions(model, data)
        x = data.site_xpos[self.sites]  # (c, N+1, 3)
        d_first = x[:, 1] - x[:, 0]
        d_last = x[:, -1] - x[:, -2]
        u_first = d_first / np.maximum(np.linalg.norm(d_first, axis=1), 1e-300)[:, None]
        u_last = d_last / np.maximum(np.linalg.norm(d_last, axis=1), 1e-300)[:, None]
        half = 0.5 * self.mu * self.L0 / self.segments
        at_b = T[:, :1] * u_first + model.body_mass[self.halves][:, None] * self.gravity
        at_a = T[:, -1:] * u_last - half[:, None] * self.gravity
        return at_b, at_a

    def node_positions(self, data) -> NDArray[np.float64]:
        """(c, N - 1, 3) m: the nodes' positions, base frame."""
        return data.xpos[self.nodes].copy()


def _add_chains(root: ET.Element, robot: CableRobot, cables: NDArray[np.int64], segments: int,
                nodes: NDArray[np.float64], L0: NDArray[np.float64]) -> None:
    """Into the MJCF tree ``root`` of :func:`~.mjcf.robot_to_mjcf`: for each cable in
    ``cables`` (its straight tendon and actuator removed) the chain of ``segments`` segments,
    its nodes at ``nodes`` (c, N-1, 3) (their bodies' positions: ``qpos`` 0 there), its half
    mass welded to the platform, its tendons with the parameters of ``L0`` (c,)."""
    world, tendon = root.find("worldbody"), root.find("tendon")
    actuator, platform = root.find("actuator"), root.find("worldbody/body[@name='platform']")
    assert world is not None and tendon is not None and actuator is not None and platform is not None
    for i in cables:
        for parent, name in ((tendon, f"cable{i}"), (actuator, f"winch{i}")):
            for el in list(parent):
                if el.get("name") == name:
                    parent.remove(el)
    planar = robot.motion.dim == 2
    axes = ("1 0 0", "0 1 0") if planar else ("1 0 0", "0 1 0", "0 0 1")
    attach = lift_vectors(robot.attachments)
    mu, EA = robot.cable_mass_per_length, robot.axial_rigidity
    size = max(1e-3, 0.002 * float(np.ptp(lift_vectors(robot.anchors), axis=0).max() or 1.0))
    N = segments
    for c, i in enumerate(cables):
        m_node = float(mu[i] * L0[c]) / N
        half = ET.SubElement(platform, "body", name=f"chain{i}_half", pos=_f(attach[i]))
        ET.SubElement(half, "inertial", pos="0 0 0", mass=_f([0.5 * m_node]), diaginertia="1e-12 1e-12 1e-12")
        for k in range(1, N):
            body = ET.SubElement(world, "body", name=f"chain{i}_node{k}", pos=_f(nodes[c, k - 1]))
            for a, ax in zip("xyz", axes, strict=False):
                ET.SubElement(body, "joint", name=f"chain{i}_node{k}_{a}", type="slide", axis=ax,
                              damping="0", armature="0")
            ET.SubElement(body, "inertial", pos="0 0 0", mass=_f([m_node]), diaginertia="1e-12 1e-12 1e-12")
            ET.SubElement(body, "site", name=f"chain{i}_node{k}", pos="0 0 0", size=f"{size:.6g}",
                          rgba="0.1 0.1 0.1 1")
        points = [f"attach{i}"] + [f"chain{i}_node{k}" for k in range(1, N)] + [f"anchor{i}"]
        seg = float(L0[c]) / N
        for j in range(N):
            sp = ET.SubElement(tendon, "spatial", name=f"chain{i}_seg{j}", width=f"{0.5 * size:.6g}",
                               rgba="0.1 0.1 0.1 1", stiffness=_f([EA[i] / seg]),
                               damping=_f([AXIAL_ZETA * math.sqrt(EA[i] * mu[i])]), springlength=f"0 {seg!r}")
            ET.SubElement(sp, "site", site=points[j])
            ET.SubElement(sp, "site", site=points[j + 1])
            ET.SubElement(actuator, "motor", name=f"chain{i}_seg{j}_rate", tendon=f"chain{i}_seg{j}", gear="1",
                          ctrllimited="false")


def hanging_chain_mjcf(anchor: ArrayLike, attachment: ArrayLike, L0: float, mass_per_length: float, EA: float,
                       gravity: ArrayLike, segments: int = DEFAULT_SEGMENTS, timestep: float = 1e-5,
                       drag_time: float = DRAG_TIME, nodes: ArrayLike | None = None) -> str:
    """MJCF of one chain (as the plant builds it) between two fixed sites, the anchor A and
    the attachment B (3,) m, for checking the chain against the catenary: its nodes start at
    ``nodes`` (segments-1, 3) (default: the chord) at rest.  Load with :class:`ChainCables`
    (cable index 0, ``planar`` False)."""
    A, B = np.asarray(anchor, dtype=float), np.asarray(attachment, dtype=float)
    N = int(segments)
    start = B + (np.arange(1, N) / N)[:, None] * (A - B) if nodes is None else np.asarray(nodes, dtype=float)
    m_node = float(mass_per_length) * float(L0) / N
    seg = float(L0) / N
    lines = ["<mujoco model='chain'>", f'  <option timestep="{timestep!r}" gravity="{_f(gravity)}" integrator="RK4">',
             '    <flag contact="disable" constraint="disable"/>', "  </option>", "  <worldbody>",
             f'    <site name="anchor0" pos="{_f(A)}"/>', f'    <body name="platform" pos="{_f(B)}">',
             '      <site name="attach0" pos="0 0 0"/>',
             '      <body name="chain0_half" pos="0 0 0">',
             f'        <inertial pos="0 0 0" mass="{0.5 * m_node!r}" diaginertia="1e-12 1e-12 1e-12"/>',
             "      </body>", "    </body>"]
    for k in range(1, N):
        lines += [f'    <body name="chain0_node{k}" pos="{_f(start[k - 1])}">']
        lines += [f'      <joint type="slide" axis="{ax}" damping="{m_node / drag_time!r}"/>'
                  for ax in ("1 0 0", "0 1 0", "0 0 1")]
        lines += [f'      <inertial pos="0 0 0" mass="{m_node!r}" diaginertia="1e-12 1e-12 1e-12"/>',
                  f'      <site name="chain0_node{k}" pos="0 0 0"/>', "    </body>"]
    lines += ["  </worldbody>", "  <tendon>"]
    points = ["attach0"] + [f"chain0_node{k}" for k in range(1, N)] + ["anchor0"]
    for j in range(N):
        lines += [f'    <spatial name="chain0_seg{j}" stiffness="{EA / seg!r}" '
                  f'damping="{AXIAL_ZETA * math.sqrt(EA * mass_per_length)!r}" springlength="0 {seg!r}">',
                  f'      <site site="{points[j]}"/><site site="{points[j + 1]}"/>', "    </spatial>"]
    lines += ["  </tendon>", "</mujoco>", ""]
    return "\n".join(lines)


def _holding_lengths(robot: CableRobot, pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n,) m: the unstrained lengths of the ``qp`` tensions that hold the platform's weight at
    rest at ``pose`` (straight cables ``l - t/k``), or, where that fails, those of the least
    tensions the cables can have there."""
    from .._cable_statics import unstrained_lengths
    from ..dynamics import gravity_term
    from ..tensions import distribute_tensions

    res = distribute_tensions(robot, pose, gravity_term(robot, pose), method="qp")
    if res.success and getattr(res, "unstrained_lengths", None) is not None:
        return np.asarray(res.unstrained_lengths, dtype=float)
    t = res.tensions if res.success and res.tensions is not None else robot.tension_min
    return unstrained_lengths(robot, pose, np.maximum(t, robot.tension_min), at_least=True)


class MujocoChainPlant(Plant):
    """MuJoCo plant whose sagging cables are lumped-mass chains (module docstring); the
    interface of :class:`~cdpr.sim.plant.OwnPlant`.

    ``robot`` (with at least one cable with mass); ``winch_mode`` ``length`` only; ``step`` s,
    the plant step (MuJoCo steps ``step / substeps``); ``disturbance``; ``segments`` N >= 2
    per sagging cable; ``drag_time`` s (each node's mass over its drag)."""

    slack_rest_length = 1e6

    def __init__(self, robot: CableRobot, winch_mode: str = "length", step: float = 1e-4,
                 disturbance: Disturbance | None = None, segments: int = DEFAULT_SEGMENTS,
                 drag_time: float = DRAG_TIME) -> None:
        check_winch_mode(winch_mode)
        if winch_mode != "length":
            raise ValueError(f"the MuJoCo chain plant (sagging cables as lumped-mass chains) runs 'length' winches "
                             f"only (the winch holds the unstrained length); winch_mode {winch_mode!r} is not done "
                             "('force' is refused with sag as on the own plant; 'torque' is not implemented)")
        if not robot.has_sag:
            raise ValueError(f"robot {robot.name!r} has no cable with mass (mass_per_length > 0): the MuJoCo chain "
                             "plant is for sagging cables; use the MuJoCo plant (MujocoPlant)")
        if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)) or segments < 2:
            raise ValueError(f"segments: expected a whole number >= 2 of segments per sagging cable; got {segments!r}")
        if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
            raise ValueError(f"plant step must be a positive finite number of seconds; got {step!r}")
        if not (isinstance(drag_time, (int, float)) and math.isfinite(drag_time) and drag_time > 0):
            raise ValueError(f"drag_time: expected a positive finite number of seconds; got {drag_time!r}")
        if not float(np.linalg.norm(robot.gravity)) > 0.0:
            raise ValueError(f"robot {robot.name!r} has no gravity: its cables do not sag; use the MuJoCo plant")
        _capture_mujoco_warnings()
        self.robot = robot
        self.winch_mode = winch_mode
        self.step = float(step)
        self.segments = int(segments)
        self.drag_time = float(drag_time)
        self.disturbance = disturbance if disturbance is not None else NoDisturbance(robot.dof)
        self.max_cable_length = self._limit_length()
        self._sag = np.flatnonzero(robot.cable_mass_per_length > 0.0)
        self._straight = np.flatnonzero(~(robot.cable_mass_per_length > 0.0))
        self._spatial = robot.motion.name == "3R3T"
        self._nq = 7 if self._spatial else robot.dof
        home = robot.home()
        L0_home = _holding_lengths(robot, home)[self._sag]
        root = ET.fromstring(robot_to_mjcf(robot, "length", self.step))
        flag = root.find("option/flag")
        assert flag is not None
        flag.set("spring", "enable")
        flag.set("damper", "enable")
        _add_chains(root, robot, self._sag, self.segments, self._chain_points(home, L0_home), L0_home)
        key = root.find("keyframe/key")
        if key is not None:  # the home pose with the chains at their bodies' positions
            nchain = (self.segments - 1) * len(self._sag) * (2 if robot.motion.dim == 2 else 3)
            key.set("qpos", _f(np.concatenate([home_qpos(robot), np.zeros(nchain)])))
        self.xml = ET.tostring(root, encoding="unicode")
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        g = lift_vectors(robot.gravity)
        self.chains = ChainCables(self.model, self._sag, robot.cable_mass_per_length[self._sag],
                                  robot.axial_rigidity[self._sag], self.segments, g, self.drag_time,
                                  robot.motion.dim == 2)
        self._body_pos = self.model.body_pos[self.chains.nodes].copy()  # (c, N-1, 3): qpos 0 of each node
        self._node_qpos = np.array([[self.model.jnt_qposadr[self.model.body_jntadr[b]] for b in row]
                                    for row in self.chains.nodes], dtype=np.int64)
        self._actuators = {int(i): self.model.actuator(f"winch{i}").id for i in self._straight}
        self._body = self.model.body("platform").id
        self._anchor_sites = np.array([self.model.site(f"anchor{i}").id for i in range(robot.n_cables)])
        self._attach_sites = np.array([self.model.site(f"attach{i}").id for i in range(robot.n_cables)])
        self._cmd = np.full(robot.n_cables, np.inf)
        self.substeps = 1
        self.time = 0.0
        self.reset(home)

    # --- layout -------------------------------------------------------------------------------

    def _chain_points(self, pose: NDArray[np.float64], L0: NDArray[np.float64]) -> NDArray[np.float64]:
        """(c, N-1, 3) m: the sagging cables' nodes on their catenaries of ``L0`` (c,) at ``pose``."""
        robot = self.robot
        p, R, _ = pose_arrays(robot, pose)
        B = lift_vectors(p[0] + robot.attachments @ R[0].T)
        A = lift_vectors(robot.anchors)
        g = lift_vectors(robot.gravity)
        w = robot.cable_weights
        EA = robot.axial_rigidity
        return np.stack([chain_nodes(A[i], B[i], float(L0[c]), float(w[i]), float(EA[i]), g, self.segments)
                         for c, i in enumerate(self._sag)]) if len(self._sag) else np.zeros((0, self.segments - 1, 3))

    def _set_substeps(self, L0: NDArray[np.float64]) -> None:
        """MuJoCo's step: the plant step in the fewest parts that keep ``h omega_max <= CHAIN_STEP``."""
        sub = max(1, math.ceil(self.step * self.chains.omega_max(L0) / CHAIN_STEP - 1e-12))
        if sub != self.substeps or self.model.opt.timestep != self.step / sub:
            self.substeps = sub
            self.model.opt.timestep = self.step / sub

    def _target_lengths(self, cmd: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """The chains' unstrained lengths (c,) m the command ``cmd`` (n,) asks for, and which
        chains are broken (their rest keeps its last length; the segment at B goes slack)."""
        broken = np.array([self.failed_cables.get(int(i), ("", 0.0))[0] == "cable_break" for i in self._sag],
                          dtype=bool)
        L0 = cmd[self._sag].copy()
        if np.any(broken):
            L0[broken] = self.chains.L0[broken]
        return L0, broken

    def _apply_lengths(self, L0: NDArray[np.float64], broken: NDArray[np.bool_], rate: NDArray[np.float64]) -> None:
        """The chains' unstrained lengths ``L0`` (c,) m, paid out at ``rate`` (c,) m/s."""
        self.chains.set_lengths(self.model, L0, broken)
        self.chains.set_rates(self.model, self.data, rate)
        self._set_substeps(L0)

    # --- Plant interface ----------------------------------------------------------------------

    def reset(self, pose, twist=None, time=0.0):
        robot = self.robot
        m = robot.dof
        x = np.asarray(pose, dtype=float).reshape(m)
        v = np.zeros(m) if twist is None else np.asarray(twist, dtype=float).reshape(m)
        d, model = self.data, self.model
        mujoco.mj_resetData(model, d)
        if self._spatial:
            Rm = Rotation.from_rotvec(x[3:])
            q = Rm.as_quat()
            d.qpos[:7] = np.concatenate([x[:3], [q[3], q[0], q[1], q[2]]])
            d.qvel[:6] = np.concatenate([v[:3], Rm.as_matrix().T @ v[3:]])
        else:
            d.qpos[:m] = x
            d.qvel[:m] = v
        full = _holding_lengths(robot, x)
        L0 = full[self._sag]
        pts = self._chain_points(x, L0)
        k = self.chains.dofs_per_node
        for c in range(len(self._sag)):
            for j in range(self.segments - 1):
                a = self._node_qpos[c, j]
                d.qpos[a:a + k] = (pts[c, j] - self._body_pos[c, j])[:k]
        self._cmd = np.full(robot.n_cables, np.inf)
        self._cmd[self._sag] = L0
        self._cmd[self._straight] = self.slack_rest_length
        self.chains.L0 = np.full(len(self._sag), np.nan)  # force the update
        self._apply_lengths(L0, np.zeros(len(L0), dtype=bool), np.zeros(len(L0)))
        self._last_target = L0.copy()
        for i, a in self._actuators.items():
            d.ctrl[a] = self._cmd[i]
        mujoco.mj_forward(model, d)
        self.time = float(time)

    def state(self):
        d = self.data
        if self._spatial:
            return spatial_state(d)
        m = self._nq
        return MeasuredState(d.qpos[:m].copy(), d.qvel[:m].copy())

    def _held_value(self, cable: int) -> float:
        return float(self._cmd[cable])

    @property
    def warnings(self) -> dict[str, int]:
        """MuJoCo's warnings since the last :meth:`reset` (as :attr:`MujocoPlant.warnings`)."""
        return {WARNING_NAMES[i]: int(c) for i, c in enumerate(self.data.warning.number) if c and i in WARNING_NAMES}

    def advance(self, duration: float, command: Command) -> None:
        """Integrate ``duration`` s.  Each sagging cable's unstrained length moves at the constant
        rate of the command's change ``delta = L0_k - L0_(k-1)`` over the period, centred on the
        command: ``L0_k + (t / T - 1/2) delta`` at the plant steps' ends (a winch moves; the
        command's jump held at once would ring the chain's axial modes, a ramp that ends at the
        command would lag it by half a period and was measured to make the sag-aware loop on
        cogiro_steel ring at hold); the period's mean is the command, and the length jumps only
        by the change of ``delta / 2`` at the periods' boundaries.  The straight cables' rest
        lengths are held (as in :class:`~.mujoco_plant.MujocoPlant`)."""
        cmd = self._check_mode(command)
        k = _steps(duration, self.step)
        target, broken = self._target_lengths(cmd)
        delta = target - self._last_target  # the winch's travel over the period
        delta[broken] = 0.0
        rate = delta / (k * self.step)
        self._last_target = target
        for i, a in self._actuators.items():
            self.data.ctrl[a] = cmd[i]
        self._cmd = cmd
        model, d = self.model, self.data
        constant = isinstance(self.disturbance, NoDisturbance)
        if constant:
            d.qfrc_applied[:] = 0.0
            d.xfrc_applied[:] = 0.0
        rm, body, m = robot_model(self.robot), self._body, self.robot.dof
        for j in range(1, k + 1):
            self._apply_lengths(np.maximum(target + (j / k - 0.5) * delta, _TINY_LENGTH), broken, rate)
            h, sub = model.opt.timestep, self.substeps
            if constant:
                mujoco.mj_step(model, d, nstep=sub)
                continue
            t0 = self.time + (j - 1) * self.step
            w = self.disturbance.at(t0 + h * np.arange(sub)).reshape(sub, m)
            for s in range(sub):
                if self._spatial:
                    d.xfrc_applied[body] = com_wrench(rm.motion, rm.idx, rm.com, d.qpos[:7].copy(), w[s])
                else:
                    d.qfrc_applied[:m] = w[s]
                mujoco.mj_step(model, d)
        self.time += k * self.step
        self._check_after_steps()

    def _check_after_steps(self) -> None:
        counts = self.data.warning.number.tolist()
        messages = mujoco_messages()
        for w, word in FATAL_WARNINGS.items():
            if counts[w]:
                text = next((msg for msg in reversed(messages) if word in msg), "")
                raise PlantDiverged(f"MuJoCo warned {WARNING_NAMES[w]} ({int(counts[w])} times) before "
                                    f"t = {self.time:.6g} s{': ' + text if text else ''}")
        x = self.data.site_xpos
        chords = np.linalg.norm(x[self._anchor_sites] - x[self._attach_sites], axis=1)
        finite, i, longest = mujoco_state_fault(self.data.qpos, self.data.qvel, chords)
        if not finite:
            raise PlantDiverged(f"MuJoCo chain plant state became NaN or infinite before t = {self.time:.6g} s")
        if not longest <= self.max_cable_length:
            raise PlantDiverged(f"cable {i} is {longest:.3g} m long at t = {self.time:.6g} s, longer than "
                                f"physically possible here ({self.max_cable_length:.3g} m): the platform has escaped")

    def cable_forces(self) -> NDArray[np.float64]:
        """(n, 3) N, base frame: the force each cable exerts on the platform at its attachment
        (a chain's first segment plus its welded half mass's weight; a straight cable along its tendon)."""
        mujoco.mj_forward(self.model, self.data)
        n = self.robot.n_cables
        out = np.zeros((n, 3))
        at_b, _ = self.chains.end_forces(self.model, self.data)
        out[self._sag] = at_b
        x = self.data.site_xpos
        for i, a in self._actuators.items():
            t = max(-float(self.data.actuator_force[a]), 0.0)
            dvec = x[self._anchor_sites[i]] - x[self._attach_sites[i]]
            out[i] = t * dvec / max(float(np.linalg.norm(dvec)), 1e-300)
        return out

    def cable_tensions(self) -> NDArray[np.float64]:
        """(n,) N: the tension at each attachment, ``|cable_forces()|`` (docs/sag.md: a chain's
        first segment with the weight of the half mass welded at B, the continuous cable's ``T_B``)."""
        return np.linalg.norm(self.cable_forces(), axis=1)

    def anchor_tensions(self) -> NDArray[np.float64]:
        """(n,) N: the tension at each anchor (a chain's last segment with its anchor half mass's
        weight, the catenary's ``T_A``; a straight cable's tension)."""
        forces = self.cable_forces()  # runs mj_forward
        out = np.linalg.norm(forces, axis=1)
        _, at_a = self.chains.end_forces(self.model, self.data)
        out[self._sag] = np.linalg.norm(at_a, axis=1)
        return out

    def rest_lengths(self) -> NDArray[np.float64]:
        """(n,) m: the unstrained lengths the plant holds now (the last command's; after
        :meth:`reset` the holding lengths for the sagging cables, the slack value for the others)."""
        return self._cmd.copy()

    def node_positions(self) -> NDArray[np.float64]:
        """(c, N-1, 3) m: each sagging cable's nodes (from B to A), base frame; cables in
        ``robot.cable_mass_per_length > 0`` order."""
        mujoco.mj_kinematics(self.model, self.data)
        return self.chains.node_positions(self.data)
