"""Commands that run cases: ``cases``, ``simulate``, ``reproduce``."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ._base import CliError, friendly, main


@main.command("cases")
@friendly
def cases_cmd() -> None:
    """List the case files shipped with cdpr."""
    from ..cases import list_cases, load_case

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
    import numpy as np

    from .._progress import StepProgress
    from ..cases import load_case, run_case, run_length
    from ..plotting import plot_result, save_png
    from ..reproduce import case_metrics, percent, window_label

    c = load_case(case)
    dur, steps = run_length(c, duration, "--duration")  # checked before anything runs or is written
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)  # a folder that cannot be made is said before the run
    bar = StepProgress(steps, not quiet, desc="cdpr simulate")
    try:
        res = run_case(c, plant=plant, winch_mode=winch_mode, duration=dur, progress=bar.runner(c.name))
    finally:
        bar.close()
    res.save(outp, c.name)
    save_png(plot_result(res, title=c.title, paper_max_error_m=c.paper.get("max_error_m")), outp / f"{c.name}.png")
    m = case_metrics(res, c.metrics_window)
    lines = [f"{c.name}: {'completed' if res.completed else 'STOPPED: ' + res.message}",
             f"  peak position error {m['max_error_m']:.4g} m over {window_label(m)}, final {m['final_error_m']:.3g} m",
             f"  commanded tensions {m['min_commanded_tension_n']:.4g} to {m['max_commanded_tension_n']:.4g} N; "
             f"actual (plant) tensions {m['min_actual_tension_run_n']:.4g} to {m['max_actual_tension_n']:.4g} N, "
             f"at least one cable slack in {percent(m['slack_fraction'])} of the window's steps"]
    eig = f"  smallest stiffness eigenvalue {m['min_stiffness_eig']:.4g}"
    if m["bound"] is not None:
        held = "held" if m["bound_violations"] == 0 else f"NOT held at {m['bound_violations']} of {m['steps']} steps"
        eig += f" (LBSC bound {m['bound']:g}: {held})"
    lines.append(f"{eig}, solver failures {m['solver_failures']}")
    if c.max_tension_step is not None and len(res.commanded) > 1:
        worst = float(np.abs(np.diff(res.commanded, axis=0)).max())
        lines.append(f"  tension step bound {c.max_tension_step:g} N per control period: largest commanded step "
                     f"{worst:.4g} N")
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
@click.option("--jobs", type=int, default=None,
              help="worker processes for the runs (default: the machine's cores, at most 8; 1: one process)")
@friendly
def reproduce_cmd(what: str, out: str, plant: str | None, duration: float | None, quiet: bool,
                  jobs: int | None) -> None:
    """Reproduce a study: WHAT is 'paper' (the paper's Section V, Figs. 6-9, and more)."""
    from ..reproduce import check_reproduction, default_jobs, reproduce_paper, summary_lines

    if what != "paper":
        raise CliError(f"unknown study {what!r}; the one there is: paper")
    if jobs is not None and jobs < 1:
        raise CliError(f"--jobs {jobs}: expected a whole number of worker processes >= 1")
    check_reproduction(duration, what="--duration")  # before anything runs or is written
    if not quiet:
        click.echo("cdpr: the first run on a machine also compiles the numerical kernels (up to a minute); "
                   "later runs reuse them", err=True)
    metrics = reproduce_paper(out, plant=plant, duration=duration, progress=not quiet,
                              jobs=default_jobs() if jobs is None else jobs)
    click.echo(f"wrote {out}/: fig6.png ... fig9.png, fig9.gif, sweep.png, workspace.png, spatial_lbsc.png, "
               "point_mass_lbsc.png, cable_break.png, metrics.json, report.md, CSV files")
    click.echo("\n".join(summary_lines(metrics)))
