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
from ._files import short_repr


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


@main.command("models")
@friendly
def models_cmd() -> None:
    """List the robot models shipped with cdpr."""
    from . import models

    for name, motion, n, desc in models.describe():
        click.echo(f"{name:14s} {motion:5s} {n:3d} cables  {desc}")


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


@main.command("info")
@click.argument("robot")
@click.option("--pose", help="pose as comma-separated numbers (array form); default: the home pose")
@click.option("--tension", type=float, default=None, help="uniform tension for the stiffness, N (default: min limit)")
@friendly
def info_cmd(robot: str, pose: str | None, tension: float | None) -> None:
    """Describe ROBOT (a robot file or a model name): motion, redundancy, closure, stiffness."""
    from .kinematics import wrench_closure
    from .stiffness import stiffness

    if tension is not None and not (np.isfinite(tension) and tension >= 0):
        raise CliError(f"--tension {tension:g} N: expected a finite tension >= 0 N (cables only pull)")
    r = resolve_robot(robot)
    x = r.home() if pose is None else _parse_pose(pose, r)
    # everything is computed before anything is printed: an error leaves no half report
    try:
        lengths = r.cable_lengths(x)
        wc = wrench_closure(r, x)
        t = np.full(r.n_cables, r.tension_min.max() if tension is None else tension)
        S = stiffness(r, x, t)
    except ValueError as exc:
        if pose is None:
            raise
        raise CliError(f"--pose {short_repr(pose)}: {str(exc).strip().splitlines()[0]}") from None
    red = r.redundancy
    lines = [
        f"robot:        {r.name}",
        f"motion:       {r.motion.name} ({r.dof} degrees of freedom)",
        f"cables:       {r.n_cables} (degree of redundancy {red}{': none, fully determined' if red == 0 else ''})",
        f"mass:         {r.mass:g} kg",
        f"pose:         {np.array2string(x, precision=4)}",
        f"lengths:      {np.array2string(lengths, precision=4)} m",
        f"closure:      {'yes' if wc.closure else 'no'} ({wc.message})",
        f"stiffness at {t[0]:g} N per cable: eigenvalues of sym(K) "
        f"{np.array2string(S.eigenvalues, precision=4)} ({'N/m' if r.motion.is_point else 'N/m, N m/rad'})",
    ]
    click.echo("\n".join(lines))


@main.command("cases")
@friendly
def cases_cmd() -> None:
    """List the case files shipped with cdpr."""
    from .cases import list_cases, load_case

    for name in list_cases():
        click.echo(f"{name:18s} {load_case(name).title}")


@main.command("simulate")
@click.argument("case")
@click.option("--out", type=click.Path(file_okay=False), default="out", show_default=True,
              help="folder for <case>.csv, <case>.json and <case>.png")
