"""``report.md`` and the command line's closing lines: every sentence that states a result is built
from the numbers it states; a claim the numbers do not support is replaced by what they show."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .._metrics import bound_verdict, percent
from ..cases import Case
from .calibration import calibration_section
from .errors import errors_section, mm_or_dash
from .metrics import comparable, window_label
from .planning import planning_section
from .pulleys import pulley_section
from .sag import SAG_PAIRS, sag_section

__all__ = ["summary_lines", "report_text", "percent"]

#: relative change below which two peak errors are reported as "the same to within 5%"
_SAME = 0.05
#: relative difference from the paper's value within which ours is said to agree with it
_AGREE = 0.10


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _mm(x: float) -> str:
    return f"{x * 1e3:.2f} mm"


def _effect(without: float, with_: float, subject: str = "LBSC") -> str:
    """How ``with_`` compares with ``without`` (two peak errors), in words."""
    if with_ <= without / (1 + _SAME):
        return f"{subject} lowers the peak error by a factor {without / with_:.2f}"
    if with_ >= without * (1 + _SAME):
        return f"{subject} raises the peak error by a factor {with_ / without:.2f}"
    return f"{subject} changes the peak error by less than {_SAME:.0%} ({(with_ / without - 1) * 100:+.1f}%)"


def _paper_mm(x: float) -> str:
    """A value the paper prints (m), in mm as printed (no digits added)."""
    return f"{x * 1e3:g} mm"


def _agreement(ours: float, paper: float) -> str:
    rel = ours / paper - 1
    if abs(rel) <= _AGREE:
        return f"agrees with the paper's {_paper_mm(paper)} to within {max(abs(rel), 0.005):.0%}"
    return f"is {abs(rel):.0%} {'larger' if rel > 0 else 'smaller'} than the paper's {_paper_mm(paper)}"


def _commanded_cell(m: dict) -> str:
    x = m["min_commanded_tension_n"]
    return f"{'yes' if x > 0 else 'no'} (min {x:.3g} N)"


def _actual_cell(m: dict, in_window: bool) -> str:
    if in_window:
        x, f = m["min_actual_tension_n"], m["slack_fraction"]
        if f == 0:
            return f"yes (min {x:.3g} N)"
        return f"no: at least one cable slack in {percent(f)} of the window's steps"
    x, f = m["min_actual_tension_run_n"], m["slack_fraction_run"]
    if f == 0:
        return f"yes (min {x:.3g} N)"
    return f"no: at least one cable slack in {percent(f)} of the steps, the last at t = {m['last_slack_s']:.3g} s"


def _bound_verdict(m: dict) -> str:
    """What was measured of a run's LBSC bound (:func:`cdpr._metrics.bound_verdict`)."""
    return bound_verdict(m["steps"], m["solved_steps"], m["bound_held_steps"])


def _bound_held_everywhere(m: dict) -> bool:
    return m["bound_held_steps"] == m["steps"]


def _eig_cell(m: dict) -> str:
    b, v = m.get("bound"), m["min_stiffness_eig"]
    if b is None:
        return f"{v:.4g}"
    return f"{v:.4g} (bound {b:g}: {_bound_verdict(m)})"


def _events_sentence(name: str, m: dict) -> str:
    """What happened in a run with cable events, from its metrics."""
    ev = ", ".join(f"the cable of index {e['cable']} (from 0) {'breaks' if e['kind'] == 'cable_break' else 'locks'} at "
                   f"t = {e['time']:g} s (the controller told {e.get('detected_after', 0.0) * 1e3:g} ms later)"
                   for e in m["events"])
    if not m["completed"]:
        return f"- **`{name}`**: {ev}. The run did not go on: {m['message']}."
    held = "" if m.get("bound") is None else f" (LBSC bound {m['bound']:g}: {_bound_verdict(m)})"
    return (f"- **`{name}`**: {ev}. The controller redistributed the wrench over the remaining cables: peak "
            f"position error {_mm(m['max_error_m'])} over {window_label(m)}, final {m['final_error_m']:.2g} m; "
            f"smallest eigenvalue {m['min_stiffness_eig']:.4g}{held}.")


