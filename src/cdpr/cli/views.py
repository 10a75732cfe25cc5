"""Commands that show results: ``view``, ``animate``, ``workspace``."""

from __future__ import annotations

import sys
from pathlib import Path

import click
import numpy as np

from .._files import short_repr
from ._base import CliError, _parse_pose, friendly, main, resolve_robot


def _parse_size(text: str, what: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels; CliError naming the option otherwise."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CliError(f"{what} {short_repr(text)}: expected WIDTHxHEIGHT in pixels, e.g. 1280x800") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise CliError(f"{what} {short_repr(text)}: expected 16 to 4096 pixels each way")
    return w, h


def _robot_option(spec: str):
    """The robot named by ``--robot`` (a model or a robot file); CliError naming the option."""
    from .. import models

    return models.resolve(spec, label=f"--robot {spec}")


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

    from ..viewer.server import METHOD_CHOICES
    from ..viewer.sources import NoRobotError, resolve_view_source

    width, height = _parse_size(size, "--size")
    if method is not None and method not in METHOD_CHOICES:
        raise CliError(f"--method {short_repr(method)}: expected one of {', '.join(METHOD_CHOICES)}")
    if sigma_min is not None and not (np.isfinite(sigma_min) and sigma_min >= 0):
        raise CliError(f"--sigma-min {sigma_min:g}: expected a finite bound >= 0")
    try:
        src = resolve_view_source(target, robot=None if robot is None else _robot_option(robot))
    except NoRobotError as exc:
        raise CliError(f"{exc} (--robot MODEL|FILE)") from None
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
    from ..viewer.browser import BrowserError
    from ..viewer.server import Viewer
    from ..viewer.server import screenshot as take_screenshot

    logging.getLogger("websockets.server").setLevel(logging.CRITICAL)  # a browser's aborted pre-connections
    from ..viewer.server import check_port_free

    try:
        check_port_free(bind, port)
    except ValueError as exc:
        raise CliError(f"{exc} (--port, --bind)") from None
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
    from ..animation import animate_result
    from ..viewer.sources import NoRobotError, load_result_path, robot_for_result

    width, height = _parse_size(size, "--size")
    if Path(out).suffix.lower() not in (".mp4", ".gif"):
        raise CliError(f"--out {short_repr(out)}: expected a .mp4 or .gif file name")
    given = None if robot is None else _robot_option(robot)
    res, folder = load_result_path(result)
    try:
        r = robot_for_result(res, folder, given)
    except NoRobotError as exc:
        raise CliError(f"{exc} (--robot MODEL|FILE)") from None
    info = animate_result(res, out, r, fps=fps, speed=speed, width=width, height=height, tensions=tensions)
    click.echo(f"wrote {info.path}: {info.frames} frames, {info.width}x{info.height}, {info.fps:g} frames/s")


# --- controller and plant in separate processes (cdpr.realtime, docs/protocol.md) --------------

@main.command("workspace")
@click.argument("robot")
@click.option("--condition", "conditions", multiple=True,
              help="wrench-closure | wrench-feasible[:KEY=VALUE...] | interference-free[:D] | "
                   "stiffness-feasible:SIGMA[:KEY=VALUE...] (repeat; default wrench-closure). Keys, "
                   "separated by ':': wrench=W1,...,Wm (a required wrench, N and N m; repeat for "
                   "several), box=LO1,...,LOm/HI1,...,HIm (a box of wrenches; wrench-feasible only), "
                   "gravity=yes|no (offsets from the gravity load; default yes), weights=W1,...,Wm. "
                   "E.g. wrench-feasible:box=-5,-5,-0.2/5,5,0.2 or stiffness-feasible:50:weights=1,1,10")
@click.option("--metric", "metrics", multiple=True,
              help="condition-number | capacity-margin | max-min-eigenvalue | lbsc-cost (repeat)")
@click.option("--lower", default=None,
              help="box lower corner X,Y[,Z] m, or one number for every axis (default: the robot's "
                   "workspace_box, else the home-reach box; the output says which)")
@click.option("--upper", default=None,
              help="box upper corner X,Y[,Z] m, or one number for every axis (default: as --lower)")
@click.option("--step", default=None, help="grid step, m (one number or one per axis)")
@click.option("--orientation", multiple=True,
              help="phi (1R2T) or rx,ry,rz (3R3T), rad; repeat for a total-orientation workspace")
@click.option("--scheduler", default=None, help="Dask scheduler address (tcp://host:port): run on that cluster")
@click.option("--zarr", "zarr_store", is_flag=True,
              help="write masks and metrics chunk by chunk to workspace.zarr (one of an earlier run is "
                   "replaced when the new one is complete, and the output says so)")
@click.option("--chunk-size", type=int, default=65_536, show_default=True, help="poses per chunk")
@click.option("--out", type=click.Path(file_okay=False), required=True,
              help="folder for workspace.npz (or .zarr), summary.json and workspace.png")
@click.option("--quiet", is_flag=True, help="no progress bar")
@friendly
def workspace_cmd(robot: str, conditions: tuple[str, ...], metrics: tuple[str, ...], lower: str | None,
                  upper: str | None, step: str | None, orientation: tuple[str, ...], scheduler: str | None,
                  zarr_store: bool, chunk_size: int, out: str, quiet: bool) -> None:
    """Workspace of ROBOT (a robot file or a model name) on a grid: masks, metrics, summary, figure."""
    from ..workspace.command import prepare_workspace

    if chunk_size < 1:
        raise CliError(f"--chunk-size {chunk_size}: expected a positive number of poses")
    r = resolve_robot(robot)
    # every option is checked before the cluster, the progress bar or any file
    run = prepare_workspace(r, out, conditions=conditions, metrics=metrics, lower=lower, upper=upper, step=step,
                            orientation=orientation, zarr_store=zarr_store, chunk_size=chunk_size)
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
    click.echo("\n".join(f"{r.name}: {line}" if k == 0 else f"  {line}" for k, line in enumerate(run.notes())))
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
        summary = run.run(client=client, progress=progress)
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
