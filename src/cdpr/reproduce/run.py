"""Running the reproduction: its runs as jobs, in this process or in worker processes.

Each run of the reproduction (a case in its winch mode, again with the other winch mode,
the extra cases, the pulley studies, the LBSC-bound sweep) is a :class:`Job`.  ``jobs=1`` runs them one after
the other here; ``jobs=N`` runs them in N worker processes (forked from a fork server
that has imported what the runs need, :func:`_worker_context`), which share the numba
cache on disk.  The first run on a machine spends most of its time compiling, so
the workers take the jobs in the order of a :class:`JobSchedule`: first two *compile
jobs* (:func:`compile_ahead`: the own plant's step with the kernels both loops'
controllers share, and LBSC at r = 1, for the one signature the runs use), then the
first job of each *kernel family* (runs that compile the same kernels: the compiled
closed loop at redundancy 1, the Python loop with the barrier LBSC above it, a run with
cable events, a run whose plant has a robot of its own, the workspace figure) once the jobs it builds on are done
(:data:`FAMILY_AFTER`), so that no worker compiles what another is compiling; the other
jobs of a family start once its first has finished and load its kernels from the cache.
Every run is deterministic: the results are the same whichever way they ran.
"""

from __future__ import annotations

import json
import math
import os
import threading
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterator, Sequence

from .._files import atomic_write_files, atomic_write_text
from .._progress import StepProgress, step_counter
from ..cases import Case, load_case, run_case, run_length
from ..robot_file import save_robot
from .calibration import calibration_study, plot_calibration
from .errors import ERROR_CASES, ERROR_SAMPLES, ERROR_SEED, error_metrics, plot_errors
from .metrics import case_metrics, comparable, rotation_share
from .planning import PLANNED_CASES, planning_metrics, plot_planning
from .pulleys import PULLEY_CASES, plot_pulleys, pulley_metrics, pulley_section
from .report import report_text
from .sag import SAG_CASES, plot_sag, sag_case_metrics, sag_studies

__all__ = ["PAPER_CASES", "EXTRA_CASES", "PULLEY_CASES", "DEFAULT_SWEEP", "Job", "JobSchedule", "check_reproduction",
           "reproduce_paper", "reproduce_pulleys", "reproduction_jobs", "run_jobs", "default_jobs", "paper_trajectory"]

PAPER_CASES = ["tracking", "tracking_lbsc", "disturbance", "disturbance_lbsc"]
EXTRA_CASES = ["spatial_lbsc", "point_mass_lbsc", "cable_break"]
DEFAULT_SWEEP = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0]


@dataclass(frozen=True)
class Job:
    """One run of the reproduction: ``case`` (a shipped case's name) with overrides.

    ``key`` names the run (``"tracking"``, ``"tracking (force)"``, ``"sweep length 50"``);
    ``steps`` its control steps (for the progress bar); ``family`` the kernels it compiles;
    ``figure`` (a PNG path) and ``animation`` (a GIF path) what the job draws of its run
    where it ran (figures are most of the work left once the kernels are compiled).  The
    job ``workspace`` (``case`` empty) makes the workspace figure into ``figure``
    (:func:`cdpr.workspace.paper_figure`) instead of a run; a job with ``compile`` (family
    ``"compile <group>"``, ``case`` empty) compiles that group of kernels (:func:`compile_ahead`).
    """

    key: str
    case: str
    duration: float
    steps: int
    family: str
    plant: str | None = None
    winch_mode: str | None = None
    tension_options: dict[str, Any] = field(default_factory=dict)
    figure: str = ""
    animation: str = ""
    compile: str = ""
    sample: int | None = None


