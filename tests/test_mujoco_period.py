"""The MuJoCo plant's short cuts per control period (issue 18 item 22) give what the long way
gives: the plain command check takes exactly the commands the full check takes and returns the
same values; the disturbance block found by its next period is the one a search finds."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import cdpr
from cdpr.messages import Command, MeasuredState
from cdpr.sim import PlantDiverged, SinusoidDisturbance, make_plant
from cdpr.sim.plant import Plant
from cdpr.winches import coulomb_speed, motor_torque
from conftest import random_pose, random_robot

POSE = np.array([0.5, 0.5, 0.0])


def _outcome(check, command):
    """("ok", values) or ("refused", message) of one command check."""
    try:
        return "ok", np.array(check(command), dtype=float)
    except ValueError as exc:
        return "refused", str(exc)


def _commands(rng, robot, mode, plant):
    """Commands of every kind: plain and valid, at and near the bounds, non-finite, out of range,
    of other types, shapes and layouts."""
    n = robot.n_cables
    lengths = robot.cable_lengths(POSE)
    out = []
    specials = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e-320, 1e300, robot.tension_min[0],
                robot.tension_max[0], robot.tension_max[0] * (1 + 1e-12), robot.tension_min[0] * (1 - 1e-12),
                plant.max_cable_length, plant.max_cable_length * (1 + 1e-15), 5e-324]
    for _ in range(300):
        t = rng.uniform(robot.tension_min, robot.tension_max)
        rest = lengths - t / robot.cable_stiffness
        which = rng.integers(6)
        if which == 1:
            t[rng.integers(n)] = specials[rng.integers(len(specials))]
        elif which == 2:
            rest[rng.integers(n)] = specials[rng.integers(len(specials))]
        elif which == 3:  # other types and layouts
            kind = rng.integers(4)
            if kind == 0:
                t = t.tolist()
            elif kind == 1:
                rest = rest.astype(np.float32)
            elif kind == 2:
                rest = np.repeat(rest, 2)[::2]  # not contiguous
            else:
                t = t[:-1]
        elif which == 4:
            t = np.round(t).astype(np.int64)
        out.append(Command(t, rest if mode == "length" else None, mode))
    out.append(Command(np.zeros(n), None if mode == "force" else lengths, mode))
    return out


@pytest.mark.parametrize("mode", ["force", "length"])
def test_plain_command_check_agrees_with_the_full_check(mode):
    robot = cdpr.models.load("paper_planar")
    plant = make_plant("mujoco", robot, mode, 1e-4)
    plant.reset(POSE)
    rng = np.random.default_rng(22)
    taken = 0
    for command in _commands(rng, robot, mode, plant):
        short = _outcome(plant._command_values, command)
        full = _outcome(lambda c: Plant._check_mode(plant, c), command)
        assert short[0] == full[0], (command, short, full)
        if short[0] == "ok":
            taken += 1
            np.testing.assert_array_equal(short[1], full[1])
        else:
            assert short[1] == full[1]
    assert 100 < taken < 300  # both kinds were met
    plant.fail_cable(1, "cable_break")  # a failed cable: the values the plant applies for it
    t = rng.uniform(robot.tension_min, robot.tension_max)
    rest = robot.cable_lengths(POSE) - t / robot.cable_stiffness
    command = Command(t, rest if mode == "length" else None, mode)
    np.testing.assert_array_equal(plant._command_values(command), Plant._check_mode(plant, command))


def test_disturbance_block_after_a_reset_and_a_jump():
    """A plant run, reset, run again (its next-period guess is then wrong) and moved in time
    gives the disturbance a fresh plant gives, bit for bit."""
    robot = cdpr.models.load("paper_planar")
    dist = SinusoidDisturbance(np.array([0.0, 5.0, 0.0]), 2.0, start=0.0, end=10.0)

    def run(plant, periods, t0=0.0):
        plant.reset(POSE, time=t0)
        t = np.full(robot.n_cables, 20.0)
        rest = robot.cable_lengths(POSE) - t / robot.cable_stiffness
        poses = []
        for _ in range(periods):
            plant.advance(1e-3, Command(t, rest, "length"))
            poses.append(plant.state().pose)
        return np.array(poses)

    used = make_plant("mujoco", robot, "length", 1e-4, dist)
    run(used, 150)
    again = run(used, 30)  # back to t = 0: the guessed next period (150) is not where the clock is
    np.testing.assert_array_equal(again, run(make_plant("mujoco", robot, "length", 1e-4, dist), 30))
    later = run(used, 20, t0=0.0573)
    np.testing.assert_array_equal(later, run(make_plant("mujoco", robot, "length", 1e-4, dist), 20, t0=0.0573))


@pytest.mark.parametrize("motion", ["2T", "1R2T", "3T"])
@pytest.mark.parametrize("mode", ["force", "length"])
def test_a_period_without_disturbance_is_its_steps_one_by_one(motion, mode):
    """A period without a disturbance is one ``mj_step`` call with ``nstep``: on seeded robots it
    moves the platform exactly as one Python call per MuJoCo step with the command in ``ctrl``
    does (a cable broken halfway: slack from then on), and the plant's state and tensions are
    MuJoCo's, as fresh float64 arrays of the kind ``MeasuredState`` makes."""
    rng = np.random.default_rng(221)
    robot = random_robot(rng, motion, cdpr.robot.MOTION_PATTERNS[motion].dof + 2)
    x0 = random_pose(rng, robot)
    plant = make_plant("mujoco", robot, mode, 1e-4)
    ref = make_plant("mujoco", robot, mode, 1e-4)  # stepped here, one Python call per step
    plant.reset(x0)
    ref.reset(x0)
    t = rng.uniform(robot.tension_min + 5.0, robot.tension_min + 20.0)
    lengths = robot.cable_lengths(x0)
    values = t if mode == "force" else lengths - t / robot.cable_stiffness
    command = Command(t, None if mode == "force" else values, mode)
    ref_ctrl = values.copy()
    dof = robot.dof
    for k in range(40):
        if k == 20:
            plant.fail_cable(0, "cable_break")
            ref_ctrl[0] = 0.0 if mode == "force" else plant.slack_rest_length
        state = plant.state()
        assert type(state) is MeasuredState
        for got, want in ((state.pose, ref.data.qpos[:dof]), (state.twist, ref.data.qvel[:dof])):
            assert got.dtype == np.float64 and got.flags.c_contiguous and got.flags.writeable
            assert not np.shares_memory(got, plant.data.qpos) and not np.shares_memory(got, plant.data.qvel)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        mujoco.mj_forward(ref.model, ref.data)
        force = ref.data.actuator_force
        want = np.maximum(-force if mode == "length" else force, 0.0)
        np.testing.assert_allclose(plant.cable_tensions(), want, rtol=0, atol=1e-9)
        plant.advance(1e-3, command)
        ref.data.ctrl[:] = ref_ctrl
        for _ in range(10):
            mujoco.mj_step(ref.model, ref.data)
    assert np.abs(plant.state().pose - x0).max() > 1e-4  # the platform moved
    np.testing.assert_allclose(plant.state().pose, ref.data.qpos[:dof], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.state().twist, ref.data.qvel[:dof], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plant.cable_tensions()[0], 0.0, atol=0)  # the broken cable


