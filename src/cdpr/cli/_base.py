"""The ``cdpr`` command line: the group, its error handling and the helpers every command uses.

Every command reports bad input as one line on stderr and exits with status 2;
no traceback reaches the user.
"""

from __future__ import annotations

import functools
from typing import Any, Callable

import click
import numpy as np

from .. import __version__
from .._files import short_repr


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
    """A robot from a file path or the name of a shipped model (:func:`cdpr.models.resolve`)."""
    from .. import models

    return models.resolve(spec)


class _OneLineGroup(click.Group):
    """The group, with a subcommand's usage errors (a bad choice, a value that is not a
    number, an unknown command) reported as one line like every other error."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            where = exc.ctx.command_path if exc.ctx is not None else "cdpr"
            raise CliError(f"{where}: {exc.format_message()}") from None


@click.group(cls=_OneLineGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="cdpr")
def main() -> None:
    """cdpr: cable-driven parallel robots (kinematics, stiffness, LBSC, co-simulation)."""
    _numba_level_one()


def _numba_level_one() -> None:
    """The command line compiles the kernels at numba optimisation level 1 unless NUMBA_OPT
    is set: its first run compiles in about 40% less time and the benchmarks measure no
    slower code.  Set here, in the command's own process before its first kernel runs
    (numba reads the level when it starts compiling); ``import cdpr`` changes nothing."""
    import os

    if "NUMBA_OPT" not in os.environ:
        from numba.core import config

        os.environ["NUMBA_OPT"] = "1"
        config.reload_config()


def _parse_pose(text: str, robot) -> np.ndarray:
    """``--pose`` as an array-form pose of ``robot``; CliError naming the value otherwise."""
    m, motion = robot.dof, robot.motion.name
    parts = [p.strip() for p in text.split(",")]
    what = f"{m} comma-separated numbers (a {motion} pose: {', '.join(_coordinate_names(robot))})"
    try:
        x = np.array([float(p) for p in parts])
    except ValueError:
        raise CliError(f"--pose {short_repr(text)}: expected {what}") from None
    if x.shape != (m,):
        raise CliError(f"--pose {short_repr(text)}: expected {what}; got {len(parts)}")
    if not np.all(np.isfinite(x)):
        raise CliError(f"--pose {short_repr(text)}: expected finite numbers")
    return x


def _coordinate_names(robot) -> list[str]:
    return {"2T": ["x", "y"], "1R2T": ["x", "y", "phi"], "3T": ["x", "y", "z"],
            "3R3T": ["x", "y", "z", "rx", "ry", "rz"]}[robot.motion.name]