#: the groups of :func:`compile_ahead` (a compile job's family is ``"compile <group>"``)
COMPILE_GROUPS = ("plant and structure", "lbsc r=1")
#: families whose first job starts only once the first jobs of these families are done (a
#: family not in the job list is not waited for): a run compiles nothing a compile job is
#: compiling meanwhile, and a run with cable events uses the kernels of both loops
FAMILY_AFTER = {
    "compiled loop": ("compile plant and structure", "compile lbsc r=1"),
    "python loop": ("compile plant and structure",),
    "workspace": ("compile plant and structure", "compile lbsc r=1"),
    "cable events": ("compiled loop", "python loop"),
    "plant robot": ("compile plant and structure", "compile lbsc r=1"),
}


def kernel_family(case: Case) -> str:
    """Which set of compiled kernels a case's run uses (see the module docstring).  A run
    with cable events is a family of its own (it goes from one loop to the other, with the
    one-call tension routes), started after the first runs of both loops; so is a run whose
    plant has a robot of its own (``plant.robot``: the step-by-step loop, with the compiled
    controller step at redundancy 1), started after both compile jobs."""
    if case.events:
        return "cable events"
    if case.plant_robot is not None:
        return "plant robot"
    return "compiled loop" if case.robot.redundancy == 1 else "python loop"


def compile_ahead(group: str) -> None:
    """Compile a group of kernels (:data:`COMPILE_GROUPS`) for the signature every run
    uses (one dtype and layout per argument): ``"plant and structure"`` the own plant's
    checked RK4 step (:func:`cdpr.sim._plant_kernels.advance_checked`) and the kernels
    the controllers of both loops share (the pose error, the structure matrix and its
    factorisation :func:`cdpr.tensions._problem_kernels.factor_structure`, the dynamics
    terms :func:`cdpr._dynamics_kernels.dynamics_terms`), ``"lbsc r=1"`` LBSC at degree of
    redundancy 1 (:func:`cdpr.tensions._lbsc_kernels.lbsc_1d`) and the derivative blocks it
    takes (:func:`cdpr._stiffness_kernels.derivative_blocks`).  The tests check that a
    run then compiles no other signature of them."""
    if group not in COMPILE_GROUPS:
        raise ValueError(f"compile group {group!r}: expected one of {', '.join(COMPILE_GROUPS)}")
    from numba import float64, int64, typeof

    from .._address import MAT, TENSOR3, VEC
    from .._model import robot_model

    model = typeof(robot_model(load_case("tracking").robot))
    if group == "plant and structure":
        from .._dynamics_kernels import dynamics_terms
        from .._kinematics_kernels import position_from_coords, structure
        from ..control._step_kernels import pose_error
        from ..sim._plant_kernels import advance_checked
        from ..tensions._problem_kernels import factor_structure

        advance_checked.compile((model, int64, VEC, TENSOR3, VEC, float64))
        factor_structure.compile((MAT, VEC))
        dynamics_terms.compile((model, MAT, VEC))
        structure.compile((model, MAT, MAT))
        pose_error.compile((int64, VEC, VEC))  # with the rotation's kernels
        position_from_coords.compile((int64, VEC))
    else:  # "lbsc r=1"
        from .._stiffness_kernels import derivative_blocks
        from ..tensions._lbsc_kernels import lbsc_1d

        lbsc_1d.compile((MAT, TENSOR3, VEC, VEC, MAT, VEC, VEC, VEC, float64, float64, float64, float64))
        derivative_blocks.compile((model, VEC, MAT, MAT, VEC))  # (model, p, r, u, L)


def sag_duration(case: Case, duration: float | None) -> float | None:
    """The duration (s) a sag study's case runs for a reproduction shortened to ``duration``: at
    least its control period (10 ms, longer than the other cases': a duration of one of their
    periods runs one step of it too); None and what :func:`cdpr.cases.run_length` refuses pass
    through unchanged."""
    if isinstance(duration, (int, float)) and not isinstance(duration, bool) and math.isfinite(duration) \
            and 0 < duration < case.control_period:
        return float(case.control_period)
    return duration


