"""A case's plant runs a robot of its own (``plant: {robot: ...}``, issue 20): the real robot,
here with pulleys, while the case's ``robot`` is the controller's model.

Checked: the plant's tensions are those of the plant's robot (recomputed from its lengths and
the controller's rest lengths), a different plant robot changes the run, the same robot gives
the very log of no plant robot, a plant robot that does not fit is refused naming
``plant.robot``, results carry and round-trip the plant's robot, and the two-process path
builds its plant from it.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import cdpr
from cdpr.cases import CaseFileError, case_from_dict, case_path, load_case, run_case
from cdpr.cli import main
from cdpr.control import FeedbackLinearizationController, LinearTrajectory
from cdpr.sim import SimulationResult, make_plant, simulate
from cdpr.sim.runner import distinct_plant_robot

BASE = {
    "name": "c", "robot": "paper_planar",
    "trajectory": {"type": "line", "start": [0.55, 0.5, 0.0], "velocity": [0.0, 0.1, 0.0]},
    "initial_pose": [0.5, 0.5, 0.0],
    "duration": 0.2, "control_period": 0.001,
    "plant": {"type": "own", "step": 0.0001, "winch_mode": "length", "robot": "paper_planar_pulleys"},
    "controller": {"kp": 100.0, "kd": 20.0, "tension_method": "lbsc", "tension_options": {"sigma_min": 50.0}},
}


def case_dict(**plant):
    d = copy.deepcopy(BASE)
    d["plant"].update(plant)
    for k, v in plant.items():
        if v is None:
            del d["plant"][k]
    return d


@pytest.fixture(scope="module")
def runs():
    """The same case with the plant robot paper_planar_pulleys, paper_planar itself (a file of its
    own, loaded apart), and none."""
    pulleys = case_from_dict(case_dict(), "c.yaml")
    same = case_from_dict(case_dict(robot="paper_planar"), "c.yaml")
    none = case_from_dict(case_dict(robot=None), "c.yaml")
    return {k: (c, run_case(c)) for k, c in (("pulleys", pulleys), ("same", same), ("none", none))}


def test_case_reads_the_plant_robot():
    c = case_from_dict(case_dict(), "c.yaml")
    assert c.robot.name == "paper-planar" and not c.robot.has_pulleys
    assert c.plant_robot is not None and c.plant_robot.name == "paper-planar-pulleys" and c.plant_robot.has_pulleys
    assert c.real_robot is c.plant_robot and c.plant_robot_spec == "paper_planar_pulleys"
    plain = case_from_dict(case_dict(robot=None), "c.yaml")
    assert plain.plant_robot is None and plain.real_robot is plain.robot and plain.plant_robot_spec is None


def test_plant_tensions_are_those_of_the_plant_robot(runs):
    """In length mode the plant's tension is k (l_plant(X) - rest), the rest length the
    controller's model gives, l_model(X_d) - t/k: recomputed with the plant robot's lengths,
    the logged tensions agree to rounding, and with the model's lengths they do not."""
    c, res = runs["pulleys"]
    model, real = c.robot, c.plant_robot
    k = model.cable_stiffness
    s = np.arange(1, len(res.time))
    rest = model.cable_lengths(res.reference[s - 1]) - res.commanded[s - 1] / k
    expected = k * np.maximum(0.0, real.cable_lengths(res.pose[s]) - rest)
    np.testing.assert_allclose(res.actual[s], expected, rtol=0, atol=1e-9)
    wrong = k * np.maximum(0.0, model.cable_lengths(res.pose[s]) - rest)
    assert np.abs(res.actual[s] - wrong).max() > 0.5  # N: the pulleys lengthen every cable by about 1.4 mm


def test_a_plant_robot_of_its_own_changes_the_run_and_the_same_robot_does_not(runs):
    _, with_pulleys = runs["pulleys"]
    _, same = runs["same"]
    _, none = runs["none"]
    for f in ("pose", "twist", "commanded", "actual", "lam_min", "status"):
        np.testing.assert_array_equal(getattr(same, f), getattr(none, f), err_msg=f)
    assert same.plant_robot is None and none.plant_robot is None
    assert same.metadata["plant_robot"] == "paper_planar" and "plant_robot" not in none.metadata
    assert np.abs(with_pulleys.actual - none.actual)[1:].max() > 1.0  # N
    assert np.abs(with_pulleys.pose - none.pose).max() > 1e-4  # m
    assert with_pulleys.plant_robot.name == "paper-planar-pulleys" and with_pulleys.robot.name == "paper-planar"
    assert with_pulleys.metadata["plant_robot"] == "paper_planar_pulleys"


