"""Robot files (YAML): reading with full validation, writing back.

Format (README.md, "Robot files")::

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
in the array form of the motion pattern), ``workspace_box`` (the box of platform
positions the robot is meant to work in, the default grid of a workspace analysis)::

    workspace_box:               # m, base frame; lower <= upper in each coordinate
      lower: [0.0, 0.0]
      upper: [1.0, 1.0]

Optional cable keys: ``name``, ``tension_limits``, ``pulley`` (a swivelling exit pulley,
docs/pulleys.md), ``length_offset`` (m >= 0, cable between the winch and the anchor,
added to every length) and ``winch`` (the winch drivetrain, all eight keys, docs/winches.md:
``drum_radius`` m, ``gear_ratio``, ``inertia`` kg m^2 motor side, ``viscous`` N m s/rad,
``coulomb`` N m, ``torque_max`` N m, ``speed_max`` rad/s motor side, ``encoder_counts`` per
motor revolution; the cable's tension limit becomes at most ``torque_max G / r``)::

      - anchor: [0.0, 1.0]
        attachment: [-0.05, 0.025]
        stiffness: 1000.0
        pulley: {radius: 0.03, axis: [0.0, 1.0]}  # m; the way the cable travels arriving at the anchor
        length_offset: 0.5

Optional cable keys for a cable with mass (docs/sag.md): ``mass_per_length`` (kg/m, >= 0;
a cable with mass is an elastic catenary under the robot's gravity, not over a pulley nor with
a length offset) and ``EA`` (N, > 0, the axial rigidity).  ``stiffness`` (N/m, the straight
cable's ``t = k (l - l0)``) may then be left out: it is ``EA`` over the cable's length at the
home pose.  Given both, both are kept (``stiffness`` for the straight-cable tools, ``EA`` for
the catenary); a massive cable given ``stiffness`` only has ``EA = stiffness`` times its length at
the home pose::

      - anchor: [-7.2, -5.4, 5.4]
        attachment: [0.5, -0.5, 0.0]
        mass_per_length: 0.011      # kg/m
        EA: 500000.0                # N

Anything else is refused.
"""

from __future__ import annotations

import os
import shlex
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ._files import MAX_FILE_BYTES, FileLoadError, atomic_write_text, load_yaml_file, load_yaml_text, short_repr
from .robot import MOTION_PATTERNS, CableRobot, RobotValidationError, _motion
from .winches import WINCH_FIELDS, winch_of

__all__ = ["RobotFileError", "ROBOT_ONLY_KEYS", "shown_name", "load_robot", "robot_from_dict", "robot_to_dict",
           "save_robot", "dump_robot"]

_TOP_KEYS = {"name", "motion", "gravity", "platform", "tension_limits", "cables",
             "description", "notes", "references", "home_pose", "workspace_box"}
_PLATFORM_KEYS = {"mass", "inertia", "center_of_mass"}
_CABLE_KEYS = {"anchor", "attachment", "stiffness", "tension_limits", "name", "pulley", "length_offset", "winch",
               "mass_per_length", "EA"}
_PULLEY_KEYS = {"radius", "axis"}
_WINCH_KEYS = set(WINCH_FIELDS)
_BOX_KEYS = {"lower", "upper"}
_NOTHING = object()
#: keys that a case file has and a robot file never has: a case file given as a robot file
_CASE_ONLY_KEYS = frozenset({"trajectory", "controller", "control_period", "plant", "duration", "robot"})
#: keys that a robot file has and a case file never has (:mod:`cdpr.cases` recognises a robot file by them)
ROBOT_ONLY_KEYS = frozenset({"motion", "platform", "cables", "tension_limits", "gravity"})


class RobotFileError(ValueError):
    """A robot file (or mapping) that cannot be loaded; the message names file and field."""


