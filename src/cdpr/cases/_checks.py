"""The checks of a case file's fields that are not a single number (:mod:`cdpr.cases`):
a robot file given as a case, tension options, notes and the paper's values.

Each check takes ``fail(field, expected, got)``, the case reader's maker of a
:class:`~cdpr.cases.CaseFileError` that names the file and the field.
"""

from __future__ import annotations

import shlex
from typing import Any

from .._files import FieldError, number_field
from ..robot import CableRobot
from ..robot_file import ROBOT_ONLY_KEYS, shown_name


def _robot_file_message(data: dict, source: str) -> str | None:
    """What to say of a robot file's mapping (robot keys and no ``trajectory``) given as a case;
    None for anything else."""
    if "trajectory" in data or not (ROBOT_ONLY_KEYS & set(data)):
        return None
    what = f"{source}: is a robot file" if source else "this mapping is a robot"
    name = data.get("name")
    called = f" (robot {shown_name(name, 200)})" if isinstance(name, str) else ""
    look = f"`cdpr info {shlex.quote(source)}`" if source else "cdpr.robot_from_dict"
    return (f"{what}{called}, not a case file; a case file names its robot in its 'robot' field; "
            f"look at the robot with {look} or cdpr.load_robot")


#: the value each tension option takes, by the sizes n (cables), m (degrees of freedom), r = n - m
def _option_shapes(n: int, m: int) -> dict[str, tuple[int, ...]]:
    return {"sigma_min": (), "tol": (), "cost": (n,), "reference": (n,), "beta": (n - m,), "weights": (m,),
            "desired_stiffness": (m, m)}


def _check_tension_option(fail, name: str, value: Any, robot: CableRobot) -> None:
    """A tension option's value: numbers (not booleans) of the shape the method takes;
    ``tension_min``/``tension_max`` a number or one per cable (N, ``tension_max`` may be
    ``.inf``).  An option without a known shape: a number or a list of numbers."""
    field = f"controller.tension_options.{name}"
    n = robot.n_cables
    if name in ("tension_min", "tension_max"):
        rule = {"minimum": 0.0, "infinite": name == "tension_max", "unit": " (N)"}
        if isinstance(value, list):
            if len(value) != n:
                raise fail(field, f"a number or a list of {n} numbers, one per cable (N)", value)
            for i, v in enumerate(value):
                _rule(fail, f"{field}[{i}]", v, rule)
        else:
            _rule(fail, field, value, rule)
        return
    shape = _option_shapes(n, robot.dof).get(name)
    _numbers_of_shape(fail, field, value, shape)


def _rule(fail, field: str, value: Any, rule: dict) -> float:
    try:
        return number_field(field, value, **rule)
    except FieldError as exc:
        raise fail(exc.field, exc.expected, value) from None


def _numbers_of_shape(fail, field: str, value: Any, shape: tuple[int, ...] | None) -> None:
    """``value`` a number (shape ``()``), a list of ``shape[0]`` such values, ...; ``shape``
    None: any rectangular nesting of numbers."""
    if shape == () or (shape is None and not isinstance(value, list)):
        _rule(fail, field, value, {})
        return
    size = None if shape is None else shape[0]
    what = "numbers" if shape is None else f"a list of {size}" + (" numbers" if len(shape) == 1 else " rows")
    if not isinstance(value, list) or (size is not None and len(value) != size) or not value:
        raise fail(field, what, value)
    for i, v in enumerate(value):
        _numbers_of_shape(fail, f"{field}[{i}]", v, None if shape is None else shape[1:])


def _notes(fail, raw: Any) -> dict[str, str]:
    """``notes``: a mapping of topic (a string) to text (a string); null: none."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise fail("notes", "a mapping of topic to text", raw)
    for k, v in raw.items():
        if not isinstance(k, str):
            raise fail(f"notes.{k}", "a topic that is a string (quote it)", k)
        if not isinstance(v, str):
            raise fail(f"notes.{k}", "text (a string)", v)
    return dict(raw)


def _paper(fail, raw: Any) -> dict[str, Any]:
    """``paper``: a mapping of a reported quantity (a string) to a finite number, a string or
    true/false; ``max_error_m`` (drawn in the figures) a positive number; null: none."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise fail("paper", "a mapping of reported quantities", raw)
    for k, v in raw.items():
        if not isinstance(k, str):
            raise fail(f"paper.{k}", "a quantity's name that is a string (quote it)", k)
        if k == "max_error_m":
            _rule(fail, "paper.max_error_m", v, {"positive": True, "unit": " (m)"})
        elif not isinstance(v, (str, bool)):
            _rule(fail, f"paper.{k}", v, {})
    return dict(raw)
