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

    rows = models.describe()
    width = max([14] + [len(r[0]) for r in rows])
    for name, motion, n, desc in rows:
        click.echo(f"{name:{width}s} {motion:5s} {n:3d} cables  {desc}  [source: {models.source(name)}]")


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
    from ._progress import StepProgress
    from .cases import load_case, run_case, run_length
    from .plotting import plot_result, save_png
    from .reproduce import case_metrics, percent, window_label

    c = load_case(case)
    dur, steps = run_length(c, duration, "--duration")  # checked before anything runs or is written
    bar = StepProgress(steps, not quiet, desc="cdpr simulate")
    try:
        res = run_case(c, plant=plant, winch_mode=winch_mode, duration=dur, progress=bar.runner(c.name))
    finally:
        bar.close()
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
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
    from .reproduce import check_reproduction, default_jobs, reproduce_paper, summary_lines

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
    click.echo(f"wrote {out}/: fig6.png ... fig9.png, fig9.gif, sweep.png, workspace.png, metrics.json, "
               "report.md, CSV files")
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


@main.command("import-caspr")
@click.argument("bodies", type=click.Path(dir_okay=False))
@click.argument("cables", type=click.Path(dir_okay=False))
@click.option("--cable-set", default=None, help="id of the cable set (default: the file's default_cable_set)")
@click.option("--stiffness", type=float, default=None,
              help="stiffness of the ideal cables, N/m (default: chosen, with its reason in the notes)")
@click.option("--name", default=None, help="the robot's name (default: from the bodies file's name)")
@click.option("--out", type=click.Path(dir_okay=False), default=None, help="robot file to write (YAML)")
@click.option("--list-sets", is_flag=True, help="list the cable sets of CABLES and stop")
@friendly
def import_caspr_cmd(bodies: str, cables: str, cable_set: str | None, stiffness: float | None, name: str | None,
                     out: str | None, list_sets: bool) -> None:
    """Import a CASPR model (BODIES.xml and CABLES.xml) as a cdpr robot file."""
    from .caspr import list_cable_sets, load_caspr
    from .robot_file import save_robot

    if list_sets:
        ids, default = list_cable_sets(cables)
        for i in ids:
            click.echo(f"{i}{'  (default)' if i == default else ''}")
        return
    if out is None:
        raise CliError("--out ROBOT.yaml is required (or --list-sets to list the cable sets)")
    if stiffness is not None and not (np.isfinite(stiffness) and stiffness > 0):
        raise CliError(f"--stiffness {stiffness:g}: expected a positive finite stiffness, N/m")
    robot = load_caspr(bodies, cables, cable_set=cable_set, stiffness=stiffness, name=name)
    path = save_robot(robot, out)
    click.echo(f"wrote {path}: {robot.name}, {robot.motion.name}, {robot.n_cables} cables "
               f"({robot.notes['source']})")
    if stiffness is None and "stiffness" in robot.notes:
        click.echo("note: ideal cables have no stiffness in CASPR; a default was chosen (see the file's "
                   "notes.stiffness); give the real one with --stiffness", err=True)


