"""``evaluate``: conditions and metrics on chunks of poses, in process or on a Dask cluster.

Each chunk of poses goes through the batched kernels of :mod:`._kernels` (both cores through
numba ``parallel``); the few poses a kernel hands over (degree of redundancy >= 2 with
unbounded tension limits, or an interior-point method that did not converge) are finished
by the general LBSC path (:func:`cdpr.lbsc`, Clarabel).  For a robot whose exact
enumerations exceed ``MAX_COMBINATIONS`` (many cables), wrench closure and wrench
feasibility are decided by one HiGHS LP per pose (:mod:`._lp`), on the same chunks.  The
same chunk gives the same numbers wherever it runs, so the cluster's masks equal the
in-process masks bit for bit.
"""

from __future__ import annotations

import os
import secrets
import shutil
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from .._files import short_repr
from .._model import HAND_OVER, PULLEY_OK, robot_model
from . import _kernels as K
from . import _stiffness_kernels as KS
from ._lp import closure_lp_batch, feasible_lp_batch
from .conditions import Spec, make_spec
from .grid import MAX_IN_MEMORY_BYTES, Grid, as_pose_array
from .result import WorkspaceResult, _meta, open_store

__all__ = ["evaluate", "plan_evaluation", "run_evaluation", "EvaluationPlan", "evaluate_poses", "DEFAULT_CHUNK",
           "MAX_IN_MEMORY_BYTES", "positions_per_chunk", "cable_status", "NO_GEOMETRY"]

#: poses per chunk: a chunk of a total-orientation grid holds chunk // orientations positions
#: (at least one), so its arrays are bounded by poses, not by positions
DEFAULT_CHUNK = 65_536
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def threads() -> int:
    """Threads a chunk is split over: numba's thread count (``NUMBA_NUM_THREADS``, by default
    the cores this process may use)."""
    from numba.core import config

    return max(1, int(getattr(config, "NUMBA_NUM_THREADS", 1)))


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=threads(), thread_name_prefix="cdpr-workspace")
        return _POOL


