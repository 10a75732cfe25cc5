"""Beyond the paper: what an unmodelled pulley costs (issue 20).

Two studies, each three shipped cases that differ only in the controller's model while the
plant runs the real robot with exit pulleys (the cases' ``plant.robot``):

- ``paper``: the paper's tracking case with LBSC (``tracking_lbsc``) on ``paper_planar_pulleys``;
- ``ipanema2``: IPAnema 2 tracking half a circle with LBSC (``spatial_lbsc`` without its
  disturbance) on ``ipanema2_pulleys``;

controlled with (a) the point-anchor model (``*_point``), (a') the point-anchor model homed,
its cable lengths referenced at the home pose (``*_homed``), and (b) the pulley model
(``*_pulleys``).  Of each run: the tracking error, the tension error (the plant's actual
tensions against what the controller commanded) and the LBSC bound as the plant achieves it
(:func:`plant_eigenvalues`: the smallest eigenvalue of sym(K) of the plant's robot at the
plant's pose and tensions), measured by :func:`pulley_metrics`, drawn by
:func:`plot_pulleys` (``pulleys.png``) and stated by :func:`pulley_section` (``report.md``).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from .._metrics import bound_verdict, measured_window
from ..cases import Case
from ..sim import SimulationResult
from .metrics import case_metrics, window_label

__all__ = ["PULLEY_STUDIES", "PULLEY_CASES", "VARIANTS", "plant_eigenvalues", "tension_errors", "pulley_metrics",
           "plot_pulleys", "pulley_section"]

#: study -> (title, its three cases in the order of :data:`VARIANTS`)
PULLEY_STUDIES: dict[str, tuple[str, list[str]]] = {
    "paper": ("the paper's robot (tracking with LBSC)",
              ["pulleys_tracking_point", "pulleys_tracking_homed", "pulleys_tracking_pulleys"]),
    "ipanema2": ("IPAnema 2 (half a circle with LBSC)",
                 ["pulleys_spatial_point", "pulleys_spatial_homed", "pulleys_spatial_pulleys"]),
}
#: every case of the studies, in order
PULLEY_CASES = [c for _, cases in PULLEY_STUDIES.values() for c in cases]
#: the controller's model of each variant (the case name's last part) and its label
VARIANTS = {"point": "(a) point anchors", "homed": "(a') point anchors, homed", "pulleys": "(b) pulley model"}


def _variant(case_name: str) -> str:
    return case_name.rsplit("_", 1)[1]


def plant_eigenvalues(res: SimulationResult, robot: Any = None) -> NDArray[np.float64]:
    """The smallest eigenvalue of sym(K) in the plant at every step (k,), N/m | N m/rad.

    ``K = A^T diag(k_i taut_i) A + K_t(t)`` (:func:`cdpr.stiffness` with the plant's tensions
    ``res.actual`` and a slack cable's stiffness 0: a slack cable adds no stiffness) of
    ``robot`` (default: the result's :attr:`~cdpr.sim.SimulationResult.plant_robot`, else its
    :attr:`~cdpr.sim.SimulationResult.robot`) at the plant's poses ``res.pose``: the LBSC bound
    as it is actually achieved, where ``res.lam_min`` is the controller's view of it (its model
    at the commanded tensions).  ``ValueError`` for a result without a robot."""
    from ..stiffness import taut_stiffness_minimum

    robot = robot if robot is not None else (res.plant_robot if res.plant_robot is not None else res.robot)
    if robot is None:
        raise ValueError("the result carries no robot: give the plant's robot")
    return taut_stiffness_minimum(robot, res.pose, res.actual)


def tension_errors(res: SimulationResult) -> NDArray[np.float64]:
    """(k, n) N: the plant's tension at step s minus the tension the controller commanded at
    step s - 1 (the command the plant holds during that control period; its winch in length
    mode holds the rest length meant to give that tension); NaN at step 0 (no command yet)
    and where the command is NaN (a two-process log's safe command)."""
    out = np.full(res.actual.shape, np.nan)
    if len(res.time) > 1:
        out[1:] = res.actual[1:] - res.commanded[:-1]
    return out


def pulley_metrics(res: SimulationResult, case: Case) -> dict[str, Any]:
    """The run's :func:`~.metrics.case_metrics` and, over the case's measuring window (the
    steps under a command): ``max_tension_error_n`` (the largest ``|actual - commanded|`` of any
    cable, :func:`tension_errors`), ``rms_tension_error_n``, ``max_actual_tension_window_n``
    against ``tension_max_n`` (the plant robot's largest limit), and the bound in the plant
    (:func:`plant_eigenvalues`): ``plant_min_eig`` (its minimum) and ``plant_bound_shortfall``
    (how far it falls below the case's ``sigma_min``, a share of it, 0 when it stays at or
    above; None without a bound), beside the controller's ``min_stiffness_eig``.
    ``controller_model`` and ``plant_robot``: the robots' names; ``plant_pulley_radius_note``
    the plant robot's note on where its pulley radius comes from."""
    m = case_metrics(res, case.metrics_window)
    w, _, _, _ = measured_window(res, case.metrics_window)
    wu = w.copy()
    if len(wu) > 1:
        wu[0] = False
    err = np.abs(tension_errors(res))[wu]
    err = err[np.isfinite(err).all(axis=1)] if err.size else err
    lam = plant_eigenvalues(res, case.real_robot)[wu]
    bound = m.get("bound")
    shortfall = None
    if bound is not None:
        shortfall = max(0.0, float((bound - lam.min()) / abs(bound))) if bound != 0 else float(lam.min() < 0)
    return m | {
        "title": case.title,
        "variant": _variant(case.name),
        "controller_model": case.robot.name,
        "plant_robot": case.real_robot.name,
        "plant_pulley_radius_note": " ".join(str(case.real_robot.notes.get("pulley_radius", "")).split()),
        "max_tension_error_n": float(err.max()) if err.size else float("nan"),
        "rms_tension_error_n": float(np.sqrt(np.mean(err ** 2))) if err.size else float("nan"),
        "max_actual_tension_window_n": float(res.actual[wu].max()),
        "tension_max_n": float(np.max(case.real_robot.tension_max)),
        "plant_min_eig": float(lam.min()),
        "plant_bound_shortfall": shortfall,
    }


def plot_pulleys(runs: Mapping[str, tuple[SimulationResult, Case]], title: str = "") -> Any:
    """``pulleys.png``: one row per study of :data:`PULLEY_STUDIES` (those in ``runs``, case
    name -> (result, case)), three panels each, the three controller models as three lines:
    the position error norm (mm), the largest tension error of any cable (N,
    :func:`tension_errors`), both on log axes, and the smallest eigenvalue of sym(K) in the
    plant (:func:`plant_eigenvalues`, from the first step under a command) with the LBSC
    bound, its axis fitted to the measuring window (shaded on every panel)."""
    from ..plotting import plt  # pyplot, with the Agg backend cdpr.plotting sets

    studies = [(s, t, names) for s, (t, names) in PULLEY_STUDIES.items() if all(n in runs for n in names)]
    if not studies:
        raise ValueError("no complete pulley study among the runs: nothing to plot")
    fig, grid = plt.subplots(len(studies), 3, figsize=(14.5, 3.9 * len(studies)), constrained_layout=True,
                             squeeze=False)
    styles = {"point": ("C3", "-"), "homed": ("C1", "--"), "pulleys": ("C0", "-")}
    for row, (study, study_title, names) in enumerate(studies):
        ax_e, ax_t, ax_k = grid[row]
        bound = None
        in_window: list[NDArray[np.float64]] = []
        for name in names:
            res, case = runs[name]
            v = _variant(name)
            color, ls = styles[v]
            label = f"{VARIANTS[v]}: {case.robot.name}"
            t = res.time
            ax_e.plot(t, np.maximum(res.position_error * 1e3, 1e-6), color=color, ls=ls, lw=1.3, label=label)
            err = np.nanmax(np.abs(tension_errors(res)[1:]), axis=1) if len(t) > 1 else np.zeros(0)
            ax_t.plot(t[1:], np.maximum(err, 1e-6), color=color, ls=ls, lw=1.1, label=label)
            lam = plant_eigenvalues(res, case.real_robot)
            ax_k.plot(t[1:], lam[1:], color=color, ls=ls, lw=1.3, label=label)
            w, _, _, _ = measured_window(res, case.metrics_window)
            in_window.append(lam[w])
            bound = res.metadata.get("sigma_min", bound)
            window = case.metrics_window
        for ax in (ax_e, ax_t, ax_k):
            ax.axvspan(window[0], min(window[1], float(t[-1])), color="0.93", zorder=0, lw=0)
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
        if bound is not None:  # its legend names the bound only: the lines are those of the first panel
            ax_k.legend(handles=[ax_k.axhline(bound, color="k", ls=(0, (4, 3)), lw=1.2,
                                              label=f"LBSC bound {bound:g} (lines as in the first panel)")],
                        fontsize=7, loc="upper right")
        shown = np.concatenate(in_window + ([np.array([bound])] if bound is not None else []))
        lo, hi = float(shown.min()), float(shown.max())
        pad = max(0.25 * (hi - lo), 0.01 * max(abs(hi), 1e-12))
        ax_k.set_ylim(lo - pad, hi + 2.5 * pad)  # the window's values; the start may go off scale
        ax_e.set_yscale("log")
        ax_t.set_yscale("log")
        ax_e.set_ylabel("position error |e_p| [mm]")
        ax_t.set_ylabel("max_i |t_i,actual - t_i,commanded| [N]")
        unit = "N/m" if res.motion in ("2T", "3T") else "N/m | N m/rad"
        ax_k.set_ylabel(f"smallest eigenvalue of sym(K) [{unit}]")
        plant_name = runs[names[0]][1].real_robot.name
        tag = "paper robot" if study == "paper" else study_title.split(" (")[0]
        ax_e.set_title(f"{tag} (plant {plant_name}): tracking error", fontsize=9)
        ax_t.set_title(f"{tag}: tension error, plant against commanded", fontsize=9)
        ax_k.set_title(f"{tag}: smallest eigenvalue in the plant, LBSC bound", fontsize=9)
        ax_e.legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title)
    return fig