def default_jobs() -> int:
    """Worker processes for the command line: the machine's cores, at most 8."""
    return max(1, min(8, os.cpu_count() or 1))


def check_reproduction(duration: float | None = None, sweep_bounds: Sequence[float] | None = None,
                       what: str = "duration", names: Sequence[str] | None = None) -> dict[str, Case]:
    """Load the reproduction's cases (``names``, default all: the paper's, the extra ones and
    the pulley studies') and check ``duration`` (s) against each; returns them by name.

    ``ValueError`` (naming the value, the limit and the case) for a duration a case refuses
    (see :func:`cdpr.cases.check_duration`) or a sweep bound that is not a finite number.
    """
    cases = {n: load_case(n) for n in (PAPER_CASES + EXTRA_CASES + PULLEY_CASES + PLANNED_CASES + ERROR_CASES
                                       + SAG_CASES if names is None else names)}
    for n, c in cases.items():
        try:
            run_length(c, sag_duration(c, duration) if n in SAG_CASES else duration, what)
        except ValueError as exc:
            raise ValueError(f"{exc} (case {n})") from None
    for b in sweep_bounds or []:
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b):
            raise ValueError(f"sweep bound {b!r}: expected a finite number (N/m)")
    return cases


def reproduction_jobs(cases: dict[str, Case], bounds: Sequence[float], plant: str | None,
                      duration: float | None, out: str | Path | None = None) -> list[Job]:
    """The reproduction's runs: each paper case in its winch mode and in the other, the extra
    cases, the pulley studies' cases and the sweep of the LBSC bound (``bounds``, N/m) in both
    winch modes, after the compile jobs; with ``out`` (a folder) the paper cases and the extra
    cases draw their figures there (``fig6.png`` ..., ``fig9.gif``, ``spatial_lbsc.png`` ...)
    and the job that makes ``workspace.png`` comes last (a family of its own: a worker that
    would otherwise wait compiles its kernels meanwhile).  Only the cases in ``cases`` run
    (:func:`reproduce_pulleys` gives the pulley studies' alone, and no sweep)."""
    folder = None if out is None else Path(out)
    jobs = []
    if any(kernel_family(c) in ("compiled loop", "cable events", "plant robot") for c in cases.values()):
        groups = [g for g in COMPILE_GROUPS if g != "plant and structure" or plant in (None, "own")]
        jobs += [Job(f"compile {g}", "", 0.0, 0, f"compile {g}", compile=g) for g in groups]

    def add(key: str, name: str, **kw: Any) -> None:
        c = cases[name]
        dur, steps = run_length(c, sag_duration(c, duration) if name in SAG_CASES else duration)
        jobs.append(Job(key, name, dur, steps, kernel_family(c), plant=plant, **kw))

    for n in [n for n in PAPER_CASES if n in cases]:
        c = cases[n]
        drawn = {} if folder is None else {"figure": str(folder / f"{c.figure}.png")}
        if folder is not None and c.figure == "fig9":  # the disturbance case with LBSC, animated
            drawn["animation"] = str(folder / "fig9.gif")
        add(n, n, **drawn)
        other = "force" if c.winch_mode == "length" else "length"
        add(f"{n} ({other})", n, winch_mode=other)
    for n in [n for n in EXTRA_CASES if n in cases]:
        add(n, n, **({} if folder is None else {"figure": str(folder / f"{n}.png")}))
    for n in [n for n in PULLEY_CASES if n in cases]:
        add(n, n)  # drawn together once all are in (pulleys.png)
    for n in [n for n in PLANNED_CASES if n in cases]:
        add(n, n)  # drawn together once all are in (planning.png)
    for n in [n for n in SAG_CASES if n in cases]:
        add(n, n)  # drawn together with the sag studies once all are in (sag.png)
    for n in [n for n in ERROR_CASES if n in cases]:
        for k in range(ERROR_SAMPLES):  # one perturbed plant each (errors.png once all are in)
            add(f"{n} sample {k}", n, sample=k)
    for mode in ("length", "force") if "disturbance_lbsc" in cases else ():
        for b in bounds:
            add(f"sweep {mode} {b:g}", "disturbance_lbsc", winch_mode=mode, tension_options={"sigma_min": float(b)})
    if folder is not None and PAPER_CASES[0] in cases:
        jobs.append(Job("workspace", "", 0.0, 0, "workspace", figure=str(folder / "workspace.png")))
    return jobs


