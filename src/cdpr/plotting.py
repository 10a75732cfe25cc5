"""Figures (matplotlib, Agg): kept apart from the computing modules.

:func:`plot_result` draws one run: the path, the position error (its norm is the peak
error the reproduction compares, in mm) and the orientation error (rad) on separate axes,
commanded and actual (plant) cable tensions side by side, and the eigenvalue extremes of
``sym(K)`` with the LBSC bound.  The disturbance window is shaded on every time axis.
:func:`plot_sweep` draws the LBSC bound sweep with the paper's two peak errors marked.
:func:`plot_winches` draws a ``torque`` winch run's drives: commanded and applied motor
torques against ``torque_max``, motor speeds against ``speed_max`` and the cable paid out.
A run is read through :class:`cdpr._run_log.RunLog` (a :class:`cdpr.sim.SimulationResult`
is one): this module imports nothing of ``sim``, so that ``SimulationResult.plot`` calls it
with no import circle.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ._run_log import RunLog

__all__ = ["plot_result", "plot_sweep", "plot_winches", "save_png"]


def save_png(fig: "Figure", path: Any, dpi: int = 110) -> None:
    """Save a figure as PNG atomically (temporary name, then rename) and close it."""
    from ._files import atomic_path

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(fig)

_ROTATIONS = ("phi", "rx", "ry", "rz")
_DISTURBANCE_STYLE: dict[str, Any] = {"color": "0.85", "zorder": 0, "lw": 0}


def _shade_disturbance(ax: "Axes", window: tuple[float, float] | None, label: bool) -> None:
    """Shade ``window`` (s, already clipped to the run) on a time axis."""
    if window is not None:
        ax.axvspan(window[0], window[1], label="disturbance" if label else "_nolegend_", **_DISTURBANCE_STYLE)


def _mark_events(ax: "Axes", res: "RunLog", label: bool) -> None:
    """Cable events of the run (metadata ``events``): a line at each, dotted where the controller is told."""
    names = res.cable_names
    for e in (res.metadata or {}).get("events", []):
        what = "breaks" if e["kind"] == "cable_break" else "locks"
        who = names[e["cable"]] if e["cable"] < len(names) else f"cable index {e['cable']}"
        ax.axvline(e["time"], color="C3", lw=1.2, zorder=3,
                   label=f"{who} (t{e['cable'] + 1}) {what}" if label else "_nolegend_")
        if e.get("detected_after"):
            ax.axvline(e["time"] + e["detected_after"], color="C3", lw=1.0, ls=":", zorder=3,
                       label="controller told" if label else "_nolegend_")


def _clipped_disturbance(res: "RunLog", window: Sequence[float | None] | None) -> tuple[float, float] | None:
    """The part of the disturbance window (s) the run covers, or None (no disturbance, or not reached)."""
    if window is None or len(res.time) == 0:
        return None
    start = 0.0 if window[0] is None else float(window[0])
    end = float(res.time[-1]) if window[1] is None else min(float(window[1]), float(res.time[-1]))
    return (start, end) if end > start else None


def _headroom(ax: "Axes", fraction: float = 0.35) -> None:
    """Extend the top of a y axis by ``fraction`` of its span, room for the legend above the data."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + fraction * (hi - lo))


def _eigen_unit(motion: str) -> str:
    """The unit of an eigenvalue of the unweighted ``sym(K)`` for a motion pattern (mixed for rigid bodies)."""
    if motion in ("2T", "3T"):
        return "N/m"
    return "N/m | N m/rad"


