"""Benchmark of the co-simulation: the paper's case at 1 kHz with LBSC every step.

Run: ``python benchmarks/cosim.py`` (``--plant mujoco`` for the MuJoCo rows only, ``--plant own``
for the own plant's; ``--clock cpu`` times with the process's CPU time, steadier than the wall
clock on a shared, loaded machine).

Times the paper's disturbance-rejection case with LBSC (2 s, 1 kHz control, 0.1 ms plant
step, length winches) against real time, the baseline a hardware-in-the-loop set-up must
beat: on the own plant with the compiled loop (the default), on the own plant with the
step-by-step Python loop, and on MuJoCo.  For the Python loops it splits the time between
the controller, the plant and the runner.  Goals: 20x real time on the own plant, 10x on
MuJoCo.
"""

from __future__ import annotations

import argparse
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
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    case = load_case("disturbance_lbsc")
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


if __name__ == "__main__":
    main()
