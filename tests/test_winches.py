"""Winch drivetrains and the ``torque`` winch mode (issue 21, docs/winches.md).

The winch dynamics are checked against closed forms (constant torque against viscous
friction, torque saturation, the speed limiter, the smooth Coulomb friction's creep speed)
and against the energy balance with friction off; the robot file's ``winch`` fields field by
field; the drives' tension limits in the tension methods and the workspace; a torque-mode
co-simulation of the paper's tracking case against force mode; the compiled loop against
the step-by-step one; the command line.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import cdpr
from cdpr import workspace as ws
from cdpr._model import kernel_array, robot_model
from cdpr.cases import CaseFileError, case_from_dict, load_case, run_case
from cdpr.cli import main
from cdpr.control import FeedbackLinearizationController
from cdpr.control._step_kernels import cable_rates
from cdpr.messages import Command
from cdpr.robot import RobotValidationError
from cdpr.robot_file import RobotFileError, dump_robot, load_robot, robot_from_dict, robot_to_dict
from cdpr.sim import make_plant, simulate
from cdpr.sim._plant_kernels import winch_acceleration
from cdpr.sim.disturbance import SinusoidDisturbance
from cdpr.sim.plant import OwnPlant
from cdpr.winches import (
    WINCH_FIELDS,
    coulomb_speed,
    drive_tension_max,
    friction_torque,
    length_per_count,
    motor_torque,
)
from conftest import random_pose, random_robot

WINCH = {"drum_radius": 0.025, "gear_ratio": 10.0, "inertia": 2.0e-6, "viscous": 4.0e-5, "coulomb": 0.004,
         "torque_max": 0.3, "speed_max": 628.0, "encoder_counts": 4096}


def winch_robot(**changes) -> cdpr.CableRobot:
    """The paper's robot with the same winch on every cable (``changes`` to its fields)."""
    w = {**WINCH, **changes}
    base = cdpr.models.load("paper_planar")
    return dataclasses.replace(base, winches=np.tile([w[f] for f in WINCH_FIELDS], (base.n_cables, 1)))


def slack_plant(robot: cdpr.CableRobot, omega0: float = 0.0) -> OwnPlant:
    """A torque-mode plant whose cables are slack (rest lengths 0.5 m longer than the cables)
    and stay so while the winches pay out: the winches turn against nothing but friction."""
    plant = OwnPlant(robot, "torque", 1e-4)
    plant.winch_zero_lengths = robot.cable_lengths(robot.home()) + 0.5
    plant.winch_state = (np.zeros(robot.n_cables), np.full(robot.n_cables, omega0))
    return plant


def torque_command(robot: cdpr.CableRobot, tau) -> Command:
    return Command(np.zeros(robot.n_cables), None, "torque", np.broadcast_to(np.asarray(tau, float),
                                                                             (robot.n_cables,)).copy())


# --- the robot file ----------------------------------------------------------------------

def test_model_with_winches_loads_and_round_trips():
    r = cdpr.models.load("paper_planar_winches")
    assert r.has_winches and r.winch(0) == tuple(WINCH[f] for f in WINCH_FIELDS)
    back = robot_from_dict(yaml.safe_load(dump_robot(r)), "back")
    np.testing.assert_array_equal(back.winches, r.winches)
    assert robot_to_dict(r)["cables"][2]["winch"] == WINCH
    assert not cdpr.models.load("paper_planar").has_winches


def test_length_per_count_is_the_drum_circumference_over_gear_and_counts():
    r = cdpr.models.load("paper_planar_winches")
    expected = 2 * math.pi * 0.025 / (10.0 * 4096)  # 3.835e-6 m
    np.testing.assert_allclose(length_per_count(r), expected, rtol=1e-15)
    np.testing.assert_allclose(length_per_count(r.winches), expected, rtol=1e-15)
    assert np.all(np.isnan(length_per_count(cdpr.models.load("paper_planar"))))
    # a turn of the motor is encoder_counts counts and reels in 2 pi r / G of cable
    plant = slack_plant(r)
    plant.winch_state = (np.full(4, 2 * math.pi), np.zeros(4))
    np.testing.assert_allclose(plant.winch_zero_lengths - plant.rest_lengths(), 4096 * expected, rtol=1e-12)


