"""CableRobot validates what robot files validate (issue 9, item 5): one set of rules,
read-only arrays, re-validation and a revision on assignment, save/load round trips and
rotation matrices that are rotations."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import cdpr
from cdpr.robot import CableRobot, Pose, RobotValidationError
from cdpr.robot_file import RobotFileError, robot_from_dict, robot_to_dict
from conftest import MOTIONS, random_robot

P_KW = dict(
    name="p", motion="1R2T", anchors=[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
    attachments=[[-0.05, -0.025], [0.05, -0.025], [0.05, 0.025], [-0.05, 0.025]], cable_stiffness=1000.0,
    tension_min=1.0, tension_max=500.0, mass=1.0, inertia=[[0.004]], center_of_mass=[0.0, 0.0],
    gravity=[0.0, -9.81],
)
NAN, INF = float("nan"), float("inf")


def build(**changes) -> CableRobot:
    kw = dict(P_KW)
    kw.update(changes)
    return CableRobot(**kw)


def test_the_issue_reproducers_are_refused():
    with pytest.raises(ValueError, match=r"field 'tension_min\[0\]'.*>= 0.*got -50"):
        build(tension_min=-50.0)
    with pytest.raises(ValueError, match=r"tension_max\[0\].*NaN"):
        build(tension_max=NAN)
    with pytest.raises(ValueError, match=r"tension_min\[0\].*finite"):
        build(tension_min=NAN)


@pytest.mark.parametrize("changes,match", [
    (dict(name=""), r"'name'.*non-empty string"),
    (dict(name=5), r"'name'.*non-empty string"),
    (dict(motion="4R"), r"'motion'.*one of 2T, 1R2T, 3T, 3R3T"),
    (dict(motion=["1R2T"]), r"'motion'.*one of"),
    (dict(anchors=[[0.0, 0.0, 0.0]] * 4), r"'anchors'.*\(n, 2\).*shape \(4, 3\)"),
    (dict(anchors=[[0.0, 0.0], [1.0, 0.0], [1.0]]), r"'anchors'"),
    (dict(anchors=[[0.0, 0.0], [1.0, NAN], [1.0, 1.0], [0.0, 1.0]]), r"'anchors\[1\]\[1\]'.*finite.*nan"),
    (dict(anchors=[["a", 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), r"'anchors'"),
    (dict(anchors=P_KW["anchors"][:2], attachments=P_KW["attachments"][:2]), r"'cables'.*at least 3 cables"),
    (dict(attachments=[[0.0, 0.0]] * 3), r"'attachments'.*\(4, 2\)"),
    (dict(attachments=[[0.0, INF]] * 4), r"'attachments\[0\]\[1\]'.*finite"),
    (dict(cable_stiffness=0.0), r"'cable_stiffness\[0\]'.*positive"),
    (dict(cable_stiffness=[1.0, 2.0, -3.0, 4.0]), r"'cable_stiffness\[2\]'.*positive.*-3"),
    (dict(cable_stiffness=[1.0, 2.0, NAN, 4.0]), r"'cable_stiffness\[2\]'.*finite"),
    (dict(cable_stiffness=[1.0, 2.0]), r"'cable_stiffness'.*4 numbers"),
    (dict(tension_min=[1.0, 1.0, 600.0, 1.0]), r"'tension_min\[2\], tension_max\[2\]'.*min <= max"),
    (dict(tension_min=INF, tension_max=INF), r"'tension_min\[0\]'.*finite"),
    (dict(tension_max=-INF), r"min <= max"),
    (dict(mass=0.0), r"'mass'.*positive"),
    (dict(mass=-1.0), r"'mass'.*positive"),
    (dict(mass=NAN), r"'mass'.*positive finite"),
    (dict(mass=True), r"'mass'"),
    (dict(mass=[1.0, 2.0]), r"'mass'"),
    (dict(inertia=[[-0.1]]), r"'inertia'.*positive"),
    (dict(inertia=[[NAN]]), r"'inertia'.*finite"),
    (dict(center_of_mass=[0.0, NAN]), r"'center_of_mass\[1\]'.*finite"),
    (dict(center_of_mass=[0.0]), r"'center_of_mass'.*2 numbers"),
    (dict(gravity=[0.0, -9.81, 0.0]), r"'gravity'.*2 numbers"),
    (dict(gravity=[NAN, 0.0]), r"'gravity\[0\]'"),
    (dict(anchors=[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 0.0]],
          attachments=[[-0.05, -0.025], [0.05, -0.025], [0.05, 0.025], [0.05, -0.025]]),
     r"'cables\[3\]'.*different from cables\[1\]"),
    (dict(cable_names=["a", "b"]), r"'cable_names'.*4 names"),
    (dict(cable_names=["a", "b", "", "d"]), r"'cable_names\[2\]'.*non-empty"),
    (dict(cable_names="abcd"), r"'cable_names'"),
    (dict(home_pose=[0.5, 0.5]), r"'home_pose'.*3 numbers"),
    (dict(home_pose=[0.5, NAN, 0.0]), r"'home_pose\[1\]'.*finite"),
    (dict(description=3), r"'description'.*string"),
    (dict(notes={"a": 1}), r"'notes.a'.*a string"),
    (dict(notes=["a"]), r"'notes'"),
    (dict(references=["a", 2]), r"'references\[1\]'"),
    (dict(references="a ref"), r"'references'.*list of strings"),
])
def test_constructor_refuses_with_field_and_value(changes, match):
    with pytest.raises(RobotValidationError, match=match) as info:
        build(**changes)
    assert isinstance(info.value, ValueError)
    assert len(str(info.value)) < 400


@pytest.mark.parametrize("inertia,match", [
    ([[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "symmetric"),
    ([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], "positive definite"),
    ([1.0, 2.0], "3x3"),
    (np.full((3, 3), NAN), "finite"),
])
def test_spatial_inertia_rules(inertia, match):
    kw = {k: getattr(cdpr.models.load("ipanema2"), k) for k in P_KW}
    kw["inertia"] = inertia
    with pytest.raises(RobotValidationError, match=rf"'inertia.*{match}"):
        CableRobot(**kw)
    kw["inertia"] = [0.1, 0.2, 0.3]  # the diagonal
    np.testing.assert_array_equal(CableRobot(**kw).inertia, np.diag([0.1, 0.2, 0.3]))


def test_point_mass_rules():
    base = cdpr.models.load("planar_point")
    kw = {k: getattr(base, k) for k in P_KW}
    for change, match in [({"attachments": np.full((base.n_cables, 2), 0.1)}, r"'attachments\[0\]'.*point mass"),
                          ({"center_of_mass": [0.1, 0.0]}, "'center_of_mass'.*point mass"),
                          ({"inertia": [[1.0]]}, "'inertia'.*point mass")]:
        with pytest.raises(RobotValidationError, match=match):
            CableRobot(**{**kw, **change})
    r = CableRobot(**{**kw, "attachments": None, "inertia": None, "center_of_mass": None, "gravity": None})
    assert r.inertia.shape == (0, 0) and not np.any(r.attachments) and not np.any(r.gravity)


def test_file_and_constructor_share_the_rules(tmp_path):
    """The same rule speaks in both: the constructor's words, the file's field names."""
    d = robot_to_dict(build())
    d["tension_limits"] = [-50.0, 10.0]
    with pytest.raises(RobotFileError, match=r"src.yaml: field 'tension_limits\[0\]': expected a minimum tension >= 0"):
        robot_from_dict(d, "src.yaml")
    d = robot_to_dict(build())
    d["cables"][2]["tension_limits"] = [1.0, float("nan")]
    with pytest.raises(RobotFileError, match=r"field 'cables\[2\].tension_limits\[1\]': expected a number, not NaN"):
        robot_from_dict(d, "src.yaml")
    d = robot_to_dict(build())
    d["cables"][1]["stiffness"] = -2.0
    with pytest.raises(RobotFileError, match=r"field 'cables\[1\].stiffness': expected a positive finite"):
        robot_from_dict(d, "src.yaml")
    d = robot_to_dict(build())
    d["motion"] = ["1R2T"]
    with pytest.raises(RobotFileError, match=r"field 'motion': expected one of"):
        robot_from_dict(d, "src.yaml")
    d = robot_to_dict(build())
    d["platform"]["center_of_mass"] = [0.0, float("inf")]
    with pytest.raises(RobotFileError, match=r"field 'platform.center_of_mass\[1\]': expected a finite number"):
        robot_from_dict(d, "src.yaml")


def test_infinite_upper_limits_are_allowed_and_round_trip(tmp_path):
    r = build(tension_max=INF)
    assert np.all(np.isinf(r.tension_max))
    r2 = cdpr.load_robot(cdpr.save_robot(r, tmp_path / "r.yaml"))
    np.testing.assert_array_equal(r2.tension_max, r.tension_max)


# --- read-only arrays, assignment, revision ---------------------------------------------

ARRAYS = ["anchors", "attachments", "cable_stiffness", "tension_min", "tension_max", "inertia",
          "center_of_mass", "gravity"]


@pytest.mark.parametrize("attr", ARRAYS + ["home_pose"])
def test_arrays_are_read_only(attr):
    r = build(home_pose=[0.5, 0.5, 0.0])
    a = getattr(r, attr)
    assert not a.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        a[(0,) * a.ndim] = 5.0
    with pytest.raises(ValueError):
        a.flags.writeable = True  # a robot's arrays are its own copies: not even this


def test_inputs_are_copied():
    anchors = np.array(P_KW["anchors"])
    r = build(anchors=anchors)
    anchors[0, 0] = 9.0
    assert r.anchors[0, 0] == 0.0


def test_assignment_revalidates_and_counts_revisions():
    r = build()
    assert r.revision == 0
    r.tension_max = 60.0
    assert r.revision == 1 and np.all(r.tension_max == 60.0) and not r.tension_max.flags.writeable
    r.tension_min = [1.0, 2.0, 3.0, 4.0]
    assert r.revision == 2
    with pytest.raises(RobotValidationError, match=r"'tension_min\[0\]'.*>= 0"):
        r.tension_min = -50.0
    with pytest.raises(RobotValidationError, match=r"min <= max"):
        r.tension_max = 0.5
    with pytest.raises(RobotValidationError, match=r"'mass'"):
        r.mass = float("nan")
    assert r.revision == 2 and r.mass == 1.0 and np.all(r.tension_max == 60.0)  # unchanged by refusals
    np.testing.assert_array_equal(r.tension_min, [1.0, 2.0, 3.0, 4.0])
    r.name = "renamed"
    r.home_pose = [0.5, 0.5, 0.1]
    assert r.revision == 4
    with pytest.raises(AttributeError):
        r.revision = 0


def test_copies_keep_the_rules():
    r = build()
    r.tension_max = 70.0
    for c in (copy.copy(r), copy.deepcopy(r), pickle.loads(pickle.dumps(r))):
        assert c.revision == r.revision
        for attr in ARRAYS:
            assert not getattr(c, attr).flags.writeable
        np.testing.assert_array_equal(c.tension_max, r.tension_max)
        c.tension_max = 80.0
        assert c.revision == r.revision + 1 and np.all(r.tension_max == 70.0)


# --- save_robot never writes what load_robot refuses -------------------------------------

def assert_same_robot(r: CableRobot, r2: CableRobot) -> None:
    for attr in ARRAYS:
        np.testing.assert_array_equal(getattr(r, attr), getattr(r2, attr))
    if r.home_pose is None:
        assert r2.home_pose is None
    else:
        np.testing.assert_array_equal(r.home_pose, r2.home_pose)
    assert (r.name, r.motion, r.mass, r.notes, r.references, r.cable_names, r.description) == (
        r2.name, r2.motion, r2.mass, r2.notes, r2.references, r2.cable_names, r2.description)


@pytest.mark.parametrize("name", cdpr.models.list_models())
def test_zoo_round_trip(tmp_path, name):
    r = cdpr.models.load(name)
    assert_same_robot(r, cdpr.load_robot(cdpr.save_robot(r, tmp_path / f"{name}.yaml")))


@pytest.mark.parametrize("motion", MOTIONS)
def test_random_robots_round_trip(tmp_path, motion):
    rng = np.random.default_rng(MOTIONS.index(motion) + 90)
    for k in range(25):
        r = random_robot(rng, motion, gravity=bool(k % 2))
        r.tension_min = rng.uniform(0.0, 5.0, r.n_cables)
        r.tension_max = np.where(rng.uniform(size=r.n_cables) < 0.3, np.inf, rng.uniform(5.0, 1e4, r.n_cables))
        if k % 3 == 0:
            r.home_pose = r.home() + rng.normal(size=r.dof) * 0.01  # near the anchors' centroid, within reach
        if k % 4 == 0:
            r.description = "  spaces and ünïcode: \u2603 \x85 \ud800 'quotes' \"dq\" # not a comment"
            r.notes = {"1": "yes", "no": "~", "k": "null"}
            r.references = ["yes", "1.5", ""]
            r.cable_names = [f"cable: #{i} - &x *y" for i in range(r.n_cables)]
        r2 = cdpr.load_robot(cdpr.save_robot(r, tmp_path / f"{motion}-{k}.yaml"))
        assert_same_robot(r, r2)


# --- Pose rotations ----------------------------------------------------------------------

def test_pose_refuses_non_rotations():
    with pytest.raises(ValueError, match="not orthogonal"):
        Pose([0.0, 0.0, 0.0], np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(ValueError, match="not orthogonal"):
        Pose([0.0, 0.0], [[1.0, 0.1], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"determinant -1.*reflection"):
        Pose([0.0, 0.0, 0.0], np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="NaN"):
        Pose([0.0, 0.0, 0.0], np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="shape"):
        Pose([0.0, 0.0, 0.0], np.eye(3)[:2])
    batch = np.stack([np.eye(3), np.eye(3), 2 * np.eye(3)])
    with pytest.raises(ValueError, match=r"pose 2 of the batch"):
        Pose(np.zeros((3, 3)), batch)


def test_pose_accepts_rotations_within_the_tolerance():
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    Pose([0.0, 0.0, 0.0], R + 1e-12)
    Pose(np.zeros((4, 3)), Rotation.random(4, random_state=1).as_matrix())
    robot = cdpr.models.load("ipanema2")
    x = robot.home()
    np.testing.assert_allclose(robot.cable_lengths(Pose(x[:3], np.eye(3))), robot.cable_lengths(x))
    with pytest.raises(ValueError, match="not orthogonal"):
        Pose([0.0, 0.0, 0.0], R * (1 + 1e-6))


def test_validation_error_pickles():
    with pytest.raises(RobotValidationError) as info:
        build(tension_min=-50.0)
    again = pickle.loads(pickle.dumps(info.value))
    assert str(again) == str(info.value) and again.path == ("tension_min", 0)