def test_the_step_by_step_loop_serves_two_robots(runs):
    """One compiled robot model serves controller and plant in the fused loop, so a plant
    robot of its own runs the step-by-step loop (with the compiled controller step); that loop
    is the definition the fused loop is tested against."""
    c, res = runs["pulleys"]
    ctl = FeedbackLinearizationController(c.robot, c.trajectory, c.kp, c.kd, tension_method=c.tension_method,
                                          tension_options=c.tension_options, winch_mode=c.winch_mode)
    again = simulate(ctl, make_plant("own", c.plant_robot, c.winch_mode, c.plant_step), c.duration,
                     c.control_period, initial_pose=c.initial_pose, compiled=False)
    np.testing.assert_array_equal(again.pose, res.pose)
    np.testing.assert_array_equal(again.actual, res.actual)


def test_simulate_refuses_a_plant_robot_that_does_not_fit():
    robot = cdpr.models.load("paper_planar")
    ctl = FeedbackLinearizationController(robot, LinearTrajectory(robot.motion, robot.home(), [0, 0, 0]), 100, 20)
    other = cdpr.models.load("ipanema2")
    with pytest.raises(ValueError, match="does not fit the controller's 'paper-planar'"):
        simulate(ctl, make_plant("own", other, "force"), 0.01, 1e-3)
    renamed = cdpr.robot_from_dict({**yaml.safe_load(cdpr.models.path("paper_planar").read_text()),
                                    "name": "renamed"}, "r.yaml")
    assert distinct_plant_robot(robot, renamed) is renamed  # another file: recorded
    assert distinct_plant_robot(robot, cdpr.models.load("paper_planar")) is None  # the same file: none


def _changed_cables(tmp_path, what):
    """paper_planar_pulleys with cable 2 renamed, or with a fifth cable."""
    data = yaml.safe_load(cdpr.models.path("paper_planar_pulleys").read_text())
    if what == "RENAMED":
        data["cables"][2]["name"] = "cable three"
    else:
        data["cables"].append({"name": "cable 5", "anchor": [0.5, 1.0], "attachment": [0.0, 0.075],
                               "stiffness": 1000.0})
    p = tmp_path / f"{what}.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("spec,match", [
    ("ipanema2", r"a robot of the motion pattern of the controller's robot 'paper-planar'.*, 1R2T; the robot "
                 r"'ipanema2' is 3R3T"),
    ("FIVE", r"a robot with the 4 cables of the controller's robot 'paper-planar'.*; the robot "
             r"'paper-planar-pulleys' has 5"),
    ("RENAMED", r"a robot with the cable names of the controller's robot .*its cable 2 is called 'cable three' "
                r"there and 'cable 3 \(upper right\)'"),
    ("no_such_model", r"no such robot file or model"),
    ("missing.yaml", r"no such robot file .*missing.yaml"),
    ("tracking_lbsc", r"'tracking_lbsc' is a shipped case, not a robot"),
    (3, r"expected a robot file or a shipped model's name"),
    ("", r"expected a robot file or a shipped model's name"),
])
def test_bad_plant_robot_refused_by_field(tmp_path, spec, match):
    if spec in ("RENAMED", "FIVE"):
        spec = str(_changed_cables(tmp_path, spec))
    with pytest.raises(CaseFileError, match=r"^c\.yaml: field 'plant\.robot': (expected )?" + match) as info:
        case_from_dict(case_dict(robot=spec), "c.yaml", tmp_path)
    assert "\n" not in str(info.value)


def test_plant_robot_file_is_relative_to_the_case_file(tmp_path):
    (tmp_path / "real.yaml").write_text(cdpr.models.path("paper_planar_pulleys").read_text())
    d = case_dict(robot="real.yaml")
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(d))
    c = load_case(tmp_path / "case.yaml")
    assert c.plant_robot.name == "paper-planar-pulleys" and c.plant_robot_spec == "real.yaml"


