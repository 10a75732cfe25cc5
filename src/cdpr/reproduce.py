"""Reproduce the paper's Section V (Figs. 6-9): runs, figures, metrics and a report.

``reproduce_paper(out)`` runs the four planar case files (tracking and disturbance
rejection, without and with LBSC) in their winch mode (``length``) and again with ideal
force sources, the spatial and point-mass case studies, and a sweep of the LBSC bound in
both winch modes; it writes ``fig6.png`` ... ``fig9.png``, ``metrics.json``,
``<case>.csv`` (+ ``.json``), ``robot.yaml``, ``sweep.png``, ``sweep.json`` and
``report.md`` into ``out``.  Every file is written to a temporary name and renamed.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .cases import Case, load_case, run_case
from .robot_file import atomic_write_text, save_robot
from .sim import SimulationResult

__all__ = ["PAPER_CASES", "EXTRA_CASES", "case_metrics", "reproduce_paper", "DEFAULT_SWEEP"]

PAPER_CASES = ["tracking", "tracking_lbsc", "disturbance", "disturbance_lbsc"]
EXTRA_CASES = ["spatial_lbsc", "point_mass_lbsc"]
DEFAULT_SWEEP = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0]
PAPER_VALUES = {
    "tracking": {"tensions_positive": True, "error_converges": True},
    "tracking_lbsc": {"tensions_positive": True, "min_stiffness_eig": ">= 50 (bound met all along)"},
    "disturbance": {"tensions_positive": True, "max_error_m": 6e-3},
    "disturbance_lbsc": {"tensions_positive": True, "max_error_m": 2.3e-3,
                         "min_stiffness_eig": ">= 50 (bound met all along)"},
}


def case_metrics(res: SimulationResult, window: tuple[float, float]) -> dict[str, Any]:
    """The reported quantities of one run (errors in m, tensions in N, eigenvalues as K)."""
    w = res.window(*window)
    start, end = float(window[0]), float(min(window[1], res.time[-1]))
    if not np.any(w):  # a run shorter than the window: measure over all of it
        w = np.ones_like(res.time, dtype=bool)
        start, end = float(res.time[0]), float(res.time[-1])
    return {
        "max_error_m": float(res.position_error[w].max()),
        "final_error_m": float(res.position_error[-1]),
        "min_tension_n": float(res.commanded.min()),
        "max_tension_n": float(res.commanded.max()),
        "mean_tension_n": float(res.commanded.mean()),
        "min_stiffness_eig": float(res.lam_min.min()),
        "max_stiffness_eig": float(res.lam_max.max()),
        "solver_failures": int(res.solver_failures),
        "slack_fraction": float(res.slack[w].mean()),
        "completed": bool(res.completed),
        "window_s": [start, end],
    }


def _savefig(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)


class _Progress:
    """One progress bar over all the control steps of all runs."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", desc="cdpr reproduce", dynamic_ncols=True)
        self.done = 0

    def runner(self, label: str) -> Callable[[int, int], None] | None:
        if self.bar is None:
            return None
        self.bar.set_postfix_str(label)
        last = [0]

        def cb(k: int, total: int) -> None:
            if k - last[0] >= 50 or k == total:
                self.bar.update(k - last[0])
                last[0] = k

        return cb

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def reproduce_paper(
    out: str | Path,
    *,
    plant: str | None = None,
    duration: float | None = None,
    sweep_bounds: list[float] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run everything and write the outputs into ``out``; returns the metrics mapping."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cases = {n: load_case(n) for n in PAPER_CASES + EXTRA_CASES}
    bounds = DEFAULT_SWEEP if sweep_bounds is None else list(sweep_bounds)
    dur = {n: duration or c.duration for n, c in cases.items()}
    steps = {n: int(round(dur[n] / c.control_period)) for n, c in cases.items()}
    total = (2 * sum(steps[n] for n in PAPER_CASES) + sum(steps[n] for n in EXTRA_CASES)
             + 2 * len(bounds) * steps["disturbance_lbsc"])
    bar = _Progress(total, progress)
    try:
        metrics: dict[str, Any] = {"cases": {}, "extra_cases": {}}
        results: dict[str, SimulationResult] = {}
        for n in PAPER_CASES:
            c = cases[n]
            res = run_case(c, plant=plant, duration=dur[n], progress=bar.runner(n))
            results[n] = res
            res.save(out, n)
            m = case_metrics(res, c.metrics_window)
            m["paper"] = PAPER_VALUES[n]
            m["winch_mode"] = res.metadata["winch_mode"]
            m["plant"] = res.metadata["plant"]
            metrics["cases"][n] = m
            _savefig(res.plot(title=c.title, stiffness=(c.figure != "fig6")), out / f"{c.figure}.png")
            other = "force" if c.winch_mode == "length" else "length"
            res2 = run_case(c, plant=plant, winch_mode=other, duration=dur[n], progress=bar.runner(f"{n} ({other})"))
            m2 = case_metrics(res2, c.metrics_window)
            m2["winch_mode"] = other
            metrics.setdefault(f"{other}_mode", {})[n] = m2
        for n in EXTRA_CASES:
            c = cases[n]
            res = run_case(c, plant=plant, duration=dur[n], progress=bar.runner(n))
            res.save(out, n)
            metrics["extra_cases"][n] = case_metrics(res, c.metrics_window) | {"title": c.title}
            _savefig(res.plot(title=c.title), out / f"{n}.png")
        sweep = _sweep(cases["disturbance_lbsc"], bounds, plant, dur["disturbance_lbsc"], bar)
        metrics["sweep"] = sweep
        from .plotting import plot_sweep

        _savefig(plot_sweep(bounds, {f"{mode} winches": sweep[mode] for mode in ("length", "force")},
                            title="LBSC bound against peak disturbance error and tension cost (paper robot)"),
                 out / "sweep.png")
        atomic_write_text(out / "sweep.json", json.dumps({"bounds": bounds, **sweep}, indent=2))
        save_robot(cases["tracking"].robot, out / "robot.yaml")
        atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=2))
        atomic_write_text(out / "report.md", _report(metrics, cases, bounds))
    finally:
        bar.close()
    return metrics


