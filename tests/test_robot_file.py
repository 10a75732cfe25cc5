"""Robot files: every validation error names file, field and expectation; round trips."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

import cdpr
from cdpr.robot_file import RobotFileError, robot_to_dict

GOOD = {
    "name": "t",
    "motion": "1R2T",
    "platform": {"mass": 1.0, "inertia": 0.004},
    "tension_limits": [1.0, 500.0],
    "cables": [
        {"anchor": [0.0, 0.0], "attachment": [-0.05, -0.025], "stiffness": 1000.0},
        {"anchor": [1.0, 0.0], "attachment": [0.05, -0.025], "stiffness": 1000.0},
        {"anchor": [1.0, 1.0], "attachment": [0.05, 0.025], "stiffness": 1000.0},
        {"anchor": [0.0, 1.0], "attachment": [-0.05, 0.025], "stiffness": 1000.0},
    ],
}


def write(tmp_path, data, text=None):
    p = tmp_path / "robot.yaml"
    p.write_text(text if text is not None else yaml.safe_dump(data))
    return p


def edited(**changes):
    d = copy.deepcopy(GOOD)
    for path, value in changes.items():
        keys = path.split("__")
        node = d
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        last = keys[-1]
        if value is KeyError:
            del node[last]
        elif last.isdigit():
            node[int(last)] = value
        else:
            node[last] = value
    return d


def test_good_file_loads(tmp_path):
    r = cdpr.load_robot(write(tmp_path, GOOD))
    assert (r.n_cables, r.dof, r.motion.name) == (4, 3, "1R2T")


@pytest.mark.parametrize("data,match", [
    (edited(name=KeyError), r"field 'name'.*missing"),
    (edited(colour="red"), r"field 'colour'.*no such key"),
    (edited(platform__size=3), r"field 'platform.size'.*no such key"),
    (edited(cables__1__color=1), r"field 'cables\[1\].color'.*no such key"),
    (edited(motion="4R"), r"field 'motion'.*one of 2T, 1R2T, 3T, 3R3T"),
    (edited(cables__2__anchor=[1.0, 1.0, 1.0]), r"field 'cables\[2\].anchor'.*list of 2 numbers"),
    (edited(gravity=[0.0, -9.81, 0.0]), r"field 'gravity'.*list of 2 numbers"),
    (edited(cables__2__stiffness=float("nan")), r"field 'cables\[2\].stiffness'.*finite"),
    (edited(cables__0__anchor=[float("inf"), 0.0]), r"field 'cables\[0\].anchor\[0\]'.*finite"),
    (edited(cables__2__stiffness=-5.0), r"field 'cables\[2\].stiffness'.*positive"),
    (edited(cables__2__stiffness="stiff"), r"field 'cables\[2\].stiffness'.*a number"),
    (edited(platform__mass=0.0), r"field 'platform.mass'.*positive"),
    (edited(platform__inertia=-1.0), r"field 'platform.inertia'.*positive"),
    (edited(tension_limits=[5.0, 1.0]), r"field 'tension_limits'.*min <= max"),
    (edited(tension_limits=[-1.0, 10.0]), r"field 'tension_limits\[0\]'.*>= 0"),
    (edited(tension_limits=KeyError), r"field 'cables\[0\].tension_limits'"),
    (edited(cables__3=dict(GOOD["cables"][1])),
     r"field 'cables\[3\]'.*different from cables\[1\].*same anchor and attachment"),
    (edited(cables=GOOD["cables"][:2]), r"field 'cables'.*at least 3 cables"),
    (edited(cables__0__attachment=KeyError), r"field 'cables\[0\].attachment'.*missing"),
    (edited(home_pose=[0.5, 0.5]), r"field 'home_pose'.*3 numbers"),
])
def test_bad_field_is_named(tmp_path, data, match):
    p = write(tmp_path, data)
    with pytest.raises(RobotFileError, match=match) as info:
        cdpr.load_robot(p)
    assert str(p) in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("inertia,match", [
    ([[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "symmetric"),
    ([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], "positive definite"),
    ([1.0, 2.0], "3x3"),
])
def test_bad_spatial_inertia(tmp_path, inertia, match):
    d = cdpr.robot_to_dict(cdpr.models.load("ipanema2"))
    d["platform"]["inertia"] = inertia
    with pytest.raises(RobotFileError, match=rf"platform.inertia.*{match}"):
        cdpr.load_robot(write(tmp_path, d))


def test_not_yaml_and_missing_file(tmp_path):
    with pytest.raises(RobotFileError, match="not valid YAML"):
        cdpr.load_robot(write(tmp_path, None, text="name: [unclosed\n  - : :"))
    with pytest.raises(RobotFileError, match="a mapping"):
        cdpr.load_robot(write(tmp_path, None, text="- 1\n- 2\n"))
    with pytest.raises(RobotFileError, match="no such robot file"):
        cdpr.load_robot(tmp_path / "absent.yaml")


def test_point_mass_refuses_attachment_and_inertia(tmp_path):
    d = robot_to_dict(cdpr.models.load("planar_point"))
    d["cables"][0]["attachment"] = [0.1, 0.0]
    with pytest.raises(RobotFileError, match=r"cables\[0\].attachment.*point mass"):
        cdpr.load_robot(write(tmp_path, d))
    d = robot_to_dict(cdpr.models.load("planar_point"))
    d["platform"]["inertia"] = 1.0
    with pytest.raises(RobotFileError, match="platform.inertia.*point mass"):
        cdpr.load_robot(write(tmp_path, d))


@pytest.mark.parametrize("name", cdpr.models.list_models())
def test_round_trip(tmp_path, name):
    r = cdpr.models.load(name)
    r2 = cdpr.load_robot(cdpr.save_robot(r, tmp_path / f"{name}.yaml"))
    for attr in ["anchors", "attachments", "cable_stiffness", "tension_min", "tension_max",
                 "inertia", "center_of_mass", "gravity"]:
        np.testing.assert_array_equal(getattr(r, attr), getattr(r2, attr))
    assert (r.name, r.motion, r.mass, r.notes, r.references, r.cable_names) == (
        r2.name, r2.motion, r2.mass, r2.notes, r2.references, r2.cable_names)
    assert cdpr.dump_robot(r) == cdpr.dump_robot(r2)