def _file_with_winch(tmp_path, winch, cable=1):
    data = yaml.safe_load(cdpr.models.path("paper_planar").read_text())
    data["cables"][cable]["winch"] = winch
    path = tmp_path / "winch_robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("field,value,expected", [
    ("drum_radius", -0.025, "positive"), ("drum_radius", 0.0, "positive"), ("gear_ratio", 0.0, "positive"),
    ("inertia", -2e-6, "positive"), ("viscous", -1e-5, ">= 0"), ("coulomb", -0.001, ">= 0"),
    ("torque_max", -0.3, "positive"), ("speed_max", 0.0, "positive"), ("encoder_counts", 1024.5, "whole"),
    ("encoder_counts", 0, "whole"), ("speed_max", float("nan"), "positive"), ("inertia", float("inf"), "positive"),
    ("torque_max", "big", "a number"), ("coulomb", 0.5, "below torque_max"),
])
def test_bad_winch_fields_are_refused_by_name(tmp_path, field, value, expected):
    path = _file_with_winch(tmp_path, {**WINCH, field: value})
    with pytest.raises(RobotFileError) as exc:
        load_robot(path)
    msg = str(exc.value)
    assert str(path) in msg and f"cables[1].winch.{field}" in msg and expected in msg, msg


def test_unknown_and_missing_winch_keys_are_refused(tmp_path):
    with pytest.raises(RobotFileError, match=r"cables\[1\]\.winch\.brake.*no such key"):
        load_robot(_file_with_winch(tmp_path, {**WINCH, "brake": 1.0}))
    partial = dict(WINCH)
    del partial["speed_max"]
    with pytest.raises(RobotFileError, match=r"cables\[1\]\.winch\.speed_max.*required"):
        load_robot(_file_with_winch(tmp_path, partial))
    with pytest.raises(RobotFileError, match=r"cables\[1\]\.winch'.*mapping"):
        load_robot(_file_with_winch(tmp_path, [0.025, 10]))


def test_cable_robot_names_the_winch_field():
    with pytest.raises(RobotValidationError, match=r"winches\[0\]\.drum_radius"):
        winch_robot(drum_radius=-1.0)
    with pytest.raises(RobotValidationError, match=r"'winches'.*\(4, 8\)"):
        dataclasses.replace(cdpr.models.load("paper_planar"), winches=np.ones((4, 3)))


# --- the tension limits a drive gives ------------------------------------------------------

def test_tension_max_follows_from_torque_max():
    # torque_max G / r = 0.125 * 10 / 0.025 = 50 N, below the file's 100 N
    r = winch_robot(torque_max=0.125)
    np.testing.assert_allclose(drive_tension_max(r), 50.0, rtol=1e-15)
    np.testing.assert_allclose(r.tension_max, 50.0, rtol=1e-15)
    assert np.all(winch_robot().tension_max == 100.0)  # a drive of 120 N lowers nothing
    # the tension methods: a wrench the file's limits reach and the drives' do not
    plain = cdpr.models.load("paper_planar")
    w = np.array([70.0, 0.0, 0.0])
    free, held = (cdpr.distribute_tensions(rob, rob.home(), w, method="lp") for rob in (plain, r))
    assert free.success and free.tensions.max() > 50.0
    assert not held.success and held.tensions.max() <= 50.0 + 1e-9
    lb = cdpr.lbsc(r, r.home(), np.zeros(3), 50.0)
    assert lb.success and lb.tensions.max() <= 50.0 + 1e-9
    # the workspace: the set where a 40 N load in any direction can be resisted shrinks
    X = np.array([[x, y, 0.0] for x in np.linspace(0.3, 0.7, 5) for y in np.linspace(0.3, 0.7, 5)])
    cond = [ws.WrenchFeasible(wrenches=[[40, 0, 0], [-40, 0, 0], [0, 40, 0], [0, -40, 0]])]
    fractions = [ws.evaluate(rob, X, cond).fraction("wrench-feasible") for rob in (plain, r)]
    assert fractions[0] > fractions[1], fractions


def test_a_minimum_tension_the_drive_cannot_give_is_refused():
    with pytest.raises(RobotValidationError, match=r"winches\[0\]\.torque_max.*minimum tension 1 N"):
        winch_robot(torque_max=0.001, coulomb=0.0)  # 0.4 N


def test_drives_that_cannot_hold_the_weight_are_refused(tmp_path):
    data = yaml.safe_load(cdpr.models.path("spatial_point").read_text())
    robot = load_robot(cdpr.models.path("spatial_point"))
    weight = float(robot.mass * np.linalg.norm(robot.gravity))
    for c in data["cables"]:  # 3 N a drive: the upper cables need 5.2 N each (the lower ones at their 1 N)
        c["winch"] = {**WINCH, "coulomb": 0.0, "torque_max": 3.0 * 0.025 / 10.0}
    path = tmp_path / "weak.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RobotFileError, match=r"cables\[0\]\.winch\.torque_max.*hold the platform's weight") as exc:
        load_robot(path)
    assert "weak.yaml" in str(exc.value)
    for c in data["cables"]:  # strong enough
        c["winch"] = {**WINCH, "torque_max": 2.0 * weight * 0.025 / 10.0}
    path.write_text(yaml.safe_dump(data))
    assert load_robot(path).has_winches