def test_reel_forces_are_the_winch_definitions():
    """The torque winches' passive-force callback (one compiled call) adds to ``qfrc_passive``
    ``(G / r) (motor_torque(tau, omega) - tau_c tanh(omega / omega_s))`` on each reel, the
    definitions of cdpr.winches, at random torque commands and reel speeds (saturated and
    speed-limited ones among them), and leaves the other coordinates alone."""
    robot = cdpr.models.load("paper_planar_winches")
    plant = make_plant("mujoco", robot, "torque", 1e-4)
    plant.reset(POSE)
    m, d = plant.model, plant.data
    n, first = robot.n_cables, m.nv - robot.n_cables
    r, G, tc, tmax, wmax = (robot.winches[:, j] for j in (0, 1, 4, 5, 6))
    rng = np.random.default_rng(2222)
    for _ in range(50):
        omega = rng.uniform(-1.3, 1.3, n) * wmax  # beyond the speed limit too
        d.qvel[first:] = omega * r / G
        d.userdata[:n] = rng.uniform(-1.5, 1.5, n) * tmax  # saturated too
        before = rng.normal(size=m.nv)
        d.qfrc_passive[:] = before
        cdpr.sim.mujoco_plant._reel_forces(m, d)
        speed = G / r * d.qvel[first:]
        want = G / r * (motor_torque(d.userdata[:n], speed, tmax, wmax) - tc * np.tanh(speed / coulomb_speed(wmax)))
        np.testing.assert_array_equal(d.qfrc_passive[:first], before[:first])
        np.testing.assert_allclose(d.qfrc_passive[first:] - before[first:], want, rtol=1e-12,
                                   atol=1e-12 * float(np.max(G / r * tmax)))


def test_state_check_after_the_steps_finds_each_fault():
    """The check after a period's steps (a sum over the state for the fault-free case, the
    compiled check otherwise) refuses a NaN or infinite state and an escaped platform with
    their messages, and passes a finite state whose sum overflows (huge speeds are finite)."""
    robot = cdpr.models.load("paper_planar")
    plant = make_plant("mujoco", robot, "length", 1e-4)
    plant.reset(POSE)
    plant._check_after_steps()  # at rest at the home pose: nothing wrong
    for value in (math.nan, math.inf, -math.inf):
        for array in ("qpos", "qvel"):
            plant.reset(POSE)
            getattr(plant.data, array)[1] = value
            with pytest.raises(PlantDiverged, match="NaN or infinite"):
                plant._check_after_steps()
    plant.reset(POSE)
    plant.data.qvel[:2] = 1.7e308  # finite; their sum is not
    plant._check_after_steps()
    plant.reset(POSE)
    plant.data.qpos[0] = 0.5 + 2.0 * plant.max_cable_length  # far away: the tendons are longer than possible
    mujoco.mj_forward(plant.model, plant.data)
    with pytest.raises(PlantDiverged, match=r"cable \d is .* longer than physically possible"):
        plant._check_after_steps()
