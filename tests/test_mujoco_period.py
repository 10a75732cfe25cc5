"""The MuJoCo plant's short cuts per control period (issue 18 item 22) give what the long way
gives: the plain command check takes exactly the commands the full check takes and returns the
same values; the disturbance block found by its next period is the one a search finds."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cdpr
from cdpr.messages import Command
from cdpr.sim import SinusoidDisturbance, make_plant
from cdpr.sim.plant import Plant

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