# --- winch dynamics against closed forms ----------------------------------------------------

def test_constant_torque_against_viscous_friction_gives_the_exponential_speed():
    J, b, tau = 2e-6, 1e-4, -0.01  # paying out: the cable stays slack; time constant J / b = 20 ms
    r = winch_robot(inertia=J, viscous=b, coulomb=0.0)
    plant = slack_plant(r)
    for k in range(1, 101):
        plant.advance(1e-3, torque_command(r, tau))
        t = k * 1e-3
        theta, omega = plant.winch_state
        np.testing.assert_allclose(omega, tau / b * (1 - np.exp(-b * t / J)), rtol=1e-8)
        np.testing.assert_allclose(theta, tau / b * (t - J / b * (1 - np.exp(-b * t / J))), rtol=1e-8)
    np.testing.assert_allclose(plant.cable_tensions(), 0.0)
    np.testing.assert_allclose(plant.state().pose, r.home(), atol=0)  # slack cables: the platform rests


def test_energy_balance_with_friction_off():
    """Kinetic energy of platform and motors plus the cables' elastic energy changes by the
    motors' work ``sum tau_i (theta_i - theta_i(0))``, to RK4's accuracy."""
    r = winch_robot(viscous=0.0, coulomb=0.0, speed_max=1e5)
    plant = OwnPlant(r, "torque", 1e-4)
    L0 = r.cable_lengths(r.home())
    plant.winch_zero_lengths = L0 - 5.0 / r.cable_stiffness  # 5 N in each cable
    tau = np.array([0.02, 0.008, 0.015, 0.004])  # unbalanced: the platform moves and turns

    def energy():
        st = plant.state()
        M = cdpr.mass_matrix(r, st.pose)
        stretch = np.maximum(r.cable_lengths(st.pose) - plant.rest_lengths(), 0.0)
        _, omega = plant.winch_state
        return (0.5 * st.twist @ M @ st.twist + 0.5 * np.sum(r.winches[:, 2] * omega ** 2)
                + 0.5 * np.sum(r.cable_stiffness * stretch ** 2))

    E0, theta0 = energy(), plant.winch_state[0]
    moved = 0.0
    for _ in range(300):
        plant.advance(1e-3, torque_command(r, tau))
        work = float(tau @ (plant.winch_state[0] - theta0))
        assert abs(energy() - E0 - work) <= 1e-7 * max(1.0, abs(work)), (energy() - E0, work)
        moved = max(moved, float(np.linalg.norm(plant.state().pose[:2] - r.home()[:2])))
    assert moved > 1e-3 and work > 0.1  # the test exercised motion and work


def test_torque_saturates_and_the_speed_limiter_holds_the_speed_limit():
    tmax, J, wmax = 0.3, 2e-6, 628.0
    r = winch_robot(viscous=0.0, coulomb=0.0)
    plant = slack_plant(r)
    for k in range(1, 4):  # 10 times the torque limit asked: the motor gives torque_max
        plant.advance(1e-3, torque_command(r, -10 * tmax))
        np.testing.assert_allclose(plant.winch_state[1], -tmax / J * k * 1e-3, rtol=1e-12)
    speeds = []
    for _ in range(500):
        plant.advance(1e-4, torque_command(r, -10 * tmax))
        speeds.append(plant.winch_state[1][0])
    assert max(abs(s) for s in speeds) <= wmax * (1 + 1e-12)
    np.testing.assert_allclose(speeds[-1], -wmax, rtol=1e-9)
    # beyond the limit (a motor driven past it), the drive brakes back to it
    plant = slack_plant(r, omega0=-1.2 * wmax)
    speeds = []
    for _ in range(60):
        plant.advance(1e-4, torque_command(r, -10 * tmax))
        speeds.append(plant.winch_state[1][0])
    assert np.all(np.diff(np.abs(speeds)) <= 0)  # braked, never below the limit
    np.testing.assert_allclose(speeds[-1], -wmax, rtol=1e-9)


