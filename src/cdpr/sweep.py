"""Monte Carlo over plants that differ from the model (issue 21): one case run many times, each
on its own seeded perturbation of the plant's robot, in this process, in worker processes or on
a Dask cluster (docs/sweep.md).

:func:`run` draws run k's plant from ``cdpr.perturbation.sample_rng(seed, k)``, so a run's
numbers depend only on (case, perturbation, seed, k): the same in any process and on any
worker, and the table is in sample order whatever order the runs finished in.  The
controller keeps the case's ``robot`` (its model); the plant runs the perturbed
``plant.robot`` (or the perturbed ``robot`` when the case gives no plant robot).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .perturbation import check_perturbation, perturb_robot, sample_rng

__all__ = ["SweepResult", "run", "run_sample", "METRICS", "QUANTILES", "MAX_SAMPLES"]

#: the per-run quantities of the table (units in the names)
METRICS = ("max_error_m", "rms_error_m", "slack_fraction", "min_actual_tension_n", "min_stiffness_eig",
           "plant_min_stiffness_eig", "solver_failures", "completed")
#: the summary's quantiles
QUANTILES = (0.05, 0.5, 0.95)
#: most runs one sweep may ask for
MAX_SAMPLES = 100_000


def run_sample(case: Any, perturb: Mapping[str, float], seed: int, sample: int,
               duration: float | None = None) -> dict[str, Any]:
    """Run ``sample`` of a sweep: the case on its perturbed plant; returns its table row
    (``sample``, :data:`METRICS`; a plant robot that breaks a rule of the robot gives a row
    with ``completed`` False and the reason in ``message``)."""
    from .cases import run_case
    from .reproduce.metrics import case_metrics
    from .stiffness import taut_stiffness_minimum

    row: dict[str, Any] = {"sample": int(sample)}
    try:
        real = perturb_robot(case.real_robot, perturb, sample_rng(seed, sample))
    except ValueError as exc:
        row.update({k: math.nan for k in METRICS})
        row.update({"completed": False, "message": f"perturbed robot refused: {exc}"})
        return row
    spec = f"{case.plant_robot_spec or case.robot_spec} (perturbed: seed {seed}, sample {sample})"
    res = run_case(dataclasses.replace(case, plant_robot=real, plant_robot_spec=spec), duration=duration)
    m = case_metrics(res, case.metrics_window)
    window = (res.time >= m["window_s"][0] - 1e-12) & (res.time <= m["window_s"][1] + 1e-12)
    if len(res.time) > 1:
        window[0] = False  # step 0 logs the plant before any command
    pe = res.position_error
    lam = math.nan
    idx = np.flatnonzero(window & ~np.any(res.broken, axis=1))
    if idx.size:  # LBSC's bound as the plant has it: the real robot's stiffness at its own tensions
        try:
            lam = float(taut_stiffness_minimum(real, res.pose[idx], res.actual[idx]).min())
        except ValueError:
            lam = math.nan
    row.update({
        "max_error_m": m["max_error_m"], "rms_error_m": float(np.sqrt(np.mean(pe[window] ** 2))) if window.any()
        else math.nan, "slack_fraction": m["slack_fraction"], "min_actual_tension_n": m["min_actual_tension_n"],
        "min_stiffness_eig": m["min_stiffness_eig"], "plant_min_stiffness_eig": lam,
        "solver_failures": m["solver_failures"], "completed": m["completed"], "message": res.message,
    })
    return row


@dataclass
class SweepResult:
    """The runs of a sweep: ``rows`` (one dict per run, in sample order: ``sample``,
    :data:`METRICS`, ``message``), with the ``case`` name, the ``perturbation``, the ``seed``
    and where the runs ran (``scheduler``: ``"in process"``, ``"N worker processes"`` or a
    Dask scheduler's address)."""

    case: str
    perturbation: dict[str, float]
    seed: int
    rows: list[dict[str, Any]]
    scheduler: str
    bound: float | None = None

    def column(self, name: str) -> np.ndarray:
        """One metric over the runs (float array, NaN where a run has none)."""
        return np.array([np.nan if r.get(name) is None else float(r[name]) for r in self.rows], dtype=float)

    def summary(self) -> dict[str, Any]:
        """Per metric: the quantiles :data:`QUANTILES` (over the finite values), the mean and
        how many runs had a value; and how many runs completed."""
        out: dict[str, Any] = {"runs": len(self.rows), "completed": int(sum(bool(r["completed"]) for r in self.rows))}
        for name in METRICS:
            if name == "completed":
                continue
            v = self.column(name)
            v = v[np.isfinite(v)]
            out[name] = {"count": int(v.size), "mean": float(v.mean()) if v.size else None,
                         **{f"q{round(q * 100):02d}": (float(np.quantile(v, q)) if v.size else None)
                            for q in QUANTILES}}
        return out

    def csv_text(self) -> str:
        """The table as CSV (one row per run)."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=["sample", *METRICS, "message"], lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({k: r.get(k) for k in ["sample", *METRICS, "message"]})
        return buf.getvalue()

    def plot(self, others: Sequence[SweepResult] = ()):
        """Histograms of the peak error, the slack fraction and the plant's smallest stiffness
        eigenvalue, this sweep and ``others`` (e.g. the same case without LBSC) side by side."""
        import matplotlib.pyplot as plt

        sweeps = [self, *others]
        names = [("max_error_m", "peak position error (mm)", 1e3), ("slack_fraction", "slack fraction (%)", 100.0),
                 ("plant_min_stiffness_eig", "smallest eigenvalue of the plant's sym(K)", 1.0)]
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
        for ax, (name, label, scale) in zip(axes, names):
            values = [s.column(name) * scale for s in sweeps]
            finite = [v[np.isfinite(v)] for v in values]
            both = np.concatenate(finite) if finite else np.zeros(0)
            bins = np.linspace(both.min(), both.max(), 21) if both.size and np.ptp(both) > 0 else 10
            for k, (s, v) in enumerate(zip(sweeps, finite)):
                ax.hist(v, bins=bins, alpha=0.55, color=f"C{k}", label=f"{s.case} ({v.size} runs)")
            if name == "plant_min_stiffness_eig":
                for k, s in enumerate(sweeps):
                    if s.bound is not None:
                        ax.axvline(s.bound, color=f"C{k}", ls="--", lw=1, label=f"bound {s.bound:g}")
            ax.set_xlabel(label)
            ax.set_ylabel("runs")
            ax.legend(fontsize=7)
        pert = ", ".join(f"{k} {v:g}" for k, v in self.perturbation.items())
        fig.suptitle(f"{len(self.rows)} perturbed plants each ({pert}; seed {self.seed})", fontsize=10)
        return fig

    def save(self, folder: str | Path) -> list[Path]:
        """Write ``sweep.csv`` (the table), ``sweep.json`` (the summary, the perturbation, the
        seed) and ``sweep.png`` (:meth:`plot`) into ``folder`` (created), all or none."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ._files import atomic_write_files

        out = Path(folder)
        fig = self.plot()
        buf = io.BytesIO()
        fig.savefig(buf, dpi=110)
        plt.close(fig)
        meta = {"case": self.case, "perturbation": self.perturbation, "seed": self.seed, "scheduler": self.scheduler,
                "bound": self.bound, "summary": self.summary()}
        out.mkdir(parents=True, exist_ok=True)
        return atomic_write_files({out / "sweep.csv": self.csv_text(),
                                   out / "sweep.json": json.dumps(meta, indent=2, allow_nan=False) + "\n",
                                   out / "sweep.png": buf.getvalue()})


def _progress_bar(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc="sweep", unit="run", disable=not enabled, leave=False)


def run(case: Any, samples: int, seed: int, *, perturb: Mapping[str, float] | None = None, client: Any = None,
        jobs: int = 1, duration: float | None = None, progress: bool | Callable[[int, int], None] = False,
        timeout: float | None = None) -> SweepResult:
    """Run ``case`` (a :class:`cdpr.cases.Case` or a case's name or file) ``samples`` times,
    run k on the plant perturbed by ``perturb`` (default the case's ``plant.perturb``) drawn
    from ``sample_rng(seed, k)``.

    ``client``: a ``dask.distributed.Client`` to run on (one task per run); else ``jobs``
    worker processes on this machine (1: in this process).  ``duration`` (s) overrides the
    case's.  ``progress``: True for a progress bar, or a callable ``(done, total)``.
    ``timeout`` (s): on a Dask cluster, the most the sweep waits for its runs (the pending
    ones are cancelled and ``TimeoutError`` raised).
    """
    from .cases import load_case

    if isinstance(case, (str, Path)):
        case = load_case(case)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 1 <= samples <= MAX_SAMPLES:
        raise ValueError(f"samples: expected an integer from 1 to {MAX_SAMPLES:,}; got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0; got {seed!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs: expected a positive integer; got {jobs!r}")
    spec = getattr(case, "plant_perturb", None) if perturb is None else perturb
    if spec is None:
        raise ValueError(f"case {case.name!r} gives no plant.perturb: pass perturb={{...}} (docs/sweep.md)")
    spec = check_perturbation(dict(spec), "perturb" if perturb is not None else "plant.perturb")
    bar = _progress_bar(int(samples), progress is True)
    report = progress if callable(progress) else None
    rows: list[dict[str, Any] | None] = [None] * int(samples)

    def done(k: int, row: dict[str, Any], count: int) -> None:
        rows[k] = row
        bar.update(1)
        if report is not None:
            report(count, int(samples))

    try:
        if client is not None:
            from dask.distributed import as_completed

            futures = client.map(run_sample, [case] * samples, [spec] * samples, [seed] * samples,
                                 list(range(samples)), [duration] * samples, pure=False)
            index = {f.key: k for k, f in enumerate(futures)}
            try:
                for count, fut in enumerate(as_completed(futures, timeout=timeout), 1):
                    done(index[fut.key], fut.result(), count)
            except TimeoutError:
                client.cancel(futures)
                raise TimeoutError(f"the sweep's {samples} runs did not finish on the cluster in {timeout} s") from None
            where = str(getattr(client.scheduler, "address", "dask"))
        elif jobs > 1:
            from concurrent.futures import ProcessPoolExecutor
            from concurrent.futures import as_completed as cf_completed

            with ProcessPoolExecutor(max_workers=int(jobs)) as pool:
                fmap = {pool.submit(run_sample, case, spec, seed, k, duration): k for k in range(samples)}
                for count, fut in enumerate(cf_completed(fmap), 1):
                    done(fmap[fut], fut.result(), count)
            where = f"{jobs} worker processes"
        else:
            for k in range(samples):
                done(k, run_sample(case, spec, seed, k, duration), k + 1)
            where = "in process"
    finally:
        bar.close()
    bound = case.tension_options.get("sigma_min") if case.tension_method == "lbsc" else None
    return SweepResult(case.name, spec, int(seed), [r for r in rows if r is not None], where,
                       None if bound is None else float(bound))