def _mm(x: float) -> str:
    return f"{x * 1e3:.3g} mm"


def _ratio(a: float, b: float) -> str:
    """``a`` against ``b`` in words (a factor, or the same to within 5%)."""
    if b > 0 and a >= 1.05 * b:
        return f"{a / b:.3g} times"
    if b > 0 and a <= b / 1.05:
        return f"{b / a:.3g} times less than"
    return "about the same as"


def pulley_section(a: Callable[[str], None], metrics: Mapping[str, Mapping[str, Any]]) -> None:
    """The report's section on the pulley studies, every number from ``metrics`` (case name ->
    :func:`pulley_metrics`)."""
    a("## Beyond the paper: what an unmodelled pulley costs\n")
    a("The plant runs the real robot, with a swivelling exit pulley at every anchor (the case's "
      "`plant.robot`, docs/pulleys.md); the controller runs (a) the point-anchor model the paper assumes, (a') "
      "the same homed (each cable's length referenced at the home pose, as homing the real robot would give it) "
      "or (b) the pulley model. Winches hold rest lengths, so a cable length the model has wrong becomes a "
      "tension error in the plant. Tension error: the plant's tension against the tension commanded for the "
      "control period; the bound in the plant: the smallest eigenvalue of sym(K) of the plant's robot at the "
      "plant's pose and tensions (a slack cable adds no stiffness), where the controller's figure is its model's "
      "at the commanded tensions. Figure: `pulleys.png`; data: `pulleys_*.csv`, `metrics.json` (`pulleys`).\n")
    a("| case | controller's model | peak error | final error | tension error: max, rms (N) | actual max (N) "
      "| smallest eigenvalue: controller, plant | plant below the bound by |")
    a("|---|---|---|---|---|---|---|---|")
    for name, m in metrics.items():
        short = m["plant_bound_shortfall"]
        a(f"| `{name}` | {VARIANTS[m['variant']]}: `{m['controller_model']}` | {_mm(m['max_error_m'])} | "
          f"{_mm(m['final_error_m'])} | {m['max_tension_error_n']:.3g}, {m['rms_tension_error_n']:.3g} | "
          f"{m['max_actual_tension_window_n']:.4g} (limit {m['tension_max_n']:g}) | "
          f"{m['min_stiffness_eig']:.4g}, {m['plant_min_eig']:.4g} | "
          f"{'-' if short is None else ('never' if short == 0 else f'{short:.2%} at most')} |")
    a("")
    for study, (title, names) in PULLEY_STUDIES.items():
        if not all(n in metrics for n in names):
            continue
        p, h, b = (metrics[n] for n in names)
        text = (f"- **{title[0].upper() + title[1:]}** (over {window_label(dict(b))}, plant `{b['plant_robot']}`). "
                f"With the pulley model the peak position error is {_mm(b['max_error_m'])} and the tension error "
                f"at most {b['max_tension_error_n']:.3g} N; ignoring the pulleys, it is {_mm(p['max_error_m'])} "
                f"({_ratio(p['max_error_m'], b['max_error_m'])} that) and at most {p['max_tension_error_n']:.3g} N "
                f"(rms {p['rms_tension_error_n']:.3g} N against {b['rms_tension_error_n']:.3g} N).")
        if p["max_actual_tension_window_n"] > p["tension_max_n"]:
            text += (f" The plant's tensions then reach {p['max_actual_tension_window_n']:.4g} N, over the "
                     f"{p['tension_max_n']:g} N the controller keeps its commands within.")
        text += (f" Homing the point-anchor model gives {_mm(h['max_error_m'])} and a tension error of at most "
                 f"{h['max_tension_error_n']:.3g} N (rms {h['rms_tension_error_n']:.3g} N): ")
        recovered = p["max_error_m"] - h["max_error_m"]
        gap = p["max_error_m"] - b["max_error_m"]
        if gap > 0 and recovered > 0:
            text += (f"homing recovers {recovered / gap:.0%} of what the pulley model gains in peak error; the "
                     "rest is what the pulleys change away from home (the lengths, through the wrap and the exit "
                     "point, the cables' directions and the stiffness).")
        elif gap > 0:
            text += ("homing does not lower the peak error here; what the pulley model gains is what the pulleys "
                     "change away from home (the lengths, through the wrap and the exit point, the cables' "
                     "directions and the stiffness).")
        else:
            text += "the pulley model does not lower the peak error here."
        bound = b.get("bound")
        if bound is not None:
            verdicts = "; ".join(f"{tag} {bound_verdict(m['steps'], m['solved_steps'], m['bound_held_steps'])}"
                                 for tag, m in (("(a)", p), ("(a')", h), ("(b)", b)))
            below = [(tag, m["plant_bound_shortfall"]) for tag, m in (("(a)", p), ("(a')", h), ("(b)", b))]
            text += (f" LBSC's bound of {bound:g} at the commanded tensions, in the controller's model: {verdicts}. "
                     f"In the plant the smallest eigenvalue is at least {p['plant_min_eig']:.4g} (a), "
                     f"{h['plant_min_eig']:.4g} (a') and {b['plant_min_eig']:.4g} (b)")
            under = [f"{tag} by up to {x:.2%}" for tag, x in below if x > 0]
            text += (": it stays at or above the bound in all three." if not under else
                     f"; it falls below the bound {', '.join(under)}, where the plant's tensions and pose are not "
                     "the commanded ones.")
        a(text)
    notes = {m["plant_robot"]: m.get("plant_pulley_radius_note") for m in metrics.values()}
    for robot, note in notes.items():
        if note:
            a(f"- **The pulleys of `{robot}`** (its notes): {note}")
    a("")
