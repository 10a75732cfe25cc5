"""Reproduce the paper's Section V (Figs. 6-9): runs, figures, metrics and a report.

``reproduce_paper(out)`` runs the four planar case files (tracking and disturbance
rejection, without and with LBSC) in their winch mode (``length``) and again with ideal
force sources, the spatial and point-mass case studies, and a sweep of the LBSC bound in
both winch modes, and the pulley studies (what an unmodelled pulley costs: the same plant
with exit pulleys under three controller models) and the sag studies (:mod:`.sag`: the
straight and the sag-aware controller on a sagging plant, the stiffness LBSC believes against
the sagging robot's, the workspace with sag); it writes ``fig6.png`` ... ``fig9.png``,
``fig9.gif``, ``metrics.json``, ``<case>.csv`` (+ ``.json``), ``robot.yaml``, ``sweep.png``,
``sweep.json``, ``pulleys.png``, ``sag.png`` and ``report.md`` into ``out``.  ``reproduce_pulleys(out)``
runs the pulley studies alone.  Every file is written to a temporary name and renamed.

The modules: :mod:`.run` (the runs as jobs, in this process or in worker processes),
:mod:`.metrics` (the reported quantities of a run), :mod:`.pulleys` (the pulley studies:
their measures, figure and section), :mod:`.report` (every sentence of ``report.md`` that
states a result is built from the numbers it states).
"""

from .metrics import case_metrics, comparable, measured_window, rotation_share, window_label
from .pulleys import PULLEY_CASES, plant_eigenvalues, pulley_metrics, tension_errors
from .report import percent, report_text, summary_lines
from .run import (
    DEFAULT_SWEEP,
    EXTRA_CASES,
    PAPER_CASES,
    Job,
    check_reproduction,
    default_jobs,
    reproduce_paper,
    reproduce_pulleys,
    reproduction_jobs,
    run_jobs,
)

__all__ = ["PAPER_CASES", "EXTRA_CASES", "PULLEY_CASES", "DEFAULT_SWEEP", "Job", "case_metrics", "comparable",
           "measured_window", "rotation_share", "window_label", "percent", "report_text", "summary_lines",
           "check_reproduction", "default_jobs", "reproduce_paper", "reproduce_pulleys", "reproduction_jobs",
           "run_jobs", "plant_eigenvalues", "pulley_metrics", "tension_errors"]