def _parse_size(text: str, what: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels; CliError naming the option otherwise."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CliError(f"{what} {short_repr(text)}: expected WIDTHxHEIGHT in pixels, e.g. 1280x800") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise CliError(f"{what} {short_repr(text)}: expected 16 to 4096 pixels each way")
    return w, h


@main.command("view")
@click.argument("target")
@click.option("--port", type=int, default=8080, show_default=True, help="port to serve the viewer on")
@click.option("--bind", default="127.0.0.1", show_default=True,
              help="address to listen on (127.0.0.1: this machine only; 0.0.0.0: every network)")
@click.option("--robot", default=None, help="the robot of a result (model or robot file) when it cannot be found")
@click.option("--method", default=None, help="tension method at the start (default: the case's, else lp)")
@click.option("--sigma-min", type=float, default=None, help="LBSC bound at the start (default: the case's, else 0)")
@click.option("--pose", default=None, help="start pose as comma-separated numbers (default: home or the case's)")
@click.option("--screenshot", type=click.Path(dir_okay=False), default=None,
              help="open the viewer in headless Chromium, save a PNG here and exit")
@click.option("--size", default="1280x800", show_default=True, help="screenshot size, WIDTHxHEIGHT pixels")
@friendly
def view_cmd(target: str, port: int, bind: str, robot: str | None, method: str | None, sigma_min: float | None,
             pose: str | None, screenshot: str | None, size: str) -> None:
    """Show TARGET (robot file, model, case, or a result directory) in the browser (viser)."""
    import logging
    import time

    from .viewer.server import METHOD_CHOICES
    from .viewer.sources import resolve_view_source

    width, height = _parse_size(size, "--size")
    if method is not None and method not in METHOD_CHOICES:
        raise CliError(f"--method {short_repr(method)}: expected one of {', '.join(METHOD_CHOICES)}")
    if sigma_min is not None and not (np.isfinite(sigma_min) and sigma_min >= 0):
        raise CliError(f"--sigma-min {sigma_min:g}: expected a finite bound >= 0")
    src = resolve_view_source(target, robot=robot)
    if pose is not None:
        if src.result is not None:
            raise CliError("--pose: a result is played back from its own poses")
        src.pose = _parse_pose(pose, src.robot)
    if method is not None:
        src.method = method
    if sigma_min is not None:
        src.sigma_min = sigma_min
    try:
        import viser  # noqa: F401
    except ImportError:
        raise CliError("the viewer needs viser: pip install -e '.[viewer]'") from None
    from .viewer.browser import BrowserError
    from .viewer.server import Viewer
    from .viewer.server import screenshot as take_screenshot

    logging.getLogger("websockets.server").setLevel(logging.CRITICAL)  # a browser's aborted pre-connections
    viewer = Viewer(src, host=bind, port=port)
    try:
        if screenshot is not None:
            try:
                take_screenshot(viewer, screenshot, width, height)
            except BrowserError as exc:
                raise CliError(str(exc)) from None
            click.echo(f"wrote {screenshot} ({width}x{height}; update {1e3 * viewer.update_times[-1]:.1f} ms)")
            return
        click.echo(f"cdpr viewer of {src.title or src.robot.name} at {viewer.url} (Ctrl-C stops it)")
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()


@main.command("animate")
@click.argument("result")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="the animation: run.mp4 or run.gif")
@click.option("--robot", default=None, help="the robot (model or robot file) when the result's cannot be found")
@click.option("--fps", type=click.IntRange(1, 120), default=25, show_default=True, help="frames per second")
@click.option("--speed", type=float, default=1.0, show_default=True, help="run seconds per second of animation")
@click.option("--size", default="800x600", show_default=True, help="WIDTHxHEIGHT pixels")
@click.option("--tensions", type=click.Choice(["actual", "commanded"]), default="actual", show_default=True,
              help="colour the cables by the plant's (actual) or the commanded tensions")
@friendly
def animate_cmd(result: str, out: str, robot: str | None, fps: int, speed: float, size: str,
                tensions: str) -> None:
    """Animate RESULT (a result directory or its .json) into an .mp4 or .gif."""
    from .animation import animate_result
    from .viewer.sources import _robot_from_spec, load_result_path, robot_for_result

    width, height = _parse_size(size, "--size")
    if Path(out).suffix.lower() not in (".mp4", ".gif"):
        raise CliError(f"--out {short_repr(out)}: expected a .mp4 or .gif file name")
    res, folder = load_result_path(result)
    r = robot_for_result(res, folder, None if robot is None else _robot_from_spec(robot))
    info = animate_result(res, out, r, fps=fps, speed=speed, width=width, height=height, tensions=tensions)
    click.echo(f"wrote {info.path}: {info.frames} frames, {info.width}x{info.height}, {info.fps:g} frames/s")