def plot_result(
    res: "RunLog",
    title: str | None = None,
    stiffness: bool = True,
    *,
    paper_max_error_m: float | None = None,
    window: Sequence[float] | None = None,
    disturbance_window: Sequence[float | None] | None = None,
) -> "Figure":
    """The paper's panels and the plant's tensions for one run.

    ``paper_max_error_m``: the paper's peak position error (m), drawn across the measuring
    window when the run covers all of it; ``window`` (s): where the peak error is measured (default: the result's
    ``metadata["metrics_window"]``, else the whole run); ``disturbance_window`` (s, end None
    for open): shaded (default ``metadata["disturbance_window"]``).  ``stiffness`` adds the
    eigenvalue panel.  Panels: path; position error [mm] with its norm ``|e_p|`` and our peak;
    orientation error [rad] (rigid bodies); commanded and actual tensions [N] on equal axes,
    with the steps where a cable is slack marked; eigenvalues of ``sym(K)`` with the bound.
    """
    from ._metrics import measured_window, percent

    if len(res.time) == 0:
        raise ValueError("the result has no steps: nothing to plot")
    meta = res.metadata or {}
    if window is None:
        window = meta.get("metrics_window", (float(res.time[0]), float(res.time[-1])))
    if disturbance_window is None:
        disturbance_window = meta.get("disturbance_window")
    dist = _clipped_disturbance(res, disturbance_window)
    names = res.coordinate_names
    rot = [j for j, c in enumerate(names) if c in _ROTATIONS]
    pos = [j for j, c in enumerate(names) if c not in _ROTATIONS]

    fig, grid = plt.subplots(2, 3, figsize=(14.5, 7.6), constrained_layout=True)
    slots = {"path": grid[0, 0], "pos": grid[0, 1], "rot": grid[0, 2], "cmd": grid[1, 0], "act": grid[1, 1],
             "eig": grid[1, 2]}
    if not rot and stiffness:  # a point mass: the eigenvalues take the orientation's place
        slots["eig"], slots["rot"] = grid[0, 2], grid[1, 2]
    used = ["path", "pos"] + (["rot"] if rot else []) + ["cmd", "act"] + (["eig"] if stiffness else [])
    for key, ax in slots.items():
        if key not in used:
            ax.set_visible(False)
    letters: dict[str, str] = {}
    for row in range(2):
        for col in range(3):
            found = next((k for k in used if slots[k] is grid[row, col]), None)
            if found is not None:
                letters[found] = f"({chr(ord('a') + len(letters))})"

    ax = slots["path"]
    ax.plot(res.reference[:, 0], res.reference[:, 1], "k--", label="desired")
    ax.plot(res.pose[:, 0], res.pose[:, 1], "C0", label="actual")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{letters['path']} path")
    ax.legend(fontsize=8)
    ax.ticklabel_format(useOffset=False)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(4))  # readable ticks however small the motion
    ax.yaxis.set_major_locator(MaxNLocator(5))

    ax = slots["pos"]
    _shade_disturbance(ax, dist, label=True)
    _mark_events(ax, res, label=True)
    for j in pos:
        ax.plot(res.time, res.error[:, j] * 1e3, lw=0.9, label=f"e_{names[j]}")
    norm = res.position_error * 1e3
    norm_line = ax.plot(res.time, norm, "k", lw=1.8, label="|e_p| (compared)")[0]
    mask, w0, w1, full = measured_window(res, window)
    if np.any(mask):
        k = int(np.flatnonzero(mask)[np.argmax(norm[mask])])
        ax.plot([res.time[k]], [norm[k]], "o", color="C3", ms=6, zorder=4,
                label=f"ours: peak {norm[k]:.2f} mm in {w0:g}-{w1:g} s")
    if paper_max_error_m is not None and full:  # the paper's value is comparable over the case's whole window only
        ax.plot([w0, w1], [paper_max_error_m * 1e3] * 2, color="C3", ls="--", lw=1.5, zorder=4,
                label=f"paper's peak {paper_max_error_m * 1e3:g} mm")
    ax.axhline(0.0, color="0.5", lw=0.5, zorder=1)
    if dist is not None and np.any(mask):  # zoom on the disturbance response; the start may go off scale
        k_mm = max(float(norm[mask].max()), float(np.abs(res.error[mask][:, pos]).max()) * 1e3,
                   (paper_max_error_m or 0.0) * 1e3)
        if k_mm > 0 and float(np.abs(res.error[:, pos]).max()) * 1e3 > 3.0 * k_mm:
            ax.set_ylim(-1.4 * k_mm, 3.2 * k_mm)
            norm_line.set_label(f"|e_p| (compared; from {norm.max():.3g} mm, off scale)")
        else:
            _headroom(ax)
    else:
        _headroom(ax)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position error [mm]")
    ax.set_title(f"{letters['pos']} position error (reference - actual)")
    ax.legend(fontsize=7, loc="upper right", ncol=2)

    if rot:
        ax = slots["rot"]
        _shade_disturbance(ax, dist, label=True)
        _mark_events(ax, res, label=False)
        for j in rot:
            ax.plot(res.time, res.error[:, j], lw=1.0, color=f"C{2 + j % 7}", label=f"e_{names[j]}")
        ax.axhline(0.0, color="0.5", lw=0.5, zorder=1)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("orientation error [rad]")
        ax.set_title(f"{letters['rot']} orientation error")
        ax.legend(fontsize=8, loc="upper right")

    n = res.commanded.shape[1]
    both = np.concatenate([res.commanded.ravel(), res.actual.ravel()])
    top = float(np.max(both)) if both.size else 1.0
    bottom = min(0.0, float(np.min(both))) if both.size else 0.0
    pad = 0.05 * (top - bottom or 1.0)
    ylim = (bottom - pad, top + 6 * pad)  # room for the legend above the curves
    for key, data, what in (("cmd", res.commanded, "commanded (controller)"), ("act", res.actual, "actual (plant)")):
        ax = slots[key]
        for i in range(n):
            ax.plot(res.time, data[:, i], lw=1.0, label=f"t{i + 1}")
        _shade_disturbance(ax, dist, label=False)
        _mark_events(ax, res, label=False)
        if key == "act":
            slack = np.any(res.slack, axis=1)
            slack[:1] = False  # the first step logs the plant before any command
            if np.any(slack):
                ax.fill_between(res.time, ylim[0], ylim[0] + 0.04 * (ylim[1] - ylim[0]), where=slack, step="mid",
                                color="k", lw=0, label=f"a cable slack ({percent(float(slack[1:].mean()))} of the run)")
        ax.set_ylim(*ylim)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("tension [N]")
        ax.set_title(f"{letters[key]} cable tensions, {what}")
        ax.legend(fontsize=7, ncol=2 if n <= 4 else 3, loc="upper right")

    if stiffness:
        ax = slots["eig"]
        unit = _eigen_unit(res.motion)
        lo, hi = np.asarray(res.lam_min), np.asarray(res.lam_max)
        ax.plot(res.time, hi, color="C3", lw=1.2, label="largest eigenvalue", zorder=2)
        ax.plot(res.time, lo, color="C2", lw=2.4, label="smallest eigenvalue", zorder=2)
        bound = meta.get("sigma_min")
        values = np.concatenate([lo, hi] + ([np.array([bound])] if bound is not None else []))
        if bound is not None:
            ax.axhline(bound, color="k", ls=(0, (4, 3)), lw=1.3, zorder=3, label=f"bound {bound:g} (LBSC)")
        _shade_disturbance(ax, dist, label=False)
        _mark_events(ax, res, label=False)
        finite = values[np.isfinite(values)]
        if finite.size and finite.min() > 0 and finite.max() / finite.min() > 10:
            ax.set_yscale("log")  # the extremes differ by more than a decade
            ax.set_ylim(finite.min() / 1.6, finite.max() * 1.6)
        else:  # within a decade (or not all positive) a log axis labels every tick alike: linear, no offset
            ax.ticklabel_format(axis="y", useOffset=False, style="plain")
            if finite.size:
                scale = max(float(np.abs(finite).max()), 1e-12)
                if np.ptp(finite) < 0.05 * scale:  # flat (e.g. held at the bound): do not magnify rounding
                    mid = 0.5 * (float(finite.max()) + float(finite.min()))
                    ax.set_ylim(mid - 0.05 * scale, mid + 0.05 * scale)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"eigenvalue of sym(K) [{unit}]")
        ax.set_title(f"{letters['eig']} stiffness eigenvalues of sym(K)" + ("" if unit == "N/m" else ", unweighted"))
        ax.legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    return fig


