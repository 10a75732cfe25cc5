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
              help="folder for <case>.csv, <case>.json, <case>.robot.yaml and <case>.png")
@click.option("--plant", type=click.Choice(["own", "mujoco"]), default=None, help="override the case's plant")
@click.option("--winch-mode", type=click.Choice(["force", "length", "torque"]), default=None,
              help="override the winch mode")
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
    from ..reproduce import case_metrics

    c = load_case(case)
    dur, steps = run_length(c, duration, "--duration")  # checked before anything runs or is written
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)  # a folder that cannot be made is said before the run
    bar = StepProgress(steps, not quiet, desc="cdpr simulate")
    try:
        res = run_case(c, plant=plant, winch_mode=winch_mode, duration=dur, progress=bar.runner(c.name))
    finally:
        bar.close()
    warnings = _late_case_events(c, steps, res)
    res.save(outp, c.name)
    save_png(plot_result(res, title=c.title, paper_max_error_m=c.paper.get("max_error_m")), outp / f"{c.name}.png")
    m = case_metrics(res, c.metrics_window)
    lines = summary_lines(c.name, res, m, warnings, outp)
    if c.max_tension_step is not None and len(res.commanded) > 1:
        worst = float(np.abs(np.diff(res.commanded, axis=0)).max())
        lines.insert(-1, f"  tension step bound {c.max_tension_step:g} N per control period: largest commanded "
                         f"step {worst:.4g} N")
    if res.estimated:
        e = res.metadata["estimation"]
        lines.insert(-1, f"  encoder sensing: largest estimate error {1e3 * e['max_position_error']:.4g} mm"
                         + (f", {1e3 * e['max_rotation_error']:.4g} mrad" if res.motion in ("1R2T", "3R3T") else "")
                         + f"; forward kinematics failed on {e['fk_failures']} of {e['steps']} steps, "
                           f"{e['fk_iterations_per_step']:.3g} iterations per step")
    click.echo("\n".join(lines))
    if not res.completed:
        sys.exit(1)


def _late_case_events(case, steps: int, res) -> list[str]:
    """The result's warnings, with a line for the case's cable events at or after the run's
    end (a shortened ``--duration``), which did not happen; the line is added to the
    result's metadata too, so the stored result says so."""
    from ..sim.events import event_steps
    from ..sim.runner import late_event_warning

    late = [e for e, at in zip(case.events, event_steps(case.events, case.control_period)) if at >= steps]
    warnings = list(res.metadata.get("warnings") or [])
    if late:
        line = late_event_warning(late, steps * case.control_period, case.robot.cable_names)
        if line not in warnings:
            warnings.append(line)
            res.metadata["warnings"] = warnings
    return warnings


