"""The controller with sagging cables (docs/sag.md, "The controller with sag"): on a robot
with massive cables it commands the unstrained lengths whose catenaries pull with its
tensions at the reference, never takes the straight-cable compiled step, and holds a static
pose on the sagging plant where the straight-cable controller cannot."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr
from cdpr import statics
from cdpr.control import FeedbackLinearizationController, MeasuredState
from cdpr.control.trajectories import LinearTrajectory
from cdpr.dynamics import gravity_term
from cdpr.robot import MOTION_PATTERNS, CableRobot
from cdpr.sim import OwnPlant, simulate


def hanging_robot(mass_per_length: float = 0.5) -> CableRobot:
    """A 20 kg point mass under four cables from the top corners of a 10 x 8 x 6 m frame
    (degree of redundancy 1: ``lp`` has a compiled step on the massless robot)."""
    return CableRobot(name="hang-sag", motion=MOTION_PATTERNS["3T"],
                      anchors=np.array([[0, 0, 6.0], [10, 0, 6], [10, 8, 6], [0, 8, 6]]), attachments=None,
                      cable_stiffness=np.full(4, 3e4), tension_min=1.0, tension_max=1e4, mass=20.0, inertia=None,
                      center_of_mass=None, gravity=np.array([0, 0, -9.81]),
                      cable_mass_per_length=mass_per_length, cable_ea=2e5)


def still(robot: CableRobot, x: np.ndarray) -> LinearTrajectory:
    return LinearTrajectory(robot.motion, np.array(x, dtype=float), np.zeros(robot.dof))


def test_sag_robot_never_takes_the_compiled_step_nor_the_fused_loop():
    x = np.array([4.0, 3.5, 2.0])
    straight, sag = hanging_robot(0.0), hanging_robot(0.5)
    assert FeedbackLinearizationController(straight, still(straight, x), 100.0, 20.0, winch_mode="length").compiled
    c = FeedbackLinearizationController(sag, still(sag, x), 100.0, 20.0, winch_mode="length")
    assert not c.compiled
    with pytest.raises(ValueError, match="no compiled step"):
        c.step_params()
    c.reset()
    assert not c.compiled
    # compiled=True (the default) runs the same step-by-step loop as compiled=False
    runs = [simulate(c, OwnPlant(sag, "length", step=1e-3), 0.05, 0.005, initial_pose=x + 0.01, compiled=flag)
            for flag in (True, False)]
    np.testing.assert_array_equal(runs[0].pose, runs[1].pose)
    np.testing.assert_array_equal(runs[0].commanded, runs[1].commanded)
    # and the fused loop refuses such a plant outright
    from cdpr.sim.runner import _simulate_compiled

    with pytest.raises(ValueError, match="sagging cables"):
        _simulate_compiled(c, OwnPlant(sag, "length", step=1e-3), 2, 0.005, None, {}, 2)


@pytest.mark.parametrize("method", ["lp", "qp"])
def test_rest_lengths_are_the_catenary_lengths_of_the_tensions_at_the_reference(method):
    """One step at the reference: the commanded rest lengths make, by statics.wrench of the
    catenaries there, the wrench the controller asked for, and each cable pulls with its
    commanded tension; the straight l - t/k would not."""
    robot = hanging_robot()
    x = np.array([4.0, 3.5, 2.0])
    c = FeedbackLinearizationController(robot, still(robot, x), 100.0, 20.0, tension_method=method,
                                        winch_mode="length")
    state = MeasuredState(x.copy(), np.zeros(3))
    cmd = c.step(0.0, state)
    w, _ = c.wrench(0.0, state)
    np.testing.assert_allclose(w, gravity_term(robot, x), rtol=1e-12)
    got = statics.cable_statics(robot, x, cmd.rest_lengths)
    assert np.abs(got.wrench - w).max() < 1e-7 * np.linalg.norm(w)
    np.testing.assert_allclose(got.tensions, cmd.tensions, rtol=1e-9)
    straight = robot.cable_lengths(x) - cmd.tensions / robot.cable_stiffness
    assert np.abs(statics.wrench(robot, x, straight) - w).max() > 1.0  # N: the sag matters here
    # the logged stiffness is the sagging robot's at those lengths
    lam = np.linalg.eigvalsh(statics.stiffness(robot, x, cmd.rest_lengths))
    assert c.log.lam_min[-1] == pytest.approx(lam[0], rel=1e-6)


def test_sag_aware_controller_holds_a_static_pose_on_the_sagging_plant():
    """cogiro_steel (8 mm steel wire rope, 0.26 kg/m) at home, length winches, qp: the
    sag-aware controller holds the pose (pose error below 1e-9 m, the plant's tensions the
    commanded ones to 1e-6 N, the plant's cable wrench gravity's to 1e-6 N); the straight
    controller (cogiro_steel_straight, the same cables without mass) on the same plant misses
    the pose by millimetres and the tensions by tens of newtons."""
    sag = cdpr.models.load("cogiro_steel")
    straight = cdpr.models.load("cogiro_steel_straight")
    x = sag.home()
    out = {}
    for robot in (sag, straight):
        c = FeedbackLinearizationController(robot, still(robot, x), 100.0, 20.0, tension_method="qp",
                                            winch_mode="length")
        plant = OwnPlant(sag, "length", step=5e-4)
        res = simulate(c, plant, 0.3, 0.005, initial_pose=x)
        assert res.completed, res.message
        pos = np.linalg.norm(res.error[1:, :3], axis=1).max()
        rot = np.linalg.norm(res.error[1:, 3:], axis=1).max()
        tension = np.abs(res.actual[1:] - res.commanded[1:]).max()
        rest = plant.held_command  # the rest lengths the winches hold now
        wrench = np.abs(statics.wrench(sag, res.pose[-1], rest) - gravity_term(sag, res.pose[-1])).max()
        out[robot.name] = (pos, rot, tension, wrench)
    pos, rot, tension, wrench = out["cogiro_steel"]
    assert pos < 1e-9 and rot < 1e-9 and tension < 1e-6 and wrench < 1e-6
    pos, rot, tension, _ = out["cogiro_steel_straight"]
    assert pos > 5e-4 and tension > 10.0


def test_torque_mode_holds_with_the_anchor_tensions():
    """Torque mode on a sagging robot: the holding torque carries the anchor tension, which
    exceeds the attachment's by the weight of the rise (T_A - T_B = w h up to the strain)."""
    robot = hanging_robot()
    x = np.array([4.0, 3.5, 2.0])
    c = FeedbackLinearizationController(robot, still(robot, x), 100.0, 20.0, tension_method="qp",
                                        winch_mode="length")
    t = cdpr.distribute_tensions(robot, x, gravity_term(robot, x), method="qp").tensions
    TA = c.anchor_tensions(x, t)
    L0 = c.sag_rest_lengths(x, t)
    rise = robot.anchors[:, 2] - x[2]
    w = robot.cable_mass_per_length * 9.81
    # h = (V L0 + W L0 / 2) / EA + (T_A - T_B) / w: the strain term is below T L0 / EA
    assert np.all(np.abs(TA - t - w * rise) <= w * L0 * (TA / 2e5) * 1.01)
    assert np.all(TA - t > 0.9 * w * rise)
