"""The model zoo: robot files shipped with cdpr.

``cdpr.models.list_models()`` lists them; ``cdpr.models.load("paper_planar")`` or
``cdpr.models.paper_planar()`` loads one; ``cdpr.models.path("ipanema2")`` gives the file;
``cdpr.models.source("caspr_cogiro")`` says where a model comes from.  The ``caspr_*``
models are converted from CASPR's model files (BSD-3; licence in ``CASPR_LICENSE``).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .._files import load_yaml_file, short_repr
from ..robot import CableRobot
from ..robot_file import RobotFileError, load_robot

__all__ = ["list_models", "load", "path", "describe", "source", "resolve"]


def _dir() -> Path:
    return Path(str(resources.files(__package__)))


def list_models() -> list[str]:
    """Names of the shipped models (file stems), sorted."""
    return sorted(p.stem for p in _dir().glob("*.yaml"))


def path(name: str) -> Path:
    """Path of a shipped model file; ``ValueError`` naming the known models if unknown."""
    p = _dir() / f"{name}.yaml"
    if not p.is_file():
        raise ValueError(f"unknown model {name!r}; known models: {', '.join(list_models())}")
    return p


def load(name: str) -> CableRobot:
    """Load a shipped model by name."""
    return load_robot(path(name))


def resolve(spec: str | os.PathLike, label: str | None = None, base: str | os.PathLike | None = None) -> CableRobot:
    """A robot from a robot file's path or a shipped model's name (what the command line takes).

    A path that exists, or a name ending in ``.yaml``/``.yml``, is read as a robot file (a
    relative path from the folder ``base`` when it is given, as a case file's ``robot``
    field is, else from the working directory); otherwise ``spec`` is a shipped model's
    name.  Refused with a ``ValueError`` that starts with ``label`` (default ``spec``) and
    names the path it looked for, whole: a robot file that does not exist, a name that is
    neither a file nor a model, and the name of a shipped case (the message names the
    case's robot and the command that runs the case).  A robot file that cannot be loaded
    raises :class:`~cdpr.robot_file.RobotFileError` (a case file given here says so)."""
    text = os.fspath(spec)
    where = text if label is None else label
    p = Path(text)
    relative = base is not None and not p.is_absolute()
    if relative:
        p = Path(base) / p  # type: ignore[arg-type]
    if os.path.lexists(p):  # whatever it is: load_robot refuses a directory, a FIFO, a device
        return load_robot(p)
    if p.suffix in (".yaml", ".yml"):
        taken = f" ({text!r} is taken relative to the folder {base})" if relative else ""
        raise RobotFileError(f"{where}: no such robot file {p}{taken}")
    if text in list_models():
        return load(text)
    case_robot = _shipped_case_robot(text)
    if case_robot is not None:
        raise RobotFileError(f"{where}: {text!r} is a shipped case, not a robot; its robot is {case_robot}; "
                             f"run the case with `cdpr simulate {text}` or look at its robot with "
                             f"`cdpr info {case_robot}`")
    raise RobotFileError(f"{where}: no such robot file or model (models: {', '.join(list_models())})")


def _shipped_case_robot(name: str) -> str | None:
    """The ``robot`` field of the shipped case called ``name`` (as it is written), None when no
    shipped case has that name.  The cases are read from their folder in the package without
    importing :mod:`cdpr.cases` (which sits above this module)."""
    folder = Path(str(resources.files("cdpr"))) / "cases"
    if name not in {q.stem for q in folder.glob("*.yaml")}:
        return None
    data = load_yaml_file(folder / f"{name}.yaml", "case file")
    robot = data.get("robot") if isinstance(data, dict) else None
    return robot if isinstance(robot, str) else short_repr(robot)


def describe() -> list[tuple[str, str, int, str]]:
    """(name, motion, n_cables, first line of description) for each model."""
    rows = []
    for name in list_models():
        r = load(name)
        rows.append((name, r.motion.name, r.n_cables, r.description.strip().split(". ")[0]))
    return rows


def source(name: str) -> str:
    """Where a shipped model comes from: its ``notes["source"]`` (e.g. a CASPR model), else ``"cdpr"``."""
    return load(name).notes.get("source", "cdpr")


def __getattr__(name: str) -> CableRobot:  # cdpr.models.paper_planar() etc.
    if name.startswith("_"):
        raise AttributeError(name)
    if (_dir() / f"{name}.yaml").is_file():
        return lambda: load(name)  # type: ignore[return-value]
    raise AttributeError(f"module 'cdpr.models' has no attribute {name!r}")
