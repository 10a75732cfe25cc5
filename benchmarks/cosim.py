"""Benchmark of the co-simulation: the paper's case at 1 kHz with LBSC every step.

Run: ``python benchmarks/cosim.py`` (``--plant mujoco`` for the MuJoCo rows only, ``--plant own``
for the own plant's; ``--clock cpu`` times with the process's CPU time, steadier than the wall
clock on a shared, loaded machine).  ``--baseline SRC`` (a ``src`` folder of another checkout,
e.g. ``git archive main src | tar -x -C /tmp/base``, then ``/tmp/base/src``) times that code
against this one in the same run: both in fresh processes, taking turns ``--rounds`` times (the
load of a shared machine falls on both alike), the best of each and their ratio printed.

Times the paper's disturbance-rejection case with LBSC (2 s, 1 kHz control, 0.1 ms plant
step, length winches) against real time, the baseline a hardware-in-the-loop set-up must
beat: on the own plant with the compiled loop (the default), on the own plant with the
step-by-step Python loop, and on MuJoCo.  For the Python loops it splits the time between
the controller, the plant and the runner.  Goals: 20x real time on the own plant, 10x on
MuJoCo.  The MuJoCo plant alone, against MuJoCo's own stepping: ``benchmarks/mujoco_plant.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from cdpr.cases import load_case
from cdpr.control import FeedbackLinearizationController
from cdpr.sim import make_plant, simulate


class Timed:
    """Wraps one method of an object and adds up the time spent in it."""

    def __init__(self, obj, name: str) -> None:
        self.total = 0.0
        orig = getattr(obj, name)

        def wrapper(*a, **k):
            t0 = CLOCK()
            try:
                return orig(*a, **k)
            finally:
                self.total += CLOCK() - t0

        setattr(obj, name, wrapper)


def run(case, plant_kind: str, compiled: bool, split: bool, step: float | None = None):
    ctl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd,
                                          tension_method=case.tension_method,
                                          tension_options=case.tension_options, winch_mode=case.winch_mode)
    plant = make_plant(plant_kind, case.robot, case.winch_mode, step or case.plant_step, case.disturbance)
    timers = (Timed(ctl, "step"), Timed(plant, "advance")) if split else None
    t0 = CLOCK()
    res = simulate(ctl, plant, case.duration, case.control_period, initial_pose=case.initial_pose,
                   compiled=compiled)
    return CLOCK() - t0, timers, res


CLOCK = time.perf_counter  # --clock cpu: time.process_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", choices=["own", "mujoco", "all"], default="all", help="which rows to run")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="wall clock (default) or the process's CPU time (steadier on a shared, loaded machine)")
    ap.add_argument("--baseline", metavar="SRC", help="a src folder of other code to time against this one")
    ap.add_argument("--rounds", type=int, default=3, help="turns each code takes with --baseline (default 3)")
    ap.add_argument("--row", help=argparse.SUPPRESS)  # one row's best time as JSON (the --baseline runs)
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    if args.baseline:
        compare(args)
        return
    case = load_case("disturbance_lbsc")
    if args.row:
        kind, compiled, step = ROWS[args.row]
        run(case, kind, compiled, False, step)  # warm up
        print(json.dumps(min(run(case, kind, compiled, False, step)[0] for _ in range(3))))
        return
    print(f"case {case.name}: {case.duration} s, control period {case.control_period * 1e3:g} ms, "
          f"plant step {case.plant_step * 1e3:g} ms, {case.winch_mode} winches, LBSC every step ({args.clock} clock)")
    reference = None
    for label, kind, compiled, goal, step in [("own plant, compiled loop", "own", True, 20, None),
                                              ("own plant, Python loop", "own", False, 20, None),
                                              ("MuJoCo plant, 0.1 ms step", "mujoco", False, 10, None),
                                              ("MuJoCo plant, 0.5 ms step", "mujoco", False, 10, 5e-4)]:
        if args.plant not in ("all", kind):
            continue
        _, _, res = run(case, kind, compiled, False, step)  # warm up: compiled kernels, MuJoCo model
        best = min(run(case, kind, compiled, False, step)[0] for _ in range(3))
        factor = case.duration / best
        w = res.window(*case.metrics_window)
        peak = float(res.position_error[w].max())
        if reference is None:
            reference, reference_label = peak, label.split(",")[0]
        line = (f"{label:26s} {best:.3f} s for {case.duration:g} s: {factor:5.1f}x real time "
                f"(goal {goal}x: {'met' if factor >= goal else 'NOT met'}); peak error {peak * 1e3:.4f} mm "
                f"({reference_label} {reference * 1e3:.4f} mm)")
        if not compiled:
            total, (tc, tp), res = run(case, kind, compiled, True, step)
            steps = len(res.time)
            line += (f"; per step: controller {tc.total / steps * 1e6:.0f} us, plant {tp.total / steps * 1e6:.0f} us, "
                     f"runner {(total - tc.total - tp.total) / steps * 1e6:.0f} us")
        print(line)


#: the rows --baseline compares: label -> (plant, compiled loop, plant step or None for the case's)
ROWS = {"own-compiled": ("own", True, None), "own-python": ("own", False, None),
        "mujoco-0.1ms": ("mujoco", False, None), "mujoco-0.5ms": ("mujoco", False, 5e-4)}


def compare(args) -> None:
    """Time the rows of ``args.plant`` with the code in ``args.baseline`` and with this
    checkout's, in fresh processes taking turns; print each code's best and the ratio."""
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src")
    duration = load_case("disturbance_lbsc").duration
    print(f"baseline {args.baseline} against {os.path.normpath(here)} ({args.clock} clock, "
          f"{args.rounds} rounds, each the best of 3 runs)")
    for row, (kind, _, _) in ROWS.items():
        if args.plant not in ("all", kind):
            continue
        best = {"baseline": float("inf"), "this": float("inf")}
        for _ in range(args.rounds):
            for who, src in (("baseline", args.baseline), ("this", here)):
                env = dict(os.environ, PYTHONPATH=os.path.abspath(src))
                out = subprocess.run([sys.executable, os.path.abspath(__file__), "--clock", args.clock, "--row", row],
                                     env=env, check=True, capture_output=True, text=True).stdout
                best[who] = min(best[who], json.loads(out.strip().splitlines()[-1]))
        b, t = best["baseline"], best["this"]
        print(f"{row:14s} baseline {b:.3f} s ({duration / b:5.1f}x real time), this {t:.3f} s "
              f"({duration / t:5.1f}x real time): {b / t:.2f}x faster")


if __name__ == "__main__":
    main()