def plot_winches(res: Any, title: str | None = None, winches: Any = None) -> "Figure":
    """The drives of a ``torque`` winch run (docs/winches.md, "In the log"): (a) the motor
    torque each controller step commanded (dashed) and the one the drive applied (solid, after
    saturation and the speed limiter), N m, with ``+-torque_max``; (b) the motor speeds rad/s
    with ``+-speed_max`` and the speed limiter's band below it; (c) the cable each drum paid
    out since the start, ``-(r / G) theta`` mm.  ``res`` a result with the winch log
    (:attr:`cdpr.sim.SimulationResult.winch_angle` ...; ``ValueError`` without one);
    ``winches`` (n, 8) the drivetrains (default: the result's plant robot's, else its robot's;
    without any, the limits and (c) are left out)."""
    from .winches import speed_band

    if getattr(res, "winch_angle", None) is None:
        raise ValueError("the result has no winch log: only a torque winch run has one (docs/winches.md)")
    if len(res.time) == 0:
        raise ValueError("the result has no steps: nothing to plot")
    if winches is None:
        robot = getattr(res, "plant_robot", None) or getattr(res, "robot", None)
        winches = None if robot is None else robot.winches
    w = None if winches is None else np.asarray(winches, dtype=float)
    t = np.asarray(res.time)
    n = res.winch_angle.shape[1]
    fig, axes = plt.subplots(1, 3 if w is not None else 2, figsize=(14.5 if w is not None else 10.5, 4.2),
                             constrained_layout=True)
    ax = axes[0]
    for i in range(n):
        ax.plot(t, res.winch_torque_applied[:, i], color=f"C{i % 10}", lw=1.1, label=f"tau{i + 1} applied")
        ax.plot(t, res.winch_torque[:, i], color=f"C{i % 10}", lw=0.8, ls="--", label=f"tau{i + 1} commanded")
    if w is not None:
        top = max(float(np.max(np.abs(res.winch_torque_applied))), float(np.max(np.abs(res.winch_torque))))
        for lim in np.unique(w[:, 5]):
            if top > 0.3 * lim:  # the limits where the torques come near them (else they flatten the curves)
                ax.axhline(lim, color="k", lw=1.0, ls=":", label=f"torque_max {lim:g} N m")
                ax.axhline(-lim, color="k", lw=1.0, ls=":", label="_nolegend_")
            else:
                ax.plot([], [], " ", label=f"torque_max {lim:g} N m (off scale)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("motor torque [N m]")
    ax.set_title("(a) motor torques, commanded and applied")
    _headroom(ax, 0.5)
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    ax = axes[1]
    for i in range(n):
        ax.plot(t, res.winch_speed[:, i], color=f"C{i % 10}", lw=1.0, label=f"omega{i + 1}")
    if w is not None:
        top = float(np.max(np.abs(res.winch_speed))) if res.winch_speed.size else 0.0
        for lim, band in zip(np.unique(w[:, 6]), speed_band(np.unique(w[:, 6]))):
            if top > 0.3 * lim:  # the limits where the speeds come near them (else they flatten the curves)
                ax.axhspan(lim - band, lim, color="0.85", lw=0, zorder=0, label=f"limiter band below {lim:g} rad/s")
                ax.axhspan(-lim, -lim + band, color="0.85", lw=0, zorder=0, label="_nolegend_")
                ax.axhline(lim, color="k", lw=1.0, ls=":", label=f"speed_max {lim:g} rad/s")
                ax.axhline(-lim, color="k", lw=1.0, ls=":", label="_nolegend_")
            else:
                ax.plot([], [], " ", label=f"speed_max {lim:g} rad/s (off scale)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("motor speed [rad/s] (+ reels in)")
    ax.set_title("(b) motor speeds")
    _headroom(ax, 0.4)
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    if w is not None:
        ax = axes[2]
        paid = -(w[:, 0] / w[:, 1])[None, :] * (res.winch_angle - res.winch_angle[:1])
        for i in range(n):
            ax.plot(t, paid[:, i] * 1e3, color=f"C{i % 10}", lw=1.0, label=f"cable {i + 1}")
        ax.axhline(0.0, color="0.5", lw=0.5, zorder=1)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("paid out since the start [mm]")
        ax.set_title("(c) cable paid out by the drums, -(r/G) theta")
        _headroom(ax, 0.3)
        ax.legend(fontsize=7, ncol=2, loc="upper right")
    if title:
        fig.suptitle(title)
    return fig


def plot_sweep(
    bounds: Sequence[float],
    series: Mapping[str, Mapping[str, Sequence[float]]],
    title: str = "",
    *,
    paper: Mapping[float, float] | None = None,
) -> "Figure":
    """Peak disturbance error (mm) and mean commanded tension (N) against the LBSC bound (N/m).

    ``series``: label -> ``{"max_error_m": [...], "mean_tension_n": [...]}`` (one value per
    bound; ``mean_commanded_tension_n`` is read when present); ``paper``: bound -> the paper's
    peak error (m), drawn as separate markers (its Fig. 8 without LBSC at bound 0, Fig. 9 at 50).
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0), constrained_layout=True)
    styles = [("o", "-"), ("s", "--"), ("^", ":"), ("D", "-.")]
    for k, (label, d) in enumerate(series.items()):
        marker, ls = styles[k % len(styles)]
        tension = d.get("mean_commanded_tension_n", d.get("mean_tension_n"))
        axes[0].plot(bounds, np.asarray(d["max_error_m"]) * 1e3, marker=marker, ls=ls, label=label)
        axes[1].plot(bounds, tension, marker=marker, ls=ls, ms=7 if k == 0 else 4, label=label)
    if paper:
        xs = sorted(paper)
        axes[0].plot(xs, [paper[x] * 1e3 for x in xs], ls="none", marker="*", ms=13, color="k",
                     label="paper (Fig. 8 at 0, Fig. 9 at 50)" if xs == [0.0, 50.0] else "paper")
    axes[0].set_xlabel("LBSC bound sigma_min [N/m, N m/rad; unweighted]")
    axes[0].set_ylabel("peak position error in the window [mm]")
    axes[0].set_ylim(bottom=0)
    axes[1].set_xlabel("LBSC bound sigma_min [N/m, N m/rad; unweighted]")
    axes[1].set_ylabel("mean commanded cable tension [N]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig
