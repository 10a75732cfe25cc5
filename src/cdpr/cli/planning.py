"""``cdpr plan``: a time-optimal motion along a path (:func:`cdpr.planning.time_optimal`)."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from .._files import FileLoadError, atomic_write_files, load_yaml_file, short_repr
from ._base import CliError, friendly, main, resolve_robot

__all__ = ["plan_cmd", "read_waypoints"]


def read_waypoints(path: str, dof: int) -> np.ndarray:
    """The poses (k, dof) of a waypoints file: YAML with one key, ``poses``, a list of at least
    two poses in the robot's array form; every field checked (``ValueError`` naming the file
    and the field)."""
    try:
        data = load_yaml_file(Path(path), "waypoints file")
    except FileLoadError as exc:
        raise ValueError(str(exc)) from None
    if not isinstance(data, dict) or set(data) != {"poses"}:
        got = sorted(map(str, data)) if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"{path}: expected a mapping with one key, 'poses' (a list of poses); got {short_repr(got)}")
    poses = data["poses"]
    if not isinstance(poses, list) or len(poses) < 2:
        raise ValueError(f"{path}: field 'poses': expected a list of at least two poses; got {short_repr(poses)}")
    out = np.empty((len(poses), dof))
    for i, p in enumerate(poses):
        ok = isinstance(p, list) and len(p) == dof and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in p)
        if not ok:
            raise ValueError(f"{path}: field 'poses[{i}]': expected {dof} finite numbers; got {short_repr(p)}")
        out[i] = p
    return out


def _pose(text: str, dof: int, option: str = "--waypoint") -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise CliError(f"{option} {text!r}: expected {dof} numbers separated by commas") from None
    if len(values) != dof or not all(np.isfinite(values)):
        raise CliError(f"{option} {text!r}: expected {dof} finite numbers separated by commas")
    return values


def _case_path(name: str, robot):
    """The shape of a case's reference trajectory over its duration (a line, a circle, ...),
    for ``robot`` (its motion pattern must be the case's)."""
    from ..cases import load_case
    from ..planning import TrajectoryPath

    case = load_case(name)
    if case.robot.motion.name != robot.motion.name:
        raise CliError(f"--path {name!r}: the case's trajectory is for a {case.robot.motion.name} robot; "
                       f"{robot.name!r} is {robot.motion.name}")
    return TrajectoryPath(case.trajectory, float(case.duration))


@main.command("plan")
@click.argument("robot")
@click.option("--waypoint", "waypoints", multiple=True,
              help="a pose on the path, its array form separated by commas (give two or more)")
@click.option("--waypoints", "waypoints_file", type=click.Path(dir_okay=False),
              help="a YAML file with 'poses': the poses the path goes through")
@click.option("--path", "path_case", default=None,
              help="a case (file or shipped name) whose reference trajectory's shape is the path")
@click.option("--sigma-min", type=float, default=None, help="stiffness bound along the motion (N/m, N m/rad)")
@click.option("--tension-limits", type=(float, float), default=None,
              help="plan within these tensions (N) instead of the robot's (headroom for the feedback)")
@click.option("--velocity-limits", default=None,
              help="largest speed per coordinate, separated by commas (m/s, rad/s)")
@click.option("--acceleration-limits", default=None,
              help="largest acceleration per coordinate, separated by commas (m/s^2, rad/s^2)")
@click.option("--wrench", default=None, help="a constant external wrench on the platform, separated by commas")
@click.option("--gridpoints", type=int, default=201, show_default=True, help="grid points along the path")
@click.option("--period", type=float, default=1e-3, show_default=True, help="the CSV's sample period, s")
@click.option("--out", type=click.Path(file_okay=False), default="out/plan", show_default=True,
              help="output folder (plan.csv, plan.json, plan.png)")
@friendly
def plan_cmd(robot: str, waypoints: tuple[str, ...], waypoints_file: str | None, path_case: str | None,
             sigma_min: float | None, tension_limits: tuple[float, float] | None, velocity_limits: str | None,
             acceleration_limits: str | None, wrench: str | None, gridpoints: int, period: float, out: str) -> None:
    """Plan the fastest rest-to-rest motion of ROBOT (a robot file or a model name) along a
    spline through the waypoints (or the shape of a case's trajectory, --path), within the
    tension limits (and a stiffness bound, speed and acceleration limits); write
    the trajectory (CSV), a summary (JSON) and the profile figure (PNG).  Exits 1 when no
    admissible motion exists, naming where."""
    from ..planning import time_optimal

    r = resolve_robot(robot)
    if sum(map(bool, (waypoints, waypoints_file, path_case))) != 1:
        raise CliError("give the path as --waypoint (two or more), as --waypoints FILE or as --path CASE, one of them")
    from ..planning import Path as PlanPath

    path: PlanPath | np.ndarray
    if path_case:
        path = _case_path(path_case, r)
        W = None
    else:
        W = read_waypoints(waypoints_file, r.dof) if waypoints_file else np.array(
            [_pose(w, r.dof) for w in waypoints])
        if len(W) < 2:
            raise CliError("--waypoint: give at least two poses")
        path = W
    limits = {name: (None if text is None else np.array(_pose(text, r.dof, option)))
              for name, option, text in (("velocity_limits", "--velocity-limits", velocity_limits),
                                         ("acceleration_limits", "--acceleration-limits", acceleration_limits),
                                         ("wrench", "--wrench", wrench))}
    plan = time_optimal(r, path, sigma_min=sigma_min, tension_limits=tension_limits, gridpoints=gridpoints,
                        **limits)
    folder = Path(out)
    summary = {"robot": r.name, "success": plan.success, "message": plan.message,
               "waypoints": None if W is None else W.tolist(), "path_case": path_case,
               "gridpoints": gridpoints, "sigma_min": sigma_min,
               "tension_limits": list(tension_limits) if tension_limits else None,
               **{k: (None if v is None else v.tolist()) for k, v in limits.items()}}
    if not plan.success:
        assert plan.failed_at is not None
        summary["failed_at"] = {"s": plan.failed_at[0], "pose": plan.failed_at[1].tolist()}
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_files({folder / "plan.json": json.dumps(summary, indent=2) + "\n"})
        click.echo(f"cdpr: {plan.message}", err=True)
        raise SystemExit(1)
    summary["duration"] = plan.duration
    summary["active"] = {name: int(sum(a == name for a in plan.active)) for name in sorted(set(plan.active))}
    csv = plan.csv_text(period)
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plan.plot(r)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=120)
    plt.close(fig)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_files({folder / "plan.csv": csv, folder / "plan.json": json.dumps(summary, indent=2) + "\n",
                        folder / "plan.png": buf.getvalue()})
    click.echo(f"{r.name}: {plan.message}; wrote {folder / 'plan.csv'}, plan.json, plan.png")
