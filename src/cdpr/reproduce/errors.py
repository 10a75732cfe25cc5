"""Beyond the paper: does LBSC's advantage survive a plant that is not the controller's model?

The paper's disturbance case without and with LBSC (``errors_disturbance`` and
``errors_disturbance_lbsc``: the cases ``disturbance`` and ``disturbance_lbsc`` with a
``plant.perturb`` of plausible model errors, docs/sweep.md), the controller knowing the
plant's pose or only its encoders (``..._encoders``, docs/sensing.md), is run on :data:`ERROR_SAMPLES`
perturbed plants each (:func:`cdpr.sweep.run_sample`, seed :data:`ERROR_SEED`).  Sample k
of both cases draws the same plant (the draw depends only on the seed, k and the
perturbation), so the two controllers are compared plant by plant: :func:`error_metrics`
gives each sweep's summary and the paired differences, :func:`plot_errors` the figure
``errors.png``, :func:`errors_section` the report's section.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..sweep import SweepResult

__all__ = ["ERROR_STUDIES", "ERROR_CASES", "ERROR_SAMPLES", "ERROR_SEED", "error_metrics", "plot_errors",
           "errors_section"]

#: the studies: label -> (the case without LBSC, the case with it); both perturb alike
ERROR_STUDIES: dict[str, tuple[str, str]] = {
    "pose sensing": ("errors_disturbance", "errors_disturbance_lbsc"),
    "encoder sensing": ("errors_disturbance_encoders", "errors_disturbance_lbsc_encoders"),
}
ERROR_CASES = [n for pair in ERROR_STUDIES.values() for n in pair]
#: perturbed plants per case
ERROR_SAMPLES = 16
#: the sweeps' seed (sample k draws from (ERROR_SEED, k))
ERROR_SEED = 1

_PAIRED = ("max_error_m", "error_change_m", "rms_error_m")


def error_metrics(sweeps: Mapping[str, SweepResult]) -> dict[str, Any]:
    """Per case of :data:`ERROR_CASES` in ``sweeps``: its summary (:meth:`SweepResult.summary`),
    the perturbation and the bound; per study: over the samples both runs completed, the
    paired difference (with LBSC minus without) of each of ``max_error_m``,
    ``error_change_m`` and ``rms_error_m`` (its median, 5 % and 95 % quantiles) and the
    fraction of the plants on which LBSC's is the smaller."""
    out: dict[str, Any] = {"seed": ERROR_SEED, "cases": {}, "studies": {}}
    for name, s in sweeps.items():
        out["cases"][name] = {"perturbation": s.perturbation, "bound": s.bound, "summary": s.summary()}
    for label, (base, lbsc) in ERROR_STUDIES.items():
        if base not in sweeps or lbsc not in sweeps:
            continue
        a, b = sweeps[base], sweeps[lbsc]
        done = np.array([bool(x["completed"]) and bool(y["completed"]) for x, y in zip(a.rows, b.rows)])
        study: dict[str, Any] = {"cases": [base, lbsc], "paired_samples": int(done.sum())}
        for name in _PAIRED:
            d = (b.column(name) - a.column(name))[done]
            d = d[np.isfinite(d)]
            study[name] = {"count": int(d.size),
                           "median": float(np.median(d)) if d.size else None,
                           "q05": float(np.quantile(d, 0.05)) if d.size else None,
                           "q95": float(np.quantile(d, 0.95)) if d.size else None,
                           "lbsc_smaller": float(np.mean(d < 0.0)) if d.size else None}
        out["studies"][label] = study
    return out