def summary_lines(metrics: dict[str, Any]) -> list[str]:
    """The closing lines of ``cdpr reproduce paper``, from the metrics (see :func:`reproduce_paper`)."""
    c = metrics["cases"]
    lines = []
    for n in ("disturbance", "disturbance_lbsc"):
        m = c[n]
        paper = m["paper"].get("max_error_m")
        ref = f"paper {paper:g} m" if paper is not None else "no paper value"
        if not comparable(m):
            ref += ", not comparable: the run does not cover the case's window and disturbance"
        lines.append(f"  {n:17s} peak error {m['max_error_m']:.3g} m over {m['window_s'][0]:g}-{m['window_s'][1]:g} s "
                     f"({ref}); at least one cable slack in {percent(m['slack_fraction'])} of the window's steps")
    by_bound: dict[float, list[str]] = {}
    for n, m in c.items():
        if m.get("bound") is not None:
            by_bound.setdefault(m["bound"], []).append(n)
    for b, names in by_bound.items():
        low = min(c[n]["min_stiffness_eig"] for n in names)
        if all(_bound_held_everywhere(c[n]) for n in names):
            lines.append(f"  LBSC bound {b:g} held: smallest eigenvalue {low:.4g} over "
                         f"{' and '.join(names)}")
        else:
            where = "; ".join(f"{n} {_bound_verdict(c[n])}" for n in names)
            lines.append(f"  LBSC bound {b:g}: {where}; smallest eigenvalue {low:.4g}")
    pulleys = metrics.get("pulleys") or {}
    for stem, label in (("pulleys_tracking", "paper robot"), ("pulleys_spatial", "IPAnema 2")):
        point, model = pulleys.get(f"{stem}_point"), pulleys.get(f"{stem}_pulleys")
        if point and model:
            lines.append(f"  pulleys ({label}): peak error {model['max_error_m']:.3g} m with the pulley model, "
                         f"{point['max_error_m']:.3g} m ignoring them; tension error up to "
                         f"{model['max_tension_error_n']:.3g} N and {point['max_tension_error_n']:.3g} N")
    planned = metrics.get("planning") or {}
    for stem, label in (("planned_tracking", "paper's line"), ("planned_spatial", "IPAnema 2")):
        runs = [m for n, m in planned.items() if n.startswith(stem)]
        if runs:
            durations = ", ".join(f"{m['planned_duration_s']:.3g} s ({_plan_bound(m['plan_sigma_min'])})"
                                  for m in runs)
            lines.append(f"  time-optimal ({label}): {durations}; peak error at most "
                         f"{max(m['max_error_m'] for m in runs):.3g} m, slack in "
                         f"{max(m['slack_fraction'] for m in runs):.0%} of the steps at most")
    errors = metrics.get("errors") or {}
    for label, st in (errors.get("studies") or {}).items():
        ch = st["error_change_m"]
        if ch["count"]:
            base, lbsc = (errors["cases"][n]["summary"]["error_change_m"]["q50"] for n in st["cases"])
            lines.append(f"  model errors ({label}, {st['paired_samples']} plants): the error changes within the "
                         f"window by {mm_or_dash(base)} without LBSC, {mm_or_dash(lbsc)} with it (medians); LBSC's is "
                         f"the smaller on {ch['lbsc_smaller']:.0%} of the plants")
    sag = (metrics.get("sag") or {}).get("cases") or {}
    for robot, (s_name, a_name) in SAG_PAIRS.items():
        s_m, a_m = sag.get(s_name), sag.get(a_name)
        if s_m and a_m:
            lines.append(f"  sag ({robot}): held error {s_m['held_error_m'] * 1e3:.3g} mm and tension error "
                         f"{s_m['held_tension_error_n']:.3g} N with the straight controller, "
                         f"{a_m['held_error_m'] * 1e3:.2g} mm and {a_m['held_tension_error_n']:.2g} N sag-aware")
    return lines



