"""CASPR import: every model and cable set against a direct computation from the XML, refusals, safety.

The reference here reads the XML itself (the standard library's parser, on trusted files) and
computes cable lengths as ``|a - p - R b|`` with CASPR's ``R`` (``Rx(a) Ry(b) Rz(c)`` for
``SPATIAL_EULER_XYZ``, the one-axis rotation of a planar joint) in 3D; the Jacobian by central
differences of that length under cdpr's pose perturbation (``p + dp``, ``R <- G(dtheta) R``).
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import tracemalloc
import warnings
import xml.etree.ElementTree as ET
import zlib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

import cdpr
from cdpr._robot_validation import home_reach
from cdpr.caspr import CasprError, caspr_pose, list_cable_sets, load_caspr
from cdpr.cli import main
from cdpr.robot import Pose

#: CASPR's model files (BSD-3, licence beside them), kept with the tests so that every run checks them
CASPR_DIR = Path(__file__).resolve().parent / "data" / "caspr-models" / "models"
MODEL_FILES = sorted(CASPR_DIR.glob("**/*_bodies.xml")) if CASPR_DIR.is_dir() else []


def test_the_casprs_model_files_are_there():
    assert len(MODEL_FILES) >= 6, CASPR_DIR


# --- the reference: read the XML and compute directly ---------------------------------------------
AXES = {"PLANAR_XY": (0, 1), "PLANAR_XZ": (0, 2), "PLANAR_YZ": (1, 2), "P_XY": (0, 1), "P_XZ": (0, 2),
        "T_XYZ": (0, 1, 2), "SPATIAL_EULER_XYZ": (0, 1, 2)}
NORMAL = {"PLANAR_XY": 2, "PLANAR_XZ": 1, "PLANAR_YZ": 0}


def rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def vec(text):
    return np.array([float(v) for v in text.split()])


class Ref:
    """A CASPR model as the test reads it: one link, one cable set."""

    def __init__(self, bodies: Path, cables: Path, cable_set: str):
        link = ET.parse(bodies).getroot().find("links/link_rigid")
        j = link.find("joint")
        self.jtype = j.get("type")
        self.q_initial, self.q_min, self.q_max = (vec(j.get(k)) for k in ("q_initial", "q_min", "q_max"))
        phys = link.find("physical")
        self.mass = float(phys.find("mass").text)
        self.com = vec(phys.find("com_location").text)
        i = {t: float(phys.find(f"inertia/{t}").text) for t in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")}
        self.inertia = np.array([[i["Ixx"], i["Ixy"], i["Ixz"]], [i["Ixy"], i["Iyy"], i["Iyz"]],
                                 [i["Ixz"], i["Iyz"], i["Izz"]]])
        if phys.find("inertia").get("ref") == "joint":
            c = self.com
            self.inertia = self.inertia - self.mass * (c @ c * np.eye(3) - np.outer(c, c))
        self.parent = vec(link.find("parent/location").text)
        root = ET.parse(cables).getroot()
        cset = [s for s in root.findall("cable_set") if s.get("id") == cable_set][0]
        self.a, self.b, self.fmin, self.fmax, self.K = [], [], [], [], []
        for c in cset:
            ends = {int(float(a.find("link").text)): vec(a.find("location").text)
                    for a in c.findall("attachments/attachment")}
            self.a.append(ends[0])
            self.b.append(ends[1] + (self.com if c.get("attachment_reference") == "com" else 0))
            self.fmin.append(float(c.find("properties/force_min").text))
            self.fmax.append(float(c.find("properties/force_max").text))
            k = c.find("properties/K")
            self.K.append(None if k is None else float(k.text))
        self.a, self.b = np.array(self.a), np.array(self.b)
        self.axes = list(AXES[self.jtype])

    def R(self, q):
        if self.jtype == "SPATIAL_EULER_XYZ":
            return rx(q[3]) @ ry(q[4]) @ rz(q[5])
        return {"PLANAR_XY": rz, "PLANAR_XZ": ry, "PLANAR_YZ": rx}.get(self.jtype, lambda t: np.eye(3))(
            q[2] if len(q) == 3 else 0.0)

    def p(self, q):
        p = self.parent.copy()
        p[self.axes] += q[: len(self.axes)]
        return p

    def lengths(self, p, R):
        return np.linalg.norm(self.a - p - self.b @ R.T, axis=1)

    def pose(self, q):
        """The cdpr pose of CASPR's q: the plane's axes of p and R (R turns about the plane's normal)."""
        p, R = self.p(q), self.R(q)
        if self.jtype.startswith("P_") or self.jtype == "T_XYZ":
            return Pose(p[self.axes])
        return Pose(p[self.axes], R[np.ix_(self.axes, self.axes)])

    def jacobian(self, q, h=1e-6):
        """dl/dX by central differences, X perturbed as cdpr does: p + dp, R <- G(dtheta) R."""
        p0, R0 = self.p(q), self.R(q)
        cols = []
        for ax in self.axes:  # translations along the robot's axes
            e = np.zeros(3)
            e[ax] = h
            cols.append((self.lengths(p0 + e, R0) - self.lengths(p0 - e, R0)) / (2 * h))
        if self.jtype.startswith("PLANAR"):
            a0, a1 = self.axes
            def G(t):
                M = np.eye(3)
                M[a0, a0] = M[a1, a1] = np.cos(t)
                M[a0, a1], M[a1, a0] = -np.sin(t), np.sin(t)
                return M
            cols.append((self.lengths(p0, G(h) @ R0) - self.lengths(p0, G(-h) @ R0)) / (2 * h))
        elif self.jtype == "SPATIAL_EULER_XYZ":
            for k in range(3):
                w = np.zeros(3)
                w[k] = h
                Gp, Gm = Rotation.from_rotvec(w).as_matrix(), Rotation.from_rotvec(-w).as_matrix()
                cols.append((self.lengths(p0, Gp @ R0) - self.lengths(p0, Gm @ R0)) / (2 * h))
        return np.column_stack(cols)


def model_cases():
    cases = []
    for b in MODEL_FILES:
        c = b.with_name(b.name.replace("_bodies.xml", "_cables.xml"))
        for s in list_cable_sets(c)[0]:
            cases.append(pytest.param(b, c, s, id=f"{b.stem.removesuffix('_bodies')}-{s}"))
    return cases


def check_against_reference(robot, ref, seed, n_poses=50):
    rng = np.random.default_rng(seed)
    qs = [ref.q_initial] + [rng.uniform(ref.q_min, ref.q_max) for _ in range(n_poses)]
    for q in qs:
        pose = ref.pose(q)
        np.testing.assert_allclose(robot.cable_lengths(pose), ref.lengths(ref.p(q), ref.R(q)), rtol=1e-12, atol=1e-12)
        # the importer's own mapping of q to the array form gives the same lengths
        np.testing.assert_allclose(robot.cable_lengths(caspr_pose(ref.jtype, q, ref.parent)),
                                   ref.lengths(ref.p(q), ref.R(q)), rtol=1e-12, atol=1e-12)
        J_ref = ref.jacobian(q)
        np.testing.assert_allclose(robot.jacobian(pose), J_ref, atol=1e-6)
        np.testing.assert_allclose(robot.structure_matrix(pose), -J_ref.T, atol=1e-6)
    # the batch form agrees with the single poses
    P = np.array([ref.pose(q).position for q in qs])
    L = np.array([ref.lengths(ref.p(q), ref.R(q)) for q in qs])
    if ref.jtype.startswith("P_") or ref.jtype == "T_XYZ":
        batch = Pose(P)
    else:
        batch = Pose(P, np.array([ref.pose(q).rotation for q in qs]))
    np.testing.assert_allclose(robot.cable_lengths(batch), L, rtol=1e-12, atol=1e-12)


def check_values(robot, ref):
    np.testing.assert_array_equal(robot.tension_min, ref.fmin)
    np.testing.assert_array_equal(robot.tension_max, ref.fmax)
    assert robot.mass == ref.mass
    if ref.jtype == "SPATIAL_EULER_XYZ":
        np.testing.assert_allclose(robot.inertia, ref.inertia, rtol=1e-15)
        np.testing.assert_array_equal(robot.center_of_mass, ref.com)
    elif ref.jtype in NORMAL:
        n = NORMAL[ref.jtype]
        np.testing.assert_allclose(robot.inertia, [[ref.inertia[n, n]]], rtol=1e-15)
        np.testing.assert_array_equal(robot.center_of_mass, ref.com[ref.axes])
    else:
        assert robot.inertia.shape == (0, 0)
    np.testing.assert_array_equal(robot.workspace_box[0], ref.parent[ref.axes] + ref.q_min[: len(ref.axes)])
    np.testing.assert_array_equal(robot.workspace_box[1], ref.parent[ref.axes] + ref.q_max[: len(ref.axes)])
    if robot.home_pose is None:
        # q_initial out of the anchors' reach (CASPR's Example_point_XZ starts at (1, 1) between anchors at
        # +-0.5): no home pose, and the notes say why
        position = caspr_pose(ref.jtype, ref.q_initial, ref.parent)[: len(ref.axes)]
        lower, upper = home_reach(robot.anchors, robot.attachments, robot.gravity)
        assert np.any((position < lower) | (position > upper)) or np.any(
            (position < robot.workspace_box[0]) | (position > robot.workspace_box[1]))
        assert "has no home pose" in robot.notes["home_pose"]
    else:
        np.testing.assert_allclose(robot.cable_lengths(robot.home()), ref.lengths(ref.p(ref.q_initial),
                                                                                  ref.R(ref.q_initial)), rtol=1e-12)


# --- every model and cable set of the subset ------------------------------------------------------
def test_the_subset_is_there():
    names = {b.stem for b in MODEL_FILES}
    assert {"IPAnema_2_bodies", "CoGiRo_bodies", "KNTU_planar_bodies", "Example_spatial_bodies"} <= names


@pytest.mark.parametrize("bodies,cables,cable_set", model_cases())
def test_model_against_direct_computation(bodies, cables, cable_set):
    ref = Ref(bodies, cables, cable_set)
    robot = load_caspr(bodies, cables, cable_set)
    assert robot.motion.name == {"PLANAR_XY": "1R2T", "PLANAR_XZ": "1R2T", "PLANAR_YZ": "1R2T", "P_XY": "2T",
                                 "P_XZ": "2T", "T_XYZ": "3T", "SPATIAL_EULER_XYZ": "3R3T"}[ref.jtype]
    assert robot.n_cables == len(ref.a)
    check_values(robot, ref)
    check_against_reference(robot, ref, seed=zlib.crc32(cable_set.encode()))
    assert any("CASPR" in r for r in robot.references) and any(cables.name in r for r in robot.references)
    assert {"source", "stiffness", "tension_limits", "frames", "home_pose"} <= set(robot.notes)


@pytest.mark.parametrize("bodies,cables,cable_set", model_cases())
def test_round_trip_through_yaml(tmp_path, bodies, cables, cable_set):
    robot = load_caspr(bodies, cables, cable_set)
    path = cdpr.save_robot(robot, tmp_path / "robot.yaml")
    back = cdpr.load_robot(path)
    rng = np.random.default_rng(7)
    ref = Ref(bodies, cables, cable_set)
    poses = [caspr_pose(ref.jtype, rng.uniform(ref.q_min, ref.q_max), ref.parent) for _ in range(20)]
    np.testing.assert_array_equal(back.cable_lengths(np.array(poses)), robot.cable_lengths(np.array(poses)))
    for f in ("tension_min", "tension_max", "cable_stiffness", "anchors", "attachments", "home_pose", "workspace_box",
              "inertia", "center_of_mass", "gravity"):
        np.testing.assert_array_equal(getattr(back, f), getattr(robot, f), err_msg=f)
    assert (back.mass, back.notes, back.references, back.cable_names) == (
        robot.mass, robot.notes, robot.references, robot.cable_names)


def test_default_cable_set_and_listing():
    d = CASPR_DIR / "SCDM/spatial_manipulators/IPAnema_2"
    ids, default = list_cable_sets(d / "IPAnema_2_cables.xml")
    assert ids == ["original", "IROS_CASPR_2016"] and default == "original"
    a = load_caspr(d / "IPAnema_2_bodies.xml", d / "IPAnema_2_cables.xml")
    b = load_caspr(d / "IPAnema_2_bodies.xml", d / "IPAnema_2_cables.xml", "IROS_CASPR_2016")
    assert a.notes["source"].endswith("'original'") and b.notes["source"].endswith("'IROS_CASPR_2016'")
    assert not np.array_equal(a.anchors, b.anchors)


# --- stiffness --------------------------------------------------------------------------------
def test_stiffness_given_or_default_with_reason():
    d = CASPR_DIR / "SCDM/planar_manipulators/KNTU_planar"
    files = (d / "KNTU_planar_bodies.xml", d / "KNTU_planar_cables.xml")
    ref = Ref(*files, "original")
    r = load_caspr(*files)
    l_home = ref.lengths(ref.p(ref.q_initial), ref.R(ref.q_initial))
    np.testing.assert_allclose(r.cable_stiffness, np.array(ref.fmax) / (0.005 * l_home), rtol=1e-12)
    assert "0.5 %" in r.notes["stiffness"] and "no stiffness" in r.notes["stiffness"]
    r = load_caspr(*files, stiffness=3000.0)
    np.testing.assert_array_equal(r.cable_stiffness, 3000.0)
    assert "given by the caller" in r.notes["stiffness"]
    r = load_caspr(*files, stiffness=[1000.0, 2000.0, 3000.0, 4000.0])
    np.testing.assert_array_equal(r.cable_stiffness, [1000.0, 2000.0, 3000.0, 4000.0])
    with pytest.raises(ValueError, match=r"stiffness: expected one number or 4 numbers"):
        load_caspr(*files, stiffness=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"stiffness: expected positive finite"):
        load_caspr(*files, stiffness=-5.0)


# --- small files written by the tests ---------------------------------------------------------
JOINT_Q = {"PLANAR_XY": 3, "PLANAR_XZ": 3, "PLANAR_YZ": 3, "P_XY": 2, "P_XZ": 2, "T_XYZ": 3,
           "SPATIAL_EULER_XYZ": 6}


def bodies_xml(joint="PLANAR_XY", q=None, qmin=None, qmax=None, mass="2.0", com="0.0 0.0 0.0",
               inertia=(0.1, 0.2, 0.3, 0.0, 0.0, 0.0), ref="com", parent="0.0 0.0 0.0", links=1, extra_joint="",
               doctype='<!DOCTYPE bodies_system SYSTEM "../templates/bodies.dtd">', physical=None):
    nq = JOINT_Q.get(joint, 3)
    q = q or " ".join(["0.5"] * nq)
    qmin = qmin or " ".join(["0.0"] * nq)
    qmax = qmax or " ".join(["1.0"] * nq)
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    if physical is None:
        mass_el = "" if mass is None else f"<mass>{mass}</mass>"
        physical = f"""{mass_el}
          <com_location>{com}</com_location>
          <end_location>0.0 0.0 0.0</end_location>
          <inertia ref="{ref}">
            <Ixx>{ixx}</Ixx><Iyy>{iyy}</Iyy><Izz>{izz}</Izz><Ixy>{ixy}</Ixy><Ixz>{ixz}</Ixz><Iyz>{iyz}</Iyz>
          </inertia>"""
    link = f"""
      <link_rigid num="{{num}}" name="Link {{num}}">
        <joint type="{joint}" q_initial="{q}" q_min="{qmin}" q_max="{qmax}"{extra_joint}/>
        <physical>
          {physical}
        </physical>
        <parent>
          <num>{{parent_num}}</num>
          <location>{parent}</location>
        </parent>
      </link_rigid>"""
    body = "".join(link.format(num=k + 1, parent_num=k) for k in range(links))
    return f"""<?xml version="1.0" encoding="utf-8"?>
{doctype}
<bodies_system>
    <links>{body}
    </links>
</bodies_system>
"""


def cable(name, anchor, attach, kind="cable_ideal", ref="com", fmin="1.0", fmax="100", extra_props="",
          extra_att="", link0="0", link1="1"):
    return f"""
    <{kind} name="{name}" attachment_reference="{ref}">
      <properties>
        <force_min>{fmin}</force_min>
        <force_max>{fmax}</force_max>{extra_props}
      </properties>
      <attachments>
        <attachment><link>{link0}</link><location>{anchor}</location></attachment>
        <attachment><link>{link1}</link><location>{attach}</location></attachment>{extra_att}
      </attachments>
    </{kind}>"""


SQUARE = [("0 0 0", "-0.05 -0.05 0"), ("1 0 0", "0.05 -0.05 0"), ("1 1 0", "0.05 0.05 0"), ("0 1 0", "-0.05 0.05 0")]


def cables_xml(sets=None, default="a", doctype='<!DOCTYPE cables SYSTEM "../templates/cables.dtd">'):
    if sets is None:
        sets = {"a": "".join(cable(f"cable {i + 1}", a, b) for i, (a, b) in enumerate(SQUARE))}
    body = "".join(f'\n  <cable_set id="{k}">{v}\n  </cable_set>' for k, v in sets.items())
    dflt = "" if default is None else f' default_cable_set="{default}"'
    return f"""<?xml version="1.0" encoding="utf-8"?>
{doctype}
<cables{dflt}>{body}
</cables>
"""


def write(tmp_path, bodies=None, cables=None):
    b, c = tmp_path / "m_bodies.xml", tmp_path / "m_cables.xml"
    b.write_text(bodies if bodies is not None else bodies_xml())
    c.write_text(cables if cables is not None else cables_xml())
    return b, c


def test_small_model_imports(tmp_path):
    r = load_caspr(*write(tmp_path))
    assert (r.motion.name, r.n_cables, r.name) == ("1R2T", 4, "m")
    np.testing.assert_array_equal(r.workspace_box, [[0, 0], [1, 1]])
    assert r.gravity.tolist() == [0.0, 0.0] and "horizontal" in r.notes["gravity"]


def test_cubes_of_every_joint_type_against_direct_computation(tmp_path):
    """The importer is general: every supported joint type, off-origin parent, com and joint references,
    inertia about the joint, linear-spring cables."""
    rng = np.random.default_rng(11)
    for joint in JOINT_Q:
        nq = JOINT_Q[joint]
        axes = AXES[joint]
        normal = NORMAL.get(joint, {"P_XY": 2, "P_XZ": 1}.get(joint))
        parent = rng.uniform(-0.3, 0.3, 3)
        com = rng.uniform(-0.05, 0.05, 3)
        n = {"P_XY": 3, "P_XZ": 3, "T_XYZ": 5}.get(joint, nq + 2)
        cables = []
        for i in range(n):
            anchor = rng.uniform(-2, 2, 3)
            b = rng.uniform(-0.2, 0.2, 3)
            ref = "com" if i % 2 else "joint"
            if normal is not None:  # keep the cable in the plane: same out-of-plane coordinate
                b[normal] = rng.uniform(-0.1, 0.1)
                anchor[normal] = parent[normal] + b[normal] + (com[normal] if ref == "com" else 0.0)
            kind = "cable_linear_spring" if i == 0 else "cable_ideal"
            text = lambda v: " ".join(repr(float(x)) for x in v)
            cables.append(cable(f"c{i}", text(anchor), text(b), kind=kind, ref=ref,
                                extra_props="\n        <K>5000</K>" if kind == "cable_linear_spring" else ""))
        lo = np.concatenate([rng.uniform(-0.5, 0.0, len(axes)), rng.uniform(-1.0, -0.2, nq - len(axes))])
        hi = np.concatenate([rng.uniform(0.1, 0.5, len(axes)), rng.uniform(0.2, 1.0, nq - len(axes))])
        q0 = (lo + hi) / 2
        s = lambda v: " ".join(repr(float(x)) for x in v)
        bx = bodies_xml(joint, q=s(q0), qmin=s(lo), qmax=s(hi), com=s(com), ref="joint",
                        inertia=(2.0, 2.5, 3.0, 0.1, -0.2, 0.05), parent=s(parent))
        b, c = write(tmp_path, bx, cables_xml({"a": "".join(cables)}))
        robot = load_caspr(b, c)
        ref = Ref(b, c, "a")
        check_values(robot, ref)
        check_against_reference(robot, ref, seed=len(joint))
        l_home = ref.lengths(ref.p(q0), ref.R(q0))
        assert robot.cable_stiffness[0] == pytest.approx(5000.0 / l_home[0], rel=1e-12)  # CASPR's K / length
        np.testing.assert_allclose(robot.cable_stiffness[1:], np.array(ref.fmax[1:]) / (0.005 * l_home[1:]))
        g = np.array([0.0, 0.0, -9.81])[list(axes)]
        np.testing.assert_array_equal(robot.gravity, g)


def test_planar_xz_phi_is_minus_caspr_angle(tmp_path):
    b, c = write(tmp_path, bodies_xml("PLANAR_XZ", q="0.5 0.5 0.3"), cables_xml())
    with pytest.raises(ValueError, match=r"leaves the PLANAR_XZ plane.*base y"):
        load_caspr(b, c)  # the square's cables are in the x-y plane, not x-z
    sq = "".join(cable(f"cable {i + 1}", f"{a.split()[0]} 0 {a.split()[1]}", f"{p.split()[0]} 0 {p.split()[1]}")
                 for i, (a, p) in enumerate(SQUARE))
    b, c = write(tmp_path, bodies_xml("PLANAR_XZ", q="0.5 0.5 0.3"), cables_xml({"a": sq}))
    r = load_caspr(b, c)
    assert r.home_pose[2] == pytest.approx(-0.3)
    assert "phi = -q3" in r.notes["frames"] and r.gravity.tolist() == [0.0, -9.81]


def loc_re(path, tag):
    return rf"{path.name}: <{tag}[^>]*>, line \d+: .*"


@pytest.mark.parametrize("kwargs,tag,match", [
    (dict(links=2), "link_rigid", r"several links \(2\) are not supported"),
    (dict(joint="S_EULER_XYZ"), "joint", r"a spherical joint is not supported; supported joint types: PLANAR_XY"),
    (dict(joint="SPHERICAL"), "joint", r"a spherical joint is not supported"),
    (dict(joint="U_XY"), "joint", r"a universal joint is not supported"),
    (dict(joint="R_Z"), "joint", r"a revolute joint \(a revolute chain.*not supported"),
    (dict(joint="WOBBLY"), "joint", r"joint type 'WOBBLY' is not supported; supported joint types"),
    (dict(extra_joint=' actuated="true"'), "joint", r"an actuated joint is not supported"),
    (dict(mass=None), "physical", r"missing <mass> \(required\)"),
    (dict(mass="heavy"), "mass", r"expected a number; got 'heavy'$"),
    (dict(mass="nan"), "mass", r"expected finite numbers; got 'nan'$"),
    (dict(mass="-2"), "mass", r"expected a positive finite number \(kg\); got -2.0 \(cdpr field 'mass'\)$"),
    (dict(q="0.5 0.5"), "joint", r"q_initial of a PLANAR_XY joint: expected 3 numbers; got 2"),
    (dict(q="0.5 x 0"), "joint", r"q_initial of a PLANAR_XY joint: expected 3 numbers; got '0.5 x 0'$"),
    (dict(qmin="2 2 2"), "joint",
     r"q_min and q_max, coordinate 1: expected q_min <= q_max; got q_min = 2 > q_max = 1$"),
    (dict(com="0 0"), "com_location", r"expected 3 numbers; got 2"),
    (dict(parent="0 0 0 0"), "location", r"expected 3 numbers; got 4"),
    (dict(inertia=(0.1, 0.2, 0.0, 0, 0, 0)), "inertia", r"expected .*positive finite number \(kg m\^2\).*; got "),
    (dict(ref="elsewhere"), "inertia", r"attribute ref: expected 'com'.*or 'joint'.*; got 'elsewhere'$"),
])
def test_bodies_refusals(tmp_path, kwargs, tag, match):
    b, c = write(tmp_path, bodies_xml(**kwargs))
    with pytest.raises(ValueError, match=loc_re(b, tag) + match):
        load_caspr(b, c)


def three_plus(one):
    return "".join(cable(f"cable {i + 1}", a, p) for i, (a, p) in enumerate(SQUARE[:3])) + one


@pytest.mark.parametrize("one,tag,match", [
    (cable("v", "0 1 0", "0 0 0", kind="cable_vsd_flexure_linear"), "cable_vsd_flexure_linear",
     r"a variable-stiffness cable is not supported; supported cable kinds: cable_ideal, cable_linear_spring"),
    (cable("v", "0 1 0", "0 0 0", kind="cable_vsd_torsion_spring"), "cable_vsd_torsion_spring",
     r"a variable-stiffness cable is not supported"),
    (cable("p", "0 1 0", "0 0 0", kind="cable_passive_linear_spring"), "cable_passive_linear_spring",
     r"a passive-spring cable \(no actuator\) is not supported"),
    (cable("r", "0 1 0", "0 0 0", extra_att="<attachment><link>1</link><location>0 0 0</location></attachment>"),
     "cable_ideal", r"3 attachments: a cable with other than two attachments"),
    (cable("s", "0 1 0", "0 0 0", link1="0"), "attachment", r"both attachments on link 0"),
    (cable("s", "0 1 0", "0 0 0", link1="2"), "link", r"expected 0 \(the base\) or 1 \(the platform\); got 2$"),
    (cable("l", "0 1", "0 0 0"), "location", r"expected 3 numbers; got 2"),
    (cable("l", "0 1 0 0", "0 0 0"), "location", r"expected 3 numbers; got 4"),
    (cable("n", "0 1 0", "0 0 0", fmax="lots"), "force_max", r"expected a number; got 'lots'$"),
    (cable("n", "0 1 0", "0 0 0", fmax=""), "force_max", r"missing value: expected a number; got an empty value$"),
    (cable("m", "0 1 0", "0 0 0", fmin="-3"), "cable_ideal", r"expected .*minimum tension >= 0.*; got "),
    (cable("m", "0 1 0", "0 0 0", fmin="300"), "cable_ideal",
     r"expected \[min, max\] with min <= max; got \[300.0, 100.0\]"),
    (cable("k", "0 1 0", "0 0 0", kind="cable_linear_spring"), "properties", r"missing <K> \(required\)"),
    (cable("k", "0 1 0", "0 0 0", kind="cable_linear_spring", extra_props="<K>-4</K>"), "K",
     r"expected a positive stiffness \(N/m\); got -4$"),
    (cable("o", "0 1 0.2", "0 0 0"), "cable_ideal", r"leaves the PLANAR_XY plane.*0.2 m along base z"),
    (cable("d", "0 0 0", "-0.05 -0.05 0"), "cable_ideal", r"different from cables\[0\]"),
    (cable("x", "0 1 0", "0 0 0", ref="nowhere"), "cable_ideal",
     r"attribute attachment_reference: expected 'joint' or 'com'; got 'nowhere'$"),
])
def test_cables_refusals(tmp_path, one, tag, match):
    b, c = write(tmp_path, None, cables_xml({"a": three_plus(one)}))
    with pytest.raises(ValueError, match=loc_re(c, tag) + match):
        load_caspr(b, c)


def test_cable_set_refusals(tmp_path):
    sets = {"a": three_plus(cable("cable 4", "0 1 0", "0 0 0")), "b": three_plus(cable("cable 4", "0 2 0", "0 0 0"))}
    b, c = write(tmp_path, None, cables_xml(sets))
    with pytest.raises(ValueError, match=loc_re(c, "cables") + r"unknown cable set 'nope' \(asked for\); the file "
                                                               r"has: a, b"):
        load_caspr(b, c, "nope")
    assert load_caspr(b, c, "b").anchors[3].tolist() == [0.0, 2.0]
    b, c = write(tmp_path, None, cables_xml(sets, default="zz"))
    with pytest.raises(ValueError, match=r"unknown cable set 'zz' \(default_cable_set\); the file has: a, b"):
        load_caspr(b, c)
    b, c = write(tmp_path, None, cables_xml(sets, default=None))
    with pytest.raises(ValueError, match=r"no default_cable_set and no cable set named; the file has: a, b"):
        load_caspr(b, c)
    assert list_cable_sets(c) == (["a", "b"], None)


def test_wrong_files_and_xml(tmp_path):
    b, c = write(tmp_path)
    with pytest.raises(ValueError, match=loc_re(c, "cables") + "the root element of a CASPR bodies file"):
        load_caspr(c, c)
    with pytest.raises(ValueError, match=loc_re(b, "bodies_system") + "the root element of a CASPR cables file"):
        load_caspr(b, b)
    bad = tmp_path / "bad.xml"
    bad.write_text("<bodies_system><links></bodies_system>")
    with pytest.raises(ValueError, match=r"bad.xml: not well-formed XML: mismatched tag: line 1"):
        load_caspr(bad, c)
    with pytest.raises(ValueError, match=r"missing.xml: no such CASPR XML file"):
        load_caspr(tmp_path / "missing.xml", c)
    assert issubclass(CasprError, ValueError)


# --- safe parsing --------------------------------------------------------------------------------
@pytest.fixture
def no_network(monkeypatch):
    """Any attempt to open a network connection fails the test."""
    def refuse(*args, **kwargs):
        raise AssertionError("the CASPR importer tried to use the network")
    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(socket, "getaddrinfo", refuse)


BOMB = """<?xml version="1.0"?>
<!DOCTYPE bodies_system [
 <!ENTITY a "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa">
 <!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
 <!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">
 <!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">
 <!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;">
 <!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">
 <!ENTITY g "&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;&f;">
]>
<bodies_system><links><link_rigid name="&g;"/></links></bodies_system>
"""


def test_entity_bomb_refused_without_memory_growth(tmp_path, no_network):
    bomb = tmp_path / "bomb_bodies.xml"
    bomb.write_text(BOMB)  # 64 * 16^6 bytes = 1 GiB if expanded
    b, c = write(tmp_path)
    load_caspr(b, c)  # warm: imports and first-use caches are not counted

    def peak(fn):
        tracemalloc.start()
        try:
            fn()
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    def refuse():
        with pytest.raises(ValueError, match=r"bomb_bodies.xml: refused: the XML declares an entity"):
            load_caspr(bomb, c)

    baseline, bomb_peak = peak(lambda: load_caspr(b, c)), peak(refuse)
    assert bomb_peak < baseline + 1024 * 1024, f"the bomb took {bomb_peak} bytes, a small model {baseline}"


@pytest.mark.parametrize("decl", [
    '<!ENTITY ext SYSTEM "http://192.0.2.1/secret.txt">',
    '<!ENTITY ext SYSTEM "file:///etc/passwd">',
    '<!ENTITY % ext SYSTEM "http://192.0.2.1/evil.dtd"> %ext;',
])
def test_external_entities_refused_without_network(tmp_path, no_network, decl):
    text = bodies_xml(doctype=f"<!DOCTYPE bodies_system [{decl}]>").replace(
        '<link_rigid num="1" name="Link 1">', '<link_rigid num="1" name="&ext;">')
    if "%" in decl:
        text = text.replace('name="&ext;"', 'name="Link 1"')
    b, c = write(tmp_path, text)
    with pytest.raises(ValueError, match=r"m_bodies.xml: refused: the XML declares an entity or references an "
                                         r"external resource"):
        load_caspr(b, c)


def test_doctype_dtd_is_never_fetched_or_read(tmp_path, no_network):
    # a DTD on the network and a local DTD that would break the parse if it were read
    (tmp_path / "broken.dtd").write_text('<!ENTITY oops SYSTEM "file:///etc/passwd"> <<< not a DTD')
    b, c = write(tmp_path, bodies_xml(doctype='<!DOCTYPE bodies_system SYSTEM "http://192.0.2.1/bodies.dtd">'),
                 cables_xml(doctype=f'<!DOCTYPE cables SYSTEM "{tmp_path / "broken.dtd"}">'))
    assert load_caspr(b, c).n_cables == 4


# --- the zoo ---------------------------------------------------------------------------------------
ZOO = {"caspr_ipanema2": ("SCDM/spatial_manipulators/IPAnema_2", "IPAnema_2", "original"),
       "caspr_cogiro": ("SCDM/spatial_manipulators/CoGiRo", "CoGiRo", "original"),
       "caspr_kntu_planar": ("SCDM/planar_manipulators/KNTU_planar", "KNTU_planar", "original"),
       "caspr_example_spatial": ("examples/Example_spatial", "Example_spatial", "basic_8_cables"),
       "caspr_example_planar_xy": ("examples/Example_planar_XY", "Example_planar_XY", "basic"),
       "caspr_example_point_xz": ("examples/Example_point_XZ", "Example_point_XZ", "3_cables")}


def test_zoo_models_are_listed_with_their_source_and_licence():
    names = cdpr.models.list_models()
    assert set(ZOO) <= set(names)
    for name in ZOO:
        r = cdpr.models.load(name)
        assert cdpr.models.source(name).startswith("CASPR model ")
        assert any(ref.startswith("D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR") for ref in r.references)
        assert r.description and r.notes["stiffness"] and r.workspace_box is not None
    for name in ("caspr_ipanema2", "caspr_cogiro", "caspr_kntu_planar"):  # and the robot's own publication
        assert len(cdpr.models.load(name).references) == 3
    assert cdpr.models.source("paper_planar") == "cdpr"
    text = resources.files("cdpr.models").joinpath("CASPR_LICENSE").read_text()
    assert "BSD 3-Clause License" in text and "Copyright (c) 2017, Darwin Lau" in text
    out = CliRunner().invoke(main, ["models"]).output
    assert "caspr_cogiro" in out and "source: CASPR model CoGiRo, cable set 'original'" in out


@pytest.mark.parametrize("name", list(ZOO))
def test_zoo_models_match_a_fresh_import(name):
    folder, stem, cable_set = ZOO[name]
    d = CASPR_DIR / folder
    b, c = d / f"{stem}_bodies.xml", d / f"{stem}_cables.xml"
    shipped = cdpr.models.load(name)
    ref = Ref(b, c, cable_set)
    check_values(shipped, ref)
    check_against_reference(shipped, ref, seed=3, n_poses=10)
    np.testing.assert_array_equal(shipped.cable_stiffness, load_caspr(b, c, cable_set).cable_stiffness)


# --- the command line ----------------------------------------------------------------------------
def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_cli_import_then_info(tmp_path):
    b, c = write(tmp_path)
    out = tmp_path / "robot.yaml"
    r = run("import-caspr", b, c, "--stiffness", "2500", "--out", out)
    assert r.exit_code == 0, r.output
    assert "wrote" in r.output and "1R2T, 4 cables" in r.output
    robot = cdpr.load_robot(out)
    np.testing.assert_array_equal(robot.cable_stiffness, 2500.0)
    assert any("m_cables.xml" in ref for ref in robot.references) and robot.notes["stiffness"]
    info = run("info", out)  # this small square is not balanced at its home pose (no gravity): exit 1
    assert info.exit_code == 1 and "motion:       1R2T" in info.output and "equilibrium:  NOT balanced" in info.output
    r = run("import-caspr", b, c, "--out", tmp_path / "default.yaml")
    assert r.exit_code == 0 and "a default was chosen" in r.output


def test_cli_list_sets(tmp_path):
    sets = {"a": three_plus(cable("cable 4", "0 1 0", "0 0 0")), "b": three_plus(cable("cable 4", "0 2 0", "0 0 0"))}
    b, c = write(tmp_path, None, cables_xml(sets, default="b"))
    r = run("import-caspr", b, c, "--list-sets")
    assert r.exit_code == 0 and r.output.splitlines() == ["a", "b  (default)"]


@pytest.mark.parametrize("extra,match", [
    (["--cable-set", "nope", "--out", "x.yaml"], r"unknown cable set 'nope'"),
    ([], r"--out ROBOT.yaml is required"),
    (["--stiffness", "-1", "--out", "x.yaml"], r"--stiffness -1: expected a positive finite stiffness"),
    (["--stiffness", "nan", "--out", "x.yaml"], r"--stiffness nan: expected a positive finite stiffness"),
    (["--stiffness", "1e999", "--out", "x.yaml"], r"--stiffness inf: expected a positive finite stiffness"),
    (["--stiffness", "0", "--out", "x.yaml"], r"--stiffness 0: expected a positive finite stiffness"),
    (["--stiffness", "abc", "--out", "x.yaml"], r"Invalid value for '--stiffness': 'abc' is not a valid float"),
    (["--name", "", "--out", "x.yaml"], r"argument name: expected a non-empty string; got ''"),
])
def test_cli_errors_are_one_line(tmp_path, extra, match):
    b, c = write(tmp_path)
    r = run("import-caspr", b, c, *extra)
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("cdpr: error: ")
    assert re.search(match, lines[0]) and "Traceback" not in r.output


def test_cli_refusal_in_a_real_process(tmp_path):
    bomb = tmp_path / "bomb_bodies.xml"
    bomb.write_text(BOMB)
    _, c = write(tmp_path)
    p = subprocess.run([sys.executable, "-m", "cdpr", "import-caspr", str(bomb), str(c), "--out",
                        str(tmp_path / "x.yaml")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and "refused: the XML declares an entity" in p.stderr
    assert not (tmp_path / "x.yaml").exists()


# --- the workspace_box field of robots and robot files ---------------------------------------------
def test_workspace_box_validated_saved_and_loaded(tmp_path):
    r = cdpr.models.load("paper_planar")
    assert r.workspace_box is None and "workspace_box" not in cdpr.robot_to_dict(r)
    r.workspace_box = [[0.1, 0.2], [0.9, 0.8]]
    assert not r.workspace_box.flags.writeable
    d = cdpr.robot_to_dict(r)
    assert d["workspace_box"] == {"lower": [0.1, 0.2], "upper": [0.9, 0.8]}
    back = cdpr.load_robot(cdpr.save_robot(r, tmp_path / "r.yaml"))
    np.testing.assert_array_equal(back.workspace_box, [[0.1, 0.2], [0.9, 0.8]])
    r.workspace_box = [[0.5, 0.5], [0.5, 0.9]]  # a flat box (a line) is allowed
    for bad, match in [([[0.0, 0.0], [1.0]], r"field 'workspace_box': expected a \(2, 2\) array"),
                       ([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], r"field 'workspace_box': expected a \(2, 2\) array"),
                       ([[0.0, 2.0], [1.0, 1.0]], r"'workspace_box': expected lower <= upper.*lower\[1\] > upper\[1\]"),
                       ([[0.0, 0.0], [1.0, np.inf]], r"field 'workspace_box.upper\[1\]': expected a finite number"),
                       ("big", r"field 'workspace_box'")]:
        with pytest.raises(ValueError, match=match):
            r.workspace_box = bad
    np.testing.assert_array_equal(r.workspace_box, [[0.5, 0.5], [0.5, 0.9]])  # unchanged by the refusals


@pytest.mark.parametrize("box,match", [
    ({"lower": [0.0, 0.0]}, r"robot.yaml: field 'workspace_box.upper': expected a value \(required key is missing\)"),
    ({"lower": [0.0, 0.0], "upper": [1.0, 1.0], "step": 0.1}, r"field 'workspace_box.step': expected no such key"),
    ({"lower": [0.0, 0.0], "upper": [1.0]}, r"field 'workspace_box.upper': expected a list of 2 numbers"),
    ({"lower": [0.0, "a"], "upper": [1.0, 1.0]}, r"field 'workspace_box.lower\[1\]': expected a number"),
    ({"lower": [0.0, 2.0], "upper": [1.0, 1.0]}, r"field 'workspace_box': expected lower <= upper"),
    ([0.0, 1.0], r"field 'workspace_box': expected a mapping"),
])
def test_workspace_box_in_robot_files_refused_by_field(tmp_path, box, match):
    d = cdpr.robot_to_dict(cdpr.models.load("paper_planar"))
    d["workspace_box"] = box
    p = tmp_path / "robot.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match=match):
        cdpr.load_robot(p)


def test_cli_help():
    r = run("import-caspr", "--help")
    assert r.exit_code == 0 and "--list-sets" in r.output and "--cable-set" in r.output


# --- hostile and malformed input (issues 18 and 19) ---------------------------------------------------
def run_bounded(args, timeout=120):
    """A real process, killed after ``timeout`` s: a file that blocks ``open()`` cannot hang the test."""
    try:
        return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"still running after {timeout} s (blocked?): {args}")


def test_fifo_refused_before_it_is_opened(tmp_path):
    b, c = write(tmp_path)
    fifo = tmp_path / "pipe_bodies.xml"
    os.mkfifo(fifo)
    script = ("import sys\nfrom cdpr.caspr import list_cable_sets, load_caspr\n"
              "fifo, bodies, cables = sys.argv[1:]\n"
              "for call in (lambda: load_caspr(fifo, cables), lambda: load_caspr(bodies, fifo),"
              " lambda: list_cable_sets(fifo)):\n"
              "    try:\n        call()\n    except ValueError as exc:\n        print(exc)\n")
    p = run_bounded(["-c", script, fifo, b, c])
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 3 and all(ln == f"{fifo}: is a FIFO (named pipe), not a CASPR XML file"
                                   for ln in lines), p.stdout
    p = run_bounded(["-m", "cdpr", "import-caspr", fifo, c, "--out", tmp_path / "x.yaml"])
    assert p.returncode == 2 and p.stdout == "" and p.stderr.count("\n") == 1, p.stderr
    assert "is a FIFO (named pipe), not a CASPR XML file" in p.stderr and not (tmp_path / "x.yaml").exists()
    p = run_bounded(["-m", "cdpr", "import-caspr", b, fifo, "--list-sets"])
    assert p.returncode == 2 and "is a FIFO (named pipe)" in p.stderr and p.stderr.count("\n") == 1
    # other files that are not regular files, refused without reading them
    with pytest.raises(CasprError, match=r"dir: is a directory, not a CASPR XML file$"):
        load_caspr(b, tmp_path.joinpath("dir").mkdir() or tmp_path / "dir")
    if Path("/dev/zero").exists():  # reading it would never end
        with pytest.raises(CasprError, match=r"^/dev/zero: is a character device, not a CASPR XML file"):
            load_caspr("/dev/zero", c)


@pytest.mark.parametrize("encoding,reason", [
    ("x-no-such", "unknown encoding: x-no-such"),
    ("utf-7", "multi-byte encodings are not supported"),
    ("rot13", "'rot13' is not a text encoding"),
])
def test_unknown_encoding_refused_by_name(tmp_path, encoding, reason):
    b, c = write(tmp_path, bodies_xml().replace('encoding="utf-8"', f'encoding="{encoding}"'))
    with pytest.raises(CasprError) as info:
        load_caspr(b, c)
    assert str(info.value).startswith(f"{b}: the XML declares the encoding '{encoding}', which cannot be read")
    assert reason in str(info.value)
    r = run("import-caspr", b, c, "--out", tmp_path / "x.yaml")
    assert r.exit_code == 2 and r.output.count("\n") == 1 and f"the encoding '{encoding}'" in r.output


def test_unknown_encoding_in_a_real_process(tmp_path):
    b, c = write(tmp_path, None, cables_xml().replace('encoding="utf-8"', 'encoding="x-no-such"'))
    p = run_bounded(["-m", "cdpr", "import-caspr", b, c, "--out", tmp_path / "x.yaml"])
    assert p.returncode == 2 and p.stdout == "" and "Traceback" not in p.stderr
    assert p.stderr == (f"cdpr: error: {c}: the XML declares the encoding 'x-no-such', which cannot be read (unknown "
                        "encoding: x-no-such); CASPR files are UTF-8 (or another encoding of one byte per character)\n")


@pytest.mark.parametrize("where,tag,child_path", [
    ("mass", "mass", r"bodies_system/links/link_rigid\[@name='Link 1'\]/physical/mass/b"),
    ("Ixx", "Ixx", r"bodies_system/links/link_rigid\[@name='Link 1'\]/physical/inertia/Ixx/b"),
    ("location", "location", r"bodies_system/links/link_rigid\[@name='Link 1'\]/parent/location/b"),
    ("anchor", "location", r"cables/cable_set\[@id='a'\]/cable_ideal\[@name='cable 4'\]/attachments/attachment/"
                           r"location/b"),
    ("force_max", "force_max", r"cables/cable_set\[@id='a'\]/cable_ideal\[@name='cable 4'\]/properties/force_max/b"),
    ("link", "link", r"cables/cable_set\[@id='a'\]/cable_ideal\[@name='cable 4'\]/attachments/attachment/link/b"),
])
def test_a_value_holding_elements_is_refused_by_name(tmp_path, where, tag, child_path):
    """``<mass>1<b>5</b>0</mass>`` was imported as mass 10 (the child's text dropped)."""
    bodies = {"mass": bodies_xml(mass="1<b>5</b>0"), "Ixx": bodies_xml(inertia=("0.<b>1</b>5", 0.2, 0.3, 0, 0, 0)),
              "location": bodies_xml(parent="0.0 <b>1.0</b> 0.0 0.0")}.get(where)
    fourth = {"anchor": cable("cable 4", "0 <b>1</b> 0", "0 0 0"), "force_max": cable("cable 4", "0 1 0", "0 0 0",
                                                                                       fmax="1<b>5</b>0"),
              "link": cable("cable 4", "0 1 0", "0 0 0", link0="0<b/>")}.get(where, cable("cable 4", "0 1 0", "0 0 0"))
    b, c = write(tmp_path, bodies, cables_xml({"a": three_plus(fourth)}))
    with pytest.raises(CasprError, match=loc_re(b if bodies else c, tag) + rf"holds the element <b> \({child_path}, "
                                                                           r"line \d+\) where .* is expected"):
        load_caspr(b, c)


def test_duplicate_cable_set_ids_refused(tmp_path):
    sets = cables_xml({"a": three_plus(cable("cable 4", "0 1 0", "0 0 0"))})
    second = '\n  <cable_set id=" a ">' + three_plus(cable("cable 4", "0 2 0", "0 0 0")) + "\n  </cable_set>"
    b, c = write(tmp_path, None, sets.replace("\n</cables>", second + "\n</cables>"))
    match = (loc_re(c, "cable_set") + r"a second cable set with id 'a' \(the first at line 4\): the ids of a cables "
             r"file's cable sets must be unique")
    with pytest.raises(CasprError, match=match):
        load_caspr(b, c)  # the first used to be taken silently
    with pytest.raises(CasprError, match=match):
        list_cable_sets(c)
    r = run("import-caspr", b, c, "--list-sets")
    assert r.exit_code == 2 and "a second cable set with id 'a'" in r.output


@pytest.mark.parametrize("names,second,unnamed", [
    (["cable 1", "cable 2", "cable 3", "cable 1"], "cable 1", False),
    (["x", "y", "z", " y "], "y", False),  # names are compared without their surrounding blanks
    (["cable 2", "", "p", "q"], "cable 2", True),  # the second cable, unnamed, gets "cable 2"
])
def test_duplicate_cable_names_refused(tmp_path, names, second, unnamed):
    body = "".join(cable(name, a, p) for name, (a, p) in zip(names, SQUARE))
    b, c = write(tmp_path, None, cables_xml({"a": body}))
    how = r" \(the name an unnamed cable gets from its place in the set\)" if unnamed else ""
    with pytest.raises(CasprError, match=loc_re(c, "cable_ideal") + rf"a second cable named '{second}'{how} in cable "
                                         r"set 'a' \(the first at line \d+\): cable names must be unique"):
        load_caspr(b, c)
    # the same names in different cable sets are what CASPR's files have: accepted
    other = "".join(cable(f"cable {i + 1}", a, p) for i, (a, p) in enumerate(SQUARE))
    b, c = write(tmp_path, None, cables_xml({"a": other, "b": other}))
    assert load_caspr(b, c, "b").cable_names == ["cable 1", "cable 2", "cable 3", "cable 4"]


# hostile files of 10 MB, under the file-size limit
HOSTILE_BYTES = 10_000_000
XML_HEAD = '<?xml version="1.0"?>\n'


def hostile(kind, root):
    """A 10 MB file of one kind of abuse under the root element ``root``."""
    room = HOSTILE_BYTES - len(XML_HEAD) - 2 * len(root) - 5
    if kind == "flat":  # millions of small elements
        return f"{XML_HEAD}<{root}>{'<a/>' * (room // 4)}</{root}>"
    if kind == "nested":  # nested a million levels deep
        n = room // 7
        return f"{XML_HEAD}<{root}>{'<a>' * n}{'</a>' * n}</{root}>"
    if kind == "attributes":  # one element with 800,000 attributes
        n = (room - 10) // 12
        return f"{XML_HEAD}<{root}>" + "<a" + "".join(f' a{i:07d}=""' for i in range(n)) + f"/></{root}>"
    if kind == "text":  # one value of 5 million numbers
        return f"{XML_HEAD}<{root}><mass>{'1 ' * ((room - 20) // 2)}</mass></{root}>"
    raise AssertionError(kind)


def traced_peak(fn):
    """Peak traced memory (bytes) while ``fn`` runs."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("kind,limit", [
    ("flat", rf"more than {cdpr.caspr.MAX_XML_ELEMENTS} elements \(<a> at line 2\); the limit of a CASPR file "
             rf"\(MAX_XML_ELEMENTS\) is {cdpr.caspr.MAX_XML_ELEMENTS}"),
    ("nested", rf"elements nested more than {cdpr.caspr.MAX_XML_DEPTH} deep \(<a> at line 2\); the limit of a CASPR "
               rf"file \(MAX_XML_DEPTH\) is {cdpr.caspr.MAX_XML_DEPTH}"),
    ("attributes", r"bytes without a '<' from line 2 on \(a tag, text or comment that long\); the limit of a CASPR "
                   r"file \(MAX_XML_TOKEN_BYTES\) is 262144 bytes"),
    ("text", r"bytes without a '<' from line 2 on .*\(MAX_XML_TOKEN_BYTES\)"),
], ids=["flat", "nested", "attributes", "text"])
@pytest.mark.parametrize("which", ["bodies", "cables"])
def test_hostile_10_mb_files_refused_while_parsing(tmp_path, kind, limit, which):
    """Refused before the tree is built: the memory stays near the file's own 10 MB (it was 770-840 MB,
    with 17-25 s, before the limits; the time is measured in the report, not asserted here)."""
    b, c = write(tmp_path)
    bad = tmp_path / f"hostile_{which}.xml"
    bad.write_text(hostile(kind, "bodies_system" if which == "bodies" else "cables"))
    assert bad.stat().st_size <= HOSTILE_BYTES
    load_caspr(b, c)  # warm

    def refuse():
        with pytest.raises(CasprError, match=rf"^{re.escape(str(bad))}: refused: .*{limit}"):
            load_caspr(*((bad, c) if which == "bodies" else (b, bad)))

    assert traced_peak(refuse) < bad.stat().st_size + 8 * 2**20


def padded(bodies, extra):
    """The bodies file with ``extra`` (elements the importer ignores) before its <links>."""
    assert bodies.count("<links>") == 1
    return bodies.replace("<links>", extra + "<links>")


def test_parse_limits_are_exact(tmp_path):
    """At each limit accepted, one past it refused with the limit named."""
    import xml.etree.ElementTree as StdET

    from cdpr.caspr import MAX_XML_ATTRIBUTES, MAX_XML_DEPTH, MAX_XML_ELEMENTS, MAX_XML_TOKEN_BYTES

    _, c = write(tmp_path)
    base = bodies_xml()
    base_elements = sum(1 for _ in StdET.fromstring(base.split("\n", 2)[2]).iter())
    pad = MAX_XML_ELEMENTS - base_elements - 1  # the padding's own element and its children
    deep = MAX_XML_DEPTH - 1  # the root is level 1
    attrs = "".join(f' a{i}="{i}"' for i in range(MAX_XML_ATTRIBUTES))
    comment = "x" * (MAX_XML_TOKEN_BYTES - 6)  # "!--" + comment + "-->" between two '<'
    for text, match in [
        (padded(base, "<operational_spaces>" + "<x/>" * pad + "</operational_spaces>"), r"\(MAX_XML_ELEMENTS\)"),
        (padded(base, "<d>" * deep + "</d>" * deep), r"\(MAX_XML_DEPTH\)"),
        (padded(base, f"<o{attrs}/>"), r"\(MAX_XML_ATTRIBUTES\) is 64"),
        (padded(base, f"<!--{comment}-->"), r"\(MAX_XML_TOKEN_BYTES\)"),
    ]:
        b, _ = write(tmp_path, text, None)
        assert load_caspr(b, c).mass == 2.0
        over = (text.replace("<x/>", "<x/><x/>", 1) if "MAX_XML_ELEMENTS" in match else
                text.replace("<d>", "<d><d>", 1).replace("</d>", "</d></d>", 1) if "DEPTH" in match else
                text.replace("<o ", '<o z="" ', 1) if "ATTRIBUTES" in match else
                text.replace("<!--", "<!--x", 1))
        b, _ = write(tmp_path, over, None)
        with pytest.raises(CasprError, match=rf"{b.name}: refused: .*{match}"):
            load_caspr(b, c)


@pytest.mark.parametrize("change,tag,match", [
    ("anchor", "location", r"coordinate 2 of cables/cable_set\[@id='a'\]/cable_ideal\[@name='cable 4'\]/"
                           r"attachments/attachment/location: expected at most 1e\+06 m in absolute value "
                           r"\(MAX_COORDINATE\); got 1e\+300 m \(out of range\)$"),
    ("platform", "location", r"coordinate 3 of .*cable_ideal\[@name='cable 4'\]/attachments/attachment/"
                             r"location: expected .*; got -2e\+06 m \(out of range\)$"),
    ("parent", "location", r"coordinate 1 of bodies_system/links/link_rigid\[@name='Link 1'\]/parent/"
                           r"location: expected .*; got 1e\+300 m \(out of range\)$"),
    ("com", "com_location", r"coordinate 2 of .*physical/com_location: expected .*; got 5e\+10 m \(out of range\)$"),
    ("q_max", "joint", r"attribute q_max of a PLANAR_XY joint: coordinate 2: expected a position of at most 1e\+06 m "
                       r"in absolute value .*; got 1e\+300 m \(out of range\)$"),
    ("q_initial", "joint", r"attribute q_initial of a PLANAR_XY joint: coordinate 1: expected .*; got -1e\+07 m "
                           r"\(out of range\)$"),
    ("many", "location", r"expected 3 numbers; got more than 3"),
])
def test_locations_out_of_range_are_named(tmp_path, change, tag, match):
    """A location of 1e300 was refused as "cable_stiffness[3] ... got 0.0", with overflow warnings."""
    bodies = {"parent": bodies_xml(parent="1e300 0 0"), "com": bodies_xml(com="0 5e10 0"),
              "q_max": bodies_xml(qmax="1 1e300 1"), "q_initial": bodies_xml(q="-1e7 0.5 0.5")}.get(change)
    one = {"anchor": cable("cable 4", "0 1e300 0", "0 0 0"), "platform": cable("cable 4", "0 1 0", "0 0 -2e6"),
           "many": cable("cable 4", " ".join(["1"] * 5000), "0 0 0")}.get(change, cable("cable 4", "0 1 0", "0 0 0"))
    b, c = write(tmp_path, bodies, cables_xml({"a": three_plus(one)}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow on the way
        with pytest.raises(CasprError, match=loc_re(b if bodies else c, tag) + match):
            load_caspr(b, c)


def test_locations_at_the_bound_and_infinite_joint_bounds_accepted(tmp_path):
    sq = "".join(cable(f"cable {i + 1}", a.replace("1 1 0", "1e6 1 0"), p) for i, (a, p) in enumerate(SQUARE))
    b, c = write(tmp_path, bodies_xml(qmin="-inf -inf -3", qmax="inf inf 3"), cables_xml({"a": sq}))
    r = load_caspr(b, c)
    assert r.anchors[2].tolist() == [1e6, 1.0] and r.workspace_box is None


@pytest.mark.parametrize("value", ["abc", "3000", b"3000", 1j, [1j, 2, 3, 4], {"a": 1}, {1.0, 2.0}, True, np.True_,
                                   [True, True, True, True], [1000.0, True, 1000.0, 1000.0], [[1.0, 2.0], [3.0, 4.0]],
                                   [1.0, None, 1.0, 1.0], [1.0, [2.0], 1.0, 1.0], object()])
def test_stiffness_argument_must_be_real_numbers(tmp_path, value):
    b, c = write(tmp_path)
    with pytest.raises(CasprError, match=r"^argument stiffness: expected a positive number or a list of positive "
                                         r"numbers \(N/m\); got "):
        load_caspr(b, c, stiffness=value)


def test_other_arguments_of_load_caspr_and_caspr_pose(tmp_path):
    b, c = write(tmp_path)
    with pytest.raises(CasprError, match=r"^argument cable_set: expected a string or None; got 5"):
        load_caspr(b, c, cable_set=5)
    with pytest.raises(CasprError, match=r"^argument name: expected a string or None; got \['x'\]"):
        load_caspr(b, c, name=["x"])
    with pytest.raises(CasprError, match=r"^argument name: expected a non-empty string; got ''"):
        load_caspr(b, c, name="")
    with pytest.raises(CasprError, match=r"^argument stiffness: expected positive finite numbers \(N/m\); got \[nan"):
        load_caspr(b, c, stiffness=[np.nan, 1.0, 1.0, 1.0])
    assert load_caspr(b, c, stiffness=np.int64(7)).cable_stiffness.tolist() == [7.0] * 4  # integers are numbers
    for q, match in [("abc", r"argument q: expected 3 numbers"), ([True, 0.0, 0.0], r"argument q: expected 3"),
                     ([1.0, 2.0], r"argument q: a PLANAR_XY joint has 3 coordinates; got shape \(2,\)"),
                     ([np.nan, 0.0, 0.0], r"expected finite numbers")]:
        with pytest.raises(ValueError, match=match):
            caspr_pose("PLANAR_XY", q)
    with pytest.raises(ValueError, match=r"argument parent_location: expected 3 numbers \(m\); got \{"):
        caspr_pose("T_XYZ", [0.0, 0.0, 0.0], {"x": 1})
    with pytest.raises(ValueError, match=r"joint type \['T_XYZ'\]: supported"):
        caspr_pose(["T_XYZ"], [0.0, 0.0, 0.0])


@pytest.mark.parametrize("bodies_kw,one,tag,expected,got", [
    (dict(mass="-1.0"), None, "mass", r"a positive finite number \(kg\)", r"-1.0"),
    ({}, cable("m", "0 1 0", "0 0 0", fmin="0.01", fmax="-5.0"), "cable_ideal",
     r"\[min, max\] with min <= max", r"\[0.01, -5.0\]"),
])
def test_value_messages_say_expected_and_got(tmp_path, bodies_kw, one, tag, expected, got):
    """The tester's reproducers: '<mass>, line 9: a positive finite number (kg); got -1.0' and
    '[min, max] with min <= max; got [0.01, -5.0]' lacked 'expected' (the robot-value builder)."""
    b, c = write(tmp_path, bodies_xml(**bodies_kw), None if one is None else cables_xml({"a": three_plus(one)}))
    with pytest.raises(ValueError) as info:
        load_caspr(b, c)
    path = c if one is not None else b
    assert str(info.value).startswith(f"{path}: <{tag}")
    assert re.search(loc_re(path, tag) + f"expected {expected}; got {got} \\(cdpr field '[^']+'\\)$",
                     str(info.value)), str(info.value)
    assert re.search(rf"line \d+: expected {expected}; got {got}", str(info.value))


def test_cli_import_needs_the_folder_of_its_output(tmp_path):
    """``import-caspr --out /nonexistent/dir/x.yaml`` made the folders quietly; now a one-line
    refusal before the import, nothing created (export-mjcf does the same)."""
    b, c = write(tmp_path)
    out = tmp_path / "no" / "dir" / "x.yaml"
    r = run("import-caspr", b, c, "--out", out)
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1, r.output
    assert lines[0].startswith(f"cdpr: error: --out '{out}': the folder '{out.parent}' does not exist")
    assert not (tmp_path / "no").exists()
    ok = run("import-caspr", b, c, "--stiffness", "2500", "--out", tmp_path / "x.yaml")
    assert ok.exit_code == 0 and cdpr.load_robot(tmp_path / "x.yaml").n_cables == 4


# --- pulleys: CASPR's <base_rotating_pulley> ------------------------------------------------------------------
def caspr_pulley_length(fixed, entry, b, radius):
    """CASPR's BaseRotatingPulleyAttachment.ComputePulleyLeavingLocation, transcribed: the
    cable length (the wrap ``R acos(n1 . n2)`` plus the free segment) from the pulley entry
    point ``fixed`` with entry vector ``entry`` to the platform point ``b`` (3,)."""
    v_fb = b - fixed
    n_plane = np.cross(entry, v_fb)
    n_unit = n_plane / np.linalg.norm(n_plane)
    v_fc = np.cross(n_plane, entry)
    centre = fixed + radius * v_fc / np.linalg.norm(v_fc)
    rho = radius / np.linalg.norm(b - centre)
    leave = centre + rho ** 2 * (b - centre) - rho * np.sqrt(1 - rho ** 2) * np.cross(n_unit, b - centre)
    n1 = (fixed - centre) / np.linalg.norm(fixed - centre)
    n2 = (leave - centre) / np.linalg.norm(leave - centre)
    return radius * np.arccos(np.clip(n1 @ n2, -1.0, 1.0)) + np.linalg.norm(b - leave)


def pulley_attachment(fixed, radius="0.025", entry="0 0 1", extra=""):
    return (f"<base_rotating_pulley><fixed_location>{fixed}</fixed_location><pulley_radius>{radius}</pulley_radius>"
            f"<cable_entry_vector>{entry}</cable_entry_vector>{extra}</base_rotating_pulley>")


def with_pulleys(cables_text, radius="0.025", entry="0 0 1"):
    """A CASPR cables file with every cable's base <attachment> replaced by a <base_rotating_pulley>."""
    return re.sub(r"<attachment>\s*<link>0</link>\s*<location>([^<]*)</location>\s*</attachment>",
                  lambda m: pulley_attachment(m.group(1), radius, entry), cables_text)


IPANEMA2 = CASPR_DIR / "SCDM" / "spatial_manipulators" / "IPAnema_2"


def test_ipanema2_with_caspr_pulleys_is_the_zoos_pulley_model(tmp_path):
    b = IPANEMA2 / "IPAnema_2_bodies.xml"
    c = tmp_path / "IPAnema_2_cables.xml"
    c.write_text(with_pulleys((IPANEMA2 / "IPAnema_2_cables.xml").read_text(), entry="0 0 2"))
    robot = load_caspr(b, c, stiffness=20000.0)
    zoo = cdpr.models.load("ipanema2_pulleys")
    np.testing.assert_array_equal(robot.pulley_radii, 0.025)
    np.testing.assert_array_equal(robot.pulley_axes, np.tile([0.0, 0.0, 1.0], (8, 1)))  # normalised
    np.testing.assert_array_equal(robot.anchors, zoo.anchors)
    rng = np.random.default_rng(20)
    poses = zoo.home() + np.concatenate([rng.uniform(-0.5, 0.5, (20, 3)), rng.uniform(-0.2, 0.2, (20, 3))], axis=1)
    np.testing.assert_allclose(robot.cable_lengths(poses), zoo.cable_lengths(poses), rtol=0, atol=1e-12)
    assert "base_rotating_pulley" in robot.notes["pulleys"] and "8 of the 8 cables" in robot.notes["pulleys"]
    back = cdpr.load_robot(cdpr.save_robot(robot, tmp_path / "r.yaml"))
    np.testing.assert_array_equal(back.pulley_radii, robot.pulley_radii)


@pytest.mark.parametrize("joint", ["SPATIAL_EULER_XYZ", "PLANAR_XZ", "T_XYZ"])
def test_pulley_lengths_against_caspr_formula(tmp_path, joint):
    """Lengths of an imported model with pulleys against CASPR's own pulley formula, in 3-D from
    the XML's numbers, at random poses (wraps below 180 degrees, where CASPR's acos holds); a
    planar model's pulleys in its plane, a point mass's anchors shifted by the platform point."""
    rng = np.random.default_rng(len(joint))
    nq = JOINT_Q[joint]
    axes = AXES[joint]
    normal = NORMAL.get(joint)
    n = nq + 2
    text = lambda v: " ".join(repr(float(x)) for x in v)
    rows, points, raw = [], [], []
    for i in range(n):
        fixed = rng.uniform(-2, 2, 3)
        b = rng.uniform(-0.2, 0.2, 3) if joint != "T_XYZ" else rng.uniform(-0.05, 0.05, 3)
        toward = -fixed / np.linalg.norm(fixed)  # toward the platform near the origin, turned by up to ~30 deg:
        entry = toward + 0.5 * rng.uniform(-1, 1, 3) / np.sqrt(3)  # wraps well below 180 deg, where CASPR's acos holds
        radius = rng.uniform(0.01, 0.1)
        if normal is not None:
            b[normal] = 0.0
            fixed[normal] = 0.0
            entry[normal] = 0.0
        raw.append((fixed, entry / np.linalg.norm(entry), b, radius))
        att = cable(f"c{i}", text(fixed), text(b), ref="joint")
        points.append(att)
        rows.append(re.sub(r"<attachment><link>0</link><location>[^<]*</location></attachment>",
                           pulley_attachment(text(fixed), repr(radius), text(entry)), att))
    lo, hi = -0.3 * np.ones(nq), 0.3 * np.ones(nq)
    s = lambda v: " ".join(repr(float(x)) for x in v)
    bx = bodies_xml(joint, q=s(np.zeros(nq)), qmin=s(lo), qmax=s(hi))
    bfile, cfile = write(tmp_path, bx, cables_xml({"a": "".join(points)}))
    ref = Ref(bfile, cfile, "a")  # CASPR's frames, read from the point-anchor file
    cfile.write_text(cables_xml({"a": "".join(rows)}))
    robot = load_caspr(bfile, cfile, stiffness=1000.0)
    assert robot.has_pulleys and robot.pulley_axes.shape == (n, len(axes))
    checked = 0
    for _ in range(30):
        q = rng.uniform(lo, hi)
        R, p = ref.R(q), ref.p(q)
        B = [p + R @ b for _, _, b, _ in raw]
        wraps_ok = all(np.dot(e, Bi - f) > -0.2 * np.linalg.norm(Bi - f) for (f, e, _, _), Bi in zip(raw, B))
        if not wraps_ok:  # keep to wraps well below CASPR's acos limit of 180 degrees
            continue
        expected = [caspr_pulley_length(f, e, Bi, r) for (f, e, _, r), Bi in zip(raw, B)]
        np.testing.assert_allclose(robot.cable_lengths(caspr_pose(joint, q)), expected, rtol=0, atol=1e-10)
        checked += 1
    assert checked >= 20, checked


@pytest.mark.parametrize("attachment,tag,match", [
    (pulley_attachment("0 1 0", radius="0"), "pulley_radius",
     r"expected a positive finite radius \(m\); got 0 \(cdpr field 'cables\[3\]\.pulley\.radius'\)$"),
    (pulley_attachment("0 1 0", radius="-0.1"), "pulley_radius", r"expected a positive finite radius"),
    (pulley_attachment("0 1 0", radius="nan"), "pulley_radius", r"expected finite numbers; got 'nan'$"),
    (pulley_attachment("0 1 0", entry="0 0 0"), "cable_entry_vector",
     r"expected a nonzero direction .*; got \[0.0, 0.0, 0.0\] \(cdpr field 'cables\[3\]\.pulley\.axis'\)$"),
    (pulley_attachment("0 1 0", entry="1 0"), "cable_entry_vector", r"expected 3 numbers; got 2"),
    (pulley_attachment("0 1 0", entry="0 1 0.5"), "cable_entry_vector", r"leaves the PLANAR_XY plane"),
    (pulley_attachment("0 1 0", extra="<width>3</width>"), "width", r"not an element of a <base_rotating_pulley>"),
    (pulley_attachment("0 1 0", extra="<link>1</link>"), "link", r"expected 0 \(a base_rotating_pulley is on"),
    (pulley_attachment("0 1 0", radius="0.5", entry="1 0 0"), "base_rotating_pulley",
     r"a pulley the attachment point does not reach.*\(cdpr field 'cables\[3\]\.pulley'\)$"),
    ("<base_rotating_pulley><pulley_radius>0.1</pulley_radius><cable_entry_vector>1 0 0</cable_entry_vector>"
     "</base_rotating_pulley>", "base_rotating_pulley", r"missing <fixed_location> \(required\)"),
    ("<screw_base_rotating_pulley/>", "screw_base_rotating_pulley", r"a screw-drive rotating pulley .* not supported"),
    ("<bracket/>", "bracket", r"not an attachment; supported: <attachment> and \(first\) <base_rotating_pulley>"),
])
def test_pulley_refusals_name_the_element(tmp_path, attachment, tag, match):
    base = "<attachment><link>0</link><location>0 1 0</location></attachment>"
    one = cable("cable 4", "0 1 0", "0 0 0").replace(base, attachment)
    b, c = write(tmp_path, None, cables_xml({"a": three_plus(one)}))
    with pytest.raises(CasprError, match=loc_re(c, tag) + match):
        load_caspr(b, c)


def test_pulley_must_be_the_first_attachment(tmp_path):
    base = "<attachment><link>0</link><location>0 1 0</location></attachment>"
    one = cable("cable 4", "0 1 0", "0 0 0").replace(base, "").replace(
        "</attachments>", pulley_attachment("0 1 0", entry="1 0 0") + "</attachments>")
    b, c = write(tmp_path, None, cables_xml({"a": three_plus(one)}))
    with pytest.raises(CasprError, match=loc_re(c, "base_rotating_pulley") + "must be the cable's first attachment"):
        load_caspr(b, c)
    both = cable("cable 4", "0 1 0", "0 0 0").replace("<attachments>", "<attachments>"
                                                       + pulley_attachment("0 1 0", entry="1 0 0"))
    b, c = write(tmp_path, None, cables_xml({"a": three_plus(both)}))
    with pytest.raises(CasprError, match=r"3 attachments: a cable with other than two attachments"):
        load_caspr(b, c)


def test_planar_pulley_in_the_plane_imports(tmp_path):
    base = "<attachment><link>0</link><location>0 1 0</location></attachment>"
    one = cable("cable 4", "0 1 0", "-0.05 0.05 0").replace(base, pulley_attachment("0 1 0", "0.02", "0 -3 0"))
    sq = "".join(cable(f"cable {i + 1}", a, p) for i, (a, p) in enumerate(SQUARE[:3])) + one
    b, c = write(tmp_path, None, cables_xml({"a": sq}))
    r = load_caspr(b, c, stiffness=1000.0)
    np.testing.assert_array_equal(r.pulley_radii, [0, 0, 0, 0.02])
    np.testing.assert_array_equal(r.pulley_axes[3], [0.0, -1.0])
    assert "1 of the 4 cables (cable 4)" in r.notes["pulleys"]
    x = r.home()
    c, s_ = np.cos(x[2]), np.sin(x[2])
    B = x[:2] + np.array([[c, -s_], [s_, c]]) @ r.attachments[3]
    expected = caspr_pulley_length(np.array([0.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0]), np.append(B, 0.0), 0.02)
    assert r.cable_lengths(x)[3] == pytest.approx(expected, abs=1e-12)


def test_shipped_caspr_models_have_no_pulleys():
    """What docs/caspr.md says: none of the CASPR models the zoo converts uses a pulley."""
    for f in CASPR_DIR.glob("**/*_cables.xml"):
        assert "rotating_pulley" not in f.read_text(), f
    for name in ZOO:
        assert not cdpr.models.load(name).has_pulleys
