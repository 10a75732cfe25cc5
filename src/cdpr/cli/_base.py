"""The ``cdpr`` command line: the group, its error handling and the helpers every command uses.

Every command reports bad input as one line on stderr and exits with status 2;
no traceback reaches the user.
"""

from __future__ import annotations

import functools
from pathlib import Path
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


def output_file(out: str | Path, option: str = "--out") -> Path:
    """The path of an output FILE given with ``option``, refused (CliError) unless its folder
    exists: a file output does not create folders, so a mistyped folder is an error, not a new
    tree (an output DIRECTORY, as ``simulate --out``, is created with its parents)."""
    path = Path(out)
    folder = path.parent
    if not folder.exists():
        raise CliError(f"{option} {str(path)!r}: the folder {str(folder)!r} does not exist "
                       "(create it first: a file output creates no folders)")
    if not folder.is_dir():
        raise CliError(f"{option} {str(path)!r}: {str(folder)!r} is not a folder")
    return path


def resolve_robot(spec: str):
    """A robot from a file path or the name of a shipped model (:func:`cdpr.models.resolve`)."""
    from .. import models

    return models.resolve(spec)


def _usage_line(exc: click.UsageError, ctx: click.Context | None) -> str:
    """A usage error of click (a bad choice, a value that is not a number, a missing argument,
    an option without its value, an unknown command or option) as the text of one
    ``cdpr: error: ...`` line: click's own words, then the command whose help says more, named
    ``cdpr ...`` however the program was started (not ``python -m cdpr``)."""
    names: list[str] = []
    c = exc.ctx if exc.ctx is not None else ctx
    while c is not None and c.parent is not None:
        names.append(c.info_name or "")
        c = c.parent
    command = " ".join(["cdpr", *reversed(names)])
    message = " ".join(exc.format_message().split())
    return f"{message.removesuffix('.')} (see '{command} --help')"


class _OneLineCommand(click.Command):
    """A command whose parse errors know the command: click raises some of them (an option
    without its value) with no context, which would name no command in the message."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as exc:
            if exc.ctx is None:
                exc.ctx = ctx
            raise


class _OneLineGroup(click.Group):
    """The group, with every usage error, its own (an unknown option) and a subcommand's (a
    bad choice, a value that is not a number, an option without its value, an unknown
    command), reported as one ``cdpr: error: ...`` line like every other error."""

    command_class = _OneLineCommand

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        try:
            return super().parse_args(ctx, args)
        except click.exceptions.NoArgsIsHelpError:
            raise  # plain ``cdpr``: the help
        except click.UsageError as exc:
            raise CliError(_usage_line(exc, ctx)) from None

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except click.exceptions.NoArgsIsHelpError:
            raise
        except click.UsageError as exc:
            raise CliError(_usage_line(exc, ctx)) from None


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