def paper_trajectory(case: Case) -> dict[str, float]:
    """The paper's trajectory as the workspace figure takes it (:func:`cdpr.workspace.paper_figure`:
    ``x`` m held, ``y = y_start + speed t`` m/s, phi = 0, for ``duration`` s), read from ``case``
    (a line at constant x and phi on a 1R2T robot), so that the report states the case's
    trajectory, not a typed copy of it."""
    from ..control.trajectories import LinearTrajectory

    traj = case.trajectory
    if not (isinstance(traj, LinearTrajectory) and case.robot.motion.name == "1R2T"
            and traj.velocity[0] == 0.0 and traj.velocity[2] == 0.0 and traj.start[2] == 0.0):
        raise ValueError(f"case {case.name!r}: the workspace figure takes a 1R2T line along y at constant x and "
                         f"phi = 0; got {case.trajectory_spec!r}")
    return {"x": float(traj.start[0]), "y_start": float(traj.start[1]), "speed": float(traj.velocity[1]),
            "duration": float(case.duration)}


def _run(job: Job, progress: Any = None) -> Any:
    if job.compile:
        return compile_ahead(job.compile)
    if job.key == "workspace":
        from ..workspace import paper_figure

        traj = paper_trajectory(load_case(PAPER_CASES[0]))
        return paper_figure(job.figure, x=traj["x"], y_start=traj["y_start"], speed=traj["speed"],
                            duration=traj["duration"])
    case = load_case(job.case)
    if job.sample is not None:  # a run on a perturbed plant: its sweep row (cdpr.sweep)
        from ..sweep import run_sample

        if job.plant is not None:
            case = replace(case, plant=job.plant)
        return run_sample(case, case.plant_perturb or {}, ERROR_SEED, job.sample, job.duration, progress)
    res = run_case(case, plant=job.plant, winch_mode=job.winch_mode, duration=job.duration,
                   tension_options=job.tension_options or None, progress=progress)
    if job.figure:
        from ..plotting import plot_result, save_png

        if job.case in PAPER_CASES:  # the paper's figure: stiffness beside it but in Fig. 6, its peak error
            fig = plot_result(res, title=case.title, stiffness=(case.figure != "fig6"),
                              paper_max_error_m=case.paper.get("max_error_m"))
        else:
            fig = plot_result(res, title=case.title)
        save_png(fig, job.figure)
    if job.animation:
        res.animate(job.animation, case.robot, fps=10, speed=0.5, width=640, height=480)
    return res


_WORKER_QUEUE: Any = None
#: what the worker processes need, imported once by the fork server they are forked from
_WORKER_PRELOAD = ["cdpr.reproduce.run", "cdpr.plotting", "cdpr.workspace"]


def _worker_context() -> Any:
    """Worker processes forked from a fresh server process that has imported what runs need
    (``forkserver``: each worker starts with numba, the kernels' modules and matplotlib
    loaded, and no state of this process), or spawned where there is no fork server."""
    import multiprocessing

    try:
        ctx = multiprocessing.get_context("forkserver")
    except ValueError:  # no fork server on this platform (Windows)
        return multiprocessing.get_context("spawn")
    ctx.set_forkserver_preload(_WORKER_PRELOAD)
    return ctx