def test_coulomb_friction_at_zero_speed_does_not_chatter():
    tc, wmax = 0.004, 628.0
    r = winch_robot(viscous=0.0, coulomb=tc)
    ws_ = float(coulomb_speed(wmax))
    # no torque at rest: the winch stays exactly at rest
    plant = slack_plant(r)
    plant.advance(0.01, torque_command(r, 0.0))
    assert np.all(plant.winch_state[1] == 0.0) and np.all(plant.winch_state[0] == 0.0)
    # half the friction torque: a smooth approach to the creep speed omega_s atanh(1/2), no sign flips
    plant = slack_plant(r)
    speeds = []
    for _ in range(300):
        plant.advance(1e-4, torque_command(r, -0.5 * tc))
        speeds.append(plant.winch_state[1][0])
    speeds = np.array(speeds)
    assert np.all(np.diff(speeds) <= 1e-15) and np.all(speeds < 0)  # monotone, one sign
    np.testing.assert_allclose(speeds[-1], -ws_ * np.arctanh(0.5), rtol=1e-9)
    # coasting from a speed: friction brakes it to rest without crossing zero
    plant = slack_plant(r, omega0=5.0)
    speeds = []
    for _ in range(400):
        plant.advance(1e-4, torque_command(r, 0.0))
        speeds.append(plant.winch_state[1][0])
    assert np.all(np.array(speeds) > 0) and np.all(np.diff(speeds) < 0) and speeds[-1] < 1e-2 * ws_


def test_kernel_winch_equation_is_the_documented_one():
    rng = np.random.default_rng(21)
    r = winch_robot()
    w = r.winches[0]
    for _ in range(200):
        speed = rng.uniform(-1.2, 1.2) * w[6]
        tau = rng.uniform(-2, 2) * w[5]
        T = rng.uniform(0, 150)
        ref = (motor_torque(tau, speed, w[5], w[6]) - w[0] / w[1] * T
               - friction_torque(speed, w[3], w[4], w[6])) / w[2]
        assert winch_acceleration(kernel_array(w), tau, speed, T) == pytest.approx(float(ref), rel=1e-12, abs=1e-6)


def test_torque_mode_refusals():
    plain = cdpr.models.load("paper_planar")
    with pytest.raises(ValueError, match=r"torque winch mode needs a winch on every cable.*cable 0"):
        OwnPlant(plain, "torque")
    traj = cdpr.control.LinearTrajectory(plain.motion, plain.home(), np.zeros(3))
    with pytest.raises(ValueError, match=r"needs a winch on every cable"):
        FeedbackLinearizationController(plain, traj, 100.0, 20.0, winch_mode="torque")
    with pytest.raises(ValueError, match=r"plant step 0.001 s is too long for the winch of cable 0"):
        OwnPlant(winch_robot(), "torque", 1e-3)
    with pytest.raises(ValueError, match=r"needs a winch on every cable"):
        make_plant("mujoco", plain, "torque")
    data = yaml.safe_load(cdpr.cases.case_path("tracking_torque").read_text())
    data["plant"]["step"] = 0.001
    with pytest.raises(CaseFileError, match=r"plant\.step.*too long for the winch"):
        case_from_dict(data, "t.yaml")
    data = yaml.safe_load(cdpr.cases.case_path("tracking").read_text())
    data["plant"]["winch_mode"] = "torque"
    with pytest.raises(CaseFileError, match=r"plant\.winch_mode.*paper-planar.*cable 0"):
        case_from_dict(data, "t.yaml")
    plant = OwnPlant(winch_robot(), "torque")
    with pytest.raises(ValueError, match=r"command field 'torques', cable 2"):
        plant.advance(1e-3, torque_command(winch_robot(), [0.0, 0.0, np.nan, 0.0]))


def test_own_plant_and_mujoco_agree_in_torque_mode():
    """The MuJoCo construction (a reel per cable on a slide joint, its tendon through the
    reel's site, a tendon spring with a dead band, the motor and friction from the
    passive-force callback) integrates the own plant's equations: on one recorded torque
    sequence (0.3 s of the tracking_torque case, the platform moving 4 cm) the poses agree to
    1e-12 m, the tensions to 1e-9 N and the motor speeds to 1e-9 rad/s.  With a disturbance
    MuJoCo holds it over each step (the own plant evaluates it at the RK stages): a
    first-order difference, below 5e-5 m at the 0.1 ms step."""
    case = load_case("tracking_torque")
    r = case.robot
    ctl = FeedbackLinearizationController(r, case.trajectory, case.kp, case.kd, winch_mode="torque")
    rec = OwnPlant(r, "torque", 1e-4)
    rec.reset(case.initial_pose)
    cmds = []
    for k in range(300):
        cmds.append(ctl.step(k * 1e-3, rec.state()))
        rec.advance(1e-3, cmds[-1])
    amp = np.array([0.0, 5.0, 0.0])
    for dist, tol in ((None, 1e-12), (SinusoidDisturbance(amp, 2.0, 0.0, 10.0), 5e-5)):
        plants = [make_plant(kind, r, "torque", 1e-4, dist) for kind in ("own", "mujoco")]
        for p in plants:
            p.reset(case.initial_pose)
        worst = 0.0
        for c in cmds:
            for p in plants:
                p.advance(1e-3, c)
            worst = max(worst, float(np.abs(plants[0].state().pose - plants[1].state().pose).max()))
            if dist is None:
                np.testing.assert_allclose(plants[0].cable_tensions(), plants[1].cable_tensions(), atol=1e-9)
                np.testing.assert_allclose(plants[0].winch_state[1], plants[1].winch_state[1], atol=1e-9)
        assert worst < tol, worst
        assert np.abs(plants[0].state().pose - case.initial_pose).max() > 0.03  # it moved


