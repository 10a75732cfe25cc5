"""Robots from CASPR model files: a bodies XML and a cables XML (the mapping: ``docs/caspr.md``).

CASPR (github.com/darwinlau/CASPR, BSD-3, D. Lau et al., IROS 2016) describes a robot by a
bodies file (links, joints, mass properties) and a cables file (one or more cable sets).  A
single-link model maps onto a ``cdpr`` motion pattern:

==================== ======== =====================================================
CASPR joint          motion   pose (cdpr array form) from CASPR's ``q``
==================== ======== =====================================================
``PLANAR_XY``        1R2T     ``(x, y, phi)`` = ``(q1, q2, q3)``, rotation about +z
``PLANAR_XZ``        1R2T     ``(x, y, phi)`` = ``(q1, q2, -q3)``: the robot's y is the
                              base z; CASPR turns by ``q3`` about +y, which turns the
                              (x, z) plane by ``-q3``
``PLANAR_YZ``        1R2T     ``(x, y, phi)`` = ``(q1, q2, q3)``: the robot's x, y are the
                              base y, z; rotation about +x
``P_XY``, ``P_XZ``   2T       ``(x, y)`` = ``(q1, q2)`` in that plane
``T_XYZ``            3T       ``(x, y, z)`` = ``q``
``SPATIAL_EULER_XYZ`` 3R3T    ``p = (q1, q2, q3)``, ``R = Rx(q4) Ry(q5) Rz(q6)`` (platform to
                              base); the array form holds the rotation vector of ``R``
==================== ======== =====================================================

The joint's ``<parent><location>`` (the joint frame's origin in the base frame) is added to
the position.  A cable runs from its base anchor (the attachment on link 0) to the platform
point ``b`` (the attachment on link 1): relative to the joint frame
(``attachment_reference="joint"``) or to the centre of mass (``"com"``: ``com_location`` is
added).  ``force_min`` / ``force_max`` are the cable's tension limits; ``q_initial`` is the
home pose and the positions of ``q_min`` / ``q_max`` the robot's ``workspace_box``.

Point-mass patterns (2T, 3T) have no rotation, so a cable with platform point ``b`` has the
length and Jacobian of a cable from the origin to the anchor ``a - b``: the importer stores
that anchor and says so in the robot's notes.  A planar model must keep every cable in its
plane (anchor and platform point at the same out-of-plane coordinate), else it is refused.

Pulleys: a cable whose base attachment is CASPR's ``<base_rotating_pulley>`` (a swivelling
exit pulley: ``fixed_location``, ``pulley_radius``, ``cable_entry_vector``) gets cdpr's pulley
(``pulley_radii``, ``pulley_axes``: the entry vector normalised; docs/pulleys.md), the same
model as CASPR's ``BaseRotatingPulleyAttachment``; a screw-drive pulley
(``<screw_base_rotating_pulley>``) is refused.

Refused, by name, never half-imported: several links, revolute, universal and spherical
joints (and every other joint type), actuated joints, cables of other kinds than
``cable_ideal`` and ``cable_linear_spring`` (variable-stiffness and passive-spring cables,
muscles), cables with other than two attachments or not between the base and the platform,
missing or non-numeric values, a value element holding elements (``<mass>1<b>5</b>0</mass>``),
locations without three coordinates or with one over :data:`MAX_COORDINATE` (1e6 m) in
absolute value, unknown cable sets, two cable sets with the same id, two cables of a set with
the same name.  Errors are :class:`CasprError` (a ``ValueError``) naming the file, the XML
element and its line.  The XML is parsed with ``defusedxml``: the DOCTYPE's external DTD is
never fetched or read, and any entity declaration (entity-expansion bombs, external
entities) is refused before anything is expanded.  Only regular files are read (a FIFO is
refused before it is opened); an encoding the XML declares that cannot be read is refused by
name; a file with more than :data:`MAX_XML_ELEMENTS` elements, nested deeper than
:data:`MAX_XML_DEPTH`, with an element of more than :data:`MAX_XML_ATTRIBUTES` attributes or
a stretch of more than :data:`MAX_XML_TOKEN_BYTES` without a ``<`` is refused while it is
parsed, before its tree is built.

Stiffness: CASPR's ``cable_linear_spring`` has ``<K>`` in N (CASPR's
``CableModelLinearSpring`` uses ``K / length`` as the stiffness in N/m); ``cdpr`` cables have
a constant stiffness, so the importer takes ``K / l_i`` at the home pose.  Ideal cables
(``cable_ideal``) have none: give ``stiffness=`` (N/m), or the importer chooses one per cable,
``force_max / (0.005 l_i)`` at the home pose (the cable stretches 0.5 % at its largest
tension, as a synthetic-fibre or steel rope sized for that load does), and writes the reason
into the robot's notes.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ._caspr_xml import (
    MAX_COORDINATE,
    MAX_XML_ATTRIBUTES,
    MAX_XML_DEPTH,
    MAX_XML_ELEMENTS,
    MAX_XML_TOKEN_BYTES,
    CasprError,
    _Node,
    _parse,
    _Reader,
)
from ._files import short_repr
from ._robot_validation import home_reach
from .robot import MOTION_PATTERNS, CableRobot, RobotValidationError, field_label

__all__ = [
    "CasprError",
    "CASPR_REFERENCE",
    "MAX_XML_ELEMENTS",
    "MAX_XML_DEPTH",
    "MAX_XML_ATTRIBUTES",
    "MAX_XML_TOKEN_BYTES",
    "MAX_COORDINATE",
    "SUPPORTED_JOINTS",
    "SUPPORTED_CABLES",
    "DEFAULT_STRAIN",
    "load_caspr",
    "list_cable_sets",
    "caspr_pose",
]

#: the citation of CASPR itself, added to every imported robot's references
CASPR_REFERENCE = (
    "D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation "
    "platform for the research of cable-driven parallel robots. IEEE/RSJ International Conference on "
    "Intelligent Robots and Systems (IROS) 2016, pp. 3004-3011. Model files BSD-3, "
    "github.com/darwinlau/CASPR."
)

#: strain of an ideal cable at its largest tension, for the default stiffness (0.5 %)
DEFAULT_STRAIN = 0.005

#: a cable shorter than this at the home pose is taken at this length for a stiffness (m)
_MIN_LENGTH = 1e-3


@dataclass(frozen=True)
class _Joint:
    motion: str
    nq: int
    axes: tuple[int, ...]      # base axes of the robot's coordinates (x, y[, z])
    normal: int | None = None  # the out-of-plane base axis of a planar joint
    rot_axis: int | None = None  # base axis CASPR rotates about (planar joints)
    phi_sign: float = 1.0      # robot phi = phi_sign * q3 (planar joints)


_AXIS = "xyz"

SUPPORTED_JOINTS: dict[str, _Joint] = {
    "PLANAR_XY": _Joint("1R2T", 3, (0, 1), normal=2, rot_axis=2, phi_sign=1.0),
    "PLANAR_XZ": _Joint("1R2T", 3, (0, 2), normal=1, rot_axis=1, phi_sign=-1.0),
    "PLANAR_YZ": _Joint("1R2T", 3, (1, 2), normal=0, rot_axis=0, phi_sign=1.0),
    "P_XY": _Joint("2T", 2, (0, 1), normal=2),
    "P_XZ": _Joint("2T", 2, (0, 2), normal=1),
    "T_XYZ": _Joint("3T", 3, (0, 1, 2)),
    "SPATIAL_EULER_XYZ": _Joint("3R3T", 6, (0, 1, 2)),
}

#: joint types CASPR has that have no cdpr counterpart, with the reason given
_REFUSED_JOINTS = {
    **{j: "a revolute joint (a revolute chain, not a free platform)" for j in ("R_X", "R_Y", "R_Z", "R_AXIS")},
    **{j: "a universal joint" for j in ("U_XY", "U_YZ", "U_XZ")},
    **{j: "a spherical joint" for j in ("S_EULER_XYZ", "S_FIXED_XYZ", "SPHERICAL", "S_QUATERNION")},
    "P_X": "a one-axis prismatic joint", "P_AXIS": "a one-axis prismatic joint",
    "SPATIAL": "a quaternion spatial joint", "SPATIAL_QUATERNION": "a quaternion spatial joint",
}

SUPPORTED_CABLES = ("cable_ideal", "cable_linear_spring")
_REFUSED_CABLES = {
    "cable_passive_linear_spring": "a passive-spring cable (no actuator)",
    "cable_vsd_torsion_spring": "a variable-stiffness cable",
    "cable_vsd_flexure_linear": "a variable-stiffness cable",
    "cable_vsd_polynomial": "a variable-stiffness cable",
    "muscle_hill_type": "a muscle",
    "pneumatic_artificial_muscle": "a pneumatic muscle",
}

_INERTIA_TAGS = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")


# --- the bodies file ---------------------------------------------------------------------
@dataclass
class _Body:
    joint_type: str
    joint: _Joint
    joint_node: _Node
    q_initial: NDArray[np.float64]
    q_min: NDArray[np.float64]
    q_max: NDArray[np.float64]
    mass: float
    mass_node: _Node
    com: NDArray[np.float64]          # (3,) joint frame, m
    com_node: _Node
    inertia: NDArray[np.float64]      # (3, 3) about the COM, joint-frame axes, kg m^2
    inertia_node: _Node
    inertia_ref: str
    parent_location: NDArray[np.float64]  # (3,) base frame, m
    link_name: str
    ignored: list[str]


def _read_bodies(path: Path) -> _Body:
    rd = _Reader(path, _parse(path))
    root = rd.root
    if root.tag != "bodies_system":
        raise rd.fail(root, "the root element of a CASPR bodies file is <bodies_system>")
    ignored = sorted({c.tag for c in root.children if c.tag != "links"})
    links = rd.one(root, "links")
    for c in links.children:
        if c.tag != "link_rigid":
            raise rd.fail(c, "not supported: cdpr imports one <link_rigid> (a rigid platform)")
    rigid = rd.children(links, "link_rigid")
    if not rigid:
        raise rd.fail(links, "no <link_rigid>: expected exactly one link (the platform)")
    if len(rigid) > 1:
        raise rd.fail(rigid[1], f"several links ({len(rigid)}) are not supported: cdpr robots have one "
                                "platform, so a model has exactly one <link_rigid> whose parent is the base (0)")
    link = rigid[0]
    num = link.attrib.get("num")
    if num is not None and num.strip() != "1":
        raise rd.bad_value(link, "attribute num", "1 (the only link)", short_repr(num))

    jn = rd.one(link, "joint")
    jtype = jn.attrib.get("type")
    if jtype is None:
        raise rd.fail(jn, f"missing attribute 'type'; supported joint types: {', '.join(SUPPORTED_JOINTS)}")
    if jtype not in SUPPORTED_JOINTS:
        what = _REFUSED_JOINTS.get(jtype, f"joint type {short_repr(jtype)}")
        raise rd.fail(jn, f"{what} is not supported; supported joint types: {', '.join(SUPPORTED_JOINTS)}")
    if jn.attrib.get("actuated", "false").strip().lower() == "true":
        raise rd.fail(jn, "an actuated joint is not supported: a cdpr platform is moved by its cables only")
    joint = SUPPORTED_JOINTS[jtype]
    qs = {}
    for key in ("q_initial", "q_min", "q_max"):
        # bounds may be infinite (no limit); the home pose must be finite
        qs[key] = rd.numbers(jn, jn.attrib.get(key), f"attribute {key} of a {jtype} joint", joint.nq,
                             finite=(key == "q_initial"))
    npos = len(joint.axes)
    for key, q in qs.items():
        big = np.flatnonzero(np.isfinite(q[:npos]) & (np.abs(q[:npos]) > MAX_COORDINATE))
        if big.size:
            i = int(big[0])
            raise rd.bad_value(jn, f"attribute {key} of a {jtype} joint: coordinate {i + 1}",
                               f"a position of at most {MAX_COORDINATE:g} m in absolute value (MAX_COORDINATE; "
                               "an infinite q_min / q_max is no bound)", f"{q[i]:g} m (out of range)")
    bad = np.flatnonzero(qs["q_min"] > qs["q_max"])
    if bad.size:
        i = int(bad[0])
        raise rd.bad_value(jn, f"attributes q_min and q_max, coordinate {i + 1}", "q_min <= q_max",
                           f"q_min = {qs['q_min'][i]:g} > q_max = {qs['q_max'][i]:g}")

    phys = rd.one(link, "physical")
    mass_node = rd.one(phys, "mass")
    mass = rd.number(mass_node)
    com_node = rd.one(phys, "com_location")
    com = rd.vector(com_node, 3)
    inode = rd.one(phys, "inertia")
    ref = inode.attrib.get("ref", "").strip()
    if ref not in ("com", "joint"):
        raise rd.bad_value(inode, "attribute ref", "'com' (about the centre of mass) or 'joint' (about the joint "
                           "frame's origin)", short_repr(ref))
    v = {t: rd.child_number(inode, t) for t in _INERTIA_TAGS}
    inertia = np.array([[v["Ixx"], v["Ixy"], v["Ixz"]], [v["Ixy"], v["Iyy"], v["Iyz"]], [v["Ixz"], v["Iyz"], v["Izz"]]])
    if ref == "joint":  # parallel axis theorem, as CASPR's BodyModelRigid does
        inertia = inertia - mass * (float(com @ com) * np.eye(3) - np.outer(com, com))

    parent = rd.one(link, "parent")
    pnum_node = rd.one(parent, "num")
    pnum = rd.number(pnum_node)
    if pnum != 0:
        raise rd.bad_value(pnum_node, "parent link", "0 (the base)", f"{pnum:g}",
                           "; chains of links are not supported")
    ploc = rd.child_vector(parent, "location")
    return _Body(jtype, joint, jn, qs["q_initial"], qs["q_min"], qs["q_max"], mass, mass_node, com, com_node, inertia,
                 inode, ref, ploc, link.attrib.get("name", "").strip(), ignored)


# --- the cables file ---------------------------------------------------------------------
@dataclass
class _Cable:
    name: str
    kind: str
    node: _Node
    anchor: NDArray[np.float64]     # (3,) base frame, m
    platform: NDArray[np.float64]   # (3,) joint frame, m (reference already applied)
    force_min: float
    force_max: float
    K: float | None                 # CASPR's K (N) of a linear-spring cable
    pulley_radius: float = 0.0      # m, of a <base_rotating_pulley>; 0: a point anchor
    pulley_axis: NDArray[np.float64] | None = None  # (3,) unit, base frame: CASPR's cable_entry_vector
    pulley_node: _Node | None = None


#: the elements of CASPR's <base_rotating_pulley> (its BaseRotatingPulleyAttachment.LoadXmlObj)
_PULLEY_TAGS = ("fixed_location", "pulley_radius", "cable_entry_vector")


def _read_pulley(rd: _Reader, node: _Node, index: int) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
    """A ``<base_rotating_pulley>``: (anchor (3,) m, radius m, unit axis (3,)), CASPR's
    ``fixed_location`` (where the cable enters the pulley, on its swivel axis),
    ``pulley_radius`` and ``cable_entry_vector`` (the way the cable travels as it enters:
    cdpr's ``pulley.axis``, docs/pulleys.md; normalised).  An optional ``<link>`` must be 0;
    any other element is refused by name; ``index``: the cable's, for the cdpr field named."""
    for c in node.children:
        if c.tag not in _PULLEY_TAGS + ("link",):
            raise rd.fail(c, f"not an element of a <base_rotating_pulley> (it has {', '.join(_PULLEY_TAGS)})")
    links = rd.children(node, "link")
    if links:
        link = rd.number(rd.one(node, "link"))
        if link != 0.0:
            raise rd.bad_value(links[0], "", "0 (a base_rotating_pulley is on the base)", f"{link:g}")
    anchor = rd.child_vector(node, "fixed_location")
    rnode = rd.one(node, "pulley_radius")
    radius = rd.number(rnode)
    if not (math.isfinite(radius) and radius > 0):
        raise rd.bad_value(rnode, "", "a positive finite radius (m)", f"{radius:g}",
                           f" (cdpr field 'cables[{index}].pulley.radius')")
    vnode = rd.one(node, "cable_entry_vector")
    v = rd.vector(vnode, 3, bound=None)
    norm = float(np.linalg.norm(v))
    if not norm > 1e-12:
        raise rd.bad_value(vnode, "", "a nonzero direction (the way the cable travels as it enters the pulley)",
                           short_repr(v.tolist()), f" (cdpr field 'cables[{index}].pulley.axis')")
    return anchor, radius, v / norm


def _cable_sets(rd: _Reader) -> tuple[list[_Node], str | None]:
    root = rd.root
    if root.tag != "cables":
        raise rd.fail(root, "the root element of a CASPR cables file is <cables>")
    sets = rd.children(root, "cable_set")
    if not sets:
        raise rd.fail(root, "no <cable_set>")
    first: dict[str, _Node] = {}
    for s in sets:
        sid = s.attrib.get("id", "").strip()
        if not sid:
            raise rd.fail(s, "a <cable_set> without an id")
        if sid in first:
            raise rd.fail(s, f"a second cable set with id {short_repr(sid)} (the first at line {first[sid].line}): "
                             "the ids of a cables file's cable sets must be unique")
        first[sid] = s
    default = root.attrib.get("default_cable_set")
    return sets, (default.strip() if default is not None else None)


def list_cable_sets(cables_xml: str | os.PathLike) -> tuple[list[str], str | None]:
    """The cable set ids of a CASPR cables file, in file order, and its ``default_cable_set``.

    Raises :class:`CasprError` (a ``ValueError``) for a file that is not a CASPR cables file.
    """
    path = Path(cables_xml)
    sets, default = _cable_sets(_Reader(path, _parse(path)))
    return [s.attrib["id"].strip() for s in sets], default


def _choose_set(rd: _Reader, cable_set: str | None) -> _Node:
    sets, default = _cable_sets(rd)
    ids = [s.attrib["id"].strip() for s in sets]
    want = cable_set if cable_set is not None else default
    if want is None:
        if len(sets) == 1:
            return sets[0]
        raise rd.fail(rd.root, f"no default_cable_set and no cable set named; the file has: {', '.join(ids)}")
    if want not in ids:
        origin = "asked for" if cable_set is not None else "default_cable_set"
        raise rd.fail(rd.root, f"unknown cable set {short_repr(want)} ({origin}); the file has: {', '.join(ids)}")
    return sets[ids.index(want)]


def _read_cables(path: Path, body: _Body, cable_set: str | None) -> tuple[str, list[_Cable], _Reader]:
    rd = _Reader(path, _parse(path))
    cset = _choose_set(rd, cable_set)
    set_id = cset.attrib["id"].strip()
    cables: list[_Cable] = []
    named: dict[str, _Cable] = {}
    for c in cset.children:
        if c.tag not in SUPPORTED_CABLES:
            what = _REFUSED_CABLES.get(c.tag, f"cable kind <{c.tag}>")
            raise rd.fail(c, f"{what} is not supported; supported cable kinds: {', '.join(SUPPORTED_CABLES)}")
        given = c.attrib.get("name", "").strip()
        name = given or f"cable {len(cables) + 1}"
        if name in named:
            how = "" if given else " (the name an unnamed cable gets from its place in the set)"
            raise rd.fail(c, f"a second cable named {short_repr(name)}{how} in cable set {short_repr(set_id)} (the "
                             f"first at line {named[name].node.line}): cable names must be unique, a case's events "
                             "and the results name cables")
        ref = c.attrib.get("attachment_reference", "").strip()
        if ref not in ("joint", "com"):
            raise rd.bad_value(c, "attribute attachment_reference", "'joint' or 'com'", short_repr(ref))
        props = rd.one(c, "properties")
        fmin = rd.child_number(props, "force_min")
        fmax = rd.child_number(props, "force_max")
        K = rd.child_number(props, "K") if c.tag == "cable_linear_spring" else None
        if K is not None and not K > 0:
            raise rd.bad_value(rd.one(props, "K"), "", "a positive stiffness (N/m)", f"{K:g}")
        att_node = rd.one(c, "attachments")
        for k, a in enumerate(att_node.children):
            if a.tag == "screw_base_rotating_pulley":
                raise rd.fail(a, "a screw-drive rotating pulley (its entry point moves along the winch's drum) is "
                                 "not supported; supported: <base_rotating_pulley> (a swivelling exit pulley) and "
                                 "<attachment>")
            if a.tag == "base_rotating_pulley" and k != 0:
                raise rd.fail(a, "a <base_rotating_pulley> must be the cable's first attachment (on the base), as "
                                 "in CASPR")
            if a.tag not in ("attachment", "base_rotating_pulley"):
                raise rd.fail(a, "not an attachment; supported: <attachment> and (first) <base_rotating_pulley>")
        pulleys = rd.children(att_node, "base_rotating_pulley")
        atts = rd.children(att_node, "attachment")
        if len(atts) + len(pulleys) != 2:
            raise rd.fail(c, f"{len(atts) + len(pulleys)} attachments: a cable with other than two attachments (a "
                             "routed cable) is not supported; expected one on the base (link 0, or a "
                             "<base_rotating_pulley>) and one on the platform (link 1)")
        ends = {}
        pulley = None
        if pulleys:
            anchor0, radius, axis = _read_pulley(rd, pulleys[0], len(cables))
            ends[0.0] = anchor0
            pulley = (radius, axis, pulleys[0])
        for a in atts:
            ln = rd.one(a, "link")
            link = rd.number(ln)
            if link not in (0.0, 1.0):
                raise rd.bad_value(ln, "", "0 (the base) or 1 (the platform)", f"{link:g}")
            if link in ends:
                also = "its <base_rotating_pulley> is on the base and " if pulley is not None and link == 0.0 else ""
                raise rd.fail(a, f"both attachments on link {link:g}: {also}expected one on the base (link 0) and "
                                 "one on the platform (link 1)")
            ends[link] = rd.child_vector(a, "location")
        b = ends[1.0] + (body.com if ref == "com" else 0.0)
        if pulley is None:
            cables.append(_Cable(name, c.tag, c, ends[0.0], b, fmin, fmax, K))
        else:
            cables.append(_Cable(name, c.tag, c, ends[0.0], b, fmin, fmax, K, pulley[0], pulley[1], pulley[2]))
        named[name] = cables[-1]
    if not cables:
        raise rd.fail(cset, "a cable set with no cables")
    return set_id, cables, rd


# --- geometry --------------------------------------------------------------------------
def _rot(axis: int, angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _joint_rotation(jtype: str, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """CASPR's rotation (3, 3), joint frame to base frame, at joint coordinates ``q``."""
    j = SUPPORTED_JOINTS[jtype]
    if j.motion == "3R3T":
        return _rot(0, q[3]) @ _rot(1, q[4]) @ _rot(2, q[5])
    if j.motion == "1R2T":
        assert j.rot_axis is not None
        return _rot(j.rot_axis, q[2])
    return np.eye(3)


def _joint_translation(jtype: str, q: NDArray[np.float64]) -> NDArray[np.float64]:
    j = SUPPORTED_JOINTS[jtype]
    t = np.zeros(3)
    t[list(j.axes)] = q[: len(j.axes)]
    return t


def caspr_pose(joint_type: str, q: ArrayLike, parent_location: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """The cdpr array-form pose (m,) of CASPR joint coordinates ``q`` (CASPR's units: m, rad).

    ``joint_type`` one of :data:`SUPPORTED_JOINTS`; ``parent_location`` (3,) m, the joint
    frame's origin in the base frame.  The mapping is the module's table: planar joints give
    ``(x, y, phi)`` in the plane's two base axes, ``SPATIAL_EULER_XYZ`` gives the position
    and the rotation vector of ``Rx(q4) Ry(q5) Rz(q6)``.
    """
    if not isinstance(joint_type, str) or joint_type not in SUPPORTED_JOINTS:
        raise ValueError(f"joint type {short_repr(joint_type)}: supported: {', '.join(SUPPORTED_JOINTS)}")
    j = SUPPORTED_JOINTS[joint_type]
    q = _real_argument("q", q, f"{j.nq} numbers (m, rad)")
    if q.shape != (j.nq,):
        raise ValueError(f"argument q: a {joint_type} joint has {j.nq} coordinates; got shape {q.shape}")
    loc = _real_argument("parent_location", parent_location, "3 numbers (m)")
    if loc.shape != (3,):
        raise ValueError(f"argument parent_location: expected 3 numbers (m); got shape {loc.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(loc))):
        raise ValueError(f"arguments q and parent_location: expected finite numbers; got {short_repr(q.tolist())} "
                         f"and {short_repr(loc.tolist())}")
    p3 = loc + _joint_translation(joint_type, q)
    pos = p3[list(j.axes)]
    if j.motion == "1R2T":
        return np.append(pos, j.phi_sign * q[2])
    if j.motion == "3R3T":
        return np.concatenate([pos, Rotation.from_matrix(_joint_rotation(joint_type, q)).as_rotvec()])
    return pos


# --- the import ------------------------------------------------------------------------
def _lengths_3d(body: _Body, cables: list[_Cable], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cable lengths (n,) m at CASPR coordinates ``q``, straight from the files' geometry."""
    R = _joint_rotation(body.joint_type, q)
    p = body.parent_location + _joint_translation(body.joint_type, q)
    return np.array([float(np.linalg.norm(c.anchor - p - R @ c.platform)) for c in cables])


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _text_argument(what: str, value: Any) -> str | None:
    """``value`` of the argument ``what``: a string or None, else a :class:`CasprError` naming it."""
    if value is not None and not isinstance(value, str):
        raise CasprError(f"argument {what}: expected a string or None; got {short_repr(value)}")
    return value


def _real_argument(what: str, value: Any, expected: str) -> NDArray[np.float64]:
    """The argument ``what`` as a float array of at most one dimension: real numbers only, never
    a bool, a string, a mapping, None or a complex number (a :class:`CasprError` naming it)."""
    refused = CasprError(f"argument {what}: expected {expected}; got {short_repr(value)}")
    if value is None or isinstance(value, (str, bytes, Mapping, bool, np.bool_)):
        raise refused
    if isinstance(value, (list, tuple)) and any(isinstance(v, (bool, np.bool_)) for v in value):
        raise refused  # [1, True] would become the integers [1, 1]
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):  # ragged lists
        raise refused from None
    if a.dtype.kind not in "iuf" or a.ndim > 1:
        raise refused
    return np.array(a, dtype=float)


def _stiffness_argument(value: Any) -> NDArray[np.float64] | None:
    """The ``stiffness`` argument (N/m) as a float array (0-d or 1-d), positive and finite."""
    if value is None:
        return None
    ks = _real_argument("stiffness", value, "a positive number or a list of positive numbers (N/m)")
    if not np.all(np.isfinite(ks) & (ks > 0)):
        raise CasprError(f"argument stiffness: expected positive finite numbers (N/m); got {short_repr(ks.tolist())}")
    return ks


def _reachable_home(home: NDArray[np.float64] | None, d: int, anchors: NDArray[np.float64],
                    attachments: NDArray[np.float64], gravity: NDArray[np.float64],
                    box: NDArray[np.float64] | None, notes: dict[str, str]) -> NDArray[np.float64] | None:
    """CASPR's ``q_initial`` as the home pose where cdpr accepts it as one; None (and a note
    saying why) where its position lies outside the ``workspace_box`` or out of the anchors'
    reach (:func:`cdpr._robot_validation.home_reach`), as in CASPR's examples whose
    ``q_initial`` is a joint-space default rather than a pose between the anchors."""
    if home is None:
        return None
    position = home[:d]
    lower, upper = home_reach(anchors, attachments, gravity)
    where = ""
    if box is not None and np.any((position < box[0]) | (position > box[1])):
        where = "outside the workspace box of q_min / q_max"
    elif np.any((position < lower) | (position > upper)):
        where = "out of the anchors' reach (cdpr's home_pose rule, docs/caspr.md)"
    if not where:
        return home
    notes["home_pose"] += (f" Its position {position.tolist()} m lies {where}, so the robot has no home pose; "
                           "CASPR's q_initial still sets the ideal cables' default stiffness.")
    return None


def load_caspr(bodies_xml: str | os.PathLike, cables_xml: str | os.PathLike, cable_set: str | None = None,
               stiffness: float | Sequence[float] | ArrayLike | None = None, *, name: str | None = None) -> CableRobot:
    """A :class:`~cdpr.robot.CableRobot` from a CASPR bodies file and cables file.

    ``cable_set``: the id of the cable set (default: the file's ``default_cable_set``; see
    :func:`list_cable_sets`).  ``stiffness``: N/m for the ideal cables (``cable_ideal``), one
    number for all, one per cable of the set (the entries of linear-spring cables are not
    used) or one per ideal cable; without it each ideal cable gets
    ``force_max / (DEFAULT_STRAIN * l_i)`` at the home pose, the reason written into the
    robot's notes.  Linear-spring cables take CASPR's ``K / l_i`` (N / m) at the home pose.
    ``name``: the robot's name (default: from the bodies file's name).

    The robot has the joint's motion pattern (module docstring), mass, centre of mass and
    inertia about the centre of mass (a planar robot the moment about the plane's normal),
    per-cable tension limits ``[force_min, force_max]`` (N), ``home_pose`` from
    ``q_initial``, ``workspace_box`` from the positions of ``q_min`` / ``q_max`` (where both
    are finite), gravity ``-9.81 m/s^2`` along the base z axis (CASPR's convention) as seen in
    the robot's coordinates, ``references`` naming CASPR and the source files, and ``notes``
    for every choice.  Raises :class:`CasprError` (a ``ValueError``) naming the file, the
    element, its line and what is supported; an argument of the wrong kind (``stiffness``
    that is not real positive numbers, a bool among them; ``cable_set`` or ``name`` that is not
    a string) is a :class:`CasprError` naming the argument.
    """
    cable_set = _text_argument("cable_set", cable_set)
    name = _text_argument("name", name)
    stiffness_given = _stiffness_argument(stiffness)
    bpath, cpath = Path(bodies_xml), Path(cables_xml)
    body = _read_bodies(bpath)
    set_id, cables, crd = _read_cables(cpath, body, cable_set)
    j, mp = body.joint, MOTION_PATTERNS[body.joint.motion]
    n, axes = len(cables), list(body.joint.axes)
    notes: dict[str, str] = {}

    # geometry in the robot's coordinates
    if j.normal is not None:
        for c in cables:
            off = c.anchor[j.normal] - (body.parent_location[j.normal] + c.platform[j.normal])
            if abs(off) > 1e-9 * max(1.0, float(np.abs(c.anchor).max())):
                raise crd.fail(c.node, f"the cable leaves the {body.joint_type} plane: its base anchor and its "
                                       f"platform point differ by {off:.6g} m along base {_AXIS[j.normal]}; "
                                       "a planar robot needs every cable in its plane")
    for c in cables:  # a planar robot's pulley swivels about an axis in its plane (docs/pulleys.md)
        if c.pulley_axis is not None and j.normal is not None and abs(c.pulley_axis[j.normal]) > 1e-9:
            assert c.pulley_node is not None
            raise crd.fail(crd.one(c.pulley_node, "cable_entry_vector"),
                           f"the pulley's cable_entry_vector leaves the {body.joint_type} plane (its base "
                           f"{_AXIS[j.normal]} component is {c.pulley_axis[j.normal]:.6g} of its length): a planar "
                           "robot's pulley axis lies in its plane, so that the wheel turns in the plane of motion")
    anchors = np.array([c.anchor[axes] for c in cables])
    platform = np.array([c.platform[axes] for c in cables])
    has_pulleys = any(c.pulley_axis is not None for c in cables)
    radii = np.array([c.pulley_radius for c in cables])
    pulley_axes = np.array([c.pulley_axis[axes] / np.linalg.norm(c.pulley_axis[axes]) if c.pulley_axis is not None
                            else np.zeros(len(axes)) for c in cables])
    plane = ", ".join(f"robot {r} = base {_AXIS[a]}" for r, a in zip("xyz", axes))
    if mp.is_point:
        anchors = anchors - platform
        attachments = np.zeros_like(anchors)
        if np.any(platform != 0):
            notes["anchors"] = ("A point-mass platform does not turn, so a cable from platform point b to anchor a "
                                "has the length and Jacobian of one from the origin to a - b: each anchor here is "
                                "CASPR's anchor minus the cable's platform point (attachment location, plus "
                                "com_location for attachment_reference com)"
                                + (", a pulley's anchor too (its geometry depends on the attachment's place relative "
                                   "to the anchor only)." if has_pulleys else "."))
    else:
        attachments = platform
    if j.motion != "3R3T":
        frames = f"The robot's coordinates are base axes of the CASPR model: {plane}."
        if j.motion == "1R2T":
            sign = "phi = q3" if j.phi_sign > 0 else "phi = -q3 (CASPR turns by q3 about +y, i.e. by -q3 in (x, z))"
            frames += f" The platform turns about base {_AXIS[j.normal or 0]}: {sign}."
        notes["frames"] = frames
    else:
        notes["frames"] = ("CASPR's frames as they are; CASPR's Euler angles q4..q6 give R = Rx(q4) Ry(q5) Rz(q6) "
                           "(platform to base); cdpr's array form holds the rotation vector of R.")
    if np.any(body.parent_location != 0):
        notes["frames"] += (" The joint frame's origin <parent><location> "
                            f"{body.parent_location.tolist()} m is added to the platform position.")

    # pose, workspace box
    home: NDArray[np.float64] | None = caspr_pose(body.joint_type, body.q_initial, body.parent_location)
    lo = body.parent_location[axes] + body.q_min[: len(axes)]
    hi = body.parent_location[axes] + body.q_max[: len(axes)]
    box = np.array([lo, hi]) if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) else None
    notes["home_pose"] = f"CASPR's q_initial {body.q_initial.tolist()}, in the cdpr array form."
    rot_bounds = ""
    if j.motion == "1R2T":
        rot_bounds = (f" CASPR's rotation bounds q3 in [{_fmt(body.q_min[2])}, {_fmt(body.q_max[2])}] rad are "
                      "not part of it.")
    elif j.motion == "3R3T":
        rot_bounds = (f" CASPR's Euler-angle bounds q4..q6 from {body.q_min[3:].tolist()} to {body.q_max[3:].tolist()}"
                      " rad are not part of it.")
    if box is None:
        notes["workspace_box"] = ("No workspace box: CASPR's q_min / q_max "
                                  f"{body.q_min.tolist()} / {body.q_max.tolist()} are not finite in the positions.")
    else:
        notes["workspace_box"] = ("The positions of CASPR's q_min / q_max: a box of platform positions (m)."
                                  + rot_bounds)

    # mass properties
    if mp.rot_dof == 3:
        inertia: Any = body.inertia
        com: Any = body.com
        notes["mass_properties"] = (f"mass, com_location and inertia (ref '{body.inertia_ref}', as the 3x3 "
                                    "[[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]] about the centre of mass) "
                                    "from the bodies file.")
    elif mp.rot_dof == 1:
        assert j.normal is not None
        inertia = float(body.inertia[j.normal, j.normal])
        com = body.com[axes]
        notes["mass_properties"] = (f"mass and com_location (in the plane) from the bodies file; the inertia is "
                                    f"I{_AXIS[j.normal] * 2} about the plane's normal through the centre of mass "
                                    f"(ref '{body.inertia_ref}').")
        if body.com[j.normal] != 0:
            notes["mass_properties"] += f" The COM's out-of-plane offset {body.com[j.normal]:g} m is dropped."
    else:
        inertia, com = None, None
        notes["mass_properties"] = ("mass from the bodies file; a point mass has no inertia and its centre of mass "
                                    "is its reference point (CASPR's inertia and com_location are not used).")

    g3 = np.array([0.0, 0.0, -9.81])
    gravity = g3[axes]
    notes["gravity"] = ("-9.81 m/s^2 along base z, CASPR's gravity"
                        + ("" if j.motion in ("3T", "3R3T") else
                           f", in the robot's coordinates {gravity.tolist()}"
                           + (" (the plane is horizontal: no gravity in it)" if not np.any(gravity) else "")) + ".")

    # stiffness
    l_home = _lengths_3d(body, cables, body.q_initial)
    l_ref = np.maximum(l_home, _MIN_LENGTH)
    ideal = [i for i, c in enumerate(cables) if c.kind == "cable_ideal"]
    k = np.zeros(n)
    for i, c in enumerate(cables):
        if c.K is not None:
            k[i] = c.K / l_ref[i]
    if not ideal and stiffness_given is not None:
        notes["stiffness"] = ("Every cable is a linear spring with its own <K>: the stiffness given at import was "
                              "not used.")
    if len(ideal) < n:
        notes["stiffness_springs"] = ("cable_linear_spring: CASPR's <K> (N) over the cable's length at the home pose, "
                                      "the stiffness K / l (N/m) CASPR's CableModelLinearSpring uses there.")
    if ideal:
        if stiffness_given is not None:
            ks = stiffness_given
            if ks.ndim == 0:
                ks = np.full(len(ideal), float(ks))
            elif ks.shape == (n,):
                ks = ks[ideal]
            elif ks.shape != (len(ideal),):
                raise CasprError(f"argument stiffness: expected one number or {n} numbers (one per cable of set "
                                 f"{short_repr(set_id)}), N/m; got shape {ks.shape}")
            k[ideal] = ks
            notes["stiffness"] = ("CASPR's ideal cables have no stiffness; given by the caller at import: "
                                  f"{', '.join(_fmt(v) for v in ks)} N/m.")
        else:
            fmax = np.array([max(cables[i].force_max, 1.0) for i in ideal])
            k[ideal] = fmax / (DEFAULT_STRAIN * l_ref[ideal])
            notes["stiffness"] = (
                "CASPR's ideal cables have no stiffness and none was given; chosen so that each cable stretches "
                f"{DEFAULT_STRAIN * 100:g} % of its home-pose length at its largest tension, as a synthetic-fibre or "
                "steel rope sized for that load does: k_i = force_max_i / (0.005 l_i), with l_i the length at the "
                f"home pose (at least {_MIN_LENGTH:g} m) and force_max_i at least 1 N. Give the real value with "
                "load_caspr(..., stiffness=K) or cdpr import-caspr --stiffness K.")

    fmin = np.array([c.force_min for c in cables])
    fmaxs = np.array([c.force_max for c in cables])
    notes["tension_limits"] = "force_min / force_max of each cable, as in the cables file."
    stem = bpath.stem.removesuffix("_bodies")
    notes["source"] = f"CASPR model {stem}, cable set '{set_id}'"
    notes["caspr_model"] = (f"Imported from {bpath.name} and {cpath.name}: a {body.joint_type} joint, {n} cables of "
                            f"kind {', '.join(sorted({c.kind for c in cables}))}.")
    if has_pulleys:
        with_pulley = [c.name for c in cables if c.pulley_axis is not None]
        notes["pulleys"] = (
            f"CASPR's <base_rotating_pulley> of {len(with_pulley)} of the {n} cables ({', '.join(with_pulley)}): "
            "fixed_location is the anchor (where the cable enters the pulley, on its swivel axis), pulley_radius the "
            "wheel's radius, cable_entry_vector (normalised) the swivel axis, the way the cable travels as it "
            "enters: cdpr's pulley model (docs/pulleys.md) is CASPR's BaseRotatingPulleyAttachment, whose cable "
            "length adds the wrap R acos(...) to the free segment; CASPR's acos takes the wrap to at most 180 "
            "degrees, cdpr's to 360 (an attachment behind the anchor, close to the axis).")
    if body.ignored:
        notes["ignored"] = ("Elements of the bodies file that describe no part of the robot, not imported: "
                            + ", ".join(f"<{t}>" for t in body.ignored) + ".")

    home = _reachable_home(home, len(axes), anchors, attachments, gravity, box, notes)
    generic = not body.link_name or re.fullmatch(r"link\s*\d*", body.link_name, flags=re.IGNORECASE)
    label = stem if generic else body.link_name
    rname = name if name is not None else re.sub(r"[^A-Za-z0-9]+", "-", stem).strip("-").lower() or "caspr-robot"
    description = (f"{label}: a {mp.name} robot with {n} cables, imported from the CASPR model files "
                   f"{bpath.name} and {cpath.name} (cable set '{set_id}').")
    values: dict[str, Any] = dict(
        name=rname, motion=mp, anchors=anchors, attachments=attachments, cable_stiffness=k,
        tension_min=fmin, tension_max=fmaxs, mass=body.mass, inertia=inertia, center_of_mass=com,
        gravity=gravity, cable_names=[c.name for c in cables], home_pose=home, description=description,
        notes=notes, references=[CASPR_REFERENCE, f"CASPR model files: {bpath.name}, {cpath.name} "
                                                  f"(cable set '{set_id}')"],
        workspace_box=box,
    )
    if has_pulleys:
        values.update(pulley_radii=radii, pulley_axes=pulley_axes)
    try:
        return CableRobot(**values)
    except RobotValidationError as exc:
        raise _element_error(exc, body, cables, bpath, crd) from None


def _element_error(exc: RobotValidationError, body: _Body, cables: list[_Cable], bpath: Path,
                   crd: _Reader) -> CasprError:
    """A robot-value error as a :class:`CasprError` naming the XML element it came from."""
    head, *index = exc.path
    tail = "" if exc.got is None else f"; got {exc.got}"
    what = f"expected {exc.expected}{tail} (cdpr field '{field_label(exc.path)}')"
    brd = _Reader(bpath, body.joint_node)
    if head == "name":  # the name comes from the argument (a name from the file's stem is never empty)
        return CasprError(f"argument name: expected {exc.expected}{tail}")
    if head == "mass":
        return brd.fail(body.mass_node, what)
    if head == "inertia":
        return brd.fail(body.inertia_node, what)
    if head == "center_of_mass":
        return brd.fail(body.com_node, what)
    if head in ("home_pose",) or str(head).startswith("workspace_box"):
        return brd.fail(body.joint_node, what)
    if index and head in ("anchors", "attachments", "cable_stiffness", "tension_min", "tension_max",
                          "tension_limits", "cables", "cable_names"):
        return crd.fail(cables[int(index[0])].node, what)
    pulley = re.fullmatch(r"cables\[(\d+)\]\.(pulley.*|length_offset)", str(head))
    if pulley is not None:  # a pulley the robot's rules refuse (e.g. one the attachment reaches at home)
        c = cables[int(pulley.group(1))]
        return crd.fail(c.pulley_node if c.pulley_node is not None else c.node, what)
    return CasprError(f"{bpath}: {what}")
