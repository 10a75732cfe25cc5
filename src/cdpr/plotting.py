"""Figures (matplotlib, Agg): kept apart from the computing modules."""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
    from .sim.result import SimulationResult

__all__ = ["plot_result", "plot_sweep"]


def plot_result(res: "SimulationResult", title: str | None = None, stiffness: bool = True):
    """The paper's panels: (a) desired and actual path, (b) errors, (c) tensions, (d) eigenvalues."""
    panels = 4 if stiffness else 3
    fig, axes = plt.subplots(1, panels, figsize=(4.2 * panels, 3.6), constrained_layout=True)
    ax = axes[0]
    ax.plot(res.reference[:, 0], res.reference[:, 1], "k--", label="desired")
    ax.plot(res.pose[:, 0], res.pose[:, 1], "C0", label="actual")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) trajectory")
    ax.legend(fontsize=8)
    ax.ticklabel_format(useOffset=False)
    ax = axes[1]
    names = res.coordinate_names
    for j, c in enumerate(names):
        unit = "rad" if c in ("phi", "rx", "ry", "rz") else "m"
        ax.plot(res.time, res.error[:, j], label=f"e_{c} [{unit}]")
    ax.set_xlabel("t [s]")
    ax.set_title("(b) tracking errors")
    ax.legend(fontsize=8)
    ax = axes[2]
    for i in range(res.commanded.shape[1]):
        ax.plot(res.time, res.commanded[:, i], label=f"t{i + 1}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tension [N]")
    ax.set_title("(c) cable tensions (commanded)")
    ax.legend(fontsize=8, ncol=2)
    if stiffness:
        ax = axes[3]
        ax.plot(res.time, res.lam_max, "C3", label="max eigenvalue")
        ax.plot(res.time, res.lam_min, "C2", lw=2, label="min eigenvalue")
        bound = res.metadata.get("sigma_min")
        if bound is not None:
            ax.axhline(bound, color="k", ls=":", lw=1, label=f"bound {bound:g}")
        if min(np.min(res.lam_min), np.min(res.lam_max)) > 0:
            ax.set_yscale("log")
        else:
            ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xlabel("t [s]")
        ax.set_title("(d) stiffness eigenvalues of sym(K)")
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def plot_sweep(bounds, series: dict[str, dict[str, np.ndarray]], title: str = ""):
    """Peak disturbance error and mean tension against the LBSC bound, one line per series."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for label, d in series.items():
        axes[0].plot(bounds, np.asarray(d["max_error_m"]) * 1e3, "o-", label=label)
        axes[1].plot(bounds, d["mean_tension_n"], "o-", label=label)
    axes[0].set_xlabel("LBSC bound sigma_min [N/m]")
    axes[0].set_ylabel("peak position error in the disturbance window [mm]")
    axes[1].set_xlabel("LBSC bound sigma_min [N/m]")
    axes[1].set_ylabel("mean cable tension [N]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig
