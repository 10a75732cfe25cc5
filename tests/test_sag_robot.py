"""Robot fields of cables with mass (docs/sag.md): mass_per_length and EA, validated field by
field; a robot without them is exactly today's robot."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import yaml

import cdpr
from cdpr._model import robot_model
from cdpr.robot_file import RobotFileError, robot_from_dict, robot_to_dict


def _cogiro_data() -> dict:
    from importlib import resources
    return yaml.safe_load((resources.files("cdpr.models") / "cogiro.yaml").read_text())


def test_massless_robot_is_unchanged():
    robot = cdpr.models.load("cogiro")
    assert not robot.has_sag
    np.testing.assert_array_equal(robot.cable_mass_per_length, 0.0)
    np.testing.assert_array_equal(robot.cable_ea, 0.0)
    out = robot_to_dict(robot)
    assert all("mass_per_length" not in c and "EA" not in c for c in out["cables"])
    model = robot_model(robot)
    assert not model.has_sag and not np.any(model.sag)
    # EA not given: stiffness times the length at the home pose
    np.testing.assert_allclose(robot.axial_rigidity, robot.cable_stiffness * robot.cable_lengths(robot.home()),
                               rtol=1e-15)


def test_ea_alone_fixes_stiffness_at_home_and_round_trips():
    data = _cogiro_data()
    for c in data["cables"]:
        del c["stiffness"]
        c["EA"] = 4.0e5
        c["mass_per_length"] = 0.012
    robot = robot_from_dict(data, "sag.yaml")
    L = robot.cable_lengths(robot.home())
    np.testing.assert_allclose(robot.cable_stiffness, 4.0e5 / L, rtol=1e-15)
    np.testing.assert_allclose(robot.axial_rigidity, 4.0e5)
    np.testing.assert_allclose(robot.cable_weights, 0.012 * 9.81)
    assert robot.has_sag
    again = robot_from_dict(robot_to_dict(robot), "again.yaml")
    np.testing.assert_array_equal(again.cable_stiffness, robot.cable_stiffness)
    np.testing.assert_array_equal(again.cable_ea, robot.cable_ea)
    np.testing.assert_array_equal(again.cable_mass_per_length, robot.cable_mass_per_length)


def test_both_given_both_kept_and_stiffness_only_gives_ea_from_home_length():
    data = _cogiro_data()
    data["cables"][0].update({"EA": 3.0e5, "mass_per_length": 0.01})  # stiffness 5e4 kept
    data["cables"][1].update({"mass_per_length": 0.01})               # EA = k l_home
    robot = robot_from_dict(data, "sag.yaml")
    assert robot.cable_stiffness[0] == 5.0e4 and robot.axial_rigidity[0] == 3.0e5
    L = robot.cable_lengths(robot.home())
    assert robot.axial_rigidity[1] == pytest.approx(5.0e4 * L[1], rel=1e-15)
    np.testing.assert_array_equal(robot_model(robot).sag, [True, True] + [False] * 6)


@pytest.mark.parametrize("field,value,expected", [
    ("mass_per_length", -0.1, "a finite number >= 0"),
    ("mass_per_length", float("nan"), "a finite number >= 0"),
    ("mass_per_length", float("inf"), "a finite number >= 0"),
    ("mass_per_length", "heavy", "a number"),
    ("mass_per_length", True, "a number"),
    ("EA", 0.0, "a positive finite number"),
    ("EA", -1.0e5, "a positive finite number"),
    ("EA", float("nan"), "a positive finite number"),
    ("EA", None, "a number"),
])
def test_bad_mass_and_ea_name_file_and_field(field, value, expected):
    data = _cogiro_data()
    data["cables"][3][field] = value
    with pytest.raises(RobotFileError, match=rf"sag\.yaml: field 'cables\[3\]\.{field}': expected {expected}"):
        robot_from_dict(data, "sag.yaml")


def test_constructor_refuses_bad_values_naming_the_field():
    robot = cdpr.models.load("paper_planar")
    with pytest.raises(ValueError, match=r"cable_mass_per_length\[2\]"):
        dataclasses.replace(robot, cable_mass_per_length=[0.0, 0.0, -1.0, 0.0])
    with pytest.raises(ValueError, match=r"cable_ea\[1\]"):
        dataclasses.replace(robot, cable_ea=[0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"cable_mass_per_length"):
        dataclasses.replace(robot, cable_mass_per_length=[0.1, 0.1])


def test_sag_with_pulleys_or_offsets_refused():
    robot = cdpr.models.load("paper_planar_pulleys")
    i = int(np.flatnonzero(robot.pulley_radii > 0)[0])
    mu = np.zeros(robot.n_cables)
    mu[i] = 0.01
    with pytest.raises(ValueError, match=rf"cable_mass_per_length\[{i}\].*pulley"):
        dataclasses.replace(robot, cable_mass_per_length=mu)
    plain = cdpr.models.load("paper_planar")
    with pytest.raises(ValueError, match=r"cable_mass_per_length\[0\].*length_offset"):
        dataclasses.replace(plain, cable_mass_per_length=[0.01, 0, 0, 0], length_offsets=[0.2, 0, 0, 0])


def test_stiffness_required_without_ea():
    data = _cogiro_data()
    del data["cables"][5]["stiffness"]
    data["cables"][5]["mass_per_length"] = 0.01
    with pytest.raises(RobotFileError, match=r"field 'cables\[5\]\.stiffness': expected a value"):
        robot_from_dict(copy.deepcopy(data), "sag.yaml")