@click.option("--plant", type=click.Choice(["own", "mujoco"]), default=None, help="override the case's plant")
@click.option("--winch-mode", type=click.Choice(["force", "length"]), default=None, help="override the winch mode")
@click.option("--duration", type=float, default=None, help="override the duration, s")
@click.option("--quiet", is_flag=True, help="no progress bar")
@friendly
def simulate_cmd(case: str, out: str, plant: str | None, winch_mode: str | None, duration: float | None,
                 quiet: bool) -> None:
    """Run CASE (a case file or the name of a shipped case) and save its log and figure."""
    from .cases import load_case, run_case, run_length
    from .plotting import plot_result
    from .reproduce import _pct, _Progress, _savefig, case_metrics, window_label

    c = load_case(case)
    dur, steps = run_length(c, duration, "--duration")  # checked before anything runs or is written
    bar = _Progress(steps, not quiet)
    try:
        res = run_case(c, plant=plant, winch_mode=winch_mode, duration=dur, progress=bar.runner(c.name))
    finally:
        bar.close()
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    res.save(outp, c.name)
    _savefig(plot_result(res, title=c.title, paper_max_error_m=c.paper.get("max_error_m")), outp / f"{c.name}.png")
    m = case_metrics(res, c.metrics_window)
    lines = [f"{c.name}: {'completed' if res.completed else 'STOPPED: ' + res.message}",
             f"  peak position error {m['max_error_m']:.4g} m over {window_label(m)}, final {m['final_error_m']:.3g} m",
             f"  commanded tensions {m['min_commanded_tension_n']:.4g} to {m['max_commanded_tension_n']:.4g} N; "
             f"actual (plant) tensions {m['min_actual_tension_run_n']:.4g} to {m['max_actual_tension_n']:.4g} N, "
             f"at least one cable slack in {_pct(m['slack_fraction'])} of the window's steps"]
    eig = f"  smallest stiffness eigenvalue {m['min_stiffness_eig']:.4g}"
    if m["bound"] is not None:
        held = "held" if m["bound_violations"] == 0 else f"NOT held at {m['bound_violations']} of {m['steps']} steps"
        eig += f" (LBSC bound {m['bound']:g}: {held})"
    lines.append(f"{eig}, solver failures {m['solver_failures']}")
    lines.append(f"  wrote {outp / (c.name + '.csv')}, .json and .png")
    click.echo("\n".join(lines))
    if not res.completed:
        sys.exit(1)


@main.command("reproduce")
@click.argument("what")
@click.option("--out", type=click.Path(file_okay=False), default="out/paper", show_default=True,
              help="folder for the figures, metrics.json, CSV files and report.md")
@click.option("--plant", type=click.Choice(["own", "mujoco"]), default=None,
              help="plant for every run (default: the case files', the own plant)")
@click.option("--duration", type=float, default=None, help="shorten every run to this many s (for a quick look)")
@click.option("--quiet", is_flag=True, help="no progress bar")
@friendly
def reproduce_cmd(what: str, out: str, plant: str | None, duration: float | None, quiet: bool) -> None:
    """Reproduce a study: WHAT is 'paper' (the paper's Section V, Figs. 6-9, and more)."""
    from .reproduce import check_reproduction, reproduce_paper, summary_lines

    if what != "paper":
        raise CliError(f"unknown study {what!r}; the one there is: paper")
    check_reproduction(duration, what="--duration")  # before anything runs or is written
    if not quiet:
        click.echo("cdpr: the first run on a machine also compiles the numerical kernels (up to a minute); "
                   "later runs reuse them", err=True)
    metrics = reproduce_paper(out, plant=plant, duration=duration, progress=not quiet)
    click.echo(f"wrote {out}/: fig6.png ... fig9.png, sweep.png, metrics.json, report.md, CSV files")
    click.echo("\n".join(summary_lines(metrics)))


@main.command("export-mjcf")
@click.argument("robot")
@click.option("--mode", "winch_mode", type=click.Choice(["force", "length"]), default="force", show_default=True,
              help="actuators: tension motors (force) or rest-length position servos (length)")
@click.option("--step", type=float, default=1e-4, show_default=True, help="MuJoCo time step, s")
@click.option("--out", type=click.Path(dir_okay=False), default=None, help="output file (default ROBOT name .xml)")
@friendly
def export_mjcf_cmd(robot: str, winch_mode: str, step: float, out: str | None) -> None:
    """Write the MuJoCo model (MJCF) of ROBOT, ready for MuJoCo's viewer."""
    import mujoco

    from ._files import atomic_write_text
    from .sim.mjcf import robot_to_mjcf

    if not step > 0:
        raise CliError(f"--step must be positive; got {step}")
    r = resolve_robot(robot)
    xml = robot_to_mjcf(r, winch_mode, step)
    mujoco.MjModel.from_xml_string(xml)  # refuse to write a model MuJoCo would not load
    path = Path(out) if out else Path(f"{Path(robot).stem}.xml")
    atomic_write_text(path, xml)
    click.echo(f"wrote {path} ({r.n_cables} tendons, {winch_mode} actuators); "
               f"view with: python -m mujoco.viewer --mjcf={path}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
