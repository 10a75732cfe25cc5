"""Seeded perturbations of a robot (issue 21): reproducible per (seed, sample), the spread
they were asked for, nothing changed that was not named, bad specs refused by field."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr
from cdpr.perturbation import check_perturbation, perturb_robot, sample_rng
from conftest import random_robot, with_pulleys


def test_same_seed_and_sample_give_the_same_robot():
    robot = cdpr.models.load("ipanema2")
    spec = {"anchors": 0.005, "stiffness": 0.1, "mass": 0.1, "inertia": 0.1}
    a = perturb_robot(robot, spec, sample_rng(7, 3))
    b = perturb_robot(robot, spec, sample_rng(7, 3))
    c = perturb_robot(robot, spec, sample_rng(7, 4))
    np.testing.assert_array_equal(a.anchors, b.anchors)
    np.testing.assert_array_equal(a.cable_stiffness, b.cable_stiffness)
    assert a.mass == b.mass and not np.array_equal(a.anchors, c.anchors)
    assert a.name == f"{robot.name} (perturbed)"


def test_the_spread_is_the_one_asked_for():
    """Over 2000 draws: anchor errors with the standard deviation given, log-factors of the
    stiffness with theirs, to the sampling error (5 %)."""
    robot = cdpr.models.load("paper_planar")
    spec = {"anchors": 0.005, "stiffness": 0.1, "mass": 0.2}
    draws = [perturb_robot(robot, spec, sample_rng(1, k)) for k in range(2000)]
    da = np.array([r.anchors - robot.anchors for r in draws])
    lk = np.log(np.array([r.cable_stiffness / robot.cable_stiffness for r in draws]))
    lm = np.log(np.array([r.mass / robot.mass for r in draws]))
    assert np.std(da) == pytest.approx(0.005, rel=0.05) and abs(np.mean(da)) < 3e-4
    assert np.std(lk) == pytest.approx(0.1, rel=0.05)
    assert np.std(lm) == pytest.approx(0.2, rel=0.05)
    # not named, not changed
    for r in draws[:20]:
        np.testing.assert_array_equal(r.attachments, robot.attachments)
        np.testing.assert_array_equal(r.inertia, robot.inertia)


def test_adding_a_perturbation_leaves_the_others_draws_alone():
    robot = cdpr.models.load("ipanema2")
    a = perturb_robot(robot, {"anchors": 0.01}, sample_rng(5, 0))
    b = perturb_robot(robot, {"anchors": 0.01, "mass": 0.1}, sample_rng(5, 0))
    np.testing.assert_array_equal(a.anchors, b.anchors)
    assert a.mass == robot.mass and b.mass != robot.mass


def test_winch_friction_is_perturbed_alone():
    """winch_friction: the viscous and Coulomb friction of each winch by log-normal factors of
    the standard deviation given (500 draws, 8 factors each); the rest of the drivetrain and the
    other draws unchanged; a robot without winches keeps its zero rows."""
    robot = cdpr.models.load("paper_planar_winches")
    draws = [perturb_robot(robot, {"winch_friction": 0.2, "mass": 0.1}, sample_rng(2, k)) for k in range(500)]
    logs = np.log(np.array([r.winches[:, 3:5] / robot.winches[:, 3:5] for r in draws]))
    assert np.std(logs) == pytest.approx(0.2, rel=0.05) and abs(np.mean(logs)) < 0.02
    for r in draws[:10]:
        np.testing.assert_array_equal(np.delete(r.winches, [3, 4], axis=1), np.delete(robot.winches, [3, 4], axis=1))
    alone = perturb_robot(robot, {"mass": 0.1}, sample_rng(2, 0))
    assert alone.mass == draws[0].mass
    np.testing.assert_array_equal(alone.winches, robot.winches)
    plain = perturb_robot(cdpr.models.load("paper_planar"), {"winch_friction": 0.2}, sample_rng(2, 0))
    assert not np.any(plain.winches)


@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T", "3R3T"])
def test_every_motion_pattern_and_pulleys(motion):
    rng = np.random.default_rng(3)
    robot = with_pulleys(rng, random_robot(rng, motion))
    spec = {"anchors": 0.002, "attachments": 0.001, "stiffness": 0.05, "mass": 0.05, "inertia": 0.05,
            "pulley_radii": 0.1}
    r = perturb_robot(robot, spec, sample_rng(0, 0))
    assert r.motion == robot.motion
    np.testing.assert_array_equal(r.pulley_radii == 0, robot.pulley_radii == 0)  # point anchors stay points
    if robot.motion.is_point:
        np.testing.assert_array_equal(r.attachments, 0.0)
    if robot.motion.rot_dof == 3:
        np.testing.assert_allclose(r.inertia, r.inertia.T)
        assert np.linalg.eigvalsh(r.inertia).min() > 0


@pytest.mark.parametrize("spec,match", [
    ({"anchor": 0.01}, r"field 'plant.perturb.anchor': expected no such perturbation"),
    ({"anchors": -0.01}, r"field 'plant.perturb.anchors': expected a number >= 0"),
    ({"mass": True}, r"field 'plant.perturb.mass'"),
    ({"stiffness": float("nan")}, r"field 'plant.perturb.stiffness'"),
    ([0.01], r"field 'plant.perturb': expected a mapping"),
])
def test_bad_perturbations_refused_by_field(spec, match):
    with pytest.raises(ValueError, match=match):
        check_perturbation(spec)
