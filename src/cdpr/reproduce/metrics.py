"""The reported quantities of one run of the reproduction (errors in m, tensions in N, eigenvalues in N/m)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .._metrics import bound_counts, control_period, measured_window
from ..cases import Case
from ..sim import SimulationResult

__all__ = ["case_metrics", "measured_window", "window_label", "comparable", "rotation_share", "control_period"]


def window_label(m: dict[str, Any]) -> str:
    """``"0.5-1.7 s"``, or what the window was when the run did not cover the case's (from metrics)."""
    start, end = m["window_s"]
    cs, ce = m["case_window_s"]
    text = f"{start:g}-{end:g} s"
    if m["window_is_case_window"]:
        return text
    if m["window_whole_run"]:
        return f"{text} (the whole run: it ends before the case's window {cs:g}-{ce:g} s starts)"
    return f"{text} (the run ends inside the case's window {cs:g}-{ce:g} s)"


def comparable(m: dict[str, Any]) -> bool:
    """True when a run covered its case's measuring window and its whole disturbance."""
    return bool(m["window_is_case_window"] and m["disturbance_covered"])


def case_metrics(res: SimulationResult, window: Sequence[float]) -> dict[str, Any]:
    """The reported quantities of one run.

    Errors in m (``max_error_m``: the peak position-error norm over the measuring window,
    see :func:`measured_window`), times in s, tensions in N, eigenvalues of the unweighted
    ``sym(K)`` (N/m, N m/rad).  Tensions: ``*_commanded_*`` are the controller's over the run;
    the plant's are counted over the steps under a command only (all but the first, which
    logs the plant before any command), of the cables not broken: ``min_actual_tension_n``
    over the window's and ``min_actual_tension_run_n`` over the run's.  ``slack_fraction``: the fraction of the
    window's steps in which at least one cable is slack (actual tension <= 0; a broken cable,
    :attr:`~cdpr.sim.SimulationResult.broken`, is not counted as slack);
    ``slack_fraction_run`` the same over the run, ``last_slack_s`` the time of the last
    such step (None if none).  ``solved_steps``: the steps whose tensions were solved
    (they produce the wrench asked for, :attr:`~cdpr.sim.SimulationResult.wrench_missed`;
    an unmet LBSC bound alone is not a failure); ``solver_failures`` the steps whose status
    is not OPTIMAL (an unmet bound included).
    ``bound``: the LBSC bound of the run (None without one), ``bound_violations`` the steps
    whose smallest eigenvalue is below it (``min_stiffness_eig`` and ``max_stiffness_eig``:
    the extremes over the steps that have eigenvalues), ``bound_held_steps`` the solved steps whose
    smallest eigenvalue is at or above it (None without a bound; the verdict is
    :func:`cdpr._metrics.bound_verdict`).  ``overshoot_m``: how far the position error
    crosses zero against the initial offset before the disturbance starts (0 without an
    initial offset); ``settle_time_s``: when it last leaves 2% of the initial offset then.
    """
    meta = res.metadata or {}
    k = len(res.time)
    if k == 0:
        raise ValueError("the result has no steps: no metrics")
    w, start, end, full = measured_window(res, window)
    T = control_period(res)
    pe = res.position_error
    under = slice(1, None) if k > 1 else slice(0, None)  # steps under a command
    wu = w.copy()  # the window's steps under a command, for the plant's tensions
    if k > 1:
        wu[0] = False
    if not np.any(wu):
        wu = w
    broken = res.broken
    slack_any = np.any(res.slack & ~broken, axis=1)  # a broken cable is broken, not slack
    intact = np.where(broken, np.inf, res.actual)  # the plant's tensions of the cables not broken
    slack_run = slack_any[under]
    last_slack = float(res.time[under][np.flatnonzero(slack_run)[-1]]) if np.any(slack_run) else None
    dw = meta.get("disturbance_window")
    if dw is None:
        covered, pre = True, np.ones(k, dtype=bool)
    else:
        t_end = res.time[-1] if k else 0.0
        covered = bool(t_end >= dw[1] - T - 1e-12) if dw[1] is not None else bool(t_end > dw[0])
        pre = res.time < dw[0]
    d = 3 if res.motion in ("3T", "3R3T") else 2
    e0 = res.error[0, :d] if k else np.zeros(d)
    n0 = float(np.linalg.norm(e0))
    overshoot, settle = 0.0, None
    if n0 > 0 and np.any(pre):
        along = res.error[pre, :d] @ (e0 / n0)
        overshoot = float(max(0.0, -along.min()))
        out = np.flatnonzero(pe[pre] > 0.02 * n0)
        settle = float(res.time[pre][out[-1] + 1]) if len(out) and out[-1] + 1 < np.sum(pre) else None
    bound = meta.get("sigma_min")
    violations = held = None
    if bound is not None:
        violations = int(np.sum(res.lam_min < bound - 1e-6 * max(1.0, abs(bound))))
        held = bound_counts(res.lam_min, res.wrench_missed, float(bound))[2]
    return {
        "max_error_m": float(pe[w].max()),
        "max_error_t_s": float(res.time[w][np.argmax(pe[w])]),
        "initial_error_m": n0,
        "final_error_m": float(pe[-1]),
        "overshoot_m": overshoot,
        "settle_time_s": settle,
        "min_commanded_tension_n": _finite_extreme(np.min, res.commanded[~res.broken]),  # not a broken cable's
        "max_commanded_tension_n": float(res.commanded.max()),
        "mean_commanded_tension_n": float(res.commanded.mean()),
        "mean_commanded_tension_per_cable_n": [float(v) for v in res.commanded.mean(axis=0)],
        "min_actual_tension_n": float(intact[wu].min()),
        "min_actual_tension_run_n": float(intact[under].min()),
        "max_actual_tension_n": float(res.actual.max()),
        "slack_fraction": float(slack_any[wu].mean()),
        "slack_fraction_run": float(slack_run.mean()),
        "last_slack_s": last_slack,
        "min_stiffness_eig": _finite_extreme(np.min, res.lam_min),
        "max_stiffness_eig": _finite_extreme(np.max, res.lam_max),
        "bound": None if bound is None else float(bound),
        "bound_violations": violations,
        "steps": int(k),
        "solved_steps": int(np.sum(~res.wrench_missed)),
        "bound_held_steps": held,
        "solver_failures": int(res.solver_failures),
        "completed": bool(res.completed),
        "run_end_s": float(res.time[-1]),
        "window_s": [start, end],
        "case_window_s": [float(window[0]), float(window[1])],
        "window_is_case_window": full,
        "window_whole_run": bool(np.all(w) and not full and res.time[-1] < window[0]),
        "disturbance_window_s": dw,
        "disturbance_covered": covered,
    }


def _finite_extreme(extreme: Any, values: np.ndarray) -> float:
    """``extreme`` of the finite entries of ``values`` (an eigenvalue column: a failed step may
    have none, NaN; commanded tensions: NaN where a two-process log's step had no command of
    this controller); NaN when there is none."""
    finite = values[np.isfinite(values)]
    return float(extreme(finite)) if finite.size else float("nan")


def rotation_share(case: Case, res: SimulationResult) -> float | None:
    """Share (0..1) of rotation in the direction of the smallest eigenvalue of sym(K) at the run's last step.

    At the last logged pose and commanded tensions; None for point masses.
    """
    from ..stiffness import stiffness

    rot = case.robot.motion.rot_dof
    if rot == 0 or len(res.time) == 0:
        return None
    S = stiffness(case.robot, res.pose[-1], res.commanded[-1])
    v = S.principal_directions[:, 0]
    return float(np.sum(v[-rot:] ** 2) / np.sum(v ** 2))