def _run(kernel: Callable, model: Any, X: NDArray, args: tuple, outs: tuple) -> None:
    """``kernel(model, X, *args, *outs)`` on slices of the poses, one per thread and a few
    more for balance (the kernels release the GIL; each pose is independent, so the result
    does not depend on the split)."""
    N = X.shape[0]
    t = threads()
    if t == 1 or N < 64:
        kernel(model, X, *args, *outs)
        return
    parts = min(4 * t, max(1, N // 16))
    edges = np.linspace(0, N, parts + 1).astype(np.int64)
    futs = [_pool().submit(kernel, model, X[a:b], *args, *(o[a:b] for o in outs))
            for a, b in zip(edges[:-1], edges[1:]) if b > a]
    for f in futs:
        f.result()
#: how a metric is reduced over the orientations of a total-orientation grid (the worst case)
_WORST = {"condition-number": np.max, "capacity-margin": np.min, "max-min-eigenvalue": np.min, "lbsc-cost": np.max}


def _required_wrench(robot: Any, x: NDArray[np.float64], offset: NDArray[np.float64], gravity: bool):
    from ..dynamics import gravity_term

    return offset + (gravity_term(robot, x) if gravity else 0.0)


def _hand_over_stiffness(robot: Any, X, spec: Spec, code, cost, lam, max_code) -> None:
    """The general path (cdpr.lbsc, Clarabel) for the poses the kernel handed over."""
    from ..tensions import lbsc

    n = robot.n_cables
    for q in np.flatnonzero(code == HAND_OVER):
        w = _required_wrench(robot, X[q], spec.stiffness_offset, spec.stiffness_gravity)
        res = lbsc(robot, X[q], w, sigma_min=spec.sigma, weights=spec.stiffness_weights, cost=np.ones(n))
        ok = bool(res.success) and res.tensions is not None
        code[q] = K.FEASIBLE if ok else K.NOT_FEASIBLE
        cost[q] = float(np.sum(np.asarray(res.tensions))) if ok else np.nan
    for q in np.flatnonzero(max_code == HAND_OVER):
        w = _required_wrench(robot, X[q], spec.stiffness_offset, spec.stiffness_gravity)
        lam[q] = _max_lam_conic(robot, X[q], w, spec.stiffness_weights)


def _max_lam_conic(robot: Any, x: NDArray, w: NDArray, weights: NDArray) -> float:
    """max lambda_min(W sym(K) W) over tensions within the limits meeting w, by Clarabel
    (PSD cone): ``+inf`` when unbounded (no upper limits along a stiffening null direction),
    NaN when no tensions meet w."""
    import clarabel

    from .._kinematics_kernels import frame
    from .._stiffness_kernels import affine_symmetric, derivative_blocks_at
    from ..tensions._backends import clarabel_solve, svec
    from ..tensions._problem_kernels import factor_structure, is_singular

    model = robot_model(robot)
    xk = np.ascontiguousarray(x, dtype=np.float64)
    AT, _ = K.structure_at(model, xk)
    tp, N, sv = factor_structure(AT, np.ascontiguousarray(w, dtype=np.float64))
    if is_singular(sv):
        return np.nan
    p, R = frame(model, xk)
    S0, Sk = affine_symmetric(AT, model.stiffness, derivative_blocks_at(model, p, R), tp, N, weights)
    m, r = S0.shape[0], N.shape[1]
    fin = np.isfinite(model.tension_max)
    A_lim = np.vstack([N[fin], -N])
    b_lim = np.concatenate([(model.tension_max - tp)[fin], tp - model.tension_min])
    A = np.vstack([np.hstack([A_lim, np.zeros((A_lim.shape[0], 1))]),
                   np.hstack([-svec(Sk).T, svec(np.eye(m))[:, None]])])  # S0 + sum a_k Sk - s I >= 0
    b = np.concatenate([b_lim, svec(S0)])
    q = np.zeros(r + 1)
    q[-1] = -1.0
    cones = [clarabel.NonnegativeConeT(b_lim.size), clarabel.PSDTriangleConeT(m)]
    status, z, _, _ = clarabel_solve(np.zeros((r + 1, r + 1)), q, A, b, cones)
    if status.name == "OPTIMAL" and z is not None:
        return float(z[-1])
    if status.name == "UNBOUNDED":
        return np.inf
    return np.nan


def _evaluate_sag(robot: Any, X: NDArray[np.float64], spec: Spec, masks: dict, metrics: dict, times: dict) -> None:
    """wrench-feasible, stiffness-feasible and lbsc-cost of a robot with sagging cables, pose
    by pose by the sag-aware tension methods (docs/sag.md, "Workspace with sag"): a pose is
    in only where the method certifies it (success); a pose where the linearisation does not
    settle (``SOLVER_ERROR``) is out, and their count is a ``RuntimeWarning``."""
    import warnings

    from ..tensions import Status, distribute_tensions, lbsc

    N, n = X.shape[0], robot.n_cables
    unsettled = {"wrench-feasible": 0, "stiffness-feasible": 0}
    if "wrench-feasible" in spec.conditions:
        t0 = time.perf_counter()
        ok = np.zeros(N, dtype=np.bool_)
        for q in range(N):
            base = _required_wrench(robot, X[q], np.zeros(robot.dof), spec.feasible_gravity)
            ok[q] = True
            for v in spec.feasible_wrenches:
                res = distribute_tensions(robot, X[q], base + v, "lp")
                if not res.success:
                    ok[q] = False
                    unsettled["wrench-feasible"] += int(res.status == Status.SOLVER_ERROR)
                    break
        masks["wrench-feasible"] = ok
        times["wrench-feasible"] = time.perf_counter() - t0
    if "stiffness-feasible" in spec.conditions or "lbsc-cost" in spec.metrics:
        t0 = time.perf_counter()
        ok = np.zeros(N, dtype=np.bool_)
        cost = np.full(N, np.nan)
        for q in range(N):
            w = _required_wrench(robot, X[q], spec.stiffness_offset, spec.stiffness_gravity)
            res = lbsc(robot, X[q], w, sigma_min=spec.sigma, weights=spec.stiffness_weights, cost=np.ones(n))
            ok[q] = bool(res.success)
            if res.success:
                cost[q] = float(np.sum(res.tensions))
            unsettled["stiffness-feasible"] += int(res.status == Status.SOLVER_ERROR)
        dt = time.perf_counter() - t0
        if "stiffness-feasible" in spec.conditions:
            masks["stiffness-feasible"] = ok
            times["stiffness-feasible"] = dt
        if "lbsc-cost" in spec.metrics:
            metrics["lbsc-cost"] = cost
            times["lbsc-cost"] = dt
    for name, count in unsettled.items():
        if count:
            warnings.warn(f"{name}: at {count} of {N} poses the sag-aware tension method did not settle (status "
                          "solver_error); those poses are counted outside the workspace", RuntimeWarning,
                          stacklevel=3)


def evaluate_poses(robot: Any, X: NDArray[np.float64], spec: Spec) -> tuple[dict, dict, dict]:
    """Masks, metrics and times (s per name) at the array-form poses X (N, m).  A robot with
    sagging cables: wrench closure of the chords by the kernels, the rest by
    :func:`_evaluate_sag`."""
    model = robot_model(robot)
    N = X.shape[0]
    X = np.ascontiguousarray(X, dtype=np.float64)
    masks: dict[str, NDArray] = {}
    metrics: dict[str, NDArray] = {}
    times: dict[str, float] = {}
    need_margin = ("wrench-feasible" in spec.conditions and not spec.feasible_lp) or "capacity-margin" in spec.metrics
    need_stiff = "stiffness-feasible" in spec.conditions or \
        bool({"lbsc-cost", "max-min-eigenvalue"} & set(spec.metrics))
    sag = bool(robot.has_sag)
    if sag:
        _evaluate_sag(robot, X, spec, masks, metrics, times)
        need_margin = need_stiff = False
    tol = 1e-9 * max(1.0, float(np.sum(np.where(np.isfinite(model.tension_max), model.tension_max, 0.0))))
    if "wrench-closure" in spec.conditions:
        t0 = time.perf_counter()
        out = np.empty(N, dtype=np.bool_)
        if spec.closure_lp:
            _run(closure_lp_batch, model, X, (), (out,))
        else:
            _run(K.closure_batch, model, X, (spec.closure_vertex, spec.combos, spec.combos_r), (out,))
        masks["wrench-closure"] = out
        times["wrench-closure"] = time.perf_counter() - t0
    if need_margin:
        t0 = time.perf_counter()
        plain_weights = bool(np.all(spec.margin_weights == 1.0))

        def margins(weights: NDArray, stop_below: float) -> NDArray:
            out = np.empty(N)
            _run(K.margin_batch, model, X, (spec.feasible_wrenches, spec.feasible_box, spec.box_centre,
                                            spec.box_half, spec.feasible_gravity, weights, stop_below, spec.combos),
                 (out,))
            return out

        margin = None
        if "capacity-margin" in spec.metrics:
            margin = margins(spec.margin_weights, -np.inf)
            times["capacity-margin"] = time.perf_counter() - t0
        if "wrench-feasible" in spec.conditions:
            t1 = time.perf_counter()
            if margin is None or not plain_weights:  # the condition is unit-free: the unweighted margin,
                plain = margins(np.ones(robot.dof), -tol)  # stopped at the first violated facet
            else:
                plain = margin
            masks["wrench-feasible"] = plain >= -tol
            times["wrench-feasible"] = time.perf_counter() - t1
        if margin is not None:
            metrics["capacity-margin"] = margin
    if "wrench-feasible" in spec.conditions and spec.feasible_lp and not sag:
        t0 = time.perf_counter()
        ok = np.empty(N, dtype=np.bool_)
        _run(feasible_lp_batch, model, X, (spec.feasible_wrenches, spec.feasible_gravity, tol), (ok,))
        masks["wrench-feasible"] = ok
        times["wrench-feasible"] = time.perf_counter() - t0
    if "interference-free" in spec.conditions:
        t0 = time.perf_counter()
        dist = np.empty(N)
        _run(K.distance_batch, model, X, (spec.exempt,), (dist,))
        scale = 1e-9 * max(1.0, float(np.abs(model.anchors).max()))
        masks["interference-free"] = dist > spec.min_distance + scale
        times["interference-free"] = time.perf_counter() - t0
    if "condition-number" in spec.metrics:
        t0 = time.perf_counter()
        cond = np.empty(N)
        _run(K.condition_batch, model, X, (), (cond,))
        metrics["condition-number"] = cond
        times["condition-number"] = time.perf_counter() - t0
    if need_stiff:
        t0 = time.perf_counter()
        code = np.empty(N, dtype=np.int8)
        cost = np.empty(N)
        lam = np.empty(N)
        max_code = np.empty(N, dtype=np.int8)
        want_feasible = not np.isnan(spec.sigma)
        want_max = "max-min-eigenvalue" in spec.metrics
        kernel = KS.stiffness_low_batch if robot.redundancy <= 1 else KS.stiffness_high_batch
        _run(kernel, model, X, (spec.stiffness_offset, spec.stiffness_gravity, spec.stiffness_weights,
                                           spec.sigma if want_feasible else 0.0, want_feasible, want_max),
             (code, cost, lam, max_code))
    if need_stiff:
        if not want_feasible:
            code[:] = K.NOT_FEASIBLE
        _hand_over_stiffness(robot, X, spec, code, cost, lam, max_code)
        dt = time.perf_counter() - t0
        if "stiffness-feasible" in spec.conditions:
            masks["stiffness-feasible"] = code == K.FEASIBLE
            times["stiffness-feasible"] = dt
        if "lbsc-cost" in spec.metrics:
            metrics["lbsc-cost"] = cost
            times["lbsc-cost"] = dt
        if "max-min-eigenvalue" in spec.metrics:
            metrics["max-min-eigenvalue"] = lam
            times["max-min-eigenvalue"] = dt
    _no_geometry(model, X, metrics)
    return masks, metrics, times


#: a metric's value at a pose where a cable has no free segment (:func:`cable_status`):
#: the value of an empty set of tensions (no robot there), never NaN
NO_GEOMETRY = {"condition-number": np.inf, "capacity-margin": -np.inf, "max-min-eigenvalue": -np.inf,
               "lbsc-cost": np.inf}


def _no_geometry(model: Any, X: NDArray[np.float64], metrics: dict) -> None:
    """Poses where a cable has no free segment (a pulley's attachment point inside its wheel
    or on its swivel axis; an attachment point on its anchor) are outside every workspace:
    the kernels give every condition False there (the cable geometry has length 0) and the
    metrics a value that is not finite; those poses' metrics are set to :data:`NO_GEOMETRY`
    (the status is computed only where a metric is not finite)."""
    if not metrics:
        return
    candidates = np.zeros(X.shape[0], dtype=bool)
    for v in metrics.values():
        candidates |= ~np.isfinite(v)
    idx = np.flatnonzero(candidates)
    if not idx.size:
        return
    status = np.empty((idx.size, model.anchors.shape[0]), dtype=np.int64)
    _run(K.cable_status_batch, model, np.ascontiguousarray(X[idx]), (), (status,))
    bad = idx[np.any(status != PULLEY_OK, axis=1)]
    for name, v in metrics.items():
        v[bad] = NO_GEOMETRY[name]


def cable_status(robot: Any, poses: Any) -> NDArray[np.int64]:
    """The status (N, n) of every cable's geometry at array-form poses (N, m) (or one pose
    (m,): N = 1), by the workspace's kernels: ``PULLEY_OK`` (0) where the cable has a free
    segment; for a pulley ``PULLEY_ON_AXIS`` (1, the attachment point on the swivel axis)
    or ``PULLEY_INSIDE`` (2, inside or on the wheel), for a point anchor ``PULLEY_INSIDE``
    where the attachment point is on the anchor (docs/pulleys.md; ``cdpr.pulleys.STATUS_TEXT``
    says what each means).  A pose with a code other than 0 is outside every workspace
    (:func:`evaluate`: every condition False, the metrics :data:`NO_GEOMETRY`)."""
    X = np.ascontiguousarray(as_pose_array(robot, poses), dtype=np.float64)
    status = np.empty((X.shape[0], robot.n_cables), dtype=np.int64)
    _run(K.cable_status_batch, robot_model(robot), X, (), (status,))
    return status


def _evaluate_chunk(robot: Any, source: Any, start: int, stop: int, spec: Spec) -> tuple[dict, dict, dict]:
    """One chunk: the poses are made here (for a grid) and reduced over its orientations."""
    if isinstance(source, Grid):
        X = source.poses(start, stop, robot.motion)
        q = source.n_orientations if not robot.motion.is_point else 1
    else:
        X = source
        q = 1
    masks, metrics, times = evaluate_poses(robot, X, spec)
    if q > 1:
        k = X.shape[0] // q
        masks = {n: np.all(v.reshape(k, q), axis=1) for n, v in masks.items()}
        metrics = {n: _WORST[n](v.reshape(k, q), axis=1) for n, v in metrics.items()}
    return masks, metrics, times


def _chunk_task(robot: Any, source: Any, start: int, stop: int, spec: Spec, store: str | None):
    """A cluster task: evaluate one chunk; write it into the Zarr store when given (and
    return only counts and times), else return the arrays."""
    masks, metrics, times = _evaluate_chunk(robot, source, start, stop, spec)
    if store is None:
        return start, masks, metrics, times
    _write_region(store, start, stop, masks, metrics)
    return start, {n: int(np.count_nonzero(v)) for n, v in masks.items()}, None, times


def _write_region(store: str, start: int, stop: int, masks: dict, metrics: dict) -> None:
    import zarr

    g = zarr.open_group(store, mode="r+")
    for key, v in [(f"masks/{n}", v) for n, v in masks.items()] + [(f"metrics/{n}", v) for n, v in metrics.items()]:
        arr: Any = g[key]
        # every chunk is written, also one equal to the fill value: a missing chunk is an error on load
        arr.with_config({"write_empty_chunks": True})[start:stop] = v


def _check_chunk(chunk_size: Any) -> int:
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise ValueError(f"chunk_size: expected a positive whole number of poses; got {short_repr(chunk_size)}")
    return int(chunk_size)


def positions_per_chunk(robot: Any, grid: Grid | None, chunk_size: int) -> int:
    """Positions per chunk: ``chunk_size`` poses over the grid's orientations (at least 1)."""
    q = grid.n_orientations if grid is not None and not robot.motion.is_point else 1
    return max(1, int(chunk_size) // q)


def _check_memory(total: int, spec: Spec) -> None:
    per = len(spec.conditions) + 8 * len(spec.metrics)
    need = total * per
    if need > MAX_IN_MEMORY_BYTES:
        raise ValueError(f"grid: {total} positions x {per} byte{'' if per == 1 else 's'} of masks and metrics "
                         f"= {need / 2**30:.3g} GiB "
                         f"in memory, more than MAX_IN_MEMORY_BYTES = {MAX_IN_MEMORY_BYTES / 2**30:g} GiB; "
                         "write a Zarr store chunk by chunk (out='x.zarr', on the command line --zarr) "
                         "or take a coarser step")


@dataclass(frozen=True, eq=False)
class EvaluationPlan:
    """An evaluation checked and ready to run (:func:`plan_evaluation`): the robot, the
    resolved :class:`~cdpr.workspace.conditions.Spec`, the grid (or the poses (N, m)),
    the number of positions, the positions per chunk and the Zarr store to write (or None)."""

    robot: Any
    spec: Spec
    grid: Grid | None
    poses: NDArray[np.float64] | None
    total: int
    chunk: int
    out: Path | None


def plan_evaluation(robot: Any, poses_or_grid: Any, conditions: Any = None, metrics: Any = None, *,
                    out: str | os.PathLike | None = None, chunk_size: int = DEFAULT_CHUNK) -> EvaluationPlan:
    """Every check :func:`evaluate` makes before it runs (the same arguments): the
    conditions and metrics against the robot, the grid against its motion pattern, the
    memory an in-memory result needs, the store's path.  ``ValueError`` for the first that
    fails; nothing runs and nothing is written."""
    spec = make_spec(robot, conditions, metrics)
    chunk = _check_chunk(chunk_size)
    grid: Grid | None = None
    X = None
    if isinstance(poses_or_grid, Grid):
        poses_or_grid.check_motion(robot.motion)
        grid = poses_or_grid
        total = len(poses_or_grid)
    else:
        X = as_pose_array(robot, poses_or_grid)
        total = X.shape[0]
    chunk = positions_per_chunk(robot, grid, chunk)
    if out is None:
        _check_memory(total, spec)
    if out is not None and not str(out).endswith(".zarr"):
        raise ValueError(f"out: expected a path ending in .zarr; got {short_repr(str(out))}")
    if out is not None and grid is None:
        raise ValueError("out: a Zarr store is written for a Grid (plain poses: evaluate, then save to .npz)")
    if out is not None:
        _check_store_target(Path(out))
    return EvaluationPlan(robot=robot, spec=spec, grid=grid, poses=X, total=total, chunk=chunk,
                          out=None if out is None else Path(out))


def evaluate(robot: Any, poses_or_grid: Any, conditions: Any = None, metrics: Any = None, *,
             client: Any = None, out: str | os.PathLike | None = None, chunk_size: int = DEFAULT_CHUNK,
             progress: Callable[[int, int], None] | None = None, timeout: float | None = None) -> WorkspaceResult:
    """Evaluate workspace conditions and metrics on a grid or on poses.

    ``robot`` a :class:`~cdpr.CableRobot`; ``poses_or_grid`` a :class:`Grid` or array-form
    poses (N, m); ``conditions`` :class:`Condition` objects or names (``'wrench-closure'``,
    ``'stiffness-feasible:50'``, ...); ``metrics`` names (``'capacity-margin'``, ...).
    ``client`` a ``dask.distributed.Client``: the grid's chunks are made and evaluated on
    its workers.  ``out`` a path ending in ``.zarr``: the masks and metrics are written
    there chunk by chunk (never held whole in memory) and the result reads them from it;
    the store appears only when complete (an interrupted run leaves none; a store already
    there is replaced then, and stays whole until then).
    ``chunk_size`` poses per chunk (a total-orientation grid: ``chunk_size // orientations``
    positions, at least one); without ``out`` the masks and metrics must fit
    :data:`MAX_IN_MEMORY_BYTES` (else ``ValueError`` naming it, before anything runs);
    ``progress(done, total)`` is called after each chunk (positions); ``timeout`` s bounds
    a cluster run (``TimeoutError`` past it).  Returns a :class:`WorkspaceResult`:
    ``masks[name]`` (N,) bool, ``metrics[name]`` (N,) float.  Every check is made first
    (:func:`plan_evaluation`); :func:`run_evaluation` runs a plan.
    """
    plan = plan_evaluation(robot, poses_or_grid, conditions, metrics, out=out, chunk_size=chunk_size)
    return run_evaluation(plan, client=client, progress=progress, timeout=timeout)


def run_evaluation(plan: EvaluationPlan, *, client: Any = None, progress: Callable[[int, int], None] | None = None,
                   timeout: float | None = None) -> WorkspaceResult:
    """Run a checked :class:`EvaluationPlan` (the arguments as in :func:`evaluate`)."""
    robot, spec, grid, X, total, chunk, out = plan.robot, plan.spec, plan.grid, plan.poses, plan.total, \
        plan.chunk, plan.out
    starts = list(range(0, total, chunk)) or [0]
    meta = _meta(robot, grid, spec, total)
    t_start = time.perf_counter()
    tmp: Path | None = None
    try:
        if out is not None:
            tmp = _create_store(out, meta, spec, total, chunk)
        store = None if tmp is None else str(tmp)
        if client is None:
            masks_parts, metric_parts, times = _run_local(robot, grid, X, starts, chunk, total, spec, store, progress)
        else:
            masks_parts, metric_parts, times = _run_cluster(client, robot, grid, X, starts, chunk, total, spec, store,
                                                            progress, timeout)
        wall = time.perf_counter() - t_start
        if tmp is not None and out is not None:
            import zarr

            g = zarr.open_group(str(tmp), mode="r+")
            g.attrs["times"] = times
            g.attrs["wall_time"] = wall
            _publish(tmp, out)
            tmp = None
            return open_store(out)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    masks = {n: np.concatenate([p[n] for p in masks_parts]) if masks_parts else np.zeros(0, bool)
             for n in spec.conditions}
    mets = {n: np.concatenate([p[n] for p in metric_parts]) if metric_parts else np.zeros(0)
            for n in spec.metrics}
    return WorkspaceResult(robot=robot, grid=grid, poses=X, masks=masks, metrics=mets,
                           parameters=spec.parameters(), times=times, wall_time=wall)


def _add_times(acc: dict, t: dict) -> None:
    for k, v in t.items():
        acc[k] = acc.get(k, 0.0) + float(v)


def _run_local(robot: Any, grid: Grid | None, X: Any, starts: list[int], chunk: int, total: int, spec: Spec,
               store: str | None, progress: Callable[[int, int], None] | None) -> tuple[list, list, dict]:
    masks_parts, metric_parts = [], []
    times: dict[str, float] = {}
    done = 0
    for s in starts:
        e = min(s + chunk, total)
        src = grid if grid is not None else X[s:e]
        a, b, t = _evaluate_chunk(robot, src, s, e, spec)
        _add_times(times, t)
        if store is not None:
            _write_region(store, s, e, a, b)
        else:
            masks_parts.append(a)
            metric_parts.append(b)
        done += e - s
        if progress is not None:
            progress(done, total)
    return masks_parts, metric_parts, times


def _run_cluster(client: Any, robot: Any, grid: Grid | None, X: Any, starts: list[int], chunk: int, total: int,
                 spec: Spec, store: str | None, progress: Callable[[int, int], None] | None,
                 timeout: float | None) -> tuple[list, list, dict]:
    from distributed import as_completed

    robot_f = client.scatter(robot, broadcast=True, hash=False)
    spec_f = client.scatter(spec, broadcast=True, hash=False)
    futures = []
    for s in starts:
        e = min(s + chunk, total)
        src = grid if grid is not None else X[s:e]  # a grid is a few numbers: its poses are made on the worker
        futures.append(client.submit(_chunk_task, robot_f, src, s, e, spec_f, store, pure=False,
                                     key=f"cdpr-workspace-{secrets.token_hex(6)}-{s}"))
    parts: dict[int, tuple[dict, dict]] = {}
    times: dict[str, float] = {}
    done = 0
    try:
        for fut in as_completed(futures, timeout=timeout):
            s, a, b, t = fut.result()
            _add_times(times, t)
            if store is None:
                parts[s] = (a, b)
            done += min(s + chunk, total) - s
            if progress is not None:
                progress(done, total)
            fut.release()
    except BaseException:
        client.cancel(futures)
        raise
    order = sorted(parts)
    return [parts[s][0] for s in order], [parts[s][1] for s in order], times


def _check_store_target(path: Path) -> None:
    """A store may be written at ``path``: nothing is there, or a Zarr store (replaced)."""
    if path.exists() and not (path / "zarr.json").exists():
        raise ValueError(f"out: {path} exists and is not a Zarr store; refusing to replace it")


def _create_store(path: Path, meta: dict, spec: Spec, total: int, chunk: int) -> Path:
    import zarr

    _check_store_target(path)
    tmp = path.with_name(f".{path.name}.partial-{secrets.token_hex(4)}")
    g = zarr.open_group(str(tmp), mode="w")
    g.attrs["cdpr_workspace"] = meta
    for n in spec.conditions:
        g.create_array(f"masks/{n}", shape=(total,), chunks=(min(chunk, max(total, 1)),), dtype="bool",
                       fill_value=False)
    for n in spec.metrics:
        g.create_array(f"metrics/{n}", shape=(total,), chunks=(min(chunk, max(total, 1)),), dtype="float64",
                       fill_value=np.nan)
    return tmp


def _publish(tmp: Path, path: Path) -> None:
    """Move the finished store into place (an older store there is replaced: moved aside,
    and put back where the new one cannot be moved in, so ``path`` is never half written)."""
    old = None
    if path.exists():
        old = path.with_name(f".{path.name}.old-{secrets.token_hex(4)}")
        os.replace(path, old)
    try:
        os.replace(tmp, path)
    except BaseException:
        if old is not None:
            os.replace(old, path)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