def plot_errors(sweeps: Mapping[str, SweepResult], title: str = "") -> Any:
    """``errors.png``: one row per study of :data:`ERROR_STUDIES` in ``sweeps``; plant by plant
    (one point each) the peak error and the error's change within the window with LBSC
    against without it (mm, the line y = x: below it LBSC does better), and the histograms of
    the smallest eigenvalue of the plant's sym(K) with the bound."""
    from ..plotting import plt  # pyplot, with the Agg backend cdpr.plotting sets

    studies = [(label, pair) for label, pair in ERROR_STUDIES.items() if all(n in sweeps for n in pair)]
    if not studies:
        raise ValueError("no error study among the sweeps: nothing to plot")
    fig, axes = plt.subplots(len(studies), 3, figsize=(12, 3.9 * len(studies)), squeeze=False,
                             constrained_layout=True)
    for row, (label, (base, lbsc)) in zip(axes, studies):
        a, b = sweeps[base], sweeps[lbsc]
        for ax, name, what in ((row[0], "max_error_m", "peak position error"),
                               (row[1], "error_change_m", "largest change of the error in the window")):
            x, y = a.column(name) * 1e3, b.column(name) * 1e3
            ok = np.isfinite(x) & np.isfinite(y)
            ax.scatter(x[ok], y[ok], s=18, color="C0")
            if ok.any():
                lo, hi = min(x[ok].min(), y[ok].min()), max(x[ok].max(), y[ok].max())
                ax.plot([lo, hi], [lo, hi], color="0.5", lw=1, ls="--", label="y = x")
            ax.set_xlabel("without LBSC (mm)")
            ax.set_ylabel("with LBSC (mm)")
            ax.set_title(f"{what}\n({label}; {int(ok.sum())} plants)", fontsize=9)
            ax.legend(fontsize=7)
        ax = row[2]
        for k, s in enumerate((a, b)):
            v = s.column("plant_min_stiffness_eig")
            v = v[np.isfinite(v)]
            ax.hist(v, bins=16, alpha=0.55, color=f"C{k + 1}", label="with LBSC" if s is b else "without LBSC")
        if b.bound is not None:
            ax.axvline(b.bound, color="C2", ls="--", lw=1, label=f"bound {b.bound:g}")
        ax.set_xlabel("smallest eigenvalue of the plant's sym(K)")
        ax.set_ylabel("plants")
        ax.set_title(f"LBSC's bound as the plant has it\n({label})", fontsize=9)
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def mm_or_dash(v: float | None) -> str:
    """A length in m as millimetres (3 digits), ``-`` for None."""
    return "-" if v is None else f"{v * 1e3:.3g} mm"


def errors_section(a: Callable[[str], None], metrics: Mapping[str, Any]) -> None:
    """The report's section on model errors, from :func:`error_metrics`'s ``metrics``."""
    cases = metrics.get("cases", {})
    if not cases:
        return
    a("## Beyond the paper: LBSC on plants that are not the controller's model\n")
    first = next(iter(cases.values()))
    pert = ", ".join(f"{k} {v:g}" for k, v in first["perturbation"].items())
    a(f"The paper's disturbance case without and with LBSC, each run on {first['summary']['runs']} plants "
      f"drawn at random (`cdpr.sweep`, seed {metrics['seed']}; {pert}: anchors and attachments in m, "
      "standard deviation per coordinate, the others relative; docs/sweep.md). Plant k is the same for both "
      "controllers, so they are compared plant by plant. Figure: `errors.png`; data: `errors.json`, "
      "`<case>.sweep.csv`.\n")
    a("| case | completed | peak error (5 / 50 / 95 %) | change of the error in the window (5 / 50 / 95 %) "
      "| steps with a slack cable (median) | plant's smallest eigenvalue (5 / 50 %) |")
    a("|---|---|---|---|---|---|")
    for name, c in cases.items():
        s = c["summary"]
        pe, ch, lam = s["max_error_m"], s["error_change_m"], s["plant_min_stiffness_eig"]
        slack = s["slack_fraction"]["q50"]
        a(f"| `{name}` | {s['completed']} of {s['runs']} "
          f"| {mm_or_dash(pe['q05'])} / {mm_or_dash(pe['q50'])} / {mm_or_dash(pe['q95'])} "
          f"| {mm_or_dash(ch['q05'])} / {mm_or_dash(ch['q50'])} / {mm_or_dash(ch['q95'])} | {_fraction(slack)} "
          f"| {_number(lam['q05'])} / {_number(lam['q50'])} |")
    a("")
    for label, st in metrics.get("studies", {}).items():
        pe, ch = st["max_error_m"], st["error_change_m"]
        if not pe["count"]:
            a(f"- **{label}**: no plant on which both runs completed.")
            continue
        a(f"- **{label}** ({st['paired_samples']} plants on which both runs completed): with LBSC the peak error "
          f"changes by {mm_or_dash(pe['median'])} in the median (5-95 %: {mm_or_dash(pe['q05'])} to "
          f"{mm_or_dash(pe['q95'])}) and is "
          f"the smaller on {pe['lbsc_smaller']:.0%} of the plants; the change of the error within the window "
          f"(what the disturbance adds to the offset the model errors leave) by {mm_or_dash(ch['median'])} "
          f"({mm_or_dash(ch['q05'])} to {mm_or_dash(ch['q95'])}), the smaller on {ch['lbsc_smaller']:.0%} of the "
          "plants.")
    a("")


def _fraction(v: float | None) -> str:
    return "-" if v is None else f"{v:.0%}"


def _number(v: float | None) -> str:
    return "-" if v is None else f"{v:.3g}"