# --- controller and plant in separate processes (cdpr.realtime, docs/protocol.md) --------------
def _realtime_options(fn: Callable) -> Callable:
    """Options shared by serve-plant and control: scheduling and the spinning part of each wait."""
    fn = click.option("--cpu", type=int, default=None,
                      help="pin to this CPU (default: the plant the last CPU, the controller the first)")(fn)
    fn = click.option("--realtime/--no-realtime", default=True, show_default=True,
                      help="ask for SCHED_FIFO and CPU pinning (said when not allowed)")(fn)
    fn = click.option("--spin-us", type=float, default=150.0, show_default=True,
                      help="spin (poll) this many us before each deadline instead of sleeping")(fn)
    return fn


def _seconds(name: str, value: float | None, *, zero: bool = False) -> None:
    if value is not None and not (np.isfinite(value) and (value >= 0 if zero else value > 0)):
        raise CliError(f"{name} {value:g}: expected a {'non-negative' if zero else 'positive'} number of seconds")


@main.command("serve-plant")
@click.argument("spec", metavar="CASE|ROBOT")
@click.option("--plant", type=click.Choice(["own", "mujoco"]), default=None, help="plant (default: the case's, or own)")
@click.option("--port", type=int, default=5005, show_default=True, help="UDP port (0: any free port)")
@click.option("--bind", "host", default="127.0.0.1", show_default=True,
              help="address to listen on (loopback unless told otherwise)")
@click.option("--step", type=float, default=None, help="plant step, s (default: the case's, or 1e-4)")
@click.option("--winch-mode", type=click.Choice(["force", "length"]), default=None,
              help="winch mode (default: the case's, or force)")
@click.option("--timeout", type=float, default=0.1, show_default=True,
              help="controller silence, s, before the safe command")
@click.option("--safe-tension", type=float, default=None,
              help="safe command: this tension on every cable, N (default: hold the last command)")
@click.option("--safe-hold", type=float, default=0.5, show_default=True,
              help="apply the safe command this long, s, then end the session")
@click.option("--wait", type=float, default=60.0, show_default=True, help="wait this long for a controller, s")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="folder for the plant's record plant.json")
@_realtime_options
@friendly
def serve_plant_cmd(spec: str, plant: str | None, port: int, host: str, step: float | None, winch_mode: str | None,
                    timeout: float, safe_tension: float | None, safe_hold: float, wait: float, out: str | None,
                    spin_us: float, realtime: bool, cpu: int | None) -> None:
    """Serve the plant of CASE (or of ROBOT, at its home pose) to one controller over UDP,
    paced to the wall clock; prints 'listening on udp://HOST:PORT' when ready."""
    import ipaddress

    from .realtime import PlantServer, PlantServerConfig
    from .realtime.runs import make_served_plant, plant_spec, write_plant_record
    from .realtime.timing import auto_cpu

    for name, v in (("--timeout", timeout), ("--safe-hold", safe_hold), ("--wait", wait)):
        _seconds(name, v)
    _seconds("--step", step)
    if not 0 <= port <= 65535:
        raise CliError(f"--port {port}: expected 0..65535")
    try:
        ipaddress.IPv4Address(host)
    except ValueError:
        raise CliError(f"--bind {short_repr(host)}: expected an IPv4 address such as 127.0.0.1") from None
    if safe_tension is not None and not (np.isfinite(safe_tension) and safe_tension >= 0):
        raise CliError(f"--safe-tension {safe_tension:g} N: expected a finite tension >= 0 N")
    if not (np.isfinite(spin_us) and 0 <= spin_us < 10_000):
        raise CliError(f"--spin-us {spin_us:g}: expected 0 to 10000 us")
    ps = plant_spec(spec, plant=plant, step=step, winch_mode=winch_mode)
    config = PlantServerConfig(host=host, port=port, timeout=timeout, safe_tension=safe_tension,
                               safe_hold=safe_hold, wait=wait, spin=spin_us * 1e-6, realtime=realtime,
                               cpu=auto_cpu("plant") if cpu is None else cpu)
    server = PlantServer(make_served_plant(ps), config, ps.initial_pose)
    try:
        h, p = server.address
        click.echo(f"listening on udp://{h}:{p} ({ps.name}, {ps.plant} plant, {ps.winch_mode} winches, "
                   f"step {ps.step:g} s)")
        sys.stdout.flush()
        record = server.serve()
    finally:
        server.close()
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
        click.echo(f"wrote {write_plant_record(record.as_dict(), out)}")
    c = record.counters
    click.echo(f"session: {record.outcome}: {record.message}")
    click.echo(f"  commands received {c.get('received', 0)}, lost {c.get('lost', 0)}, duplicated "
               f"{c.get('duplicated', 0)}, out of order {c.get('out_of_order', 0)}, late {c.get('late', 0)}, "
               f"malformed {c.get('malformed', 0)}, foreign {c.get('foreign', 0)}; plant overruns "
               f"{c.get('overruns', 0)} of {len(record.steps)} ticks")
    if record.outcome != "bye":
        sys.exit(1)


