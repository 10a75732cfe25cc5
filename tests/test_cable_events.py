"""Cable failures (issue 9, item 18): case-file events honoured by both plants and the
compiled loop; the controller told, redistributing over the remaining cables; a run that
cannot go on says so."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

import cdpr
from cdpr.cases import CaseFileError, load_case, run_case
from cdpr.control import FeedbackLinearizationController, LinearTrajectory
from cdpr.sim import CableEvent, OwnPlant, simulate


@pytest.fixture(scope="module")
def case():
    return load_case("cable_break")


@pytest.fixture(scope="module")
def runs(case):
    return {plant: run_case(case, plant=plant) for plant in ("own", "mujoco")}


def _after(res, t):
    return res.time >= t - 1e-12


@pytest.mark.parametrize("plant", ["own", "mujoco"])
def test_item18_the_plant_drops_the_broken_cable(runs, case, plant):
    res = runs[plant]
    e = case.events[0]
    later = res.time > e.time + 1e-9  # actual tensions are logged before the step's command
    assert res.completed, res.message
    assert np.all(res.actual[later, e.cable] == 0.0) and np.all(res.slack[later, e.cable])
    assert np.all(res.actual[(res.time > 0) & ~_after(res, e.time), e.cable] > 0.0)  # step 0: no command yet
    assert res.metadata["events"] == [e.as_dict()]


def test_item18_the_controller_redistributes_once_told(runs, case):
    res = runs["own"]
    e = case.events[0]
    told = _after(res, e.time + e.detected_after)
    before_told = _after(res, e.time) & ~told
    assert np.all(res.commanded[told, e.cable] == 0.0)
    assert np.all(res.commanded[before_told, e.cable] > 0.0)  # not yet noticed: still commanded
    # the commanded tensions of the seven cables produce the controller's wrench: the platform recovers
    assert res.position_error[told][-1] < 1e-6 and res.position_error[_after(res, e.time)].max() > 1e-5
    # the bound held before the break and, once the seven cables are commanded, after it
    bound = res.metadata["sigma_min"]
    settled = _after(res, e.time + e.detected_after + 0.05)
    assert res.lam_min[~_after(res, e.time)].min() >= bound - 1e-6 and res.lam_min[settled].min() >= bound - 1e-6


def test_item18_own_and_mujoco_agree_through_the_break(runs):
    a, b = runs["own"], runs["mujoco"]
    np.testing.assert_allclose(a.position_error, b.position_error, atol=2e-5)
    assert abs(a.position_error.max() - b.position_error.max()) < 0.1 * a.position_error.max()


@pytest.mark.parametrize("mode", ["force", "length"])
def test_item18_compiled_loop_honours_events_like_the_python_loop(mode):
    """Paper robot (r = 1, the compiled loop): a lower cable breaks; the compiled loop runs
    up to the event and the step-by-step loop from there, with the same log as the Python loop."""
    P = cdpr.models.load("paper_planar")
    traj = LinearTrajectory(P.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))
    logs = []
    for compiled in (True, False):
        ctl = FeedbackLinearizationController(P, traj, [100.0] * 3, [20.0] * 3, tension_method="lbsc",
                                              tension_options={"sigma_min": 10.0}, winch_mode=mode)
        res = simulate(ctl, OwnPlant(P, mode), 0.3, 1e-3, initial_pose=[0.5, 0.5, 0.0], compiled=compiled,
                       events=[CableEvent(0.1, 0, "cable_break")], max_failure_fraction=1.0)
        logs.append(res)
    a, b = logs
    assert len(a.time) == len(b.time) == 300
    for f in ("pose", "commanded", "actual", "lam_min"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-9, err_msg=f)
    assert np.all(a.actual[a.time > 0.1 + 1e-9, 0] == 0.0)


def test_item18_remaining_cables_that_cannot_hold_say_so(case):
    """At the home pose the seven cables left after an upper cable breaks cannot hold gravity."""
    P = case.robot
    home = P.home()
    traj = LinearTrajectory(P.motion, home, np.zeros(6))
    ctl = FeedbackLinearizationController(P, traj, 100.0, 20.0, tension_method="lp", winch_mode="length",
                                          tension_options={"tension_min": 10.0})
    res = simulate(ctl, OwnPlant(P, "length"), 0.5, 1e-3, initial_pose=home,
                   events=[CableEvent(0.1, 0, "cable_break")])
    assert not res.completed
    assert "cable 1 (index 0) breaks at t = 0.1 s" in res.message
    assert "controller failed" in res.message or "left the workspace" in res.message


def test_item18_too_few_cables_left(case):
    P = cdpr.models.load("paper_planar")
    traj = LinearTrajectory(P.motion, np.array([0.55, 0.5, 0.0]), np.zeros(3))
    ctl = FeedbackLinearizationController(P, traj, [100.0] * 3, [20.0] * 3)
    res = simulate(ctl, OwnPlant(P), 0.05, 1e-3, initial_pose=[0.55, 0.5, 0.0],
                   events=[CableEvent(0.01, 0, "cable_break"), CableEvent(0.01, 1, "cable_break")])
    assert not res.completed
    assert any("fewer than the 3 degrees of freedom" in m for m in res.messages.values())


def test_item18_a_locked_winch_keeps_its_command():
    P = cdpr.models.load("paper_planar")
    traj = LinearTrajectory(P.motion, np.array([0.55, 0.5, 0.0]), np.array([0.0, 0.1, 0.0]))
    ctl = FeedbackLinearizationController(P, traj, [100.0] * 3, [20.0] * 3, winch_mode="length",
                                          tension_method="lbsc", tension_options={"sigma_min": 10.0})
    plant = OwnPlant(P, "length")
    res = simulate(ctl, plant, 0.3, 1e-3, initial_pose=[0.55, 0.5, 0.0],
                   events=[CableEvent(0.1, 2, "winch_lock")], max_failure_fraction=1.0)
    kind, held = plant.failed_cables[2]
    assert kind == "winch_lock" and plant.held_command[2] == held
    # the locked cable still pulls (a spring at its held rest length) and the controller counts on it
    later = res.time > 0.1 + 1e-9
    L = cdpr.cable_lengths(P, res.pose[later])[:, 2]
    np.testing.assert_allclose(res.actual[later, 2], np.maximum(P.cable_stiffness[2] * (L - held), 0.0), rtol=1e-9)
    assert res.position_error[-1] < res.position_error[later].max() + 1e-3


@pytest.mark.parametrize("events,field", [
    ([{"time": 1.0, "cable": 8, "kind": "cable_break"}], "events[0].cable"),
    ([{"time": 1.0, "cable": 1, "kind": "melts"}], "events[0].kind"),
    ([{"time": 5.0, "cable": 1, "kind": "cable_break"}], "events[0].time"),
    ([{"time": 1.0, "cable": 1}], "events[0].kind"),
    ([{"time": 1.0, "cable": 1, "kind": "cable_break", "when": 2}], "events[0].when"),
    ([{"time": 1.0, "cable": 1, "kind": "cable_break", "detected_after": -1}], "events[0].detected_after"),
    ([{"time": 1.0, "cable": 1, "kind": "cable_break"}, {"time": 1.5, "cable": 1, "kind": "winch_lock"}], "events"),
    ({"time": 1.0}, "events"),
])
def test_item18_bad_events_in_a_case_file_are_named(tmp_path, events, field):
    from importlib import resources

    data = yaml.safe_load((resources.files("cdpr.cases") / "cable_break.yaml").read_text())
    data["events"] = events
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(CaseFileError, match=re.escape(f"bad.yaml: field '{field}'")):
        load_case(tmp_path / "bad.yaml")


def test_item18_cable_named_by_its_name(tmp_path, case):
    from importlib import resources

    data = yaml.safe_load((resources.files("cdpr.cases") / "cable_break.yaml").read_text())
    data["events"] = [{"time": 1.0, "cable": case.robot.cable_names[4], "kind": "cable_break"}]
    (tmp_path / "named.yaml").write_text(yaml.safe_dump(data))
    assert load_case(tmp_path / "named.yaml").events[0].cable == 4


def test_item18_simulate_command_runs_the_case(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "cdpr", "simulate", "cable_break", "--out", str(tmp_path),
                           "--quiet", "--duration", "1.2"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "cable_break.png").exists()


def test_an_unknown_cable_name_is_refused_with_the_names(tmp_path, case):
    """It said "a cable index from 0 to 7 or a cable name; got 'nope'" without the names."""
    from importlib import resources

    data = yaml.safe_load((resources.files("cdpr.cases") / "cable_break.yaml").read_text())
    data["events"] = [{"time": 1.0, "cable": "nope", "kind": "cable_break"}]
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(CaseFileError) as exc:
        load_case(tmp_path / "bad.yaml")
    assert "'nope'" in str(exc.value) and case.robot.cable_names[0] in str(exc.value)