def test_results_round_trip_with_the_plant_robot(runs, tmp_path):
    _, res = runs["pulleys"]
    res.save(tmp_path, "run")
    assert (tmp_path / "run.plant-robot.yaml").is_file() and (tmp_path / "run.robot.yaml").is_file()
    back = SimulationResult.load(tmp_path, "run")
    dump = cdpr.robot_file.dump_robot
    assert dump(back.plant_robot) == dump(res.plant_robot) and dump(back.robot) == dump(res.robot)
    np.testing.assert_array_equal(back.actual, res.actual)
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["plant_robot"]["file"] == "run.plant-robot.yaml" and len(meta["plant_robot"]["sha256"]) == 64
    # a result without a plant robot of its own writes no such file
    _, plain = runs["none"]
    plain.save(tmp_path, "plain")
    assert not (tmp_path / "plain.plant-robot.yaml").exists() and SimulationResult.load(tmp_path, "plain").plant_robot \
        is None


def test_a_changed_plant_robot_file_is_refused(runs, tmp_path):
    _, res = runs["pulleys"]
    res.save(tmp_path, "run")
    p = tmp_path / "run.plant-robot.yaml"
    p.write_text(p.read_text().replace("radius: 0.025", "radius: 0.026"))
    with pytest.raises(ValueError, match=r"run\.plant-robot\.yaml: does not match its result run\.json \(SHA-256"):
        SimulationResult.load(tmp_path, "run")
    meta = json.loads((tmp_path / "run.json").read_text())
    meta["plant_robot"]["file"] = "elsewhere.yaml"
    (tmp_path / "run.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"field 'plant_robot': expected a manifest with 'file' "
                                         r"\('run\.plant-robot\.yaml'\)"):
        SimulationResult.load(tmp_path, "run")


def test_a_plant_robot_that_does_not_fit_the_log_is_not_saved(runs, tmp_path):
    import dataclasses

    _, res = runs["pulleys"]
    bad = dataclasses.replace(res, plant_robot=cdpr.models.load("ipanema2"))
    with pytest.raises(ValueError, match="the plant robot .* does not fit the log"):
        bad.save(tmp_path, "bad")
    assert not list(tmp_path.iterdir())


def test_cli_simulate_names_both_robots(tmp_path):
    d = case_dict()
    d["duration"] = 0.05
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(d))
    r = CliRunner().invoke(main, ["simulate", str(tmp_path / "case.yaml"), "--out", str(tmp_path / "out"), "--quiet"])
    assert r.exit_code == 0, r.output
    assert "the plant runs the robot 'paper-planar-pulleys' (plant.robot); the controller models 'paper-planar'" \
        in r.output
    assert "in the plant (its robot at its pose and tensions" in r.output and ".plant-robot.yaml" in r.output
    assert (tmp_path / "out" / "c.plant-robot.yaml").is_file()
    bad = case_dict(robot="ipanema2")
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(bad))
    r = CliRunner().invoke(main, ["simulate", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "o2")])
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and "field 'plant.robot'" in lines[0], r.output


def test_two_process_plant_is_built_from_the_plant_robot(tmp_path):
    from cdpr.realtime.runs import make_served_plant, plant_spec

    (tmp_path / "case.yaml").write_text(yaml.safe_dump(case_dict()))
    spec = plant_spec(str(tmp_path / "case.yaml"))
    assert spec.robot.name == "paper-planar-pulleys"
    assert make_served_plant(spec).robot is spec.robot
    assert plant_spec("tracking_lbsc").robot.name == "paper-planar"  # a case without one: its robot


def test_shipped_pulley_cases_switch_plants_with_one_word():
    """The pulley studies' cases name their plant's type once: 'own' today, 'mujoco' for the
    MuJoCo virtual prototype (the same plant.robot)."""
    for name in ("pulleys_tracking_point", "pulleys_spatial_homed"):
        data = yaml.safe_load(case_path(name).read_text())
        assert data["plant"]["type"] == "own"
        data["plant"]["type"] = "mujoco"
        c = case_from_dict(data, f"{name}.yaml")
        assert c.plant == "mujoco" and c.plant_robot is not None and c.plant_robot.has_pulleys