@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T", "3R3T"])
def test_torque_mode_plant_rhs_is_the_definition(motion):
    """The compiled right-hand side in torque mode, on seeded random robots with random
    winches: the platform's acceleration is ``cdpr.forward_dynamics`` under the pull-only
    springs at the rest lengths ``l0(0) - (r / G) theta``, the motors' acceleration the
    documented equation (:mod:`cdpr.winches`)."""
    from scipy.spatial.transform import Rotation

    from cdpr.sim import _plant_kernels as pk

    rng = np.random.default_rng(2121)
    for _ in range(3):
        base = random_robot(rng, motion)
        n = base.n_cables
        W = np.column_stack([rng.uniform(0.01, 0.05, n), rng.uniform(1, 20, n), rng.uniform(1e-6, 1e-4, n),
                             rng.uniform(0, 1e-4, n), rng.uniform(0, 0.01, n), rng.uniform(1.0, 5.0, n),
                             rng.uniform(100, 1000, n), rng.integers(100, 5000, n).astype(float)])
        r = dataclasses.replace(base, winches=W, gravity=np.zeros(base.motion.dim))
        model = robot_model(r)
        x, v = random_pose(rng, r), rng.normal(size=r.dof) * 0.3
        theta, omega = rng.normal(size=n), rng.normal(size=n) * 50
        L = r.cable_lengths(x)
        zero = L + W[:, 0] / W[:, 1] * theta - rng.uniform(-1e-3, 4e-3, n)  # some cables slack, some taut
        tau = rng.uniform(-1, 1, n) * W[:, 5] * 1.5
        if motion == "3R3T":
            q = Rotation.from_rotvec(x[3:]).as_quat()
            y = kernel_array(np.r_[x[:3], q[3], q[:3], v, theta, omega])
        else:
            y = kernel_array(np.r_[x, v, theta, omega])
        cmd = kernel_array(np.r_[tau, zero])
        wext = kernel_array(rng.normal(size=r.dof))
        dy = np.empty_like(y)
        pk.plant_rhs(model, 2, cmd, wext, y, dy, pk.plant_work(model))
        rest = zero - W[:, 0] / W[:, 1] * theta
        t = r.cable_stiffness * np.maximum(L - rest, 0.0)
        np.testing.assert_allclose(pk.state_tensions(model, 2, y, cmd), t, rtol=1e-12, atol=1e-9)
        acc = cdpr.forward_dynamics(r, x, v, r.structure_matrix(x) @ t + wext)
        off = y.shape[0] - 2 * n
        np.testing.assert_allclose(dy[off - r.dof:off], acc, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(dy[off:off + n], omega, rtol=0, atol=0)
        alpha = (motor_torque(tau, omega, W[:, 5], W[:, 6]) - W[:, 0] / W[:, 1] * t
                 - friction_torque(omega, W[:, 3], W[:, 4], W[:, 6])) / W[:, 2]
        np.testing.assert_allclose(dy[off + n:], alpha, rtol=1e-10, atol=1e-6)


# --- the controller's feed-forward -----------------------------------------------------------

@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T", "3R3T"])
def test_cable_rates_are_those_of_the_motion(motion):
    rng = np.random.default_rng(7)
    r = random_robot(rng, motion)
    model = robot_model(r)
    for _ in range(5):
        x = random_pose(rng, r)
        v, a = rng.normal(size=r.dof), rng.normal(size=r.dof)
        rate, acc = cable_rates(model, kernel_array(x), kernel_array(v), kernel_array(a), 1e-4)
        np.testing.assert_allclose(rate, r.jacobian(x) @ v, rtol=1e-6, atol=1e-8)
        if motion != "3R3T":  # along x(t) = x + v t + a t^2 / 2 in coordinates (a planar angle is one)
            h = 1e-3
            L = [r.cable_lengths(x + v * s + 0.5 * a * s * s) for s in (-h, 0.0, h)]
            np.testing.assert_allclose(acc, (L[2] - 2 * L[1] + L[0]) / h ** 2, rtol=1e-4, atol=1e-5)


# --- closed loop ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tracking_runs():
    case = load_case("tracking_torque")
    return run_case(case), run_case(case, winch_mode="force")


def test_torque_mode_tracks_close_to_force_mode(tracking_runs):
    """The paper's tracking case with winch drivetrains (tracking_torque): after the start
    (t >= 0.5 s) the platform is within 2.5 mm of the force-mode run (measured 1.2 mm), and
    the peak tracking error in the case's window is at most 3 mm (force mode 2.0 mm)."""
    torque, force = tracking_runs
    assert torque.completed and force.completed
    after = torque.time >= 0.5
    gap = np.linalg.norm(torque.pose[after, :2] - force.pose[after, :2], axis=1).max()
    assert gap < 2.5e-3, gap
    err = np.linalg.norm(torque.error[after & (torque.time <= 1.7), :2], axis=1).max()
    assert err < 3e-3, err
    assert torque.metadata["winch_mode"] == "torque"


def test_compiled_loop_equals_python_loop_in_torque_mode():
    case = load_case("tracking_torque")
    out = []
    for compiled in (True, False):
        ctrl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd, winch_mode="torque")
        assert ctrl.compiled
        plant = OwnPlant(case.robot, "torque", case.plant_step)
        res = simulate(ctrl, plant, 0.3, case.control_period, initial_pose=case.initial_pose, compiled=compiled)
        out.append((res, plant.state_vector.copy()))
    (a, ya), (b, yb) = out
    for f in ("pose", "twist", "commanded", "actual"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-9, atol=1e-9, err_msg=f)
    np.testing.assert_allclose(ya, yb, rtol=1e-9, atol=1e-9)


