"""Commands about robots: ``models``, ``info``, ``export-mjcf``, ``import-caspr``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click
import numpy as np

from .._files import short_repr
from ..statics import EQUILIBRIUM_METHODS
from ._base import CliError, _parse_pose, friendly, main, output_file, resolve_robot


@main.command("models")
@friendly
def models_cmd() -> None:
    """List the robot models shipped with cdpr."""
    from .. import models

    rows = models.describe()
    width = max([14] + [len(r[0]) for r in rows])
    for name, motion, n, desc in rows:
        click.echo(f"{name:{width}s} {motion:5s} {n:3d} cables  {desc}  [source: {models.source(name)}]")


@main.command("info")
@click.argument("robot")
@click.option("--pose", help="pose as comma-separated numbers (array form); default: the home pose")
@click.option("--lbsc", "sigma_min", type=float, default=None,
              help="also LBSC's tensions holding the load with lambda_min(sym K) >= this bound (N/m)")
@click.option("--method", type=click.Choice(EQUILIBRIUM_METHODS), default="lp", show_default=True,
              help="tension method of the equilibrium (lp: least cost, min sum t)")
@click.option("--tension", type=float, default=None,
              help="also the stiffness at this uniform tension per cable, N (it need not hold the load)")
@friendly
def info_cmd(robot: str, pose: str | None, sigma_min: float | None, method: str, tension: float | None) -> None:
    """Describe ROBOT (a robot file or a model name): motion, redundancy, closure, and the static
    equilibrium at the pose (tensions holding gravity, their stiffness, capacity margin); for a
    robot with pulleys, each pulley's radius and axis and its swivel angle, wrap angle and exit
    point at the pose.

    Exit status 0 when the cables hold the load at the pose (and meet the --lbsc bound), 1
    when they do not (the whole report is printed first), 2 for bad input."""
    from ..statics import static_equilibrium

    if tension is not None and not (np.isfinite(tension) and tension >= 0):
        raise CliError(f"--tension {tension:g} N: expected a finite tension >= 0 N (cables only pull)")
    if sigma_min is not None and not np.isfinite(sigma_min):
        raise CliError(f"--lbsc {sigma_min:g}: expected a finite stiffness bound, N/m")
    r = resolve_robot(robot)
    x = r.home() if pose is None else _parse_pose(pose, r)
    # everything is computed before anything is printed: an error leaves no half report
    try:
        lengths = r.cable_lengths(x)
        eq = static_equilibrium(r, x, sigma_min=sigma_min, method=method)
        uniform = None if tension is None else _uniform_stiffness(r, x, tension)
        pulleys = _pulley_lines(r, x)
    except ValueError as exc:
        if pose is None:
            raise
        raise CliError(f"--pose {short_repr(pose)}: {str(exc).strip().splitlines()[0]}") from None
    wc = eq.closure
    red = r.redundancy
    closure = f"{'yes' if wc.closure else 'no'} ({wc.message})"
    if not wc.closure and eq.gravity and eq.least_cost.success:
        closure += "; suspended: gravity keeps the cables taut"
    lines = [
        f"robot:        {r.name}",
        f"motion:       {r.motion.name} ({r.dof} degrees of freedom)",
        f"cables:       {r.n_cables} (degree of redundancy {red}{': none, fully determined' if red == 0 else ''})",
        f"mass:         {r.mass:g} kg",
        f"pose:         {np.array2string(x, precision=4)}",
        f"lengths:      {np.array2string(lengths, precision=4)} m",
        *pulleys,
        *_winch_lines(r),
        *_sag_lines(r, lengths),
        f"closure:      {closure}",
        eq.summary(),
    ]
    if uniform is not None:
        lines.append(f"stiffness at {tension:g} N per cable (not an equilibrium unless it holds the load"
                     f"{'; at the attachments, the catenaries at their unstrained lengths' if r.has_sag else ''}): "
                     f"eigenvalues of sym(K) {np.array2string(uniform, precision=4)} "
                     f"({'N/m' if r.motion.is_point else 'N/m, N m/rad'})")
    click.echo("\n".join(lines))
    if not eq.success:  # not held, or the LBSC bound not met: a script sees it without reading the text
        sys.exit(1)


def _uniform_stiffness(r: Any, x: Any, tension: float) -> Any:
    """Eigenvalues of sym(K) (m,) with ``tension`` N in every cable: the straight cables'
    stiffness (``cdpr.stiffness``), or on a robot with sagging cables the catenaries' at the
    unstrained lengths that pull with it at the attachments (``cdpr.statics``)."""
    t = np.full(r.n_cables, float(tension))
    if not r.has_sag:
        from ..stiffness import stiffness

        return stiffness(r, x, t).eigenvalues
    from .. import statics

    K = statics.stiffness(r, x, statics.unstrained_lengths(r, x, t))
    return np.linalg.eigvalsh(0.5 * (K + K.T))


def _sag_lines(r: Any, lengths: Any) -> list[str]:
    """The ``sag:`` lines of ``cdpr info`` (none for a robot of massless cables): each massive
    cable's mass per metre, weight per metre under the robot's gravity, axial rigidity EA (and
    whether it is given or ``stiffness`` x the length at the home pose) and its whole weight at
    the chord length of the pose (docs/sag.md)."""
    if not r.has_sag:
        return []
    idx = np.flatnonzero(r.cable_mass_per_length > 0.0)
    weight = r.cable_weights
    lines = [f"sag:          {len(idx)} of {r.n_cables} cables with mass, elastic catenaries under gravity "
             "(docs/sag.md):"]
    for i in idx:
        name = r.cable_names[i] if i < len(r.cable_names) and r.cable_names[i] else f"cable {i + 1}"
        given = "given" if r.cable_ea[i] > 0.0 else "stiffness x home length"
        lines.append(f"  {name}: {r.cable_mass_per_length[i]:.4g} kg/m ({weight[i]:.4g} N/m), EA "
                     f"{r.axial_rigidity[i]:.4g} N ({given}), weight {weight[i] * lengths[i]:.4g} N over the chord")
    return lines


def _winch_lines(r: Any) -> list[str]:
    """The ``winches:`` lines of ``cdpr info`` (none for a robot without winches): each
    drivetrain's drum radius, gear ratio, torque limit and the tension it gives
    (``torque_max G / r``), the cable speed at the speed limit, the inertia seen along the
    cable and the cable length per encoder count (docs/winches.md)."""
    from ..winches import drive_tension_max, length_per_count, reflected_mass

    idx = np.flatnonzero(r.winches[:, 0] > 0.0)
    if not idx.size:
        return []
    tmax, per_count, mass = drive_tension_max(r.winches), length_per_count(r.winches), reflected_mass(r.winches)
    lines = [f"winches:      {len(idx)} of {r.n_cables} cables on a winch drivetrain (tension_max is the smaller "
             "of the file's and the drive's):"]
    for i in idx:
        w = r.winch(int(i))
        name = r.cable_names[i] if i < len(r.cable_names) and r.cable_names[i] else f"cable {i + 1}"
        speed = w.speed_max * w.drum_radius / w.gear_ratio
        lines.append(f"  {name}: drum {w.drum_radius:g} m, gear {w.gear_ratio:g}, torque_max {w.torque_max:g} N m "
                     f"(drive tension_max {tmax[i]:.4g} N), cable speed max {speed:.4g} m/s, inertia along the "
                     f"cable {mass[i]:.4g} kg, encoder {per_count[i]:.4g} m per count")
    return lines


def _pulley_lines(r: Any, x: Any) -> list[str]:
    """The ``pulleys:`` lines of ``cdpr info`` (none for a robot without pulleys): each pulley's
    radius (m), unit swivel axis, length offset where not 0, and at the pose ``x`` its swivel
    angle and wrap angle (degrees) and exit point (m, base frame), docs/pulleys.md."""
    if not r.has_pulleys:
        return []
    from ..pulleys import geometry_of, robot_pulleys
    from ..robot import pose_arrays

    p, R, _ = pose_arrays(r, x)
    B = p[0][None, :] + r.attachments @ R[0].T
    g = geometry_of(r.anchors, robot_pulleys(r), B[None])
    idx = np.flatnonzero(r.pulley_radii > 0.0)
    lines = [f"pulleys:      {len(idx)} of {r.n_cables} cables over a swivelling pulley (swivel and wrap angles, "
             "exit points at the pose):"]
    for i in idx:
        name = r.cable_names[i] if i < len(r.cable_names) and r.cable_names[i] else f"cable {i + 1}"
        offset = f", length offset {r.length_offsets[i]:g} m" if r.length_offsets[i] else ""
        lines.append(f"  {name}: radius {r.pulley_radii[i]:g} m, axis {np.array2string(r.pulley_axes[i], precision=4)}"
                     f"{offset}; swivel {np.degrees(g.swivel_angles[0, i]):.2f} deg, "
                     f"wrap {np.degrees(g.wrap_angles[0, i]):.2f} deg, "
                     f"exit point {np.array2string(g.exit_points[0, i], precision=4)} m")
    return lines


@main.command("export-mjcf")
@click.argument("robot")
@click.option("--mode", "winch_mode", type=click.Choice(["force", "length", "torque"]), default="force",
              show_default=True, help="actuators: tension motors (force), rest-length position servos (length) or "
              "a reel per cable coupled to its tendon (torque: the motor forces come from cdpr's plant, "
              "docs/winches.md)")
@click.option("--step", type=float, default=1e-4, show_default=True, help="MuJoCo time step, s")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="output file, in an existing folder (default ROBOT name .xml)")
@friendly
def export_mjcf_cmd(robot: str, winch_mode: str, step: float, out: str | None) -> None:
    """Write the MuJoCo model (MJCF) of ROBOT, ready for MuJoCo's viewer (straight tendons: a
    robot with sagging cables gets a warning that its model does not sag)."""
    import mujoco

    from .._files import atomic_write_text
    from ..sim.mjcf import robot_to_mjcf

    if not step > 0:
        raise CliError(f"--step must be positive; got {step}")
    path = output_file(out) if out else Path(f"{Path(robot).stem}.xml")  # its folder must exist
    r = resolve_robot(robot)
    xml = robot_to_mjcf(r, winch_mode, step)
    mujoco.MjModel.from_xml_string(xml)  # refuse to write a model MuJoCo would not load
    atomic_write_text(path, xml)
    click.echo(f"wrote {path} ({r.n_cables} tendons, {winch_mode} actuators); "
               f"view with: python -m mujoco.viewer --mjcf={path}")
    if r.has_sag:  # said after the file is written, on stderr: the model is still the robot's, less the sag
        massive = int(np.count_nonzero(r.cable_mass_per_length > 0.0))
        click.echo(f"warning: {massive} of {r.n_cables} cables of {r.name} have mass; the MJCF's tendons are "
                   "straight massless springs (MuJoCo has no catenary tendon), so the model does not sag: "
                   "the own plant simulates it (docs/sag.md)", err=True)


@main.command("import-caspr")
@click.argument("bodies", type=click.Path(dir_okay=False))
@click.argument("cables", type=click.Path(dir_okay=False))
@click.option("--cable-set", default=None, help="id of the cable set (default: the file's default_cable_set)")
@click.option("--stiffness", type=float, default=None,
              help="stiffness of the ideal cables, N/m (default: chosen, with its reason in the notes)")
@click.option("--name", default=None, help="the robot's name (default: from the bodies file's name)")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="robot file to write (YAML), in an existing folder")
@click.option("--list-sets", is_flag=True, help="list the cable sets of CABLES and stop")
@friendly
def import_caspr_cmd(bodies: str, cables: str, cable_set: str | None, stiffness: float | None, name: str | None,
                     out: str | None, list_sets: bool) -> None:
    """Import a CASPR model (BODIES.xml and CABLES.xml) as a cdpr robot file."""
    from ..caspr import list_cable_sets, load_caspr
    from ..robot_file import save_robot

    if list_sets:
        ids, default = list_cable_sets(cables)
        for i in ids:
            click.echo(f"{i}{'  (default)' if i == default else ''}")
        return
    if out is None:
        raise CliError("--out ROBOT.yaml is required (or --list-sets to list the cable sets)")
    if stiffness is not None and not (np.isfinite(stiffness) and stiffness > 0):
        raise CliError(f"--stiffness {stiffness:g}: expected a positive finite stiffness, N/m")
    out_path = output_file(out)  # its folder must exist: checked before the import
    robot = load_caspr(bodies, cables, cable_set=cable_set, stiffness=stiffness, name=name)
    path = save_robot(robot, out_path)
    click.echo(f"wrote {path}: {robot.name}, {robot.motion.name}, {robot.n_cables} cables "
               f"({robot.notes['source']})")
    if stiffness is None and "stiffness" in robot.notes:
        click.echo("note: ideal cables have no stiffness in CASPR; a default was chosen (see the file's "
                   "notes.stiffness); give the real one with --stiffness", err=True)