@main.command("control")
@click.argument("case")
@click.option("--plant", "url", required=True, help="the plant server, udp://HOST:PORT")
@click.option("--rate", type=float, default=None, help="control rate, Hz (default: the case's, 1000 for the shipped)")
@click.option("--duration", type=float, default=None, help="run length, s (default: the case's)")
@click.option("--out", type=click.Path(file_okay=False), default="out", show_default=True,
              help="folder for <case>.csv, <case>.json and <case>_timing.csv")
@click.option("--timeout", type=float, default=0.1, show_default=True, help="plant silence, s, before stopping")
@click.option("--connect-timeout", type=float, default=10.0, show_default=True,
              help="wait this long for the plant to answer, s")
@_realtime_options
@friendly
def control_cmd(case: str, url: str, rate: float | None, duration: float | None, out: str, timeout: float,
                connect_timeout: float, spin_us: float, realtime: bool, cpu: int | None) -> None:
    """Run the controller of CASE at a fixed wall-clock rate against a plant server; the log
    is a SimulationResult (with the timing summary in its metadata) and the timing record."""
    from .cases import load_case
    from .realtime import ControllerClient, ControllerConfig
    from .realtime.link import parse_udp_url
    from .realtime.runs import case_controller, control_length, write_run
    from .realtime.timing import auto_cpu, summary_lines

    for name, v in (("--timeout", timeout), ("--connect-timeout", connect_timeout)):
        _seconds(name, v)
    address = parse_udp_url(url)
    c = load_case(case)
    dur, period = control_length(c, duration, rate)
    if not (np.isfinite(spin_us) and 0 <= spin_us * 1e-6 < period):
        raise CliError(f"--spin-us {spin_us:g}: expected 0 us or more and less than the control period")
    config = ControllerConfig(control_period=period, duration=dur, timeout=timeout, connect_timeout=connect_timeout,
                              spin=spin_us * 1e-6, realtime=realtime,
                              cpu=auto_cpu("controller") if cpu is None else cpu)
    meta = {"case": c.name, "title": c.title, "plant": url, "winch_mode": c.winch_mode,
            "tension_method": c.tension_method, "control_period": period, "plant_step": c.plant_step,
            "metrics_window": list(c.metrics_window)}
    if "sigma_min" in c.tension_options:
        meta["sigma_min"] = float(c.tension_options["sigma_min"])
    client = ControllerClient(case_controller(c), address, config, metadata=meta,
                              say=lambda line: click.echo(f"cdpr control: {line}", err=True))
    run = client.run()
    paths = write_run(run, out, c.name)
    res = run.result
    lines = [f"{c.name}: {'completed' if res.completed else 'STOPPED: ' + res.message}"]
    w = res.window(*c.metrics_window)
    if np.any(w):
        lines.append(f"  peak position error {float(res.position_error[w].max()):.4g} m over "
                     f"{c.metrics_window[0]:g}-{min(c.metrics_window[1], float(res.time[-1])):g} s, "
                     f"{len(res.time)} states logged")
    else:
        lines.append(f"  {len(res.time)} states logged (none in the metrics window {c.metrics_window[0]:g}-"
                     f"{c.metrics_window[1]:g} s)")
    lines += ["  " + ln for ln in summary_lines(run.timing.summary())]
    for who, cnt in (("states (controller)", run.counters), ("commands (plant)", run.plant_counters)):
        lines.append(f"  {who}: received {cnt['received']}, lost {cnt['lost']}, duplicated {cnt['duplicated']}, "
                     f"out of order {cnt['out_of_order']}, late {cnt['late']}, malformed {cnt['malformed']}, "
                     f"foreign {cnt['foreign']}")
    lines.append(f"  wrote {paths[0]}, .json and {paths[2].name}")
    click.echo("\n".join(lines))
    if not res.completed:
        sys.exit(1)


