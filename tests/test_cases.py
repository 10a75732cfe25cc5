"""The case layer refuses what would write outside the output folder or run without bound (issue 9, items 10, 13)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from cdpr.cases import (
    MAX_CONTROL_STEPS,
    MAX_PLANT_STEPS,
    CaseFileError,
    case_from_dict,
    case_path,
    load_case,
    run_case,
    run_length,
)

BASE = {
    "name": "c", "robot": "paper_planar",
    "trajectory": {"type": "line", "start": [0.55, 0.5, 0.0], "velocity": [0.0, 0.1, 0.0]},
    "duration": 0.01, "control_period": 0.001, "plant": {"type": "own", "step": 0.0001, "winch_mode": "length"},
    "controller": {"kp": 100.0, "kd": 20.0, "tension_method": "lp"},
}


def case_dict(**changes):
    d = copy.deepcopy(BASE)
    for k, v in changes.items():
        if k.startswith("plant_"):
            d["plant"][k[len("plant_"):]] = v
        else:
            d[k] = v
    return d


# --- item 10: a case name becomes a file name only after checking ---------------------------------------------

@pytest.mark.parametrize("name", ["../../x", "/tmp/x", "a/b", "a\\b", ".", "..", "", "a\x00b", "a\nb", "tab\there"])
def test_case_name_must_be_a_plain_file_name(name):
    with pytest.raises(CaseFileError, match="field 'name'"):
        case_from_dict(case_dict(name=name), "case.yaml")


@pytest.mark.parametrize("figure", ["../fig", "/abs/fig", ".."])
def test_figure_name_must_be_a_plain_file_name(figure):
    with pytest.raises(CaseFileError, match="field 'figure'"):
        case_from_dict(case_dict(figure=figure), "case.yaml")


def test_plain_names_are_accepted():
    c = case_from_dict(case_dict(name="my case-1.v2", figure="fig 10"), "case.yaml")
    assert c.name == "my case-1.v2" and c.figure == "fig 10"


def test_non_string_name_is_refused():
    with pytest.raises(CaseFileError, match="field 'name'"):
        case_from_dict(case_dict(name=["x"]), "case.yaml")


# --- item 13: run lengths are bounded, in the case layer -------------------------------------------------------

@pytest.fixture(scope="module")
def tracking():
    return load_case("tracking")


@pytest.mark.parametrize("duration,match", [
    (0, "finite, positive"),
    (0.0, "finite, positive"),
    (-1.0, "finite, positive"),
    (float("inf"), "finite, positive"),
    (float("nan"), "finite, positive"),
    (0.0001, "shorter than one control period"),
    (1e9, f"at most {MAX_CONTROL_STEPS:,} control steps"),
    (True, "a number of seconds"),
    ("2", "a number of seconds"),
])
def test_run_case_refuses_bad_durations(tracking, duration, match):
    with pytest.raises(ValueError, match=match) as exc:
        run_case(tracking, duration=duration)
    assert "\n" not in str(exc.value)


def test_duration_zero_is_not_the_full_case(tracking):
    # before: ``duration or case.duration`` ran the whole 2 s case for duration=0
    with pytest.raises(ValueError, match="duration 0"):
        run_case(tracking, duration=0)


def test_plant_step_limit_names_value_and_limit():
    # 2e5 control steps of 1 ms (within the limit), 100 plant steps of 10 us each: 2e7 plant steps
    c = case_from_dict(case_dict(plant_step=1e-5), "case.yaml")
    with pytest.raises(ValueError, match=f"at most {MAX_PLANT_STEPS:,} plant steps") as exc:
        run_length(c, 200.0)
    assert "duration 200 s" in str(exc.value) and "1e-05 s" in str(exc.value)
    assert run_length(c, 100.0) == (100.0, 100_000)


def test_one_control_period_is_the_shortest_run(tracking):
    assert run_length(tracking, 0.001) == (0.001, 1)
    res = run_case(tracking, duration=0.001)
    assert len(res.time) == 1


@pytest.mark.parametrize("step", [1e-9, 5e-324])
def test_tiny_plant_step_in_a_case_file_is_refused(step):
    with pytest.raises(CaseFileError, match="plant.step") as exc:
        case_from_dict(case_dict(duration=2.0, plant_step=step), "case.yaml")
    assert "plant steps" in str(exc.value)


def test_tiny_control_period_in_a_case_file_is_refused():
    d = case_dict(duration=2.0, control_period=1e-12)
    d["plant"]["step"] = 1e-12
    with pytest.raises(CaseFileError, match="control steps"):
        case_from_dict(d, "case.yaml")


@pytest.mark.parametrize("duration,match", [(1e9, "control steps"), (0.0005, "shorter than one control period")])
def test_case_file_duration_is_bounded(duration, match):
    with pytest.raises(CaseFileError, match=match):
        case_from_dict(case_dict(duration=duration), "case.yaml")


@pytest.mark.parametrize("win", [[1.0, 0.5], ["a", 1.0], [0.0, float("nan")]])
def test_metrics_window_is_checked(win):
    with pytest.raises(CaseFileError, match="metrics_window"):
        case_from_dict(case_dict(metrics_window=win), "case.yaml")


# --- item 14 (case part): a directory is not a case file ---------------------------------------------------------

def test_directory_is_not_a_case_file(tmp_path):
    d = tmp_path / "dir.yaml"
    d.mkdir()
    with pytest.raises(CaseFileError, match="directory") as exc:
        case_path(d)
    assert str(d) in str(exc.value)


def test_shipped_cases_round_trip_and_disturbance_window():
    c = load_case("disturbance")
    assert c.disturbance_window == (0.5, 1.5)
    assert load_case("tracking").disturbance_window is None
    text = yaml.safe_dump(case_dict())
    assert np.isfinite(case_from_dict(yaml.safe_load(text), "x").duration)


# --- issue 20: the pulley studies' cases -----------------------------------------------------------------------
PULLEY_STUDY_CASES = {
    "pulleys_tracking": ("tracking_lbsc", "paper_planar_pulleys", ["paper_planar", "paper_planar_homed",
                                                                   "paper_planar_pulleys"]),
    "pulleys_spatial": ("spatial_lbsc", "ipanema2_pulleys", ["ipanema2", "ipanema2_homed", "ipanema2_pulleys"]),
}


@pytest.mark.parametrize("stem", list(PULLEY_STUDY_CASES))
def test_pulley_cases_differ_only_in_the_controllers_model(stem):
    base, plant_robot, models = PULLEY_STUDY_CASES[stem]
    datas = []
    for variant, model in zip(("point", "homed", "pulleys"), models):
        c = load_case(f"{stem}_{variant}")
        assert c.robot_spec == model and c.plant_robot_spec == plant_robot and c.plant == "own"
        assert c.plant_robot.has_pulleys and c.robot.has_pulleys == (variant == "pulleys")
        data = yaml.safe_load(case_path(f"{stem}_{variant}").read_text())
        datas.append({k: v for k, v in data.items() if k not in ("name", "title", "robot", "notes")})
    assert datas[0] == datas[1] == datas[2]
    # and the motion, gains, bound and plant of the case they are built on
    ref = yaml.safe_load(case_path(base).read_text())
    for key in ("trajectory", "initial_pose", "duration", "control_period", "metrics_window", "controller"):
        assert datas[0][key] == ref[key], key
    assert {k: v for k, v in datas[0]["plant"].items() if k != "robot"} == ref["plant"]
    assert datas[0]["disturbance"] is None
