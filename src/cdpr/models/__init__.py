"""The model zoo: robot files shipped with cdpr.

``cdpr.models.list_models()`` lists them; ``cdpr.models.load("paper_planar")`` or
``cdpr.models.paper_planar()`` loads one; ``cdpr.models.path("ipanema2")`` gives the file;
``cdpr.models.source("caspr_cogiro")`` says where a model comes from.  The ``caspr_*``
models are converted from CASPR's model files (BSD-3; licence in ``CASPR_LICENSE``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..robot import CableRobot
from ..robot_file import load_robot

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


def resolve(spec: str, label: str | None = None) -> CableRobot:
    """A robot from a robot file's path or a shipped model's name (what the command line takes).

    A ``.yaml``/``.yml`` name or an existing path is read as a robot file; otherwise a
    model name.  ``ValueError`` starting with ``label`` (default ``spec``) when it is neither."""
    p = Path(spec)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return load_robot(p)
    if spec in list_models():
        return load(spec)
    raise ValueError(f"{label or spec}: no such robot file or model (models: {', '.join(list_models())})")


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