def _worker_init(queue: Any) -> None:
    import signal

    global _WORKER_QUEUE
    _WORKER_QUEUE = queue
    # Ctrl-C is the main process's to handle (it stops the workers): no traceback from here
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_run(job: Job) -> Any:
    q = _WORKER_QUEUE
    return _run(job, None if q is None else step_counter(q.put, every=100))


class JobSchedule:
    """The order in which worker processes take ``jobs`` (a free worker takes the next).

    The first job of each family (in the order of ``jobs``) is ready at once, or, for a
    family of :data:`FAMILY_AFTER`, once the first jobs of the families it names have
    finished; the other jobs of a family once its first has finished (its kernels are then
    in the cache).  Of the ready jobs, first jobs go first, then those that make an
    animation, then those that draw a figure, then the others, each in the order of ``jobs``.
    """

    def __init__(self, jobs: Sequence[Job]) -> None:
        self._order = {id(j): i for i, j in enumerate(jobs)}
        self._first: dict[str, Job] = {}
        for job in jobs:
            self._first.setdefault(job.family, job)
        self._needs = {f: {g for g in FAMILY_AFTER.get(f, ()) if g in self._first} for f in self._first}
        self._waiting = [j for j in jobs if self._first[j.family] is not j]
        self._held = [j for j in self._first.values() if self._needs[j.family]]
        self._ready = [j for j in self._first.values() if not self._needs[j.family]]
        self._finished: set[str] = set()

    def take(self) -> Job | None:
        """The next job to start, or None while none is ready."""
        return self._ready.pop(0) if self._ready else None

    def finished(self, job: Job) -> None:
        """``job`` is done: release what waited for it."""
        if self._first.get(job.family) is not job:
            return
        self._finished.add(job.family)
        released = [j for j in self._held if self._needs[j.family] <= self._finished]
        released += [j for j in self._waiting if j.family == job.family]
        for j in released:
            (self._held if j in self._held else self._waiting).remove(j)
        self._ready += released
        self._ready.sort(key=lambda j: (self._first[j.family] is not j, not j.animation, not j.figure,
                                        self._order[id(j)]))


def run_jobs(jobs: Sequence[Job], workers: int = 1, bar: StepProgress | None = None
             ) -> Iterator[tuple[Job, Any]]:
    """Run ``jobs``, yielding ``(job, result)`` as each finishes (in order when ``workers == 1``).

    With ``workers > 1`` the workers take them in the order of a :class:`JobSchedule`
    (first jobs of each kernel family first, the others of a family once its kernels are
    in the cache; see the module docstring).  An error in any run is raised here once the
    others are cancelled.
    """
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield job, _run(job, None if bar is None else bar.runner(job.key))
        return
    ctx = _worker_context()
    queue = ctx.Queue() if bar is not None and bar.enabled else None
    stop = threading.Event()

    def drain() -> None:
        import queue as queue_module

        assert queue is not None  # started only with a queue
        while not stop.is_set():
            try:
                n = queue.get(timeout=0.1)
            except queue_module.Empty:
                continue
            except (EOFError, OSError):
                return
            if bar is not None:
                bar.advance(n)

    schedule = JobSchedule(jobs)
    drainer = threading.Thread(target=drain, daemon=True) if queue is not None else None
    if drainer is not None:
        drainer.start()
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(queue,))
    finished_all = False
    try:
        pending: dict[Future, Job] = {}

        def hand_out() -> None:  # jobs are handed to the workers one at a time, as they come free
            while len(pending) < workers:
                j = schedule.take()
                if j is None:
                    return
                pending[pool.submit(_worker_run, j)] = j

        hand_out()
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                job = pending.pop(fut)
                schedule.finished(job)
                hand_out()
                if bar is not None:
                    bar.label(f"{job.key} done")
                yield job, fut.result()
        finished_all = True
    except BaseException:  # an error in a run, or Ctrl-C: stop the other runs now
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()
        raise
    finally:
        # once every job is done the idle workers exit while the caller writes its outputs
        pool.shutdown(wait=not finished_all, cancel_futures=True)
        stop.set()
        if drainer is not None:
            drainer.join(timeout=2.0)


