"""Both plants refuse commands they cannot carry out, and MuJoCo's warnings are the plant's
(issue 19 item 2); the MuJoCo plant's one-call period with a disturbance (issue 18 item 22)."""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
import pytest

import cdpr
from cdpr.messages import Command
from cdpr.sim import PlantDiverged, SinusoidDisturbance, make_plant
from cdpr.sim._plant_kernels import com_wrench
from conftest import random_pose, random_robot

PLANTS = ["own", "mujoco"]


def _plant(kind: str, mode: str):
    robot = cdpr.models.load("paper_planar")  # limits [1, 100] N on every cable
    plant = make_plant(kind, robot, mode, 1e-4)
    plant.reset(np.array([0.5, 0.5, 0.0]))
    return robot, plant


def _good(robot, mode):
    x = np.array([0.5, 0.5, 0.0])
    t = np.full(robot.n_cables, 20.0)
    rest = robot.cable_lengths(x) - t / robot.cable_stiffness if mode == "length" else None
    return t, rest


BAD_TENSIONS = [("nan", math.nan, "not a finite number"), ("inf", math.inf, "not a finite number"),
                ("-inf", -math.inf, "not a finite number"), ("1e300", 1e300, "outside the cable's limits"),
                ("5000", 5000.0, "outside the cable's limits"), ("negative", -1.0, "outside the cable's limits"),
                ("below the minimum", 0.5, "outside the cable's limits")]


@pytest.mark.parametrize("kind", PLANTS)
@pytest.mark.parametrize("label,value,why", BAD_TENSIONS, ids=[b[0] for b in BAD_TENSIONS])
def test_force_mode_refuses_a_bad_tension_by_field_and_cable(kind, label, value, why):
    robot, plant = _plant(kind, "force")
    t, _ = _good(robot, "force")
    plant.advance(1e-3, Command(t, None, "force"))
    before = plant.state(), plant.time
    t[2] = value
    with pytest.raises(ValueError, match=rf"command field 'tensions', cable 2: .*{why}"):
        plant.advance(1e-3, Command(t, None, "force"))
    after = plant.state()
    assert plant.time == before[1]  # nothing was applied
    np.testing.assert_array_equal(after.pose, before[0].pose)
    np.testing.assert_array_equal(after.twist, before[0].twist)


@pytest.mark.parametrize("kind", PLANTS)
def test_force_mode_takes_the_limits_and_zero(kind):
    robot, plant = _plant(kind, "force")
    for t in ([0.0, 1.0, 100.0, 50.0], [1.0 - 1e-10, 100.0 + 1e-8, 0.0, 0.0]):  # 1e-9 of the limit tolerated
        plant.advance(1e-3, Command(np.array(t), None, "force"))
    assert plant.time == pytest.approx(2e-3)


BAD_RESTS = [("nan", math.nan, "not a finite number"), ("-inf", -math.inf, "not a finite number"),
             ("inf", math.inf, "not a finite number"), ("negative", -1.0, "not a rest length this cable can have"),
             ("zero", 0.0, "not a rest length this cable can have"),
             ("beyond the longest cable", 1e6, "not a rest length this cable can have")]


@pytest.mark.parametrize("kind", PLANTS)
@pytest.mark.parametrize("label,value,why", BAD_RESTS, ids=[b[0] for b in BAD_RESTS])
def test_length_mode_refuses_a_bad_rest_length_by_field_and_cable(kind, label, value, why):
    robot, plant = _plant(kind, "length")
    t, rest = _good(robot, "length")
    plant.advance(1e-3, Command(t, rest, "length"))
    before = plant.state(), plant.time
    rest[1] = value
    with pytest.raises(ValueError, match=rf"command field 'rest_lengths', cable 1: .*{why}"):
        plant.advance(1e-3, Command(t, rest, "length"))
    assert plant.time == before[1]
    np.testing.assert_array_equal(plant.state().pose, before[0].pose)


@pytest.mark.parametrize("kind", PLANTS)
def test_length_mode_refuses_non_finite_tensions_and_wrong_shapes(kind):
    robot, plant = _plant(kind, "length")
    t, rest = _good(robot, "length")
    bad = t.copy()
    bad[3] = math.nan
    with pytest.raises(ValueError, match="command field 'tensions', cable 3: nan is not a finite number"):
        plant.advance(1e-3, Command(bad, rest, "length"))
    with pytest.raises(ValueError, match=r"command field 'rest_lengths': expected 4 numbers .*shape \(3,\)"):
        plant.advance(1e-3, Command(t, rest[:3], "length"))
    with pytest.raises(ValueError, match="command field 'tensions': expected 4 numbers"):
        plant.advance(1e-3, Command(np.array(["a", "b", "c", "d"]), rest, "length"))
    # the longest rest length a cable can have is accepted (the cable is slack)
    long = rest.copy()
    long[0] = plant.max_cable_length
    plant.advance(1e-3, Command(t, long, "length"))


@pytest.mark.parametrize("kind", PLANTS)
@pytest.mark.parametrize("mode", ["force", "length"])
def test_a_failed_cables_value_is_not_checked(kind, mode):
    """The plant replaces a broken cable's value (slack), so a controller that knows of the
    break may send anything there (the controller sends inf rest lengths for it)."""
    robot, plant = _plant(kind, mode)
    t, rest = _good(robot, mode)
    plant.fail_cable(0, "cable_break")
    (rest if mode == "length" else t)[0] = math.inf
    plant.advance(1e-3, Command(t, rest, mode))
    assert plant.cable_tensions()[0] == 0.0
    (rest if mode == "length" else t)[1] = math.nan  # an intact cable is still checked
    with pytest.raises(ValueError, match="cable 1"):
        plant.advance(1e-3, Command(t, rest, mode))