def _plan_bound(sigma: float | None) -> str:
    return "no bound" if sigma is None else f"bound {sigma:g}"


def report_text(metrics: dict, cases: dict[str, Case], bounds: list[float]) -> str:
    """``report.md``: the paper's values beside ours; every stated result computed from ``metrics``."""
    c = metrics["cases"]
    f = metrics["force_mode"]
    robot = cases["tracking"].robot
    L: list[str] = []
    a = L.append
    a("# Reproduction of Yu, Lee, Tang and Krovi, Section V (Figs. 6-9)\n")
    ends = sorted({m["run_end_s"] for m in c.values()})
    full = all(comparable(m) for m in c.values())
    length_note = ("the case files' full runs" if all(m["steps"] == round(cases[n].duration / cases[n].control_period)
                                                      for n, m in c.items())
                   else f"shortened runs (last step at {', '.join(f'{e:g}' for e in ends)} s)")
    a(f"Plant: `{c['tracking']['plant']}`; winch mode of the case files: `{c['tracking']['winch_mode']}` "
      "(winches hold rest lengths, the cables' elasticity acts). Every run is also repeated with ideal "
      "force sources (`force` mode, the paper's eq. 3 assumption). Figures: `fig6.png` ... `fig9.png` "
      "(`fig9.gif`: the LBSC disturbance run animated), "
      "`sweep.png`, `workspace.png`, `spatial_lbsc.png`, `point_mass_lbsc.png`, `cable_break.png`, `pulleys.png`, "
      "`calibration.png`; "
      "data: `<case>.csv`, `metrics.json`. "
      f"Runs: {length_note}.\n")
    if not full:
        a("**These runs do not cover the case files' measuring windows and disturbances, so their numbers are "
          "not comparable with the paper's**; run `cdpr reproduce paper` without `--duration` for the "
          "comparison.\n")
    a("Tensions: *commanded* are the controller's; *actual* are the plant's cable tensions (zero when a "
      "cable is slack). The paper's claim that the tensions are always positive is checked against both.\n")
    a("## Paper against ours\n")
    a("| case | quantity | paper | ours (length winches) | ours (force winches) |")
    a("|---|---|---|---|---|")
    rows = [
        ("tracking", "tensions always positive: commanded", "yes", _commanded_cell),
        ("tracking", "tensions always positive: actual (plant), steps under a command", "yes",
         lambda m: _actual_cell(m, False)),
        ("tracking", "error converges to zero (final position error, m)", "yes", lambda m: m["final_error_m"]),
        ("tracking_lbsc", "tensions always positive: commanded", "yes", _commanded_cell),
        ("tracking_lbsc", "tensions always positive: actual (plant), steps under a command", "yes",
         lambda m: _actual_cell(m, False)),
        ("tracking_lbsc", "smallest stiffness eigenvalue over the run", ">= 50", _eig_cell),
        ("tracking", "mean commanded tension (N)", "-", lambda m: m["mean_commanded_tension_n"]),
        ("tracking_lbsc", "mean commanded tension (N)", "higher than without LBSC",
         lambda m: m["mean_commanded_tension_n"]),
        ("disturbance", f"peak position error, {window_label(c['disturbance'])} (m)", "6e-3",
         lambda m: m["max_error_m"]),
        ("disturbance", "tensions always positive: commanded", "yes", _commanded_cell),
        ("disturbance", "tensions always positive: actual (plant), in the window", "yes",
         lambda m: _actual_cell(m, True)),
        ("disturbance_lbsc", f"peak position error, {window_label(c['disturbance_lbsc'])} (m)", "2.3e-3",
         lambda m: m["max_error_m"]),
        ("disturbance_lbsc", "tensions always positive: commanded", "yes", _commanded_cell),
        ("disturbance_lbsc", "tensions always positive: actual (plant), in the window", "yes",
         lambda m: _actual_cell(m, True)),
        ("disturbance_lbsc", "smallest stiffness eigenvalue over the run", ">= 50", _eig_cell),
        ("disturbance_lbsc", "tension solver failures", "none reported", lambda m: m["solver_failures"]),
    ]
    for case, q, paper, get in rows:
        a(f"| {case} | {q} | {paper} | {_fmt(get(c[case]))} | {_fmt(get(f[case]))} |")
    a("")
    a("## What agrees and what does not\n")
    d, dl = c["disturbance"], c["disturbance_lbsc"]
    fd, fdl = f["disturbance"], f["disturbance_lbsc"]
    pd, pdl = d["paper"].get("max_error_m"), dl["paper"].get("max_error_m")
    both_comparable = comparable(d) and comparable(dl)
    if not both_comparable:
        dwin = d["disturbance_window_s"]
        dtext = f"{dwin[0]:g}-{dwin[1]:g} s" if dwin and dwin[1] is not None else "its window"
        a(f"- **Disturbance rejection.** The runs end at {d['run_end_s']:g} s, before the disturbance ({dtext}) "
          f"and the case's window ({d['case_window_s'][0]:g}-{d['case_window_s'][1]:g} s) are over: the peak errors "
          f"({_mm(d['max_error_m'])} without LBSC, {_mm(dl['max_error_m'])} with it, over "
          f"{d['window_s'][0]:g}-{d['window_s'][1]:g} s) are not comparable with the paper's"
          + (f" ({_paper_mm(pd)} and {_paper_mm(pdl)})." if pd and pdl else "."))
    else:
        text = (f"- **Disturbance rejection (length winches).** Peak position error {_mm(d['max_error_m'])} without "
                f"LBSC and {_mm(dl['max_error_m'])} with it over {window_label(d)}: "
                f"{_effect(d['max_error_m'], dl['max_error_m'])}.")
        if pd and pdl:
            text += (f" The paper reports {_paper_mm(pd)} and {_paper_mm(pdl)} ({_effect(pd, pdl)}). With LBSC ours "
                     f"{_agreement(dl['max_error_m'], pdl)}; without LBSC ours {_agreement(d['max_error_m'], pd)}. "
                     "Both depend on the gains and the cable stiffness, which the paper does not give.")
        a(text)
    # the mechanism: slack cables, from the plant's tensions
    s0, s1 = d["slack_fraction"], dl["slack_fraction"]
    with_text = "never" if s1 == 0 else f"in {percent(s1)} of them"
    text = (f"- **Commanded against actual tensions (length winches).** The commanded tensions stay at or above "
            f"{d['min_commanded_tension_n']:.3g} N without LBSC and {dl['min_commanded_tension_n']:.3g} N with it "
            f"(up to {dl['max_commanded_tension_n']:.3g} N), but in the plant at least one cable is slack (actual "
            f"tension 0) in {percent(s0)} of the window's steps without LBSC, and {with_text} with it. A slack cable "
            "adds no stiffness.")
    lowered = dl["max_error_m"] <= d["max_error_m"] / (1 + _SAME)
    if s0 > s1 and lowered:
        text += (" That is how LBSC improves the disturbance rejection here: the pretension its bound needs "
                 "keeps the cables taut, and taut elastic cables resist the disturbance.")
    elif s0 > s1:
        text += " Fewer slack steps did not lower the peak error in these runs."
    else:
        text += " Slack does not tell the two runs apart here."
    a(text)
    if both_comparable and comparable(fd) and comparable(fdl):
        text = (f"- **With ideal force sources** the peak errors are {_mm(fd['max_error_m'])} and "
                f"{_mm(fdl['max_error_m'])}: {_effect(fd['max_error_m'], fdl['max_error_m'])}; at least one cable "
                f"is slack in {percent(fd['slack_fraction'])} and {percent(fdl['slack_fraction'])} "
                "of the window's steps.")
        force_same = abs(fdl["max_error_m"] / fd["max_error_m"] - 1) < _SAME
        if force_same and lowered:
            text += (" LBSC changes little but the tensions there: a tension source with a fast loop has no "
                     "elasticity for the stiffness to act through, so the paper's improvement is reproduced only "
                     "with length-controlled (elastic) winches; the paper does not say which its virtual "
                     "prototype had.")
        a(text)
    else:
        a(f"- **With ideal force sources** the peak errors are {_mm(fd['max_error_m'])} and {_mm(fdl['max_error_m'])} "
          f"over {fd['window_s'][0]:g}-{fd['window_s'][1]:g} s (not comparable: the runs are shorter than the case).")
    # the stiffness bound
    lbsc = [n for n in ("tracking_lbsc", "disturbance_lbsc") if c[n].get("bound") is not None]
    if lbsc:
        b = c[lbsc[0]]["bound"]
        mins = " and ".join(f"{c[n]['min_stiffness_eig']:.4g} ({n})" for n in lbsc)
        if all(_bound_held_everywhere(c[n]) for n in lbsc):
            text = (f"- **Stiffness bound.** With LBSC the smallest eigenvalue of sym(K) stays at or above {b:g} "
                    f"at every step (minimum {mins})")
        else:
            text = (f"- **Stiffness bound.** With LBSC, the bound of {b:g} on the smallest eigenvalue of sym(K): "
                    + "; ".join(f"{n} {_bound_verdict(c[n])} (minimum {c[n]['min_stiffness_eig']:.4g}, solver "
                                f"failures {c[n]['solver_failures']})" for n in lbsc))
        t = c["tracking"]["min_stiffness_eig"]
        text += f"; without LBSC it is {t:.3g}, {'below' if t < b else 'at or above'} the bound."
        share = c["disturbance_lbsc"].get("min_eig_rotation_share")
        text += " As in the paper the eigenvalues are of the unweighted K (N/m and N m/rad mixed)"
        if share is not None:
            if share >= 0.9:
                text += (f"; at the last step of disturbance_lbsc the direction of the smallest is {share:.0%} "
                         "rotation, so the bound acts on the plate's rotational stiffness (N m/rad)")
            else:
                text += (f"; at the last step of disturbance_lbsc the direction of the smallest is {share:.0%} "
                         "rotation and the rest translation")
        text += (". `cdpr.lbsc` offers `weights` (e.g. `cdpr.rotation_weights(robot, length)`) for a "
                 "unit-consistent bound.")
        a(text)
    # tracking
    tr, trf, tl = c["tracking"], f["tracking"], c["tracking_lbsc"]
    e0 = tr["initial_error_m"]
    text = "- **Tracking.**"
    if e0 > 0:
        text += f" The initial position error of {_mm(e0)}"
        if tr["overshoot_m"] > 0.01 * e0:
            text += (f" overshoots, to {_mm(tr['overshoot_m'])} on the other side ({tr['overshoot_m'] / e0:.0%} of "
                     "the offset), with length winches")
            if trf["overshoot_m"] <= 0.01 * trf["initial_error_m"]:
                text += (f" (with force winches it does not: at most {_mm(trf['overshoot_m'])}, the gains being "
                         "critically damped for the ideal force model)")
            else:
                text += f" (with force winches to {_mm(trf['overshoot_m'])})"
        else:
            text += f" does not overshoot (at most {_mm(tr['overshoot_m'])} beyond zero)"
        if tr["final_error_m"] < 0.01 * e0:
            text += (f" and falls to {_mm(tr['final_error_m'])} ({tr['final_error_m'] / e0:.2%} of it) by the "
                     f"last step (t = {tr['run_end_s']:g} s): the error converges.")
        else:
            text += (f" and is still {_mm(tr['final_error_m'])} ({tr['final_error_m'] / e0:.0%} of it) at the "
                     f"last step (t = {tr['run_end_s']:g} s).")
    text += (f" The commanded tensions are at least {tr['min_commanded_tension_n']:.3g} N"
             f"{' (the lower limit)' if np.isclose(tr['min_commanded_tension_n'], robot.tension_min.min()) else ''}")
    if tr["slack_fraction_run"] > 0:
        text += (f"; the plant's actual tensions leave a cable slack in {percent(tr['slack_fraction_run'])} "
                 "of the steps, "
                 f"the last at t = {tr['last_slack_s']:.3g} s")
        if tr["settle_time_s"] is not None and tr["last_slack_s"] <= tr["settle_time_s"]:
            text += ", within the initial transient"
        text += "."
    else:
        text += "; no cable is ever slack in the plant."
    per0, per1 = tr["mean_commanded_tension_per_cable_n"], tl["mean_commanded_tension_per_cable_n"]
    higher = [i + 1 for i in range(len(per0)) if per1[i] > per0[i]]
    if len(higher) == len(per0):
        text += (f" With LBSC every cable's mean commanded tension is higher ({min(per1):.3g}-{max(per1):.3g} N "
                 f"against {min(per0):.3g}-{max(per0):.3g} N), as the paper's Fig. 7(c) shows.")
    else:
        lower = [i + 1 for i in range(len(per0)) if i + 1 not in higher]
        text += f" With LBSC the mean commanded tension of cable(s) {', '.join(map(str, lower))} is not higher."
    text += f" Tension solver failures: {sum(m['solver_failures'] for m in c.values())} over the four runs."
    a(text)
    a("- **Paper typo.** Eq. (4) as printed (`- Kp e - Kd e'` with `e = X_d - X`) is unstable; the "
      "controller uses the signs eq. (5) needs. Eq. (25) as printed minimises `sigma_min - sigma_d`; the "
      "implemented LBSC meets the bound at least tension cost.\n")
    _sweep_section(a, metrics["sweep"], bounds, c["disturbance_lbsc"])
    if metrics.get("pulleys"):
        pulley_section(a, metrics["pulleys"])
    if metrics.get("planning"):
        planning_section(a, metrics["planning"])
    if metrics.get("errors"):
        errors_section(a, metrics["errors"])
    if metrics.get("calibration"):
        calibration_section(a, metrics["calibration"])
    if metrics.get("sag"):
        sag_section(a, metrics["sag"])
    ws = metrics.get("workspace")
    if ws:
        a("## Where the bound can be held: the stiffness-feasible workspace\n")
        a(" ".join(ws["sentences"]) + " Figure: `workspace.png` (left: where `lambda_min(sym K) >= "
          f"{ws['sigma_min']:g}` can be met within the tension limits; right: LBSC's least total tension there), "
          "from `cdpr.workspace` (docs/workspace.md).\n")
    a("## Further case studies (spatial and point-mass robots, a cable failure)\n")
    a("| case | peak error (m) | window | final error (m) | commanded tensions (N) | actual min, window (N) "
      "| a cable slack (window) | smallest eigenvalue | failures |")
    a("|---|---|---|---|---|---|---|---|---|")
    for m in metrics["extra_cases"].values():
        a(f"| {m['title']} | {m['max_error_m']:.3g} | {window_label(m)} | {m['final_error_m']:.3g} | "
          f"{m['min_commanded_tension_n']:.3g} - {m['max_commanded_tension_n']:.3g} | "
          f"{m['min_actual_tension_n']:.3g} | {percent(m['slack_fraction'])} | {_eig_cell(m)} | "
          f"{m['solver_failures']} |")
    for name, m in metrics["extra_cases"].items():
        if m.get("events"):
            a("\n" + _events_sentence(name, m))
    a("\n## Choices (the paper does not give these)\n")
    a("Robot (`robot.yaml`, model `paper_planar`):\n")
    for k, v in robot.notes.items():
        a(f"- **{k}**: {' '.join(v.split())}")
    a("\nCase files (`src/cdpr/cases/*.yaml`):\n")
    for k, v in cases["disturbance_lbsc"].notes.items():
        a(f"- **{k}**: {' '.join(v.split())}")
    a("")
    return "\n".join(L)