def reproduce_paper(
    out: str | Path,
    *,
    plant: str | None = None,
    duration: float | None = None,
    sweep_bounds: list[float] | None = None,
    progress: bool = True,
    jobs: int = 1,
) -> dict[str, Any]:
    """Run everything and write the outputs into ``out``; returns the metrics mapping.

    ``duration`` (s) shortens every run (default: each case file's); it is checked for
    every case before anything runs or is written.  ``sweep_bounds``: the LBSC bounds of
    the sweep (default :data:`DEFAULT_SWEEP`).  ``jobs``: worker processes (1: all runs in
    this process); the outputs are the same either way.  The pulley studies
    (:mod:`.pulleys`) write ``pulleys.png``, ``<case>.csv`` (+ ``.json``, ``.robot.yaml``,
    ``.plant-robot.yaml``) for their cases and ``metrics["pulleys"]``.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs {jobs!r}: expected a whole number of worker processes >= 1")
    cases = check_reproduction(duration, sweep_bounds)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bounds = DEFAULT_SWEEP if sweep_bounds is None else [float(b) for b in sweep_bounds]
    job_list = reproduction_jobs(cases, bounds, plant, duration, out)
    bar = StepProgress(sum(j.steps for j in job_list), progress, desc="cdpr reproduce")

    try:
        metrics: dict[str, Any] = {"cases": {}, "extra_cases": {}, "pulleys": {}, "planning": {}}
        sweep_runs: dict[str, dict[str, Any]] = {}
        pulley_runs: dict[str, tuple[Any, Case]] = {}
        planned_runs: dict[str, tuple[Any, Case]] = {}
        error_rows: dict[str, dict[int, dict[str, Any]]] = {n: {} for n in ERROR_CASES if n in cases}
        sag_runs: dict[str, Any] = {}

        def draw_sweep() -> None:  # once the sweep's runs and the paper's Fig. 9 case are in
            from ..plotting import plot_sweep, save_png

            sweep = _sweep_rows(sweep_runs, bounds)
            metrics["sweep"] = sweep
            paper = {0.0: cases["disturbance"].paper.get("max_error_m"),
                     float(cases["disturbance_lbsc"].tension_options["sigma_min"]):
                         cases["disturbance_lbsc"].paper.get("max_error_m")}
            ref = metrics["cases"]["disturbance_lbsc"]
            title = (f"LBSC bound against peak disturbance error ({ref['window_s'][0]:g}-{ref['window_s'][1]:g} s) "
                     "and tension cost (paper robot)")
            if not comparable(ref):  # the paper's values are not drawn beside numbers they cannot be compared with
                title += "\nshortened runs: not comparable with the paper's values"
            save_png(plot_sweep(bounds, {f"{mode} winches": sweep[mode] for mode in ("length", "force")},
                                title=title,
                                paper={b: v for b, v in paper.items() if v is not None} if comparable(ref) else None),
                     out / "sweep.png")
            atomic_write_text(out / "sweep.json", json.dumps({"bounds": bounds, **sweep}, indent=2))

        for job, res in run_jobs(job_list, jobs, bar):
            if job.compile:  # kernels compiled ahead: nothing to write
                continue
            if job.key == "workspace":  # the figure is written; its numbers and sentences
                metrics["workspace"] = res
                continue
            c = cases[job.case]
            if job.key in PAPER_CASES:
                res.save(out, job.key)
                m = case_metrics(res, c.metrics_window)
                m["paper"] = dict(c.paper)
                m["winch_mode"] = res.metadata["winch_mode"]
                m["plant"] = res.metadata["plant"]
                m["min_eig_rotation_share"] = rotation_share(c, res)
                metrics["cases"][job.key] = m
            elif job.key in EXTRA_CASES:
                res.save(out, job.key)
                metrics["extra_cases"][job.key] = case_metrics(res, c.metrics_window) | {
                    "title": c.title, "events": res.metadata.get("events", []), "message": res.message}
            elif job.key in PULLEY_CASES:
                res.save(out, job.key)
                metrics["pulleys"][job.key] = pulley_metrics(res, c)
                pulley_runs[job.key] = (res, c)
            elif job.sample is not None:
                error_rows[job.case][job.sample] = res
            elif job.key in SAG_CASES:
                res.save(out, job.key)
                metrics.setdefault("sag", {"cases": {}})["cases"][job.key] = sag_case_metrics(res, c)
                sag_runs[job.key] = res
            elif job.key in PLANNED_CASES:
                res.save(out, job.key)
                metrics["planning"][job.key] = planning_metrics(res, c)
                planned_runs[job.key] = (res, c)
            elif job.key.startswith("sweep "):
                sweep_runs[job.key] = case_metrics(res, c.metrics_window)
            else:  # a paper case with the other winch mode
                m2 = case_metrics(res, c.metrics_window)
                m2["winch_mode"] = job.winch_mode
                metrics.setdefault(f"{job.winch_mode}_mode", {})[job.case] = m2
            if ("sweep" not in metrics and len(sweep_runs) == 2 * len(bounds)
                    and "disturbance_lbsc" in metrics["cases"]):
                draw_sweep()  # while the last runs run
        # the mappings in the order of the job list, whatever order the runs finished in
        metrics["cases"] = {n: metrics["cases"][n] for n in PAPER_CASES}
        metrics["extra_cases"] = {n: metrics["extra_cases"][n] for n in EXTRA_CASES}
        metrics["pulleys"] = {n: metrics["pulleys"][n] for n in PULLEY_CASES}
        _draw_pulleys(pulley_runs, out)
        metrics["planning"] = {n: metrics["planning"][n] for n in PLANNED_CASES}
        from ..plotting import save_png

        save_png(plot_planning(planned_runs, title="Time-optimal motion along a path, with and without a stiffness "
                                                   "bound, followed with LBSC"), out / "planning.png")
        _error_study(error_rows, cases, metrics, out)
        metrics["calibration"], calibration_runs = calibration_study(duration)  # in process: about 30 s
        save_png(plot_calibration(metrics["calibration"], calibration_runs, title="Calibrating IPAnema 2's anchors "
                                  "(plant: anchors off by millimetres), then tracking with each model"),
                 out / "calibration.png")
        _sag_study(sag_runs, metrics, out)
        for mode in ("force_mode", "length_mode"):
            if mode in metrics:
                metrics[mode] = {n: metrics[mode][n] for n in PAPER_CASES}
        if "sweep" not in metrics:
            draw_sweep()
        metrics["sweep"] = metrics.pop("sweep")  # last, wherever it was drawn
        save_robot(cases["tracking"].robot, out / "robot.yaml")
        atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=2))
        atomic_write_text(out / "report.md", report_text(metrics, cases, bounds))
    finally:
        bar.close()
    return metrics


def _error_study(rows: dict[str, dict[int, dict[str, Any]]], cases: dict[str, Case], metrics: dict[str, Any],
                 out: Path) -> None:
    """The model-error study (:mod:`.errors`) from its runs' rows: ``metrics["errors"]``,
    ``<case>.sweep.csv`` per case and ``errors.png``."""
    from ..plotting import save_png
    from ..sweep import sweep_result

    sweeps = {n: sweep_result(cases[n], cases[n].plant_perturb or {}, ERROR_SEED,
                              [r[k] for k in sorted(r)], "reproduction") for n, r in rows.items()}
    if not sweeps:
        return
    metrics["errors"] = error_metrics(sweeps)
    atomic_write_files({out / f"{n}.sweep.csv": s.csv_text() for n, s in sweeps.items()})
    save_png(plot_errors(sweeps, title="The paper's disturbance case on perturbed plants, without and with LBSC"),
             out / "errors.png")


def _sag_study(runs: dict[str, Any], metrics: dict[str, Any], out: Path) -> None:
    """The sag studies (:mod:`.sag`): (a) from the runs of its cases, (b) and (c) computed here
    (:func:`.sag.sag_studies`, a few seconds); ``metrics["sag"]`` and ``sag.png``."""
    if not runs:
        return
    from ..plotting import save_png

    sag = metrics.setdefault("sag", {"cases": {}})
    sag["cases"] = {n: sag["cases"][n] for n in SAG_CASES if n in sag["cases"]}
    sag["studies"] = sag_studies()
    save_png(plot_sag({n: runs[n] for n in SAG_CASES if n in runs}, sag["studies"],
                      title="Sagging cables on CoGiRo's geometry: the stiffness LBSC believes and the robot has (b), "
                            "the straight and the sag-aware controller (a), the stiffness-feasible workspace (c)"),
             out / "sag.png")


def _draw_pulleys(runs: dict[str, tuple[Any, Case]], out: Path) -> None:
    """``pulleys.png`` from the pulley studies' runs (:func:`.pulleys.plot_pulleys`)."""
    from ..plotting import save_png

    save_png(plot_pulleys(runs, title="What an unmodelled pulley costs: the same plant (a robot with exit pulleys), "
                                      "three controller models"), out / "pulleys.png")


