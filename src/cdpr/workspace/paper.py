"""The paper robot's stiffness-feasible workspace (sigma = 50) and LBSC cost map.

:func:`paper_figure` evaluates ``stiffness-feasible`` and ``lbsc-cost`` for the paper's
planar robot (``cdpr.models.paper_planar``) at phi = 0 on a grid over its frame, checks the
paper's trajectory (x = 0.55 m, y = 0.5 + 0.1 t m, phi = 0, t in [0, 2] s, the case files'
duration) sample by sample with :func:`verify_trajectory`, draws both maps with the
trajectory on them and returns the numbers and sentences for a report.  The required
wrench is the static one (the model has no gravity in the plane, so zero): the workspace
says where the bound can be held at rest; the controller's dynamic wrench along the
trajectory is small (0.1 m/s at constant speed) and is what ``cdpr reproduce`` simulates.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .conditions import StiffnessFeasible
from .evaluate import evaluate
from .grid import Grid
from .trajectory import verify_trajectory

__all__ = ["paper_figure"]


def paper_figure(path: str | os.PathLike | None = None, *, sigma_min: float = 50.0, step: float = 0.005,
                 robot: Any = None, x: float = 0.55, y_start: float = 0.5, speed: float = 0.1,
                 duration: float = 2.0, samples: int = 401) -> dict[str, Any]:
    """Make the figure (PNG at ``path``, written atomically; none when ``path`` is None) and
    return its numbers: ``fraction`` and ``area_m2`` of the stiffness-feasible set on the
    grid, ``trajectory_inside`` (bool), ``trajectory_failures`` (the y values, m, of the
    samples outside), ``lbsc_cost_on_trajectory_n`` (min, max) N, ``sentences`` (list of
    str for a report), ``figure`` (the path or None), ``time_s``.

    ``sigma_min`` N m/rad (the bound on the smallest eigenvalue of the unweighted
    stiffness, as in the paper); ``step`` m; the trajectory x = ``x``, y = ``y_start`` +
    ``speed`` t for t in [0, ``duration``] s.
    """
    from .. import models
    from .._files import atomic_path

    robot = models.load("paper_planar") if robot is None else robot
    A = np.asarray(robot.anchors)
    grid = Grid(A.min(axis=0), A.max(axis=0), step, orientation=0.0)
    cond = StiffnessFeasible(sigma_min=sigma_min)
    res = evaluate(robot, grid, [cond], ["lbsc-cost"])
    t = np.linspace(0.0, duration, samples)
    traj = np.c_[np.full_like(t, x), y_start + speed * t, np.zeros_like(t)]
    check = verify_trajectory(robot, traj, [cond], times=t, metrics=["lbsc-cost"])
    mask = check.masks["stiffness-feasible"]
    bad_y = traj[~mask, 1]
    cost = check.metrics["lbsc-cost"]
    fin = cost[np.isfinite(cost)]
    frac = res.fraction("stiffness-feasible")
    area = res.volume("stiffness-feasible")
    sentences = [
        f"The paper robot is stiffness-feasible (lambda_min(sym K) >= {sigma_min:g} within the tension limits "
        f"{robot.tension_min.min():g}-{robot.tension_max.max():g} N, phi = 0, static) on {100 * frac:.1f}% "
        f"of its {A.max(0)[0] - A.min(0)[0]:g} m x {A.max(0)[1] - A.min(0)[1]:g} m frame "
        f"({area:.3f} m^2, grid step {step:g} m).",
    ]
    if mask.all():
        sentences.append(f"The paper's trajectory x = {x:g} m, y = {y_start:g} ... {y_start + speed * duration:g} m "
                         f"lies inside it at all {samples} samples; holding the bound there costs "
                         f"{fin.min():.1f} to {fin.max():.1f} N of total tension (LBSC's least cost).")
    else:
        sentences.append(f"The paper's trajectory x = {x:g} m leaves it at {bad_y.size} of {samples} samples, "
                         f"for y in [{bad_y.min():.4f}, {bad_y.max():.4f}] m (first at t = "
                         f"{check.first_failure['stiffness-feasible']:.3f} s).")
    fig_path = None
    if path is not None:
        import matplotlib.pyplot as plt

        fig = res.plot(["stiffness-feasible", "lbsc-cost"], trajectory=traj[:, :2],
                       title=f"Paper robot: stiffness-feasible workspace (sigma = {sigma_min:g}) and LBSC cost "
                             f"(phi = 0, static)")
        fig_path = Path(path)
        try:
            with atomic_path(fig_path) as tmp:
                fig.savefig(tmp, dpi=110, format="png")
        finally:
            plt.close(fig)
    return {"fraction": frac, "area_m2": area, "trajectory_inside": bool(mask.all()),
            "trajectory_failures": bad_y.tolist(),
            "lbsc_cost_on_trajectory_n": [float(fin.min()), float(fin.max())] if fin.size else None,
            "sentences": sentences, "figure": None if fig_path is None else str(fig_path),
            "time_s": res.wall_time, "sigma_min": sigma_min, "step": step}
