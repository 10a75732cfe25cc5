"""Measures of one run shared by the figures and the reproduction (below both).

``plotting`` draws a run's peak error over the window the reproduction reports, and both
write fractions the same way; ``cdpr simulate`` and the reproduction's report give the same
verdict on an LBSC bound (:func:`bound_verdict`); these pieces live here so that none imports
another
(``docs/architecture.md``: imports point down).  Imports nothing of ``cdpr``.
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["RunRecord", "bound_counts", "bound_verdict", "control_period", "measured_window", "percent"]


class RunRecord(Protocol):
    """What these measures read of a run (a :class:`cdpr.sim.SimulationResult` is one; named
    by its parts so that this module stays below ``sim``)."""

    @property
    def time(self) -> NDArray[np.float64]: ...

    @property
    def metadata(self) -> Mapping[str, Any]: ...

    def window(self, start: float = ..., end: float = ...) -> NDArray[np.bool_]: ...


def control_period(res: RunRecord) -> float:
    """The control period of a run (s): from its metadata, else from its time stamps."""
    T = res.metadata.get("control_period") if res.metadata else None
    if T is None:
        T = float(np.median(np.diff(res.time))) if len(res.time) > 1 else 0.0
    return float(T)


def measured_window(res: RunRecord,
                    window: Sequence[float]) -> tuple[NDArray[np.bool_], float, float, bool]:
    """The steps over which a run's peak error is measured.

    ``window`` (start, end) in s.  Returns ``(mask (k,), start s, end s, full)``: the steps of
    the window the run reached, with the times of its first and last; a run that ends
    before the window starts is measured over all of it.  ``full`` is True when the run
    covers the whole window (its last step within one control period of the window's end).
    """
    if len(res.time) == 0:
        return np.zeros(0, dtype=bool), 0.0, 0.0, False
    w = res.window(float(window[0]), float(window[1]))
    if not np.any(w):
        w = np.ones_like(res.time, dtype=bool)
    t = res.time[w]
    full = bool(res.time[0] <= window[0] + 1e-12 and res.time[-1] >= window[1] - control_period(res) - 1e-12)
    return w, float(t[0]), float(t[-1]), full


def percent(x: float) -> str:
    """A fraction as a percentage; a small non-zero one is not rounded to 0%."""
    if x == 0:
        return "0%"
    if x < 0.01:
        return f"{x * 100:.1f}%"
    return f"{x * 100:.0f}%"


def bound_counts(lam_min: NDArray[np.float64], failed: NDArray[np.bool_], bound: float) -> tuple[int, int, int]:
    """``(steps, solved, held)`` of a run with an LBSC bound (N/m): its steps, those whose
    tensions were solved (``failed`` (k,) False: they produce the wrench asked for, the
    result's ``wrench_missed``; an unmet bound alone is not a failure) and those of them
    whose smallest eigenvalue of ``sym(K)`` (``lam_min`` (k,), at the commanded tensions) is
    at or above ``bound`` (to a relative 1e-6; a NaN eigenvalue does not hold it)."""
    held = np.asarray(lam_min, dtype=float) >= bound - 1e-6 * max(1.0, abs(bound))
    solved = ~np.asarray(failed, dtype=bool)
    return int(solved.size), int(solved.sum()), int((held & solved).sum())


def bound_verdict(steps: int, solved: int, held: int) -> str:
    """What was measured of an LBSC bound (:func:`bound_counts`'s numbers): held on the steps
    whose tensions were solved, n of N, and how many failed; never "held" for a step that
    failed.  E.g. ``"held on all 2000 steps"``, ``"held on 20 of 1000 steps that succeeded;
    980 of 1000 failed"``, ``"not measured: none of the 5 steps succeeded"``."""
    if solved == 0:
        return f"not measured: none of the {steps} steps succeeded"
    if solved == steps:
        return f"held on all {steps} steps" if held == steps else f"NOT held on {steps - held} of {steps} steps"
    if held == solved:
        return f"held on {held} of {solved} steps that succeeded; {steps - solved} of {steps} failed"
    return f"NOT held on {solved - held} of {solved} steps that succeeded; {steps - solved} of {steps} failed"