def summary_lines(name: str, res, m: dict, warnings: list[str], out: Path) -> list[str]:
    """What ``cdpr simulate`` prints about a run: its outcome and the plant that ran, warnings,
    the error, the tensions (a broken cable named as broken, not counted as slack), the
    stiffness against the LBSC bound on the steps whose tensions were solved."""
    import numpy as np

    from .._metrics import bound_counts, bound_verdict, measured_window
    from ..reproduce import percent, window_label
    from ..sim.events import CableEvent, describe_event

    meta = res.metadata or {}
    step = meta.get("plant_step")
    plant = f"{meta.get('plant', '?')} plant, {meta.get('winch_mode', '?')} winches" + (
        f", step {step:g} s" if isinstance(step, (int, float)) else "")
    lines = [f"{name}: {'completed' if res.completed else 'NOT COMPLETED: ' + res.message} ({plant})"]
    own = getattr(res, "plant_robot", None)
    if own is not None and res.robot is not None:
        lines.append(f"  the plant runs the robot {own.name!r} (plant.robot); the controller models "
                     f"{res.robot.name!r} (robot)")
    lines += [f"  warning: {w}" for w in warnings]
    lines.append(f"  peak position error {m['max_error_m']:.4g} m over {window_label(m)}, "
                 f"final {m['final_error_m']:.3g} m")
    k = len(res.time)
    breaks = [CableEvent(**e) for e in meta.get("events") or []  # those the run reached
              if e.get("kind") == "cable_break" and k and e["time"] <= res.time[-1] + 1e-12]
    gone = ""
    if breaks:
        gone = (f" (not counting the broken: {'; '.join(describe_event(e, res.cable_names) for e in breaks)})")
    lines.append(f"  commanded tensions {m['min_commanded_tension_n']:.4g} to {m['max_commanded_tension_n']:.4g} N; "
                 f"actual (plant) tensions {m['min_actual_tension_run_n']:.4g} to {m['max_actual_tension_n']:.4g} N, "
                 f"at least one cable slack in {percent(m['slack_fraction'])} of the window's steps{gone}")
    eig = f"  smallest stiffness eigenvalue {m['min_stiffness_eig']:.4g}"
    missed = res.wrench_missed
    if m["bound"] is not None:
        bound = float(m["bound"])
        verdict = bound_verdict(*bound_counts(res.lam_min, missed, bound))
        eig += f" (LBSC bound {bound:g}: {verdict})"
    lines.append(f"{eig}; controller failures (wrench not produced) on {int(missed.sum())} of {k} steps")
    if own is not None and k > 1:
        from ..reproduce import plant_eigenvalues

        w, _, _, _ = measured_window(res, meta.get("metrics_window", (0.0, float(res.time[-1]))))
        w[0] = False  # the first step logs the plant before any command
        lam = plant_eigenvalues(res, own)[w if np.any(w) else slice(1, None)]
        lines.append(f"  in the plant (its robot at its pose and tensions, over {window_label(m)}): smallest "
                     f"stiffness eigenvalue {float(lam.min()):.4g}")
    files = ".json, .robot.yaml, .plant-robot.yaml and .png" if own is not None else ".json, .robot.yaml and .png"
    lines.append(f"  wrote {out / (name + '.csv')}, {files}")
    return lines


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
    """Reproduce a study: WHAT is 'paper' (the paper's Section V, Figs. 6-9, and more) or
    'pulleys' (only its part on what an unmodelled pulley costs: pulleys.png, pulleys.md)."""
    from ..reproduce import PULLEY_CASES, check_reproduction, default_jobs, reproduce_paper, summary_lines

    if what not in ("paper", "pulleys"):
        raise CliError(f"unknown study {what!r}; the ones there are: paper, pulleys")
    if jobs is not None and jobs < 1:
        raise CliError(f"--jobs {jobs}: expected a whole number of worker processes >= 1")
    if what == "pulleys":
        from ..reproduce import reproduce_pulleys

        check_reproduction(duration, what="--duration", names=PULLEY_CASES)
        pm = reproduce_pulleys(out, plant=plant, duration=duration, progress=not quiet,
                               jobs=default_jobs() if jobs is None else jobs)
        click.echo(f"wrote {out}/: pulleys.png, pulleys.md, pulleys.json, CSV files")
        for n, m in pm.items():
            click.echo(f"  {n:26s} peak error {m['max_error_m']:.3g} m, tension error up to "
                       f"{m['max_tension_error_n']:.3g} N, smallest eigenvalue in the plant {m['plant_min_eig']:.4g}")
        return
    check_reproduction(duration, what="--duration")  # before anything runs or is written
    if not quiet:
        click.echo("cdpr: the first run on a machine also compiles the numerical kernels (up to a minute); "
                   "later runs reuse them", err=True)
    metrics = reproduce_paper(out, plant=plant, duration=duration, progress=not quiet,
                              jobs=default_jobs() if jobs is None else jobs)
    click.echo(f"wrote {out}/: fig6.png ... fig9.png, fig9.gif, sweep.png, workspace.png, spatial_lbsc.png, "
               "point_mass_lbsc.png, cable_break.png, pulleys.png, metrics.json, report.md, CSV files")
    click.echo("\n".join(summary_lines(metrics)))