# --- the command line ----------------------------------------------------------------------

def test_cli_info_and_simulate_with_winches(tmp_path):
    robot_file = tmp_path / "winch_robot.yaml"
    robot_file.write_text(dump_robot(winch_robot(torque_max=0.125)))
    res = CliRunner().invoke(main, ["info", str(robot_file)])
    assert res.exit_code == 0, res.output
    assert "winches:      4 of 4 cables" in res.output and "drive tension_max 50 N" in res.output
    assert "3.835e-06 m per count" in res.output
    case = yaml.safe_load(cdpr.cases.case_path("tracking_torque").read_text())
    case["robot"] = str(robot_file)
    case_file = tmp_path / "mine.yaml"
    case_file.write_text(yaml.safe_dump(case))
    res = CliRunner().invoke(main, ["simulate", str(case_file), "--duration", "0.2", "--quiet",
                                    "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    assert "torque winches" in res.output and (tmp_path / "out" / "tracking_torque.csv").is_file()
    res = CliRunner().invoke(main, ["simulate", "tracking", "--winch-mode", "torque", "--duration", "0.1",
                                    "--quiet", "--out", str(tmp_path / "out2")])
    assert res.exit_code != 0 and "winch" in res.output


# --- the winches in the log (docs/winches.md, "In the log") ------------------------------------

@pytest.fixture(scope="module")
def limited_run():
    """tracking_torque on drives the run pushes to their limits: torque_max 0.02 N m (8 N of
    tension) and speed_max 60 rad/s (the case asks for up to 115 rad/s), inertia 5e-6 kg m^2
    (so that the 0.1 ms plant step resolves the steeper friction and limiter slopes)."""
    case = load_case("tracking_torque")
    r = winch_robot(speed_max=60.0, torque_max=0.02, inertia=5e-6)
    ctrl = FeedbackLinearizationController(r, case.trajectory, case.kp, case.kd, winch_mode="torque")
    plant = OwnPlant(r, "torque", case.plant_step)
    return r, simulate(ctrl, plant, 1.0, case.control_period, initial_pose=case.initial_pose)


def test_logged_torques_never_exceed_torque_max_and_speeds_stay_within_the_band(limited_run):
    """The applied torque is the command saturated at torque_max (the command exceeds it on
    some steps) and derated by the speed limiter; the speed goes past speed_max by at most the
    limiter's band (docs/winches.md: beyond the limit the drive brakes with up to torque_max,
    a load weaker than that cannot drive it further)."""
    from cdpr.winches import SPEED_BAND_FRACTION

    r, res = limited_run
    assert res.completed, res.message
    tmax, wmax = r.winches[0, 5], r.winches[0, 6]
    assert np.all(np.abs(res.winch_torque_applied) <= tmax * (1 + 1e-12))
    band = SPEED_BAND_FRACTION * wmax
    speed = np.abs(res.winch_speed)
    over = np.abs(res.winch_torque) > tmax
    saturated = over & (speed < wmax - band)  # below the limiter's band: the command clipped at torque_max
    assert saturated.sum() >= 20  # the saturation was exercised (measured: 35 cable-steps)
    np.testing.assert_array_equal(res.winch_torque_applied[saturated], np.sign(res.winch_torque[saturated]) * tmax)
    assert speed.max() <= wmax + band, speed.max()
    assert speed.max() > wmax - band  # the limiter was reached
    free = (speed < wmax - band) & ~over  # far from the limits the drive gives the command
    np.testing.assert_array_equal(res.winch_torque_applied[free], res.winch_torque[free])
    derated = (speed > wmax - band) & (np.sign(res.winch_speed) == np.sign(res.winch_torque))
    assert np.any(np.abs(res.winch_torque_applied[derated]) < np.abs(res.winch_torque[derated]))


def test_the_logged_winch_state_is_the_plants(limited_run):
    """Against the plant's definitions: the actual tensions of every step follow from the logged
    motor angles (rest length ``l(x0) - t_min / k - (r / G) theta``, pull-only spring), and the
    angle's increments are the integral of the logged speed (trapezoid, 1 ms steps)."""
    r, res = limited_run
    w = r.winches
    zero = r.cable_lengths(res.pose[0]) - r.tension_min / r.cable_stiffness
    rest = zero[None, :] - (w[:, 0] / w[:, 1])[None, :] * res.winch_angle
    t = r.cable_stiffness * np.maximum(r.cable_lengths(res.pose) - rest, 0.0)
    np.testing.assert_allclose(res.actual, t, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(res.winch_angle[0], 0.0)
    dt = np.diff(res.time)[:, None]
    trapezoid = 0.5 * dt * (res.winch_speed[1:] + res.winch_speed[:-1])
    scale = np.abs(np.diff(res.winch_angle, axis=0)).max()
    assert np.abs(np.diff(res.winch_angle, axis=0) - trapezoid).max() < 0.05 * scale


def test_both_plants_and_both_loops_log_the_winches_alike():
    """The compiled loop, the step-by-step loop and MuJoCo (step by step) give the same winch log
    on 0.2 s of tracking_torque (the loops bit for bit where the compiled and the Python loop run
    the same kernels, MuJoCo to its agreement with the own plant)."""
    case = load_case("tracking_torque")
    runs = []
    for kind, compiled in (("own", True), ("own", False), ("mujoco", False)):
        ctrl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd, winch_mode="torque")
        plant = make_plant(kind, case.robot, "torque", case.plant_step)
        runs.append(simulate(ctrl, plant, 0.2, case.control_period, initial_pose=case.initial_pose,
                             compiled=compiled))
    fields = ("winch_angle", "winch_speed", "winch_torque", "winch_torque_applied")
    for f in fields:
        np.testing.assert_allclose(getattr(runs[0], f), getattr(runs[1], f), rtol=1e-9, atol=1e-9, err_msg=f)
        np.testing.assert_allclose(getattr(runs[0], f), getattr(runs[2], f), rtol=0, atol=1e-6, err_msg=f)
    assert np.abs(runs[2].winch_speed).max() > 10.0  # the motors turned


def test_plot_winches_draws_the_drives_and_refuses_a_run_without_them(limited_run, tmp_path):
    import matplotlib.pyplot as plt

    from cdpr.plotting import save_png

    r, res = limited_run
    fig = res.plot_winches(title="limited drives")
    assert len(fig.axes) == 3  # r.winches are known: torques, speeds, cable paid out
    assert any("torque_max 0.02" in t.get_text() for t in fig.axes[0].get_legend().get_texts())
    save_png(fig, tmp_path / "w.png")
    assert (tmp_path / "w.png").stat().st_size > 10_000
    bare = dataclasses.replace(res, robot=None, plant_robot=None)
    fig = bare.plot_winches()
    assert len(fig.axes) == 2  # without the drivetrains: no limits, no cable paid out
    plt.close(fig)
    with pytest.raises(ValueError, match="no winch log"):
        dataclasses.replace(res, winch_angle=None).plot_winches()


# --- MuJoCo torque winches over pulleys (docs/winches.md, "Over pulleys") -----------------------

def _pulley_winch_robot(model: str) -> cdpr.CableRobot:
    base = cdpr.models.load(model)
    w = dict(WINCH)
    if model.startswith("ipanema"):  # drives for its 10 kg platform: 3 N m, 1200 N of tension
        w.update(torque_max=3.0, inertia=2.0e-5)
    return dataclasses.replace(base, winches=np.tile([w[f] for f in WINCH_FIELDS], (base.n_cables, 1)))


@pytest.mark.parametrize("case_name,model,tols", [
    ("pulleys_tracking_pulleys", "paper_planar_pulleys", (1e-12, 1e-9, 1e-9)),
    ("pulleys_spatial_pulleys", "ipanema2_pulleys", (5e-6, 0.05, 0.05)),
], ids=["planar", "spatial"])
def test_mujoco_torque_winches_over_pulleys_agree_with_the_own_plant(case_name, model, tols):
    """The reel's segment runs back along the swivel axis from the tendon's upstream site (collinear
    with the cable's arrival): the tendon's length is the cable's plus ``d0 + q``, so MuJoCo's
    cable lengths and rest lengths are the own plant's; on one recorded torque sequence (0.3 s of
    the pulley study's motion, the platform moving 5-8 cm) the plants agree: planar pulleys (a
    fixed wheel) to rounding (measured 1.5e-15 m, 3.4e-12 N, 5.6e-12 rad/s); spatial ones as in
    length mode (the swivels' and guides' own dynamics, docs/pulleys.md: measured 1.1e-6 m,
    0.014 N, 7.8e-3 rad/s, a sequence over which cables go slack and taut again)."""
    case = load_case(case_name)
    r = _pulley_winch_robot(model)
    mj = make_plant("mujoco", r, "torque", 1e-4)
    rng = np.random.default_rng(11)
    for _ in range(5):  # the reels' segment adds d0 + q exactly, over every pulley
        x = case.initial_pose + rng.normal(size=r.dof) * np.r_[[0.02] * r.motion.dim, [0.01] * (r.dof - r.motion.dim)]
        mj.reset(x)
        np.testing.assert_allclose(mj._reels.cable_lengths(mj.data), r.cable_lengths(x), rtol=0, atol=1e-9)
        np.testing.assert_allclose(mj.rest_lengths(), r.cable_lengths(x) - r.tension_min / r.cable_stiffness,
                                   rtol=0, atol=1e-9)
    ctl = FeedbackLinearizationController(r, case.trajectory, case.kp, case.kd, tension_method=case.tension_method,
                                          tension_options=case.tension_options, winch_mode="torque")
    rec = OwnPlant(r, "torque", 1e-4)
    rec.reset(case.initial_pose)
    cmds = []
    for k in range(300):
        cmds.append(ctl.step(k * 1e-3, rec.state()))
        rec.advance(1e-3, cmds[-1])
    plants = [make_plant(kind, r, "torque", 1e-4) for kind in ("own", "mujoco")]
    for p in plants:
        p.reset(case.initial_pose)
    worst = np.zeros(4)
    for c in cmds:
        for p in plants:
            p.advance(1e-3, c)
        a, b = plants
        worst = np.maximum(worst, [np.abs(a.state().pose - b.state().pose).max(),
                                   np.abs(a.cable_tensions() - b.cable_tensions()).max(),
                                   np.abs(a.winch_state[1] - b.winch_state[1]).max(),
                                   np.abs(a.rest_lengths() - b.rest_lengths()).max()])
    assert worst[0] < tols[0] and worst[1] < tols[1] and worst[2] < tols[2], worst
    assert worst[3] < max(tols[0], 1e-9) * 10, worst
    assert np.abs(plants[0].state().pose - case.initial_pose).max() > 0.04  # it moved


def test_the_winch_log_across_a_cable_event():
    """The compiled loop runs up to a winch lock, the step-by-step loop after it: one log; the
    locked winch's applied torque is the torque it kept (0 N m commanded by the controller for
    a broken cable's winch is what the plant applies too)."""
    from cdpr.sim import CableEvent
    from cdpr.winches import motor_torque

    case = load_case("tracking_torque")
    ctrl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd, winch_mode="torque")
    plant = OwnPlant(case.robot, "torque", case.plant_step)
    res = simulate(ctrl, plant, 0.2, case.control_period, initial_pose=case.initial_pose,
                   events=[CableEvent(0.1, 1, "winch_lock", 0.005)])
    assert res.has_winch_log and res.winch_angle.shape == (200, 4)
    k = 100  # the lock's step: from here the plant holds cable 1's torque of step 99
    kept = res.winch_torque[k - 1, 1]
    w = case.robot.winches
    np.testing.assert_allclose(res.winch_torque_applied[k:, 1],
                               motor_torque(kept, res.winch_speed[k:, 1], w[1, 5], w[1, 6]), rtol=0, atol=1e-15)
    # until the controller is told (5 ms later) it commands another torque than the one applied; then the kept one
    assert np.abs(res.winch_torque[k:k + 5, 1] - kept).max() > 0
    np.testing.assert_array_equal(res.winch_torque[k + 5:, 1], kept)
    others = [0, 2, 3]
    np.testing.assert_allclose(res.winch_torque_applied[:, others],
                               motor_torque(res.winch_torque[:, others], res.winch_speed[:, others], w[0, 5], w[0, 6]),
                               rtol=0, atol=1e-15)