class _Checker:
    """The structure of a robot file: mappings, keys, lists and number types.

    Values (finite, positive, limits, inertia, point-mass rules, distinct cables) are
    checked once, by :func:`cdpr.robot.validate_robot` when the robot is built.
    """

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, expected: str, got: Any = _NOTHING) -> RobotFileError:
        return _file_error(self.source, field, expected, None if got is _NOTHING else short_repr(got))

    def mapping(self, field: str, value: Any, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(value, dict):
            raise self.fail(field or "<top level>", "a mapping", value)
        unknown = sorted(set(map(str, value)) - allowed)
        if unknown:
            prefix = f"{field}." if field else ""
            raise self.fail(prefix + short_repr(unknown[0], 40).strip("'\""),
                            f"no such key (allowed: {', '.join(sorted(allowed))})")
        for key in sorted(required):
            if key not in value:
                prefix = f"{field}." if field else ""
                raise self.fail(prefix + key, "a value (required key is missing)")
        return value

    def number(self, field: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(field, "a number", value)
        try:
            return float(value)
        except OverflowError:  # an integer beyond the float range
            raise self.fail(field, "a finite number", value) from None

    def vector(self, field: str, value: Any, size: int) -> list[float]:
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise self.fail(field, f"a list of {size} numbers", value)
        return [self.number(f"{field}[{i}]", v) for i, v in enumerate(value)]


def _file_error(source: str, field: str, expected: str, got: str | None) -> RobotFileError:
    where = f"{source}: " if source else ""
    tail = "" if got is None else f"; got {got}"
    return RobotFileError(f"{where}field '{field}': expected {expected}{tail}")


_CABLE_FIELDS = {"anchors": "anchor", "attachments": "attachment", "cable_stiffness": "stiffness",
                 "cable_names": "name", "pulley_radii": "pulley.radius", "pulley_axes": "pulley.axis",
                 "length_offsets": "length_offset", "cable_mass_per_length": "mass_per_length", "cable_ea": "EA"}
_TOP_FIELDS = {"name": "name", "motion": "motion", "mass": "platform.mass", "inertia": "platform.inertia",
               "center_of_mass": "platform.center_of_mass", "gravity": "gravity", "home_pose": "home_pose",
               "description": "description", "notes": "notes", "references": "references", "cables": "cables"}


def _file_field(path: tuple, default_limits: list[bool]) -> str:
    """A :class:`~cdpr.robot.RobotValidationError` path as the robot file's field name."""
    head, *index = path
    if head == "winches":
        if not index:
            return "cables"
        return f"cables[{index[0]}].winch" + "".join(f".{j}" for j in index[1:])
    if head in ("tension_min", "tension_max", "tension_limits"):
        if not index:
            return "tension_limits"
        i = index[0]
        field = "tension_limits" if default_limits[i] else f"cables[{i}].tension_limits"
        return field + {"tension_min": "[0]", "tension_max": "[1]", "tension_limits": ""}[head]
    if head in _CABLE_FIELDS:
        if not index:
            return "cables"
        return f"cables[{index[0]}].{_CABLE_FIELDS[head]}" + "".join(f"[{j}]" for j in index[1:])
    return _TOP_FIELDS.get(head, str(head)) + "".join(f".{j}" if isinstance(j, str) else f"[{j}]" for j in index)


def _inertia(ck: _Checker, value: Any, rot_dof: int) -> Any:
    field = "platform.inertia"
    if rot_dof == 1:
        return ck.number(field, value)
    if isinstance(value, (list, tuple)) and len(value) == 3 and not any(isinstance(v, (list, tuple)) for v in value):
        return np.diag(ck.vector(field, value, 3))
    if isinstance(value, (list, tuple)) and len(value) == 3:
        return np.array([ck.vector(f"{field}[{i}]", row, 3) for i, row in enumerate(value)])
    raise ck.fail(field, "a 3x3 matrix or [Ixx, Iyy, Izz]", value)


def robot_from_dict(data: Any, source: str = "") -> CableRobot:
    """Build a :class:`CableRobot` from a parsed robot-file mapping, validating every field.

    The file's structure (keys, lists, number types) is checked here; the values are
    checked by the robot itself (:func:`cdpr.robot.validate_robot`, the one set of rules),
    whose errors come back as :class:`RobotFileError` naming ``source`` and the file's field.
    """
    ck = _Checker(source)
    _refuse_a_case(data, source)
    data = ck.mapping("", data, _TOP_KEYS, {"name", "motion", "platform", "cables"})
    try:
        mp = _motion(data["motion"]) if isinstance(data["motion"], str) else None
    except ValueError:
        mp = None
    if mp is None:
        raise ck.fail("motion", f"one of {', '.join(MOTION_PATTERNS)}", data["motion"])
    d = mp.dim

    gravity = ck.vector("gravity", data["gravity"], d) if "gravity" in data else None

    plat_required = {"mass"} if mp.is_point else {"mass", "inertia"}
    plat = ck.mapping("platform", data["platform"], _PLATFORM_KEYS, plat_required)
    mass = ck.number("platform.mass", plat["mass"])
    if mp.is_point:
        if "inertia" in plat:
            raise ck.fail("platform.inertia", f"no inertia for a {mp.name} point mass", plat["inertia"])
        inertia = None
    else:
        inertia = _inertia(ck, plat["inertia"], mp.rot_dof)
    com = ck.vector("platform.center_of_mass", plat["center_of_mass"], d) if "center_of_mass" in plat else None

    default_limits = ck.vector("tension_limits", data["tension_limits"], 2) if "tension_limits" in data else None

    cables = data["cables"]
    if not isinstance(cables, list) or not cables:
        raise ck.fail("cables", "a non-empty list of cables", cables)
    anchors, attachments, ks, tmin, tmax, names, uses_default = [], [], [], [], [], [], []
    radii, axes, offsets, winches, masses, eas = [], [], [], [], [], []
    for i, c in enumerate(cables):
        f = f"cables[{i}]"
        needs_k = not (isinstance(c, dict) and "EA" in c)
        c = ck.mapping(f, c, _CABLE_KEYS, {"anchor"} | ({"stiffness"} if needs_k else set())
                       | (set() if mp.is_point else {"attachment"}))
        anchors.append(ck.vector(f"{f}.anchor", c["anchor"], d))
        attachments.append(ck.vector(f"{f}.attachment", c["attachment"], d) if "attachment" in c else [0.0] * d)
        masses.append(ck.number(f"{f}.mass_per_length", c["mass_per_length"]) if "mass_per_length" in c else 0.0)
        if "EA" in c:
            ea = ck.number(f"{f}.EA", c["EA"])
            if not (np.isfinite(ea) and ea > 0):  # 0 means "not given" to CableRobot; a file says so by leaving it out
                raise ck.fail(f"{f}.EA", "a positive finite number (N)", ea)
            eas.append(ea)
        else:
            eas.append(0.0)
        ks.append(ck.number(f"{f}.stiffness", c["stiffness"]) if "stiffness" in c else np.nan)
        if "tension_limits" in c:
            lo, hi = ck.vector(f"{f}.tension_limits", c["tension_limits"], 2)
        elif default_limits is not None:
            lo, hi = default_limits
        else:
            raise ck.fail(f"{f}.tension_limits", "tension limits here or a top-level 'tension_limits'")
        uses_default.append("tension_limits" not in c)
        tmin.append(lo)
        tmax.append(hi)
        names.append(c["name"] if "name" in c else f"cable {i + 1}")
        if "pulley" in c:
            pl = ck.mapping(f"{f}.pulley", c["pulley"], _PULLEY_KEYS, _PULLEY_KEYS)
            radius = ck.number(f"{f}.pulley.radius", pl["radius"])
            if not radius > 0:  # 0 is a point anchor for CableRobot; a file says so by giving no pulley
                raise ck.fail(f"{f}.pulley.radius", "a positive finite number (m; a cable without a pulley has "
                              "no 'pulley' key)", radius)
            radii.append(radius)
            axes.append(ck.vector(f"{f}.pulley.axis", pl["axis"], d))
        else:
            radii.append(0.0)
            axes.append([0.0] * d)
        offsets.append(ck.number(f"{f}.length_offset", c["length_offset"]) if "length_offset" in c else 0.0)
        if "winch" in c:
            wm = ck.mapping(f"{f}.winch", c["winch"], _WINCH_KEYS, _WINCH_KEYS)
            winches.append([ck.number(f"{f}.winch.{k}", wm[k]) for k in WINCH_FIELDS])
            if winches[-1][0] == 0.0:  # a zero row means "no winch" to CableRobot
                raise ck.fail(f"{f}.winch.drum_radius", "a positive finite number (m; a cable without a winch has "
                              "no 'winch' key)", winches[-1][0])
        else:
            winches.append([0.0] * len(WINCH_FIELDS))

    home = ck.vector("home_pose", data["home_pose"], mp.dof) if "home_pose" in data else None
    box = None
    if "workspace_box" in data:
        b = ck.mapping("workspace_box", data["workspace_box"], _BOX_KEYS, _BOX_KEYS)
        box = np.array([ck.vector(f"workspace_box.{k}", b[k], d) for k in ("lower", "upper")])
    notes = data.get("notes")
    if isinstance(notes, dict):
        notes = {str(k): v for k, v in notes.items()}
    try:
        fields: dict[str, Any] = dict(  # checked for structure above; CableRobot validates the values
            name=data["name"], motion=mp, anchors=np.array(anchors), attachments=np.array(attachments),
            cable_stiffness=np.array(ks), tension_min=np.array(tmin), tension_max=np.array(tmax),
            mass=mass, inertia=inertia, center_of_mass=com, gravity=gravity, cable_names=names,
            home_pose=home, description=data.get("description"), notes=notes, references=data.get("references"),
            workspace_box=box, pulley_radii=np.array(radii), pulley_axes=np.array(axes),
            length_offsets=np.array(offsets), winches=np.array(winches),
            cable_mass_per_length=np.array(masses), cable_ea=np.array(eas),
        )
        derived = np.isnan(np.array(ks))  # stiffness left out (EA given): EA over the length at home
        if np.any(derived):
            fields["cable_stiffness"] = np.where(derived, 1.0, ks)
            lengths = CableRobot(**fields).cable_lengths(_home_of(fields, mp))
            bad = np.flatnonzero(derived & ~(lengths > 0.0))
            if bad.size:
                i = int(bad[0])
                raise ck.fail(f"cables[{i}].stiffness", "a stiffness (N/m): the cable has length 0 at the home "
                              "pose, so EA over that length gives none")
            fields["cable_stiffness"] = np.where(derived, np.array(eas) / np.where(derived, lengths, 1.0), ks)
        return CableRobot(**fields)
    except RobotValidationError as exc:
        raise _file_error(source, _file_field(exc.path, uses_default), exc.expected, exc.got) from None


def _home_of(fields: dict[str, Any], mp: Any) -> Any:
    """The home pose (array form) of the robot the fields describe: its ``home_pose``, else
    the anchors' centroid (as :meth:`CableRobot.home`)."""
    if fields["home_pose"] is not None:
        return np.asarray(fields["home_pose"], dtype=float)
    x = np.zeros(mp.dof)
    x[: mp.dim] = np.asarray(fields["anchors"], dtype=float).mean(axis=0)
    return x


def shown_name(value: Any, limit: int = 4096) -> str:
    """A file or model name for a message, whole (``repr``) when it is a string of at most
    ``limit`` characters (no path is that long), else bounded by :func:`short_repr`."""
    return repr(value) if isinstance(value, str) and len(value) <= limit else short_repr(value)


def _refuse_a_case(data: Any, source: str) -> None:
    """A case file's mapping (it has case keys and no ``cables``) is refused as what it is:
    the message names its robot and the command that runs it."""
    if not isinstance(data, dict) or "cables" in data or not (_CASE_ONLY_KEYS & set(data)):
        return
    what = f"{source}: is a case file" if source else "this mapping is a case"
    robot = f"its robot is {shown_name(data['robot'])}" if "robot" in data else "it names no robot"
    run = f"`cdpr simulate {shlex.quote(source)}`" if source else "cdpr.cases.case_from_dict"
    raise RobotFileError(f"{what}, not a robot file; {robot}; load the case with cdpr.cases.load_case or run it "
                         f"with {run}")


def load_robot(path: str | os.PathLike) -> CableRobot:
    """Read and validate a robot YAML file; :class:`RobotFileError` names file, field and expectation.

    Files over :data:`cdpr._files.MAX_FILE_BYTES` and YAML documents whose aliases expand
    beyond :data:`cdpr._files.MAX_YAML_NODES` nodes are refused before any value is used.
    """
    path = Path(path)
    try:
        data = load_yaml_file(path, "robot file")
    except FileLoadError as exc:
        raise RobotFileError(str(exc)) from None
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
        if robot.pulley_radii[i] > 0:
            c["pulley"] = {"radius": float(robot.pulley_radii[i]), "axis": _plain(robot.pulley_axes[i])}
        if robot.length_offsets[i] != 0:
            c["length_offset"] = float(robot.length_offsets[i])
        if robot.cable_mass_per_length[i] > 0:
            c["mass_per_length"] = float(robot.cable_mass_per_length[i])
        if robot.cable_ea[i] > 0:
            c["EA"] = float(robot.cable_ea[i])
        winch = winch_of(robot.winches, i)
        if winch is not None:
            c["winch"] = winch.as_dict()
        cables.append(c)
    out["cables"] = cables
    if robot.home_pose is not None:
        out["home_pose"] = _plain(robot.home_pose)
    if robot.workspace_box is not None:
        out["workspace_box"] = {"lower": _plain(robot.workspace_box[0]), "upper": _plain(robot.workspace_box[1])}
    if robot.notes:
        out["notes"] = dict(robot.notes)
    if robot.references:
        out["references"] = list(robot.references)
    return out


def dump_robot(robot: CableRobot) -> str:
    """The robot file text (YAML)."""
    return yaml.safe_dump(robot_to_dict(robot), sort_keys=False, width=100)


def save_robot(robot: CableRobot, path: str | os.PathLike) -> Path:
    """Write a robot file atomically (temporary name, then rename) with the ordinary file mode.

    The text is read back through :func:`robot_from_dict` before anything is written, so
    a file that :func:`load_robot` would refuse is never written (``RobotFileError``).
    """
    path = Path(path)
    text = dump_robot(robot)
    if len(text.encode("utf-8")) > MAX_FILE_BYTES:
        raise RobotFileError(f"{path}: the robot file would be over the limit of {MAX_FILE_BYTES} bytes; not written")
    try:
        robot_from_dict(load_yaml_text(text, str(path)), str(path))
    except (FileLoadError, RobotFileError) as exc:
        raise RobotFileError(f"not written, it would not load back: {exc}") from None
    atomic_write_text(path, text)
    return path
