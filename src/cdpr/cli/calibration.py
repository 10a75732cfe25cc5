"""``cdpr calibrate``: identify a robot's geometry from a measurement CSV (docs/calibration.md)."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import click
import numpy as np

from .._files import atomic_write_files
from ._base import friendly, main, output_file, resolve_robot

__all__ = ["calibrate_cmd", "report_text", "residual_figure"]


def _fmt(a: Any) -> str:
    return np.array2string(np.asarray(a, dtype=float), precision=6, suppress_small=False, separator=", ",
                           max_line_width=100)


def report_text(res: Any) -> str:
    """The calibration's report in words and numbers (what ``cdpr calibrate`` prints)."""
    lines = [res.summary(), ""]
    for name, value in res.estimates.items():
        lines.append(f"{name} (m{'; unit axes' if name.endswith('axis') or name == 'pulley_axes' else ''}):")
        lines.append("  estimate " + _fmt(value).replace("\n", "\n           "))
        lines.append("  std      " + _fmt(res.std[name]).replace("\n", "\n           "))
    s = res.singular_values
    lines.append("")
    lines.append(f"singular values of the scaled identification Jacobian (poses eliminated): largest {s[0]:.4g}, "
                 f"smallest identifiable {s[res.rank - 1]:.4g}, {res.nullity} null" if s.size and res.rank else
                 "no singular values")
    return "\n".join(lines)


def residual_figure(res: Any, title: str) -> Any:
    """The residuals (mm) per pose and cable, and the singular values (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [2, 1]})
    P, n = res.residuals.shape
    for i in range(n):
        ax1.plot(np.arange(P), 1e3 * res.residuals[:, i], ".-", lw=0.8, ms=3, label=f"l{i + 1}")
    ax1.axhline(0.0, color="k", lw=0.5)
    ax1.set_xlabel("pose")
    ax1.set_ylabel("model reading - measured (mm)")
    ax1.set_title(f"residuals (RMS {1e3 * float(np.sqrt(np.mean(res.residuals ** 2))):.3g} mm; "
                  f"length std {1e3 * res.length_std:.3g} mm)", fontsize=9)
    ax1.legend(fontsize=7, ncol=min(n, 8), loc="upper right")
    s = np.asarray(res.singular_values)
    shown = np.where(s > 0, s, np.nan)
    ax2.semilogy(np.arange(1, s.size + 1), shown, "o", ms=3)
    if res.nullity:
        ax2.axvline(res.rank + 0.5, color="r", lw=0.8, ls="--", label=f"{res.nullity} null (fixed by the gauge)")
        ax2.legend(fontsize=7)
    ax2.set_xlabel("index")
    ax2.set_ylabel("singular value (scaled, per length std)")
    ax2.set_title("identification Jacobian", fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


@main.command("calibrate")
@click.argument("robot")
@click.argument("measurements", type=click.Path(dir_okay=False))
@click.option("--identify", default="anchors,offsets", show_default=True,
              help="what to identify, separated by commas: anchors, attachments, offsets, pulleys, pulley_radii, "
                   "pulley_axes, or one cable's field (cables[3].anchor)")
@click.option("--out", default="calibrated.yaml", show_default=True, type=click.Path(dir_okay=False),
              help="the calibrated robot file; its report goes beside it (<stem>.calibration.json, "
                   "<stem>.residuals.png)")
@click.option("--length-std", type=float, default=None,
              help="the readings' standard deviation, m (default: estimated from the residuals)")
@click.option("--pose-std", type=float, default=None,
              help="with pose columns: their standard deviation (m, rad); without it the poses are exact")
@friendly
def calibrate_cmd(robot: str, measurements: str, identify: str, out: str, length_std: float | None,
                  pose_std: float | None) -> None:
    """Calibrate ROBOT (a robot file or a model name, the initial guess) from MEASUREMENTS (a CSV
    of encoder lengths l1..ln per pose, optionally with the measured poses): write the
    calibrated robot file, a JSON report (estimates, standard deviations, singular values,
    what cannot be identified) and the residual plot, and print the report.  Exits 1 when the
    fit does not converge (the files are written, and say so)."""
    from ..calibration import calibrate, read_measurements
    from ..robot_file import save_robot

    target = output_file(out)
    r = resolve_robot(robot)
    meas = read_measurements(measurements, r, pose_std=pose_std)
    res = calibrate(r, meas, identify, length_std=length_std)
    stem = target.name.removesuffix(".yaml").removesuffix(".yml")
    report = {"robot": r.name, "measurements": str(measurements), "identify": identify, "success": res.success,
              "message": res.message, "iterations": res.iterations, "length_std_m": res.length_std,
              "rms_residual_m": float(np.sqrt(np.mean(res.residuals ** 2))), "rank": res.rank,
              "nullity": res.nullity, "unidentifiable": res.unidentifiable,
              "estimates": {k: np.asarray(v).tolist() for k, v in res.estimates.items()},
              "std": {k: np.where(np.isfinite(v), v, -1.0).tolist() for k, v in res.std.items()},
              "offsets_m": res.offsets.tolist(), "poses": res.poses.tolist(),
              "singular_values": res.singular_values.tolist()}
    import matplotlib.pyplot as plt

    fig = residual_figure(res, f"{r.name}: calibration from {Path(measurements).name} ({identify})")
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110)
    plt.close(fig)
    save_robot(res.robot, target)
    folder = target.parent
    atomic_write_files({folder / f"{stem}.calibration.json": json.dumps(report, indent=2) + "\n",
                        folder / f"{stem}.residuals.png": buf.getvalue()})
    click.echo(report_text(res))
    click.echo(f"wrote {target}, {folder / (stem + '.calibration.json')}, {folder / (stem + '.residuals.png')}")
    if not res.success:
        click.echo(f"cdpr: {res.message}", err=True)
        raise SystemExit(1)
