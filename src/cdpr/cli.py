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
    from .cases import load_case, run_case
    from .reproduce import _Progress, _savefig, case_metrics

    if duration is not None and not duration > 0:
        raise CliError(f"--duration must be positive; got {duration}")
    c = load_case(case)
    dur = duration or c.duration
    bar = _Progress(int(round(dur / c.control_period)), not quiet)
    try:
        res = run_case(c, plant=plant, winch_mode=winch_mode, duration=dur, progress=bar.runner(c.name))
    finally:
        bar.close()
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    res.save(outp, c.name)
    _savefig(res.plot(title=c.title), outp / f"{c.name}.png")
    m = case_metrics(res, c.metrics_window)
    click.echo(f"{c.name}: {'completed' if res.completed else 'STOPPED: ' + res.message}")
    click.echo(f"  peak position error {m['max_error_m']:.4g} m in {m['window_s'][0]:g}-{m['window_s'][1]:g} s, "
               f"final {m['final_error_m']:.3g} m")
    click.echo(f"  tensions {m['min_tension_n']:.4g} to {m['max_tension_n']:.4g} N, smallest stiffness "
               f"eigenvalue {m['min_stiffness_eig']:.4g}, solver failures {m['solver_failures']}")
    click.echo(f"  wrote {outp / (c.name + '.csv')}, .json and .png")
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
    from .reproduce import reproduce_paper

    if what != "paper":
        raise CliError(f"unknown study {what!r}; the one there is: paper")
    if duration is not None and not duration > 0:
        raise CliError(f"--duration must be positive; got {duration}")
    if not quiet:
        click.echo("cdpr: the first run on a machine also compiles the numerical kernels (up to a minute); "
                   "later runs reuse them", err=True)
    metrics = reproduce_paper(out, plant=plant, duration=duration, progress=not quiet)
    c = metrics["cases"]
    click.echo(f"wrote {out}/: fig6.png ... fig9.png, sweep.png, metrics.json, report.md, CSV files")
    for n in ("disturbance", "disturbance_lbsc"):
        paper = c[n]["paper"].get("max_error_m")
        click.echo(f"  {n:17s} peak error {c[n]['max_error_m']:.3g} m (paper {paper:g} m)")
    click.echo(f"  LBSC bound 50 held: smallest eigenvalue {min(c['tracking_lbsc']['min_stiffness_eig'], c['disturbance_lbsc']['min_stiffness_eig']):.4g}")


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

    from .robot_file import atomic_write_text
    from .sim.mjcf import robot_to_mjcf

    if not step > 0:
        raise CliError(f"--step must be positive; got {step}")
    r = resolve_robot(robot)
    xml = robot_to_mjcf(r, winch_mode, step)
    mujoco.MjModel.from_xml_string(xml)  # refuse to write a model MuJoCo would not load
    path = Path(out) if out else Path(f"{Path(robot).stem}.xml")
    atomic_write_text(path, xml)
    click.echo(f"wrote {path} ({r.n_cables} tendons, {winch_mode} actuators); view with: python -m mujoco.viewer --mjcf={path}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