def reproduce_pulleys(
    out: str | Path,
    *,
    plant: str | None = None,
    duration: float | None = None,
    progress: bool = True,
    jobs: int = 1,
) -> dict[str, Any]:
    """Run the pulley studies alone (:mod:`.pulleys`: the part of :func:`reproduce_paper`
    beyond the paper on pulleys) and write into ``out``: ``pulleys.png``, ``<case>.csv``
    (+ ``.json``, ``.robot.yaml``, ``.plant-robot.yaml``), ``pulleys.json`` (the metrics,
    case name -> :func:`.pulleys.pulley_metrics`) and ``pulleys.md`` (the report's section).
    ``plant``, ``duration`` (s), ``progress`` and ``jobs`` as for :func:`reproduce_paper`;
    returns the metrics."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs {jobs!r}: expected a whole number of worker processes >= 1")
    cases = check_reproduction(duration, names=PULLEY_CASES)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    job_list = reproduction_jobs(cases, [], plant, duration, out)
    bar = StepProgress(sum(j.steps for j in job_list), progress, desc="cdpr reproduce pulleys")
    metrics: dict[str, Any] = {}
    runs: dict[str, tuple[Any, Case]] = {}
    try:
        for job, res in run_jobs(job_list, jobs, bar):
            if job.compile:
                continue
            c = cases[job.case]
            res.save(out, job.key)
            metrics[job.key] = pulley_metrics(res, c)
            runs[job.key] = (res, c)
        metrics = {n: metrics[n] for n in PULLEY_CASES}
        _draw_pulleys(runs, out)
        atomic_write_text(out / "pulleys.json", json.dumps(metrics, indent=2))
        lines: list[str] = []
        pulley_section(lines.append, metrics)
        atomic_write_text(out / "pulleys.md", "\n".join(lines) + "\n")
    finally:
        bar.close()
    return metrics


def _sweep_rows(runs: dict[str, dict[str, Any]], bounds: Sequence[float]) -> dict[str, dict[str, list]]:
    """The sweep's metrics per winch mode, one entry per bound in ``bounds``' order."""
    keys = ("max_error_m", "mean_commanded_tension_n", "min_stiffness_eig", "solver_failures", "slack_fraction",
            "bound_violations")
    return {mode: {k: [runs[f"sweep {mode} {b:g}"][k] for b in bounds] for k in keys} for mode in ("length", "force")}