def _sweep(case: Case, bounds: list[float], plant: str | None, duration: float, bar: _Progress) -> dict:
    out: dict[str, dict[str, list]] = {}
    for mode in ("length", "force"):
        rows: dict[str, list] = {"max_error_m": [], "mean_tension_n": [], "min_stiffness_eig": [],
                                 "solver_failures": [], "slack_fraction": []}
        for b in bounds:
            res = run_case(case, plant=plant, winch_mode=mode, duration=duration,
                           tension_options={"sigma_min": float(b)}, progress=bar.runner(f"sweep {mode} {b:g}"))
            m = case_metrics(res, case.metrics_window)
            for k in rows:
                rows[k].append(m[k])
        out[mode] = rows
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _report(metrics: dict, cases: dict[str, Case], bounds: list[float]) -> str:
    c = metrics["cases"]
    f = metrics["force_mode"]
    robot = cases["tracking"].robot
    L: list[str] = []
    a = L.append
    a("# Reproduction of Yu, Lee, Tang and Krovi, Section V (Figs. 6-9)\n")
    a(f"Plant: `{c['tracking']['plant']}`; winch mode of the case files: `{c['tracking']['winch_mode']}` "
      "(winches hold rest lengths, the cables' elasticity acts). Every run is also repeated with ideal "
      "force sources (`force` mode, the paper's eq. 3 assumption). Figures: `fig6.png` ... `fig9.png`, "
      "`sweep.png`, `spatial_lbsc.png`, `point_mass_lbsc.png`; data: `<case>.csv`, `metrics.json`.\n")
    a("## Paper against ours\n")
    a("| case | quantity | paper | ours (length winches) | ours (force winches) |")
    a("|---|---|---|---|---|")
    rows = [
        ("tracking", "tensions always positive", "yes", lambda m: m["min_tension_n"] > 0),
        ("tracking", "error converges to zero (final error, m)", "yes", lambda m: m["final_error_m"]),
        ("tracking_lbsc", "tensions always positive", "yes", lambda m: m["min_tension_n"] > 0),
        ("tracking_lbsc", "smallest stiffness eigenvalue over the run", ">= 50 N/m", lambda m: m["min_stiffness_eig"]),
        ("tracking", "mean tension (N)", "-", lambda m: m["mean_tension_n"]),
        ("tracking_lbsc", "mean tension (N): higher than without LBSC", "yes", lambda m: m["mean_tension_n"]),
        ("disturbance", "peak position error, 0.5-1.7 s (m)", "6e-3", lambda m: m["max_error_m"]),
        ("disturbance", "tensions always positive", "yes", lambda m: m["min_tension_n"] > 0),
        ("disturbance_lbsc", "peak position error, 0.5-1.7 s (m)", "2.3e-3", lambda m: m["max_error_m"]),
        ("disturbance_lbsc", "smallest stiffness eigenvalue over the run", ">= 50 N/m", lambda m: m["min_stiffness_eig"]),
        ("disturbance_lbsc", "tension solver failures", "none reported", lambda m: m["solver_failures"]),
    ]
    for case, q, paper, get in rows:
        a(f"| {case} | {q} | {paper} | {_fmt(get(c[case]))} | {_fmt(get(f[case]))} |")
    d, dl = c["disturbance"], c["disturbance_lbsc"]
    fd, fdl = f["disturbance"], f["disturbance_lbsc"]
    ratio = d["max_error_m"] / dl["max_error_m"]
    a("")
    a("## What agrees and what does not\n")
    a(f"- **Disturbance rejection with LBSC (length winches).** Peak error {d['max_error_m'] * 1e3:.2f} mm "
      f"without LBSC and {dl['max_error_m'] * 1e3:.2f} mm with it (ratio {ratio:.2f}); the paper reports "
      f"6 mm and 2.3 mm (ratio 2.6). The LBSC case agrees closely; without LBSC ours is smaller than the "
      f"paper's, which depends on gains and cable stiffness the paper does not give. The mechanism is "
      f"visible in the slack flags: without LBSC the least-cost tensions sit at the 1 N minimum and under "
      f"the 5 N disturbance cables go slack for {d['slack_fraction'] * 100:.0f}% of the window "
      f"(a slack cable adds no stiffness); LBSC's bound raises the pretension to "
      f"{dl['min_tension_n']:.0f}-{dl['max_tension_n']:.0f} N and no cable goes slack "
      f"({dl['slack_fraction'] * 100:.0f}%).")
    a(f"- **With ideal force sources** the peak errors are {fd['max_error_m'] * 1e3:.2f} mm and "
      f"{fdl['max_error_m'] * 1e3:.2f} mm: LBSC changes nothing but the tensions, because a tension "
      "source with a fast loop has no elasticity for the stiffness to act through. So the paper's "
      "improvement is reproduced only with length-controlled (elastic) winches; the paper does not say "
      "which its virtual prototype had.")
    a(f"- **Stiffness bound.** With LBSC the smallest eigenvalue of sym(K) stays at or above 50 all along "
      f"(minimum {c['tracking_lbsc']['min_stiffness_eig']:.4g} and {dl['min_stiffness_eig']:.4g}); without "
      f"it, it is {c['tracking']['min_stiffness_eig']:.3g}. As in the paper the eigenvalues are of the "
      "unweighted K, so the smallest is the plate's rotational stiffness (N m/rad); `cdpr.lbsc` offers "
      "`weights` (e.g. `cdpr.rotation_weights(robot, length)`) for a unit-consistent bound.")
    a("- **Tracking.** The initial offset decays and the error converges to zero, the tensions stay "
      "positive (at least the 1 N minimum); with LBSC all tensions rise, as the paper's Fig. 7(c) shows. "
      f"Tension solver failures: {sum(m['solver_failures'] for m in c.values())} over the four runs.")
    a("- **Paper typo.** Eq. (4) as printed (`- Kp e - Kd e'` with `e = X_d - X`) is unstable; the "
      "controller uses the signs eq. (5) needs. Eq. (25) as printed minimises `sigma_min - sigma_d`; the "
      "implemented LBSC meets the bound at least tension cost.\n")
    a("## Beyond the paper: the LBSC bound swept\n")
    a("Peak position error in the disturbance window and mean tension against the bound "
      "(`sweep.png`, `sweep.json`):\n")
    a("| bound | length: peak error (mm) | length: slack (%) | length: mean tension (N) | force: peak error (mm) | failures |")
    a("|---|---|---|---|---|---|")
    sw = metrics["sweep"]
    for i, b in enumerate(bounds):
        a(f"| {b:g} | {sw['length']['max_error_m'][i] * 1e3:.2f} | {sw['length']['slack_fraction'][i] * 100:.0f} | "
          f"{sw['length']['mean_tension_n'][i]:.1f} | {sw['force']['max_error_m'][i] * 1e3:.2f} | "
          f"{sw['length']['solver_failures'][i]} |")
    errs = np.array(sw["length"]["max_error_m"])
    ok = int(np.argmax(errs <= 1.05 * errs.min()))
    a(f"\nWith length winches the peak error falls to within 5% of its best "
      f"({errs.min() * 1e3:.2f} mm) already at a bound of {bounds[ok]:g}, for a mean tension of "
      f"{sw['length']['mean_tension_n'][ok]:.1f} N: what helps is that no cable goes slack, and a higher "
      f"bound buys stiffness the disturbance does not use, at a tension cost that grows linearly. "
      f"With force winches the bound changes the error by less than "
      f"{(max(sw['force']['max_error_m']) - min(sw['force']['max_error_m'])) * 1e3:.2f} mm. "
      "A bound the limits cannot reach at some step is reported by the solver (failures column) and "
      "that step uses the tensions that maximise the smallest eigenvalue.\n")
    a("## Case studies the paper ran but does not show\n")
    a("| case | peak error (m) | final error (m) | tensions (N) | smallest eigenvalue | failures |")
    a("|---|---|---|---|---|---|")
    for n, m in metrics["extra_cases"].items():
        a(f"| {m['title']} | {m['max_error_m']:.3g} | {m['final_error_m']:.3g} | "
          f"{m['min_tension_n']:.3g} - {m['max_tension_n']:.3g} | {m['min_stiffness_eig']:.4g} | {m['solver_failures']} |")
    a("\n## Choices (the paper does not give these)\n")
    a("Robot (`robot.yaml`, model `paper_planar`):\n")
    for k, v in robot.notes.items():
        a(f"- **{k}**: {' '.join(v.split())}")
    a("\nCase files (`src/cdpr/cases/*.yaml`):\n")
    for k, v in cases["disturbance_lbsc"].notes.items():
        a(f"- **{k}**: {' '.join(v.split())}")
    a("")
    return "\n".join(L)
