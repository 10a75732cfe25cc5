"""The ``cdpr`` command line: a thin face over the library.

Every command reports bad input as one line on stderr and exits with status 2;
no traceback reaches the user.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any, Callable

import click
import numpy as np

from . import __version__


class CliError(click.ClickException):
    exit_code = 2

    def show(self, file: Any = None) -> None:
        click.echo(f"cdpr: error: {self.format_message()}", err=True)


def friendly(fn: Callable) -> Callable:
    """Turn library errors (ValueError, OSError, KeyError) into one-line CLI errors."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except click.ClickException:
            raise
        except (ValueError, OSError, KeyError) as exc:
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise CliError(msg) from None

    return wrapper


def resolve_robot(spec: str):
    """A robot from a file path or the name of a shipped model."""
    from . import models
    from .robot_file import load_robot

    p = Path(spec)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return load_robot(p)
    if spec in models.list_models():
        return models.load(spec)
    raise ValueError(f"{spec}: no such robot file or model (models: {', '.join(models.list_models())})")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="cdpr")
def main() -> None:
    """cdpr: cable-driven parallel robots (kinematics, stiffness, LBSC, co-simulation)."""


@main.command("models")
@friendly
def models_cmd() -> None:
    """List the robot models shipped with cdpr."""
    from . import models

    for name, motion, n, desc in models.describe():
        click.echo(f"{name:14s} {motion:5s} {n:3d} cables  {desc}")


@main.command("info")
@click.argument("robot")
@click.option("--pose", help="pose as comma-separated numbers (array form); default: the home pose")
@click.option("--tension", type=float, default=None, help="uniform tension for the stiffness, N (default: min limit)")
@friendly
def info_cmd(robot: str, pose: str | None, tension: float | None) -> None:
    """Describe ROBOT (a robot file or a model name): motion, redundancy, closure, stiffness."""
    from .kinematics import wrench_closure
    from .stiffness import stiffness

    r = resolve_robot(robot)
    x = r.home() if pose is None else np.array([float(v) for v in pose.split(",")])
    click.echo(f"robot:        {r.name}")
    click.echo(f"motion:       {r.motion.name} ({r.dof} degrees of freedom)")
    red = r.redundancy
    click.echo(f"cables:       {r.n_cables} (degree of redundancy {red}{': none, fully determined' if red == 0 else ''})")
    click.echo(f"mass:         {r.mass:g} kg")
    click.echo(f"pose:         {np.array2string(x, precision=4)}")
    click.echo(f"lengths:      {np.array2string(r.cable_lengths(x), precision=4)} m")
    wc = wrench_closure(r, x)
    click.echo(f"closure:      {'yes' if wc.closure else 'no'} ({wc.message})")
    t = np.full(r.n_cables, r.tension_min.max() if tension is None else tension)
    S = stiffness(r, x, t)
    click.echo(f"stiffness at {t[0]:g} N per cable: eigenvalues of sym(K) "
               f"{np.array2string(S.eigenvalues, precision=4)} (N/m, N m/rad)")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