@main.command("workspace")
@click.argument("robot")
@click.option("--condition", "conditions", multiple=True,
              help="wrench-closure | wrench-feasible | interference-free[:d] | stiffness-feasible:SIGMA "
                   "(repeat; default wrench-closure)")
@click.option("--metric", "metrics", multiple=True,
              help="condition-number | capacity-margin | max-min-eigenvalue | lbsc-cost (repeat)")
@click.option("--lower", default=None, help="box lower corner, comma-separated m (default: the anchors' box)")
@click.option("--upper", default=None, help="box upper corner, comma-separated m (default: the anchors' box)")
@click.option("--step", default=None, help="grid step, m (one number or one per axis)")
@click.option("--orientation", multiple=True,
              help="phi (1R2T) or rx,ry,rz (3R3T), rad; repeat for a total-orientation workspace")
@click.option("--scheduler", default=None, help="Dask scheduler address (tcp://host:port): run on that cluster")
@click.option("--zarr", "zarr_store", is_flag=True, help="write masks and metrics chunk by chunk to workspace.zarr")
@click.option("--chunk-size", type=int, default=65_536, show_default=True, help="poses per chunk")
@click.option("--out", type=click.Path(file_okay=False), required=True,
              help="folder for workspace.npz (or .zarr), summary.json and workspace.png")
@click.option("--quiet", is_flag=True, help="no progress bar")
@friendly
def workspace_cmd(robot: str, conditions: tuple[str, ...], metrics: tuple[str, ...], lower: str | None,
                  upper: str | None, step: str | None, orientation: tuple[str, ...], scheduler: str | None,
                  zarr_store: bool, chunk_size: int, out: str, quiet: bool) -> None:
    """Workspace of ROBOT (a robot file or a model name) on a grid: masks, metrics, summary, figure."""
    from .workspace.command import run_workspace

    if chunk_size < 1:
        raise CliError(f"--chunk-size {chunk_size}: expected a positive number of poses")
    r = resolve_robot(robot)
    client = None
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise CliError("--scheduler needs dask: pip install 'cdpr[distributed]'") from None
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise CliError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    bar = None
    if not quiet:
        from tqdm import tqdm

        bar = tqdm(total=0, unit="pose", desc="cdpr workspace", dynamic_ncols=True, file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.n = done
            bar.refresh()

    try:
        summary = run_workspace(r, out, conditions=conditions, metrics=metrics, lower=lower, upper=upper, step=step,
                                orientation=orientation, client=client, zarr_store=zarr_store, chunk_size=chunk_size,
                                progress=progress)
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
    lines = [f"{r.name}: {summary['poses']} positions x {summary['orientations']} orientation(s) "
             f"in {summary['wall_time_s']:.3g} s"]
    for name, row in summary["results"].items():
        if "count" in row:
            vol = f", {row['volume']:.4g} {row['volume_unit']}" if "volume" in row else ""
            lines.append(f"  {name}: {row['count']} of {row['poses']} ({100 * row['fraction']:.1f}%{vol})")
        else:
            rng = "no finite values" if row["min"] is None else f"{row['min']:.4g} to {row['max']:.4g}"
            lines.append(f"  {name}: {rng}")
    lines.append(f"  wrote {out}/: {', '.join(summary['files'])}")
    click.echo("\n".join(lines))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
