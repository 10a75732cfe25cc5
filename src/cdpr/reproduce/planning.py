"""Beyond the paper: time-optimal motion, with and without a stiffness bound (issue 22).

Two studies of shipped cases whose reference is planned by :func:`cdpr.time_optimal` when
the case loads (``trajectory: {type: time_optimal}``, docs/planning.md):

- ``paper``: the paper's 0.1 m line on its robot, planned within 5-80 N without a stiffness
  bound, with the paper's 50 N/m and with 70 N/m;
- ``ipanema2``: IPAnema 2 along a spline through three poses, planned within 20-140 N
  without a bound and with 50 N/m;

each followed in the co-simulation (own plant, length winches) by the LBSC controller.  Of
each: the planned duration and what limited it, and of the run the tracking error, the
tensions against their limits and slack, measured by :func:`planning_metrics`, drawn by
:func:`plot_planning` (``planning.png``) and stated by :func:`planning_section`.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from .._metrics import measured_window
from ..cases import Case
from ..sim import SimulationResult
from .metrics import case_metrics
from .pulleys import plant_eigenvalues

__all__ = ["PLANNING_STUDIES", "PLANNED_CASES", "planning_metrics", "plot_planning", "planning_section"]

#: study -> (title, its cases: the plan without a bound first)
PLANNING_STUDIES: dict[str, tuple[str, list[str]]] = {
    "paper": ("the paper's line (0.1 m, paper robot)", ["planned_tracking_none", "planned_tracking_50",
                                                        "planned_tracking_70"]),
    "ipanema2": ("IPAnema 2 along a spline (0.9 m, a 0.1 rad turn)", ["planned_spatial_none", "planned_spatial_50"]),
}
#: every case of the studies, in order
PLANNED_CASES = [c for _, cases in PLANNING_STUDIES.values() for c in cases]


def planning_metrics(res: SimulationResult, case: Case) -> dict[str, Any]:
    """The run's :func:`~.metrics.case_metrics` and the plan's: ``planned_duration_s``, the
    plan's bound ``plan_sigma_min`` (None without one), ``plan_tension_limits_n``, ``active``
    (what limited the path speed: grid points per name); of the run over the case's window
    (steps under a command): ``max_actual_tension_window_n`` against ``tension_max_n``, and
    ``plant_min_eig`` (the smallest eigenvalue of sym(K) in the plant)."""
    plan: Any = case.trajectory  # a PlannedTrajectory (the case's trajectory type time_optimal)
    m = case_metrics(res, case.metrics_window)
    w, _, _, _ = measured_window(res, case.metrics_window)
    if len(w) > 1:
        w = w.copy()
        w[0] = False
    active = getattr(plan, "active", [])
    return m | {
        "title": case.title,
        "planned_duration_s": float(plan.duration),
        "plan_sigma_min": getattr(plan, "sigma_min", None),
        "plan_tension_limits_n": case.trajectory_spec.get("tension_limits"),
        "active": {name: int(active.count(name)) for name in sorted(set(active))},
        "max_actual_tension_window_n": float(res.actual[w].max()),
        "tension_max_n": float(np.max(case.robot.tension_max)),
        "plant_min_eig": float(plant_eigenvalues(res, case.real_robot)[w].min()),
    }


def _label(case: Case) -> str:
    sigma = getattr(case.trajectory, "sigma_min", None)
    return "no bound" if sigma is None else f"bound {sigma:g} N/m"


def plot_planning(runs: Mapping[str, tuple[SimulationResult, Case]], title: str = "") -> Any:
    """``planning.png``: one row per study of :data:`PLANNING_STUDIES` (those in ``runs``,
    case name -> (result, case)), three panels: the planned path speed over the path
    parameter (one line per bound), the position error norm of the run (mm, log axis) and
    the plant's smallest tension of any cable (N; 0 is slack), against time."""
    from ..plotting import plt  # pyplot, with the Agg backend cdpr.plotting sets

    studies = [(t, [n for n in names if n in runs]) for t, names in PLANNING_STUDIES.values()]
    studies = [(t, names) for t, names in studies if names]
    if not studies:
        raise ValueError("no planned case among the runs: nothing to plot")
    fig, axes = plt.subplots(len(studies), 3, figsize=(13, 3.6 * len(studies)), squeeze=False,
                             constrained_layout=True)
    for row, (study, names) in enumerate(studies):
        ax_s, ax_e, ax_t = axes[row]
        for k, n in enumerate(names):
            res, case = runs[n]
            plan: Any = case.trajectory
            style = dict(color=f"C{k}", lw=1.4, ls=("-", "--", ":")[k % 3])
            label = f"{_label(case)}: {plan.duration:.3g} s"
            ax_s.plot(plan.grid, np.sqrt(plan.speed2), label=label, **style)
            ax_e.semilogy(res.time[1:], np.maximum(res.position_error[1:] * 1e3, 1e-6), label=_label(case), **style)
            ax_t.plot(res.time[1:], res.actual[1:].min(axis=1), label=_label(case), **style)
            ax_e.axvline(plan.duration, color=f"C{k}", lw=0.6, alpha=0.5)
        ax_s.set_title(f"{study}\nplanned path speed", fontsize=10)
        ax_s.set_xlabel("path parameter s")
        ax_s.set_ylabel("ds/dt (1/s)")
        ax_s.set_ylim(bottom=0.0)
        ax_s.legend(fontsize=8)
        ax_e.set_title("position error in the co-simulation\n(thin lines: the end of each plan)", fontsize=10)
        ax_e.set_xlabel("time (s)")
        ax_e.set_ylabel("|e| (mm)")
        ax_t.axhline(0.0, color="k", lw=0.8)
        ax_t.set_title("the plant's smallest tension\n(0: a cable slack)", fontsize=10)
        ax_t.set_xlabel("time (s)")
        ax_t.set_ylabel("N")
        ax_t.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def planning_section(a: Callable[[str], None], metrics: Mapping[str, Mapping[str, Any]]) -> None:
    """The report's section on the planned motions, every number from ``metrics`` (case name
    -> :func:`planning_metrics`)."""
    a("## Beyond the paper: time-optimal motion, with and without a stiffness bound\n")
    a("Each reference is planned when its case loads (`cdpr.time_optimal`, docs/planning.md): the fastest "
      "rest-to-rest motion along the path whose tensions stay within the plan's limits (narrower than the "
      "robot's: the rest is the feedback's headroom) and, with a bound, whose stiffness keeps lambda_min(sym K) "
      "at or above it at every grid point. The LBSC controller then follows it in the co-simulation (own plant, "
      "length winches). Figure: `planning.png`; data: `planned_*.csv`, `metrics.json` (`planning`).\n")
    a("| case | plan's limits (N) | plan's bound | planned duration | what limited the speed (grid points) "
      "| peak error | final error | steps with a slack cable | plant's tensions (N) | plant's smallest eigenvalue |")
    a("|---|---|---|---|---|---|---|---|---|---|")
    for name, m in metrics.items():
        lim = m["plan_tension_limits_n"]
        act = ", ".join(f"{k} {v}" for k, v in m["active"].items())
        sigma = m["plan_sigma_min"]
        a(f"| `{name}` | {'-' if lim is None else f'{lim[0]:g}-{lim[1]:g}'} | "
          f"{'-' if sigma is None else f'{sigma:g} N/m'} | {m['planned_duration_s']:.4g} s | {act} | "
          f"{m['max_error_m'] * 1e3:.3g} mm | {m['final_error_m'] * 1e3:.3g} mm | "
          f"{m['slack_fraction'] * 100:.3g} % | {m['min_actual_tension_n']:.3g}-{m['max_actual_tension_window_n']:.4g} "
          f"(limit {m['tension_max_n']:g}) | {m['plant_min_eig']:.4g} |")
    a("")
    for _, (title, names) in PLANNING_STUDIES.items():
        if not all(n in metrics for n in names):
            continue
        free = metrics[names[0]]
        parts = []
        for n in names[1:]:
            m = metrics[n]
            ratio = m["planned_duration_s"] / free["planned_duration_s"]
            how = ("does not slow it (the motion without a bound already keeps it)" if ratio < 1 + 1e-4 else
                   f"slows it {ratio:.3g} times, to {m['planned_duration_s']:.4g} s")
            parts.append(f"a bound of {m['plan_sigma_min']:g} N/m {how}")
        completed = all(metrics[n]["completed"] for n in names)
        slack = [n for n in names if metrics[n]["slack_fraction"] > 0]
        a(f"- **{title[0].upper() + title[1:]}**: the fastest motion takes {free['planned_duration_s']:.4g} s; "
          + "; ".join(parts) + ". "
          + ("Every run completes" if completed else "Not every run completes")
          + (", with no cable slack" if not slack else f"; a cable goes slack in {', '.join(slack)}")
          + f"; the peak position error is at most {max(metrics[n]['max_error_m'] for n in names) * 1e3:.3g} mm.")
    a("")
