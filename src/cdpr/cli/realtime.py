"""Controller and plant in separate processes: ``serve-plant``, ``control``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable

import click
import numpy as np

from .._files import short_repr
from ._base import CliError, friendly, main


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
@click.option("--winch-mode", type=click.Choice(["force", "length", "torque"]), default=None,
              help="winch mode (default: the case's, or force); torque needs a winch on every cable")
@click.option("--timeout", type=float, default=0.1, show_default=True,
              help="controller silence (no acceptable command), s, before the safe command; "
                   "a session's control period must be shorter")
@click.option("--safe-tension", type=float, default=None,
              help="safe command: this tension on every cable, N (default: hold the last command)")
@click.option("--safe-hold", type=float, default=0.5, show_default=True,
              help="apply the safe command this long, s, then end the session")
@click.option("--wait", type=float, default=60.0, show_default=True, help="wait this long for a controller, s")
@click.option("--out", type=click.Path(file_okay=False), default=None, help="folder for the plant's record plant.json")
@click.option("--lockstep", is_flag=True, default=False,
              help="step on each command instead of the wall clock: the plant waits for the controller (at most "
                   "--timeout), and the run is the in-process one with a one-period delay, whatever the load")
@_realtime_options
@friendly
def serve_plant_cmd(spec: str, plant: str | None, port: int, host: str, step: float | None, winch_mode: str | None,
                    timeout: float, safe_tension: float | None, safe_hold: float, wait: float, out: str | None,
                    lockstep: bool, spin_us: float, realtime: bool, cpu: int | None) -> None:
    """Serve the plant of CASE (or of ROBOT, at its home pose) to one controller over UDP,
    paced to the wall clock (or, with --lockstep, to the controller's commands); prints
    'listening on udp://HOST:PORT' when ready."""
    import ipaddress

    from ..realtime import PlantServer, PlantServerConfig
    from ..realtime.runs import make_served_plant, plant_spec, write_plant_record
    from ..realtime.timing import auto_cpu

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
                               cpu=auto_cpu("plant") if cpu is None else cpu, lockstep=lockstep)
    server = PlantServer(make_served_plant(ps), config, ps.initial_pose, sensing=ps.sensing)
    try:
        h, p = server.address
        click.echo(f"listening on udp://{h}:{p} ({ps.name}, {ps.plant} plant, {ps.winch_mode} winches, "
                   f"step {ps.step:g} s, {'encoder counts' if ps.sensing else 'true pose'} in its states"
                   f"{', lockstep' if lockstep else ''})")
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
               f"malformed {c.get('malformed', 0)}, refused {c.get('refused', 0)}, foreign {c.get('foreign', 0)}; "
               + (f"lockstep: the clock slipped {record.slipped * 1e3:.1f} ms in all, waiting for commands"
                  if lockstep else
                  f"plant overruns {c.get('overruns', 0)} of {len(record.steps)} ticks"))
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
@click.option("--winch-mode", type=click.Choice(["force", "length", "torque"]), default=None,
              help="winch mode the controller commands (default: the case's; the plant's must be the same)")
@_realtime_options
@friendly
def control_cmd(case: str, url: str, rate: float | None, duration: float | None, out: str, timeout: float,
                connect_timeout: float, winch_mode: str | None, spin_us: float, realtime: bool,
                cpu: int | None) -> None:
    """Run the controller of CASE at a fixed wall-clock rate against a plant server; the log
    is a SimulationResult (with the timing summary in its metadata) and the timing record."""
    from ..cases import load_case
    from ..realtime import ControllerClient, ControllerConfig
    from ..realtime.link import parse_udp_url
    from ..realtime.runs import case_controller, control_length, write_run
    from ..realtime.timing import auto_cpu, summary_lines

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
    controller = case_controller(c, winch_mode)
    meta = {"case": c.name, "title": c.title, "plant": url, "winch_mode": controller.winch_mode,
            "tension_method": c.tension_method, "control_period": period, "plant_step": c.plant_step,
            "metrics_window": list(c.metrics_window)}
    if "sigma_min" in c.tension_options:
        meta["sigma_min"] = float(c.tension_options["sigma_min"])
    if c.max_tension_step is not None:
        meta["max_tension_step"] = float(c.max_tension_step)
    if c.plant_robot_spec is not None:
        meta["plant_robot"] = c.plant_robot_spec
    client = ControllerClient(controller, address, config, metadata=meta,
                              say=lambda line: click.echo(f"cdpr control: {line}", err=True),
                              plant_robot=c.plant_robot, sensing=c.sensing)
    run = client.run()
    paths = write_run(run, out, c.name)
    res = run.result
    lines = [f"{c.name}: {'completed' if res.completed else 'STOPPED: ' + res.message}"]
    if c.sensing is not None:
        e = res.metadata.get("estimation", {})
        lines.append(f"  encoder sensing: the log's pose is the controller's estimate (the truth stays with the "
                     f"plant); forward kinematics failed on {e.get('fk_failures', 0)} of {e.get('steps', 0)} "
                     f"states, {e.get('fk_iterations_per_step', 0.0):.3g} iterations per state")
    w = res.window(*c.metrics_window)
    if np.any(w):
        lines.append(f"  peak position error {float(res.position_error[w].max()):.4g} m over "
                     f"{c.metrics_window[0]:g}-{min(c.metrics_window[1], float(res.time[-1])):g} s, "
                     f"{len(res.time)} states logged")
    else:
        lines.append(f"  {len(res.time)} states logged (none in the metrics window {c.metrics_window[0]:g}-"
                     f"{c.metrics_window[1]:g} s)")
    if "sigma_min" in c.tension_options and len(res.time):
        from .._metrics import bound_counts, bound_verdict

        bound = float(c.tension_options["sigma_min"])
        lines.append(f"  LBSC bound {bound:g} (at the commanded tensions): "
                     f"{bound_verdict(*bound_counts(res.lam_min, res.wrench_missed, bound))}")
    sent = res.commanded[np.all(np.isfinite(res.commanded), axis=1)]
    if c.max_tension_step is not None and len(sent) > 1:
        lines.append(f"  tension step bound {c.max_tension_step:g} N per control period: largest commanded step "
                     f"{float(np.abs(np.diff(sent, axis=0)).max()):.4g} N")
    if client.lockstep:
        lines.append("  the plant steps in lockstep (its clock slips while it waits for a command): the run is the "
                     "in-process one with a one-period delay; the timing below is the pace it kept")
    lines += ["  " + ln for ln in summary_lines(run.timing.summary())]
    for who, cnt in (("states (controller)", run.counters), ("commands (plant)", run.plant_counters)):
        lines.append(f"  {who}: received {cnt['received']}, lost {cnt['lost']}, duplicated {cnt['duplicated']}, "
                     f"out of order {cnt['out_of_order']}, late {cnt['late']}, malformed {cnt['malformed']}, "
                     f"refused {cnt['refused']}, foreign {cnt['foreign']}")
    lines.append(f"  wrote {paths[0]}, .json, .robot.yaml and {paths[2].name}")
    click.echo("\n".join(lines))
    if not res.completed:
        sys.exit(1)
