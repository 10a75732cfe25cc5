"""Every field of every shipped case and robot file, replaced by a value of the wrong type, is a
ValueError naming that field, never a TypeError from deep inside (issue 18 item 12, issue 19
item 10: booleans are not numbers)."""

from __future__ import annotations

import copy
import re
from importlib import resources
from typing import Any, Iterator

import pytest
import yaml

import cdpr
from cdpr.cases import CaseFileError, case_from_dict, list_cases
from cdpr.robot_file import RobotFileError, robot_from_dict

#: the wrong values put in place of each field in turn
MUTANTS: dict[str, Any] = {"dict": {"k": 1.0}, "list": ["x"], "str": "x", "bool": True, "none": None,
                           "nan": float("nan")}


def _nodes(value: Any, label: str = "", keys: tuple = ()) -> Iterator[tuple[str, tuple]]:
    """(the field's name as messages give it, its keys from the top) for every node below the top."""
    if isinstance(value, dict):
        for k, v in value.items():
            name = f"{label}.{k}" if label else str(k)
            yield name, keys + (k,)
            yield from _nodes(v, name, keys + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            name = f"{label}[{i}]"
            yield name, keys + (i,)
            yield from _nodes(v, name, keys + (i,))


def _replaced(data: Any, keys: tuple, value: Any) -> Any:
    out = copy.deepcopy(data)
    node = out
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = copy.deepcopy(value)
    return out


def _names_the_field(message: str, label: str) -> bool:
    """The message names ``label`` itself or a field inside it (``label.x``, ``label[0]``)."""
    return any(f"field '{label}{end}" in message for end in ("'", ".", "["))


# --- case files -------------------------------------------------------------------------------------------------
def _case_data(name: str) -> dict:
    return yaml.safe_load((resources.files("cdpr.cases") / f"{name}.yaml").read_text())


#: (field, mutant) pairs that are valid by the documented format (docs/cases.md): an optional
#: field given as null, a free text, a flag
def _case_mutant_is_valid(label: str, mutant: str, data: dict) -> bool:
    optional = {"initial_pose", "figure", "disturbance", "events", "notes", "paper", "sensing"}
    if data["controller"].get("tension_method") != "lbsc":  # LBSC needs its bound, sigma_min
        optional.add("controller.tension_options")
    if mutant == "none" and label in optional:
        return True
    free_paper = label.startswith("paper.") and label != "paper.max_error_m"
    if mutant == "str" and (label in ("name", "title", "figure") or label.startswith("notes.") or free_paper):
        return True
    if mutant == "bool" and (label == "controller.compensate" or free_paper):
        return True
    return mutant == "dict" and label == "paper"  # {k: 1.0}: a reported quantity


CASE_FIELDS = [(case, label, keys) for case in list_cases() for label, keys in _nodes(_case_data(case))]


def test_the_walk_covers_the_case_format():
    labels = {label for _, label, _ in CASE_FIELDS}
    for expected in ("trajectory.center[1]", "trajectory.axes[0]", "disturbance.amplitude[1]", "disturbance.start",
                     "controller.kp", "controller.kd[2]", "controller.tension_options.sigma_min",
                     "events[0].cable", "events[0].detected_after", "plant.winch_mode", "metrics_window[1]",
                     "initial_pose[0]", "paper.max_error_m", "notes.gains", "trajectory.velocity[1]"):
        assert expected in labels, expected
    assert len(CASE_FIELDS) > 150


@pytest.mark.parametrize("case,label,keys", CASE_FIELDS, ids=[f"{c}:{lab}" for c, lab, _ in CASE_FIELDS])
def test_every_case_field_of_the_wrong_type_is_a_value_error_naming_it(case, label, keys):
    data = _case_data(case)
    for mutant, value in MUTANTS.items():
        bad = _replaced(data, keys, value)
        if _case_mutant_is_valid(label, mutant, data):
            case_from_dict(bad, f"{case}.yaml")
            continue
        try:
            case_from_dict(bad, f"{case}.yaml")
        except CaseFileError as exc:
            msg = str(exc)
            assert msg.startswith(f"{case}.yaml: ") and "\n" not in msg, (mutant, msg)
            assert _names_the_field(msg, label), (label, mutant, msg)
        else:
            pytest.fail(f"{case}: {label} = {value!r} ({mutant}) was accepted")


@pytest.mark.parametrize("label,value", [
    ("trajectory.velocity", [0.0, True, 0.0]), ("trajectory.start", [0.55, 0.5, False]),
    ("duration", True), ("control_period", True), ("plant.step", True), ("controller.kp", True),
    ("disturbance.amplitude", [0.0, True, 0.0]), ("disturbance.frequency", True), ("disturbance.start", True),
    ("metrics_window", [True, 1.0]), ("controller.tension_options.sigma_min", True),
    ("events", [{"time": True, "cable": 0, "kind": "cable_break"}]),
    ("events", [{"time": 1.0, "cable": True, "kind": "cable_break"}]),
    ("events", [{"time": 1.0, "cable": 0, "kind": "cable_break", "detected_after": True}]),
])
def test_booleans_are_not_numbers_in_a_case_file(label, value):
    data = _case_data("disturbance_lbsc")
    data.setdefault("events", None)
    keys = tuple(label.split("."))
    with pytest.raises(CaseFileError, match=f"field '{label}") as info:
        case_from_dict(_replaced(data, keys, value), "c.yaml")
    assert "True" in str(info.value) or "False" in str(info.value)


def test_keys_that_are_not_strings_are_named_not_a_type_error():
    data = _case_data("tracking")
    data[1] = "x"  # a YAML key 1: sorting it among the string keys raised TypeError
    with pytest.raises(CaseFileError, match="field '1': expected no such key"):
        case_from_dict(data, "c.yaml")
    data = _case_data("tracking")
    data["controller"]["tension_options"] = {2: 1.0, "cost": [1.0] * 4}
    with pytest.raises(CaseFileError, match="field 'controller.tension_options.2'"):
        case_from_dict(data, "c.yaml")
    data = _case_data("tracking")
    data["notes"] = {3: "text"}
    with pytest.raises(CaseFileError, match="field 'notes.3'"):
        case_from_dict(data, "c.yaml")


@pytest.mark.parametrize("option,value,field", [
    ("tension_min", [1.0, 2.0], "controller.tension_options.tension_min"),
    ("tension_min", -1.0, "controller.tension_options.tension_min"),
    ("tension_max", [100.0, 100.0, float("nan"), 100.0], "controller.tension_options.tension_max[2]"),
    ("cost", [1.0, 1.0], "controller.tension_options.cost"),
    ("beta", [[1.0]], "controller.tension_options.beta[0]"),
])
def test_tension_options_are_checked_at_load(option, value, field):
    data = _case_data("tracking")
    data["controller"]["tension_options"] = {option: value}
    with pytest.raises(CaseFileError, match=re.escape(f"field '{field}'")):
        case_from_dict(data, "c.yaml")
    data["controller"]["tension_options"] = {"tension_max": float("inf"), "cost": [1.0, 2.0, 1.0, 2.0]}
    case = case_from_dict(data, "c.yaml")
    assert case.tension_options["cost"] == [1.0, 2.0, 1.0, 2.0]


def test_an_event_after_the_duration_is_refused_at_load():
    """Issue 19 item 10: an event at or after the case's duration would never happen; refused when
    the case is read (a run called with a shorter duration is the results helper's warning)."""
    data = _case_data("cable_break")
    data["events"][0]["time"] = data["duration"]
    with pytest.raises(CaseFileError, match=r"field 'events\[0\].time'.*0 <= t < 2"):
        case_from_dict(data, "c.yaml")
    data["events"][0]["time"] = data["duration"] - 0.5
    assert case_from_dict(data, "c.yaml").events[0].time == 1.5


# --- robot files ------------------------------------------------------------------------------------------------
def _model_data(name: str) -> dict:
    return yaml.safe_load(cdpr.models.path(name).read_text())


def _robot_mutant_is_valid(label: str, mutant: str) -> bool:
    if mutant == "none" and label in ("description", "notes", "references"):
        return True
    if mutant == "list" and label == "references":  # ["x"]: a list of references
        return True
    text = label in ("name", "description") or label.startswith(("notes.", "references["))
    return mutant == "str" and (text or (label.startswith("cables[") and label.endswith("].name")))


#: every shipped model is walked; the CASPR conversions repeat the same format, one of them suffices
MODELS = [m for m in cdpr.models.list_models() if not m.startswith("caspr_")] + ["caspr_kntu_planar"]
ROBOT_FIELDS = [(m, label, keys) for m in MODELS for label, keys in _nodes(_model_data(m))]


@pytest.mark.parametrize("model,label,keys", ROBOT_FIELDS, ids=[f"{m}:{lab}" for m, lab, _ in ROBOT_FIELDS])
def test_every_robot_field_of_the_wrong_type_is_a_value_error_naming_it(model, label, keys):
    data = _model_data(model)
    for mutant, value in MUTANTS.items():
        bad = _replaced(data, keys, value)
        if _robot_mutant_is_valid(label, mutant):
            robot_from_dict(bad, f"{model}.yaml")
            continue
        try:
            robot_from_dict(bad, f"{model}.yaml")
        except RobotFileError as exc:
            msg = str(exc)
            assert msg.startswith(f"{model}.yaml: ") and "\n" not in msg, (mutant, msg)
            assert _names_the_field(msg, label), (label, mutant, msg)
        else:
            pytest.fail(f"{model}: {label} = {value!r} ({mutant}) was accepted")