def _sweep_section(a: Callable[[str], None], sw: dict, bounds: list[float], ref: dict) -> None:
    """The sweep's table and sentences (``ref``: the metrics of the case swept, for its window)."""
    a("## Beyond the paper: the LBSC bound swept\n")
    a(f"Peak position error over {window_label(ref)} and mean commanded tension against the bound "
      "(`sweep.png`, `sweep.json`):\n")
    a("| bound | length: peak error (mm) | length: a cable slack (% of window steps) | length: mean tension (N) "
      "| force: peak error (mm) | failures (length) |")
    a("|---|---|---|---|---|---|")
    L, F = sw["length"], sw["force"]
    for i, bound in enumerate(bounds):
        a(f"| {bound:g} | {L['max_error_m'][i] * 1e3:.2f} | {percent(L['slack_fraction'][i])} | "
          f"{L['mean_commanded_tension_n'][i]:.1f} | {F['max_error_m'][i] * 1e3:.2f} | {L['solver_failures'][i]} |")
    order = np.argsort(bounds)
    b = np.asarray(bounds, dtype=float)[order]
    errs = np.asarray(L["max_error_m"])[order]
    tens = np.asarray(L["mean_commanded_tension_n"])[order]
    slack = np.asarray(L["slack_fraction"])[order]
    best = float(errs.min())
    near = errs <= (1 + _SAME) * best
    ok = int(next(i for i in range(len(b)) if np.all(near[i:])))  # from here on, within 5% of the best
    text = (f"\nWith length winches the smallest peak error is {_mm(best)} (at a bound of "
            f"{b[int(np.argmin(errs))]:g}); from a bound of {b[ok]:g} on it stays within {_SAME:.0%} of that, "
            f"at a mean commanded tension of {tens[ok]:.1f} N.")
    if ok > 0:
        text += (f" At the smallest bound ({b[0]:g}) the peak error is {_mm(errs[0])} and at least one cable is "
                 f"slack in {percent(slack[0])} of the window's steps; at {b[ok]:g}, {percent(slack[ok])}.")
        if slack[ok] < slack[0]:
            text += " What the bound buys is taut cables."
    if ok < len(b) - 1:
        spread = (errs[ok:].max() - errs[ok:].min()) / errs[ok:].min()
        text += (f" Higher bounds, up to {b[-1]:g}, keep the peak error between {_mm(errs[ok:].min())} and "
                 f"{_mm(errs[ok:].max())} (a spread of {spread:.1%}) while the mean tension rises to {tens[-1]:.1f} N")
        if len(b) - ok >= 3:
            slope, icpt = np.polyfit(b[ok:], tens[ok:], 1)
            fit = slope * b[ok:] + icpt
            r2 = 1 - np.sum((tens[ok:] - fit) ** 2) / max(np.sum((tens[ok:] - tens[ok:].mean()) ** 2), 1e-300)
            if r2 >= 0.99:
                text += f" (about linearly, {slope:.2g} N per unit of bound)"
        text += "."
    ferr = np.asarray(F["max_error_m"])
    text += (f" With force winches the peak error spans {_mm(ferr.min())} to {_mm(ferr.max())} over the bounds "
             f"({(ferr.max() - ferr.min()) / ferr.max():.1%} of the largest).")
    failing = [(bounds[i], L["solver_failures"][i]) for i in range(len(bounds)) if L["solver_failures"][i]]
    if failing:
        text += (" The tension solver reports failing steps at " + ", ".join(f"a bound of {bb:g} ({k} steps)"
                                                                     for bb, k in failing)
                 + ": a bound the limits cannot reach at a step is reported by the solver and that step uses the "
                 "tensions within the limits that maximise the smallest eigenvalue.")
    else:
        text += " The tension solver reports no failing step at any bound."
    text += "\n"
    a(text)
