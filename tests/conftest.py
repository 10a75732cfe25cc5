"""Shared test helpers: seeded random robots and poses of every motion pattern."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr
from cdpr.robot import MOTION_PATTERNS, CableRobot, perturb_pose

MOTIONS = ["2T", "1R2T", "3T", "3R3T"]


def elastic_wrench(robot: CableRobot, pose, rest_lengths: np.ndarray) -> np.ndarray:
    """Cable wrench A^T t with t = k (l - l0), zero when slack: the definition."""
    L = robot.cable_lengths(pose)
    t = robot.cable_stiffness * np.maximum(L - rest_lengths, 0.0)
    return robot.structure_matrix(pose) @ t


def fd_stiffness(robot: CableRobot, x: np.ndarray, t: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """-dw/dX (m, m) by central differences of the elastic wrench at the fixed rest lengths that
    give tensions t at x: the definition every stiffness is checked against."""
    return fd_stiffness_at_rest(robot, x, robot.cable_lengths(x) - t / robot.cable_stiffness, h)


def fd_stiffness_at_rest(robot: CableRobot, x: np.ndarray, l0: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """-dw/dX (m, m) by central differences of the pull-only elastic wrench at rest lengths
    ``l0`` (n,) m (a cable whose rest length exceeds its length is slack)."""
    m = robot.dof
    fd = np.empty((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        fd[:, j] = -(elastic_wrench(robot, perturb_pose(robot.motion, x, e), l0)
                     - elastic_wrench(robot, perturb_pose(robot.motion, x, -e), l0)) / (2 * h)
    return fd


def random_robot(rng: np.random.Generator, motion: str, n: int | None = None, *,
                 gravity: bool = True) -> CableRobot:
    """A random robot: anchors on a 2 m box around the origin, small platform, random COM/inertia."""
    mp = MOTION_PATTERNS[motion]
    d = mp.dim
    if n is None:
        n = mp.dof + int(rng.integers(1, 4))
    anchors = rng.uniform(-1.0, 1.0, (n, d))
    anchors /= np.linalg.norm(anchors, axis=1, keepdims=True)  # on a unit sphere/circle
    anchors *= rng.uniform(1.5, 2.5, (n, 1))
    attachments = np.zeros((n, d)) if mp.is_point else rng.uniform(-0.2, 0.2, (n, d))
    if mp.rot_dof == 3:
        Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        inertia = Q @ np.diag(rng.uniform(0.05, 0.5, 3)) @ Q.T
    elif mp.rot_dof == 1:
        inertia = np.array([[rng.uniform(0.01, 0.1)]])
    else:
        inertia = np.zeros((0, 0))
    com = np.zeros(d) if mp.is_point else rng.uniform(-0.1, 0.1, d)
    return CableRobot(
        name=f"random-{motion}-{n}", motion=mp, anchors=anchors, attachments=attachments,
        cable_stiffness=rng.uniform(100.0, 5000.0, n), tension_min=np.full(n, 1.0),
        tension_max=np.full(n, 1000.0), mass=float(rng.uniform(0.5, 5.0)), inertia=inertia,
        center_of_mass=com, gravity=rng.normal(size=d) * 5 if gravity else np.zeros(d),
    )


def with_pulleys(rng: np.random.Generator, robot: CableRobot, *, point_anchors: int = 1) -> CableRobot:
    """``robot`` with a swivelling exit pulley on every cable but ``point_anchors`` of them:
    radii 1-10 cm, random unit axes (in the plane for planar robots) and random length offsets
    (docs/pulleys.md); the anchors are 1.5 m or more from the origin, so poses near it keep
    every attachment point outside the wheels and off the axes."""
    import dataclasses

    n, d = robot.n_cables, robot.motion.dim
    radii = rng.uniform(0.01, 0.1, n)
    radii[rng.permutation(n)[:point_anchors]] = 0.0
    axes = rng.normal(size=(n, d))
    return dataclasses.replace(robot, name=robot.name + "-pulleys", pulley_radii=radii, pulley_axes=axes,
                               length_offsets=rng.uniform(0.0, 0.5, n))


def random_pose(rng: np.random.Generator, robot: CableRobot) -> np.ndarray:
    """A random array-form pose near the origin (rotations up to about 0.5 rad)."""
    mp = robot.motion
    x = np.zeros(mp.dof)
    x[: mp.dim] = rng.uniform(-0.3, 0.3, mp.dim)
    if mp.rot_dof == 1:
        x[2] = rng.uniform(-0.5, 0.5)
    elif mp.rot_dof == 3:
        x[3:] = rng.uniform(-0.3, 0.3, 3)
    return x


def robot_cases(seed: int, count: int, *, pulleys: bool = False):
    """``count`` (robot, pose) pairs over every motion pattern, seeded; ``pulleys``: every
    robot with pulleys (:func:`with_pulleys`)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        r = random_robot(rng, MOTIONS[k % 4])
        if pulleys:
            r = with_pulleys(rng, r)
        out.append((r, random_pose(rng, r)))
    return out


@pytest.fixture
def paper_robot() -> CableRobot:
    return cdpr.models.load("paper_planar")