def test_mujoco_warning_is_reported_and_no_log_file_is_written(tmp_path, monkeypatch):
    """A velocity MuJoCo calls bad (it then resets its state to the model's origin, silently):
    the plant says so by name, and MuJoCo writes no MUJOCO_LOG.TXT in the working directory."""
    monkeypatch.chdir(tmp_path)
    robot, plant = _plant("mujoco", "force")
    t, _ = _good(robot, "force")
    plant.reset(np.array([0.5, 0.5, 0.0]), twist=np.array([1e11, 0.0, 0.0]))
    with pytest.raises(PlantDiverged, match=r"MuJoCo warned mjWARN_BADQVEL .*QVEL"):
        plant.advance(1e-3, Command(t, None, "force"))
    assert plant.warnings.get("mjWARN_BADQVEL", 0) >= 1
    assert any("QVEL" in m for m in cdpr.sim.mujoco_plant.mujoco_messages())
    assert not os.path.exists(tmp_path / "MUJOCO_LOG.TXT")
    plant.reset(np.array([0.5, 0.5, 0.0]))  # a reset starts the counts again
    assert plant.warnings == {}
    plant.advance(1e-3, Command(t, None, "force"))


@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T"])
def test_mujoco_period_with_a_disturbance_is_one_call_of_the_step_by_step_forces(motion):
    """Issue 18 item 22: a period with a disturbance is one MuJoCo call (rollout) with the
    disturbance as generalised forces held over each step; it moves the platform exactly as
    stepping MuJoCo here once per step with those forces does, on seeded robots."""
    rng = np.random.default_rng(22)
    robot = random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof + 2)
    x0 = random_pose(rng, robot)
    dist = SinusoidDisturbance(rng.normal(size=robot.dof) * 3.0, 3.0, 0.0, 10.0)
    plant = make_plant("mujoco", robot, "force", 1e-4, dist)
    ref = make_plant("mujoco", robot, "force", 1e-4)  # stepped here, one Python call per step
    plant.reset(x0)
    ref.reset(x0)
    t = np.full(robot.n_cables, 10.0)
    for k in range(50):
        plant.advance(1e-3, Command(t, None, "force"))
        ref.data.ctrl[:] = t
        for s in range(10):
            ref.data.qfrc_applied[:] = dist(k * 1e-3 + s * 1e-4)
            mujoco.mj_step(ref.model, ref.data)
    moved = np.abs(plant.state().pose - x0).max()
    assert moved > 1e-3
    np.testing.assert_allclose(plant.state().pose, ref.data.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.state().twist, ref.data.qvel, rtol=0, atol=1e-12)
    assert plant.time == pytest.approx(0.05) and plant.data.time == pytest.approx(0.05)


@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T"])
def test_the_generalised_force_of_a_wrench_about_the_reference_point_is_the_wrench(motion):
    """Why the disturbance can be MuJoCo's ``qfrc_applied`` as it is: for planar and point
    robots the joints are the pose coordinates, so the generalised force MuJoCo computes
    (``mj_applyFT``) of a force F at the centre of mass with the moment ``tau_p - r_c x F``
    (what the plant applied through ``xfrc_applied`` before) is ``(F, tau_p)``, at any pose."""
    rng = np.random.default_rng(23)
    for _ in range(5):
        robot = random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof + 1)
        plant = make_plant("mujoco", robot, "force", 1e-4)
        plant.reset(random_pose(rng, robot))
        rm = cdpr._model.robot_model(robot)
        body = plant.model.body("platform").id
        w = rng.normal(size=robot.dof) * 5.0
        ft = com_wrench(rm.motion, rm.idx, rm.com, plant.data.qpos, w)  # (F, tau_c) at the COM
        qfrc = np.zeros(plant.model.nv)
        mujoco.mj_applyFT(plant.model, plant.data, ft[:3].copy(), ft[3:].copy(), plant.data.xipos[body].copy(),
                          body, qfrc)
        np.testing.assert_allclose(qfrc, w, rtol=1e-12, atol=1e-12)


def test_mujoco_disturbance_evaluated_ahead_follows_resets_and_replacements():
    """The MuJoCo plant evaluates its disturbance for many periods at once: a reset to
    another time, or another disturbance object, is seen at once (compared with fresh
    plants that start there)."""
    robot = cdpr.models.load("paper_planar")
    x0 = np.array([0.5, 0.5, 0.0])
    t = np.full(4, 20.0)
    cmd = Command(t, None, "force")
    first = SinusoidDisturbance(np.array([0.0, 5.0, 0.0]), 2.0, 0.0, 10.0)
    second = SinusoidDisturbance(np.array([3.0, 0.0, 0.1]), 5.0, 0.0, 10.0)

    def run(plant, time, periods):
        plant.reset(x0, time=time)
        for _ in range(periods):
            plant.advance(1e-3, cmd)
        return plant.state().pose

    plant = make_plant("mujoco", robot, "force", 1e-4, first)
    run(plant, 0.0, 30)
    for time, dist in [(0.37, first), (0.0, first), (0.2, second)]:
        plant.disturbance = dist
        fresh = make_plant("mujoco", robot, "force", 1e-4, dist)
        np.testing.assert_array_equal(run(plant, time, 20), run(fresh, time, 20))
    assert np.abs(run(plant, 0.2, 20) - run(make_plant("mujoco", robot, "force", 1e-4, first), 0.2, 20)).max() > 1e-6
