"""Robot files (YAML): reading with full validation, writing back.

Format (DESIGN.md section 7)::

    name: my-robot
    motion: 1R2T                 # 2T | 1R2T | 3T | 3R3T
    gravity: [0.0, -9.81]        # base frame, optional (default none)
    platform:
      mass: 1.0                  # kg
      inertia: 0.004             # kg m^2 about the COM: scalar (planar), 3x3 or [Ixx, Iyy, Izz]
      center_of_mass: [0.0, 0.0] # platform frame, optional
    tension_limits: [1.0, 500.0] # N, for all cables (a cable may override with its own)
    cables:
      - anchor: [0.0, 0.0]       # base frame
        attachment: [-0.05, -0.025]  # platform frame (omit for point masses)
        stiffness: 1000.0        # N/m

Optional top-level keys: ``description`` (text), ``notes`` (mapping of a topic to the
reason for a chosen value), ``references`` (list of citations), ``home_pose`` (m numbers
in the array form of the motion pattern).  Optional cable keys: ``name``,
``tension_limits``.  Anything else is refused.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .robot import MOTION_PATTERNS, CableRobot

__all__ = ["RobotFileError", "load_robot", "robot_from_dict", "robot_to_dict", "save_robot", "dump_robot"]

_TOP_KEYS = {"name", "motion", "gravity", "platform", "tension_limits", "cables",
             "description", "notes", "references", "home_pose"}
_PLATFORM_KEYS = {"mass", "inertia", "center_of_mass"}
_CABLE_KEYS = {"anchor", "attachment", "stiffness", "tension_limits", "name"}


class RobotFileError(ValueError):
    """A robot file (or mapping) that cannot be loaded; the message names file and field."""


class _Checker:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, expected: str, got: Any = None) -> RobotFileError:
        tail = "" if got is None else f"; got {got!r}"
        where = f"{self.source}: " if self.source else ""
        return RobotFileError(f"{where}field '{field}': expected {expected}{tail}")

    def mapping(self, field: str, value: Any, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(value, dict):
            raise self.fail(field or "<top level>", "a mapping", value)
        unknown = sorted(set(map(str, value)) - allowed)
        if unknown:
            prefix = f"{field}." if field else ""
            raise self.fail(prefix + unknown[0], f"no such key (allowed: {', '.join(sorted(allowed))})")
        for key in sorted(required):
            if key not in value:
                prefix = f"{field}." if field else ""
                raise self.fail(prefix + key, "a value (required key is missing)")
        return value

    def number(self, field: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(field, "a number", value)
        x = float(value)
        if not math.isfinite(x):
            raise self.fail(field, "a finite number", value)
        if positive and not x > 0:
            raise self.fail(field, "a positive number", value)
        if nonneg and x < 0:
            raise self.fail(field, "a non-negative number", value)
        return x

    def vector(self, field: str, value: Any, size: int) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise self.fail(field, f"a list of {size} numbers", value)
        return np.array([self.number(f"{field}[{i}]", v) for i, v in enumerate(value)])

    def limits(self, field: str, value: Any) -> tuple[float, float]:
        lo, hi = self.vector(field, value, 2)
        if lo < 0:
            raise self.fail(field, "a minimum tension >= 0 (cables only pull)", value)
        if lo > hi:
            raise self.fail(field, "[min, max] with min <= max", value)
        return float(lo), float(hi)

    def text(self, field: str, value: Any) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(field, "a non-empty string", value)
        return value


def _inertia(ck: _Checker, value: Any, rot_dof: int) -> np.ndarray:
    field = "platform.inertia"
    if rot_dof == 1:
        return np.array([[ck.number(field, value, positive=True)]])
    if isinstance(value, (list, tuple)) and len(value) == 3 and not isinstance(value[0], (list, tuple)):
        I = np.diag(ck.vector(field, value, 3))
    elif isinstance(value, (list, tuple)) and len(value) == 3:
        I = np.array([ck.vector(f"{field}[{i}]", row, 3) for i, row in enumerate(value)])
    else:
        raise ck.fail(field, "a 3x3 matrix or [Ixx, Iyy, Izz]", value)
    if not np.allclose(I, I.T, atol=1e-12 * max(1.0, np.abs(I).max())):
        raise ck.fail(field, "a symmetric matrix", I.tolist())
    if np.linalg.eigvalsh(I).min() <= 0:
        raise ck.fail(field, "a positive definite matrix", I.tolist())
    return I


def robot_from_dict(data: Any, source: str = "") -> CableRobot:
    """Build a :class:`CableRobot` from a parsed robot-file mapping, validating every field."""
    ck = _Checker(source)
    data = ck.mapping("", data, _TOP_KEYS, {"name", "motion", "platform", "cables"})
    name = ck.text("name", data["name"])
    motion_name = data["motion"]
    if motion_name not in MOTION_PATTERNS:
        raise ck.fail("motion", f"one of {', '.join(MOTION_PATTERNS)}", motion_name)
    mp = MOTION_PATTERNS[motion_name]
    d = mp.dim

    gravity = ck.vector("gravity", data["gravity"], d) if "gravity" in data else np.zeros(d)

    plat_required = {"mass"} if mp.is_point else {"mass", "inertia"}
    plat = ck.mapping("platform", data["platform"], _PLATFORM_KEYS, plat_required)
    mass = ck.number("platform.mass", plat["mass"], positive=True)
    if mp.is_point:
        if "inertia" in plat:
            raise ck.fail("platform.inertia", f"no inertia for a {mp.name} point mass", plat["inertia"])
        if "center_of_mass" in plat and np.any(ck.vector("platform.center_of_mass", plat["center_of_mass"], d)):
            raise ck.fail("platform.center_of_mass", f"the origin for a {mp.name} point mass", plat["center_of_mass"])
        inertia = np.zeros((0, 0))
        com = np.zeros(d)
    else:
        inertia = _inertia(ck, plat["inertia"], mp.rot_dof)
        com = ck.vector("platform.center_of_mass", plat["center_of_mass"], d) if "center_of_mass" in plat else np.zeros(d)

    default_limits = ck.limits("tension_limits", data["tension_limits"]) if "tension_limits" in data else None

    cables = data["cables"]
    if not isinstance(cables, list) or not cables:
        raise ck.fail("cables", "a non-empty list of cables", cables)
    if len(cables) < mp.dof:
        raise ck.fail("cables", f"at least {mp.dof} cables for {mp.name} ({mp.dof} degrees of freedom)",
                      f"{len(cables)} cables")
    anchors, attachments, ks, tmin, tmax, names = [], [], [], [], [], []
    for i, c in enumerate(cables):
        f = f"cables[{i}]"
        c = ck.mapping(f, c, _CABLE_KEYS, {"anchor", "stiffness"} | (set() if mp.is_point else {"attachment"}))
        anchors.append(ck.vector(f"{f}.anchor", c["anchor"], d))
        if "attachment" in c:
            b = ck.vector(f"{f}.attachment", c["attachment"], d)
            if mp.is_point and np.any(b):
                raise ck.fail(f"{f}.attachment", f"the origin for a {mp.name} point mass", c["attachment"])
        else:
            b = np.zeros(d)
        attachments.append(b)
        ks.append(ck.number(f"{f}.stiffness", c["stiffness"], positive=True))
        if "tension_limits" in c:
            lo, hi = ck.limits(f"{f}.tension_limits", c["tension_limits"])
        elif default_limits is not None:
            lo, hi = default_limits
        else:
            raise ck.fail(f"{f}.tension_limits", "tension limits here or a top-level 'tension_limits'")
        tmin.append(lo)
        tmax.append(hi)
        names.append(ck.text(f"{f}.name", c["name"]) if "name" in c else f"cable {i + 1}")
    for i in range(len(cables)):
        for j in range(i):
            if np.allclose(anchors[i], anchors[j]) and np.allclose(attachments[i], attachments[j]):
                raise ck.fail(f"cables[{i}]", f"a cable different from cables[{j}] (same anchor and attachment)")

    home = ck.vector("home_pose", data["home_pose"], mp.dof) if "home_pose" in data else None
    description = ck.text("description", data["description"]) if "description" in data else ""
    notes: dict[str, str] = {}
    if "notes" in data:
        raw = data["notes"]
        if not isinstance(raw, dict) or not all(isinstance(v, str) for v in raw.values()):
            raise ck.fail("notes", "a mapping of topic to text", raw)
        notes = {str(k): v for k, v in raw.items()}
    refs: list[str] = []
    if "references" in data:
        raw = data["references"]
        if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
            raise ck.fail("references", "a list of strings", raw)
        refs = list(raw)

    try:
        return CableRobot(
            name=name, motion=mp, anchors=np.array(anchors), attachments=np.array(attachments),
            cable_stiffness=np.array(ks), tension_min=np.array(tmin), tension_max=np.array(tmax),
            mass=mass, inertia=inertia, center_of_mass=com, gravity=gravity, cable_names=names,
            home_pose=home, description=description, notes=notes, references=refs,
        )
    except ValueError as exc:  # pragma: no cover - all checked above
        raise RobotFileError(f"{source}: {exc}") from exc


def load_robot(path: str | os.PathLike) -> CableRobot:
    """Read and validate a robot YAML file; :class:`RobotFileError` names file, field and expectation."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RobotFileError(f"{path}: no such robot file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotFileError(f"{path}: cannot read robot file ({exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RobotFileError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return robot_from_dict(data, str(path))


def _plain(x: np.ndarray) -> Any:
    return np.asarray(x, dtype=float).tolist()


def robot_to_dict(robot: CableRobot) -> dict[str, Any]:
    """The robot as a robot-file mapping (inverse of :func:`robot_from_dict`)."""
    mp = robot.motion
    out: dict[str, Any] = {"name": robot.name, "motion": mp.name}
    if robot.description:
        out["description"] = robot.description
    if np.any(robot.gravity):
        out["gravity"] = _plain(robot.gravity)
    plat: dict[str, Any] = {"mass": float(robot.mass)}
    if mp.rot_dof == 1:
        plat["inertia"] = float(robot.inertia[0, 0])
    elif mp.rot_dof == 3:
        plat["inertia"] = _plain(robot.inertia)
    if not mp.is_point:
        plat["center_of_mass"] = _plain(robot.center_of_mass)
    out["platform"] = plat
    same = np.all(robot.tension_min == robot.tension_min[0]) and np.all(robot.tension_max == robot.tension_max[0])
    if same:
        out["tension_limits"] = [float(robot.tension_min[0]), float(robot.tension_max[0])]
    cables = []
    for i in range(robot.n_cables):
        c: dict[str, Any] = {"name": robot.cable_names[i], "anchor": _plain(robot.anchors[i])}
        if not mp.is_point:
            c["attachment"] = _plain(robot.attachments[i])
        c["stiffness"] = float(robot.cable_stiffness[i])
        if not same:
            c["tension_limits"] = [float(robot.tension_min[i]), float(robot.tension_max[i])]
        cables.append(c)
    out["cables"] = cables
    if robot.home_pose is not None:
        out["home_pose"] = _plain(robot.home_pose)
    if robot.notes:
        out["notes"] = dict(robot.notes)
    if robot.references:
        out["references"] = list(robot.references)
    return out


def dump_robot(robot: CableRobot) -> str:
    """The robot file text (YAML)."""
    return yaml.safe_dump(robot_to_dict(robot), sort_keys=False, width=100)


def save_robot(robot: CableRobot, path: str | os.PathLike) -> Path:
    """Write a robot file atomically (temporary name, then rename)."""
    path = Path(path)
    atomic_write_text(path, dump_robot(robot))
    return path


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
