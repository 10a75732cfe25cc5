"""Forward statics (cdpr.statics.resting_pose): the pose at which given unstrained lengths hold
the platform at rest, for straight and sagging cables. Checked against the definition (the
wrench of the lengths balances the load there: statics.wrench), a round trip through the
tension distribution's lengths, SciPy's generic root finder, and the stability's sign against
the potential energy's finite differences."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import root

import cdpr
from cdpr import statics
from cdpr.dynamics import gravity_term
from cdpr.robot import perturb_pose, pose_arrays, pose_coordinates
from conftest import random_pose, random_robot


def array_form(robot, pose) -> np.ndarray:
    return pose_coordinates(robot.motion, *pose_arrays(robot.motion, pose)[:2])[0]


def sagging(robot):
    g = float(np.linalg.norm(robot.gravity))
    return dataclasses.replace(robot, name=robot.name + "-sag", cable_mass_per_length=np.full(robot.n_cables, 1.0 / g),
                               cable_ea=np.full(robot.n_cables, 5e4))


def restoring_stiffness_min(robot, x, L0, h=1e-6) -> float:
    """lambda_min of sym(-dF/dX), F = wrench(X, L0) - g(X), by central differences."""
    m = robot.dof
    K = np.empty((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        xp, xm = perturb_pose(robot.motion, x, e), perturb_pose(robot.motion, x, -e)
        K[:, j] = -((statics.wrench(robot, xp, L0) - gravity_term(robot, xp))
                    - (statics.wrench(robot, xm, L0) - gravity_term(robot, xm))) / (2 * h)
    return float(np.linalg.eigvalsh(0.5 * (K + K.T))[0])


def holding_lengths(robot, x):
    res = cdpr.distribute_tensions(robot, x, gravity_term(robot, x), method="qp")
    assert res.success, res.message
    return res.tensions, (res.unstrained_lengths if robot.has_sag
                          else robot.cable_lengths(x) - res.tensions / robot.cable_stiffness)


@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T", "3R3T"])
@pytest.mark.parametrize("sag", [False, True])
def test_the_lengths_of_a_holding_tension_set_rest_the_platform_where_they_were_taken(motion, sag):
    """Lengths of the qp tensions that hold the weight at random poses of random robots (the
    first 5 seeds whose pose can be held; at most 60 tried): from a start 5 mm (and 0.005 rad)
    away the solver returns to that pose, where the wrench of the lengths balances the load by
    the definition (statics.wrench), and the cables pull with the qp tensions. (Poses where
    that equilibrium is unstable are passed over.)"""
    done = 0
    for seed in range(60):
        rng = np.random.default_rng(1000 * seed + len(motion))
        robot = random_robot(rng, motion)
        if sag:
            robot = sagging(robot)
        x = array_form(robot, random_pose(rng, robot))
        res = cdpr.distribute_tensions(robot, x, gravity_term(robot, x), method="qp")
        if not res.success:
            continue
        t, L0 = holding_lengths(robot, x)
        if restoring_stiffness_min(robot, x, L0) <= 0.0:
            continue  # an unstable equilibrium: no platform rests there (Newton finds it only from close by)
        start = array_form(robot, perturb_pose(robot.motion, x, rng.uniform(-0.005, 0.005, robot.dof)))
        rest = statics.resting_pose(robot, L0, start)
        assert rest.success, (seed, rest.message)
        np.testing.assert_allclose(rest.pose, x, atol=1e-7)
        residual = statics.wrench(robot, rest.pose, L0) - gravity_term(robot, rest.pose)
        assert np.linalg.norm(residual) <= 1e-9 * max(1.0, np.linalg.norm(gravity_term(robot, x)))
        np.testing.assert_allclose(rest.tensions, t, rtol=1e-6, atol=1e-6)
        assert rest.stable == (rest.min_eigenvalue > 0)
        done += 1
        if done == 5:
            break
    assert done == 5, f"only {done} holdable random poses in 60 seeds"


def test_against_another_root_finder_on_cogiro_steel_with_an_external_push():
    """CoGiRo with steel cables holding lengths for home, pushed sideways by 200 N: the resting
    pose equals the one SciPy's Levenberg-Marquardt finds on the same residual, the platform
    moved along the push."""
    robot = cdpr.models.load("cogiro_steel")
    x0 = robot.home()
    _, L0 = holding_lengths(robot, x0)
    push = np.array([200.0, 0, 0, 0, 0, 0])
    rest = statics.resting_pose(robot, L0, x0, external_wrench=push)
    assert rest.success and rest.stable, rest.message

    def F(x):
        return statics.wrench(robot, x, L0) + push - gravity_term(robot, x)

    ref = root(F, x0, method="lm", tol=1e-13)  # Levenberg-Marquardt: another method than the solver's
    assert ref.success
    np.testing.assert_allclose(rest.pose, ref.x, atol=1e-8)
    assert rest.pose[0] - x0[0] > 1e-4  # it gave way along the push
    # the sag makes it softer: the straight robot of the same cables moves less under the push
    straight = dataclasses.replace(robot, cable_mass_per_length=None, cable_ea=None)
    _, L0s = holding_lengths(straight, x0)
    moved = statics.resting_pose(straight, L0s, x0, external_wrench=push).pose[0] - x0[0]
    assert 0 < moved < rest.pose[0] - x0[0]


def test_stability_is_the_potential_energys_curvature():
    """A point mass hung from two cables below their anchors rests stably; the report's
    stiffness is -dF/dX (central differences of the residual)."""
    robot = cdpr.models.load("planar_point")
    x = robot.home()
    _, L0 = holding_lengths(robot, x)
    rest = statics.resting_pose(robot, L0, x)
    assert rest.success and rest.stable
    h = 1e-6
    m = robot.dof
    K = np.empty((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = h
        Fp = statics.wrench(robot, rest.pose + e, L0) - gravity_term(robot, rest.pose + e)
        Fm = statics.wrench(robot, rest.pose - e, L0) - gravity_term(robot, rest.pose - e)
        K[:, j] = -(Fp - Fm) / (2 * h)
    np.testing.assert_allclose(rest.stiffness, K, rtol=1e-5, atol=1e-6 * np.abs(K).max())


def test_lengths_too_long_to_hold_the_platform_are_a_result_not_an_exception():
    robot = cdpr.models.load("cogiro")  # suspended: slack cables let it fall
    x = robot.home()
    rest = statics.resting_pose(robot, robot.cable_lengths(x) + 5.0, x, max_iterations=20)
    assert not rest.success and rest.status == cdpr.Status.SOLVER_ERROR
    assert "no equilibrium found" in rest.message and "slack" in rest.message


@pytest.mark.parametrize("lengths, match", [([1.0, 1.0], "expected 4 positive finite lengths"),
                                            ([1.0, np.nan, 1.0, 1.0], "positive finite"),
                                            ([1.0, -1.0, 1.0, 1.0], "positive finite"),
                                            ("abc", "expected 4")])
def test_bad_lengths_are_named(lengths, match):
    with pytest.raises(ValueError, match=match):
        statics.resting_pose(cdpr.models.load("paper_planar"), lengths)


def test_bad_arguments_are_named():
    robot = cdpr.models.load("paper_planar")
    L0 = robot.cable_lengths(robot.home())
    with pytest.raises(ValueError, match="external_wrench"):
        statics.resting_pose(robot, L0, external_wrench=[1.0, 2.0])
    with pytest.raises(ValueError, match="max_iterations"):
        statics.resting_pose(robot, L0, max_iterations=0)
    with pytest.raises(ValueError, match="robot"):
        statics.resting_pose("paper_planar", L0)  # type: ignore[arg-type]
