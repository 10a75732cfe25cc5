"""A plant that differs from the model: seeded random perturbations of a robot (issue 21).

A perturbation is a mapping of what to perturb to how much, as a case file's
``plant: {perturb: {...}}`` gives it (docs/sweep.md)::

    anchors: 0.005        # m, standard deviation of each anchor coordinate
    attachments: 0.002    # m, of each attachment coordinate (platform frame)
    stiffness: 0.10       # relative: each cable's stiffness times exp(0.10 xi)
    mass: 0.10            # relative: the platform's mass
    inertia: 0.10         # relative: the platform's inertia (every entry by one factor)
    pulley_radii: 0.05    # relative: each pulley's radius
    winch_friction: 0.20  # relative: each winch's viscous and Coulomb friction (two factors)

``xi`` standard normal.  Positions get additive normal errors; positive quantities a
multiplicative log-normal factor ``exp(sigma xi)`` (positive whatever the draw, ``1 + sigma
xi`` to first order).  Each run draws from its own generator, ``numpy.random.default_rng((seed,
sample))``: the same seed and sample give the same robot in any process, on any worker.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._files import FieldError, number_field
from .robot import CableRobot

__all__ = ["PERTURBATION_KEYS", "check_perturbation", "perturb_robot", "sample_rng"]

#: what a perturbation may name, and its unit
PERTURBATION_KEYS = {"anchors": "m", "attachments": "m", "stiffness": "relative", "mass": "relative",
                     "inertia": "relative", "pulley_radii": "relative", "winch_friction": "relative"}


def check_perturbation(spec: Any, where: str = "plant.perturb") -> dict[str, float]:
    """The perturbation ``spec`` checked: a mapping of :data:`PERTURBATION_KEYS` to numbers
    >= 0 (standard deviations); an unknown key or a bad value is a
    :class:`~cdpr._files.FieldError` naming ``where.key``."""
    if not isinstance(spec, Mapping):
        raise FieldError(where, f"a mapping of {', '.join(PERTURBATION_KEYS)} to standard deviations", spec)
    out: dict[str, float] = {}
    for key, value in spec.items():
        if key not in PERTURBATION_KEYS:
            raise FieldError(f"{where}.{key}", f"no such perturbation (allowed: {', '.join(PERTURBATION_KEYS)})")
        unit = " (m)" if PERTURBATION_KEYS[key] == "m" else " (relative)"
        out[str(key)] = number_field(f"{where}.{key}", value, minimum=0.0, unit=unit)
    return out


def sample_rng(seed: int, sample: int) -> np.random.Generator:
    """The generator of run ``sample`` of a sweep seeded ``seed`` (independent streams)."""
    return np.random.default_rng((int(seed), int(sample)))


def perturb_robot(robot: CableRobot, spec: Mapping[str, float], rng: np.random.Generator) -> CableRobot:
    """``robot`` with the perturbations of ``spec`` (checked by :func:`check_perturbation`)
    drawn from ``rng``, named ``"<name> (perturbed)"``.  The draws are taken in a fixed order
    (anchors, attachments, stiffness, mass, inertia, pulley radii, winch friction), each whether its standard
    deviation is zero or not, so that adding one perturbation does not change the others'
    draws.  Point masses keep their attachments at the origin; the inertia keeps its
    symmetry (one factor for the matrix).  A perturbed robot that breaks a rule of
    :class:`CableRobot` (e.g. a home pose that leaves the anchors' reach) raises its
    ``ValueError``."""
    s = check_perturbation(dict(spec))
    n, d = robot.anchors.shape
    xi_a = rng.standard_normal((n, d))
    xi_b = rng.standard_normal((n, d))
    xi_k = rng.standard_normal(n)
    xi_m = rng.standard_normal()
    xi_i = rng.standard_normal()
    xi_r = rng.standard_normal(n)
    xi_f = rng.standard_normal((n, 2))
    changes: dict[str, Any] = {"name": f"{robot.name} (perturbed)"}
    changes["anchors"] = robot.anchors + s.get("anchors", 0.0) * xi_a
    if not robot.motion.is_point:
        changes["attachments"] = robot.attachments + s.get("attachments", 0.0) * xi_b
    changes["cable_stiffness"] = robot.cable_stiffness * np.exp(s.get("stiffness", 0.0) * xi_k)
    changes["mass"] = float(robot.mass * np.exp(s.get("mass", 0.0) * xi_m))
    if robot.inertia.size:
        inertia = robot.inertia * np.exp(s.get("inertia", 0.0) * xi_i)
        changes["inertia"] = float(inertia[0, 0]) if robot.motion.rot_dof == 1 else inertia
    changes["pulley_radii"] = robot.pulley_radii * np.exp(s.get("pulley_radii", 0.0) * xi_r)
    if np.any(robot.winches[:, 0] > 0.0):  # viscous (column 3) and Coulomb (column 4) friction, docs/winches.md
        winches = robot.winches.copy()
        winches[:, 3:5] *= np.exp(s.get("winch_friction", 0.0) * xi_f)
        changes["winches"] = winches
    return dataclasses.replace(robot, **changes)
