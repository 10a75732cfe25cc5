"""Benchmark of the MuJoCo plant alone: its calls per control period against MuJoCo's own stepping.

Run: ``python benchmarks/mujoco_plant.py`` (``--clock cpu`` times with the process's CPU
time, steadier than the wall clock on a shared, loaded machine; ``--repeats N`` runs of each
row, the median and the best printed; ``--step 5e-4`` another plant step).  ``--baseline SRC``
(a ``src`` folder of another checkout, e.g. ``git archive main src | tar -x -C /tmp/base``,
then ``/tmp/base/src``) also times the plant row with that code, in fresh processes taking
turns ``--rounds`` times.

The paper's disturbance-rejection case (2 s, 1 kHz control, length winches, the case's
disturbance) is run once as a co-simulation with LBSC on the MuJoCo plant, the commands the
plant received recorded; then the plant's part of each control period is replayed with those
commands (the plant is deterministic: the replay is the co-simulation's trajectory, checked
below), the controller left out.  Rows, each over the whole 2 s:

* **MuJoCo alone**: every MuJoCo step of the run in one ``mujoco.rollout`` call, the commands
  and the disturbance (as generalised forces held over each step) filled in beforehand, no
  Python between steps: what MuJoCo's RK4 costs here, the floor;
* **the plant's MuJoCo calls**: the MuJoCo calls the plant makes each period, their inputs
  filled in beforehand (``mj_forward``, then ``rollout`` or ``mj_step`` with ``nstep``): the
  plant less its Python;
* **per-step Python loop**: what a plain Python plant does each control period: the state's
  copies, ``mj_forward`` for the tensions, the command into ``ctrl``, then for each MuJoCo step
  the disturbance into ``qfrc_applied`` and one ``mj_step`` call (no checks);
* **the plant**: :class:`cdpr.sim.MujocoPlant`'s ``state()``, ``cable_tensions()`` and
  ``advance()`` each period, as the runner calls them (with its checks of the command and of
  the state, the disturbance evaluated ahead, one MuJoCo call for the period's steps).

It prints each row's time, its "x real time" (2 s over the time), the plant against the
per-step loop and against MuJoCo alone, the plant's time per period beyond MuJoCo's
(its Python), and the load average.  Goal (issue 18 item 22): 10x real time for the plant at
the 0.1 ms step; MuJoCo alone bounds what any plant can reach.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import mujoco
import numpy as np
from mujoco.rollout import Rollout

from cdpr.cases import load_case
from cdpr.control import FeedbackLinearizationController
from cdpr.sim import make_plant, simulate

CLOCK = time.perf_counter  # --clock cpu: time.process_time


def recorded_run(step: float):
    """The case, the MuJoCo plant and the commands it received in a co-simulation with LBSC
    (one per control period), and the co-simulation's poses (steps, m)."""
    case = load_case("disturbance_lbsc")
    ctl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd,
                                          tension_method=case.tension_method,
                                          tension_options=case.tension_options, winch_mode=case.winch_mode)
    plant = make_plant("mujoco", case.robot, case.winch_mode, step, case.disturbance)
    commands = []
    advance = plant.advance

    def recording(duration, command):
        commands.append(command)
        return advance(duration, command)

    plant.advance = recording  # type: ignore[method-assign]
    res = simulate(ctl, plant, case.duration, case.control_period, initial_pose=case.initial_pose)
    del plant.advance
    return case, plant, commands, np.asarray(res.pose)


def start(case, plant) -> None:
    plant.reset(case.robot.home() if case.initial_pose is None else case.initial_pose)
    plant.clear_cable_failures()


def plant_row(case, plant, commands):
    """The plant's calls of each period, as the runner makes them: (seconds, poses)."""
    start(case, plant)
    period = case.control_period
    poses = []
    t0 = CLOCK()
    for command in commands:
        poses.append(plant.state().pose)
        plant.cable_tensions()
        plant.advance(period, command)
    return CLOCK() - t0, np.array(poses)


def loop_row(case, plant, commands, forces):
    """The per-step Python loop (see the module): (seconds, poses)."""
    start(case, plant)
    m, d, dof = plant.model, plant.data, case.robot.dof
    k = forces.shape[1]
    poses = []
    t0 = CLOCK()
    for j, command in enumerate(commands):
        pose, _ = d.qpos[:dof].copy(), d.qvel[:dof].copy()
        poses.append(pose)
        mujoco.mj_forward(m, d)
        np.maximum(np.negative(d.actuator_force), 0.0)
        d.ctrl[:] = command.rest_lengths
        w = forces[j]
        for s in range(k):
            d.qfrc_applied[:dof] = w[s]
            mujoco.mj_step(m, d)
    return CLOCK() - t0, np.array(poses)


def alone_row(case, plant, commands, forces):
    """Every MuJoCo step of the run in one rollout call: (seconds, final pose)."""
    start(case, plant)
    m, d, dof = plant.model, plant.data, case.robot.dof
    periods, k = forces.shape[:2]
    control = np.zeros((1, periods * k, m.nu + m.nv))
    control[0, :, :m.nu] = np.repeat(np.array([c.rest_lengths for c in commands]), k, axis=0)
    control[0, :, m.nu:m.nu + dof] = forces.reshape(periods * k, dof)
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state0 = np.empty((1, mujoco.mj_stateSize(m, spec)))
    mujoco.mj_getState(m, d, state0[0], spec)
    control_spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED)
    with Rollout(nthread=0) as rollout:
        t0 = CLOCK()
        rollout.rollout([m], [d], state0, control, control_spec=control_spec, skip_checks=True, nstep=periods * k)
        seconds = CLOCK() - t0
    return seconds, d.qpos[:dof].copy()


def calls_row(case, plant, commands, forces):
    """The MuJoCo calls the plant makes each period, alone (their inputs filled in beforehand):
    ``mj_forward`` (the tensions), then the period's steps in one call (``mj_getState`` and
    ``rollout`` where the disturbance is not zero, else ``mj_step`` with ``nstep``): (seconds,
    final pose)."""
    start(case, plant)
    m, d, dof = plant.model, plant.data, case.robot.dof
    periods, k = forces.shape[:2]
    controls = np.zeros((periods, 1, k, m.nu + m.nv))
    for j, command in enumerate(commands):
        controls[j, 0, :, :m.nu] = command.rest_lengths
    controls[:, 0, :, m.nu:m.nu + dof] = forces
    disturbed = np.any(forces != 0.0, axis=(1, 2)).tolist()
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state0 = np.empty((1, mujoco.mj_stateSize(m, spec)))
    control_spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED)
    models, datas = [m], [d]
    with Rollout(nthread=0) as rollout:
        t0 = CLOCK()
        for j, command in enumerate(commands):
            mujoco.mj_forward(m, d)
            if disturbed[j]:
                mujoco.mj_getState(m, d, state0[0], spec)
                rollout.rollout(models, datas, state0, controls[j], control_spec=control_spec, skip_checks=True,
                                nstep=k)
            else:
                d.qfrc_applied[:] = 0.0
                d.ctrl[:] = command.rest_lengths
                mujoco.mj_step(m, d, nstep=k)
        seconds = CLOCK() - t0
    return seconds, d.qpos[:dof].copy()


def disturbance_forces(case, plant, periods: int) -> np.ndarray:
    """The disturbance at the start of each MuJoCo step (periods, k, m), as the plant evaluates it."""
    k = int(round(case.control_period / plant.step))
    starts = np.add.accumulate(np.r_[0.0, np.full(periods - 1, k * plant.step)])
    times = (starts[:, None] + plant.step * np.arange(k)[None, :]).reshape(-1)
    return np.asarray(case.disturbance.at(times), dtype=float).reshape(periods, k, -1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="wall clock (default) or the process's CPU time (steadier on a shared, loaded machine)")
    ap.add_argument("--repeats", type=int, default=5, help="runs of each row, taking turns (default 5)")
    ap.add_argument("--step", type=float, default=1e-4, help="the plant's MuJoCo step, s (default 1e-4)")
    ap.add_argument("--baseline", metavar="SRC", help="a src folder of other code whose plant row to time against this")
    ap.add_argument("--rounds", type=int, default=3, help="turns each code takes with --baseline (default 3)")
    ap.add_argument("--row", action="store_true", help=argparse.SUPPRESS)  # the plant row's median as JSON
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    if args.baseline:
        compare(args)
        return
    case, plant, commands, cosim_poses = recorded_run(args.step)
    forces = disturbance_forces(case, plant, len(commands))
    if args.row:  # the plant row and its MuJoCo calls, taking turns: their medians
        plant_row(case, plant, commands)  # warm up
        runs = [(plant_row(case, plant, commands)[0], calls_row(case, plant, commands, forces)[0])
                for _ in range(args.repeats)]
        print(json.dumps([statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)]))
        return
    # the replay is the co-simulation, and the per-step loop moves the platform as the plant does
    _, poses = plant_row(case, plant, commands)
    _, loop_poses = loop_row(case, plant, commands, forces)
    final = plant.state().pose
    replay_gap = float(np.abs(poses - cosim_poses[:len(poses)]).max())
    loop_gap = float(np.abs(poses - loop_poses).max())
    alone_gap = float(np.abs(alone_row(case, plant, commands, forces)[1] - final).max())
    calls_gap = float(np.abs(calls_row(case, plant, commands, forces)[1] - final).max())
    if replay_gap != 0.0 or max(loop_gap, alone_gap, calls_gap) > 1e-12:
        raise SystemExit(f"the replay left the co-simulation ({replay_gap:.3g} m) or another row the plant (per-step "
                         f"loop {loop_gap:.3g} m, MuJoCo alone {alone_gap:.3g} m, its calls {calls_gap:.3g} m)")
    rows = {"MuJoCo alone": lambda: alone_row(case, plant, commands, forces)[0],
            "the plant's MuJoCo calls": lambda: calls_row(case, plant, commands, forces)[0],
            "per-step Python loop": lambda: loop_row(case, plant, commands, forces)[0],
            "the plant": lambda: plant_row(case, plant, commands)[0]}
    times: dict[str, list[float]] = {name: [] for name in rows}
    for _ in range(args.repeats):
        for name, row in rows.items():
            times[name].append(row())
    load = os.getloadavg()
    k = forces.shape[1]
    print(f"case {case.name}: {case.duration:g} s, {len(commands)} control periods of "
          f"{case.control_period * 1e3:g} ms, "
          f"{k} MuJoCo RK4 steps of {args.step * 1e3:g} ms each, {case.winch_mode} winches, the case's disturbance; "
          f"{args.clock} clock, {args.repeats} runs of each row taking turns (median, best); "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} CPUs")
    median = {name: statistics.median(ts) for name, ts in times.items()}
    for name, ts in times.items():
        med = median[name]
        print(f"{name:22s} {med:.3f} s (best {min(ts):.3f} s): {case.duration / med:5.1f}x real time, "
              f"{med / len(commands) * 1e6:6.1f} us per control period")
    plant_t, loop_t, alone_t = median["the plant"], median["per-step Python loop"], median["MuJoCo alone"]
    calls_t = median["the plant's MuJoCo calls"]
    factor = case.duration / plant_t
    print(f"the plant: {loop_t / plant_t:.2f}x the per-step Python loop's speed, {plant_t / alone_t:.2f}x MuJoCo "
          f"alone's time; its Python {(plant_t - calls_t) / len(commands) * 1e6:.1f} us per period (beyond its "
          f"MuJoCo calls), those calls {(calls_t - alone_t) / len(commands) * 1e6:.1f} us beyond MuJoCo alone; "
          f"{factor:.1f}x real time (goal 10x: {'met' if factor >= 10 else 'NOT met'}; MuJoCo alone "
          f"{case.duration / alone_t:.1f}x)")


def compare(args) -> None:
    """Time the plant row (and its MuJoCo calls alone) with the code in ``args.baseline`` and
    with this checkout's, in fresh processes taking turns; print each code's best median, the
    ratio and each code's Python per control period (the plant less its MuJoCo calls)."""
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src")
    print(f"baseline {args.baseline} against {os.path.normpath(here)} ({args.clock} clock, {args.rounds} rounds, "
          f"each the median of {args.repeats} runs of the plant row, step {args.step:g} s)")
    best = {"baseline": [float("inf")] * 2, "this": [float("inf")] * 2}
    for _ in range(args.rounds):
        for who, src in (("baseline", args.baseline), ("this", here)):
            env = dict(os.environ, PYTHONPATH=os.path.abspath(src))
            out = subprocess.run([sys.executable, os.path.abspath(__file__), "--clock", args.clock, "--row",
                                  "--repeats", str(args.repeats), "--step", str(args.step)],
                                 env=env, check=True, capture_output=True, text=True).stdout
            medians = json.loads(out.strip().splitlines()[-1])
            best[who] = [min(a, b) for a, b in zip(best[who], medians)]
    (b, b_calls), (t, t_calls) = best["baseline"], best["this"]
    case = load_case("disturbance_lbsc")
    periods = int(round(case.duration / case.control_period))
    load = os.getloadavg()
    print(f"the plant: baseline {b:.3f} s ({case.duration / b:5.1f}x real time), this {t:.3f} s "
          f"({case.duration / t:5.1f}x real time): {b / t:.2f}x faster; its Python per control period (beyond its "
          f"MuJoCo calls): baseline {(b - b_calls) / periods * 1e6:.1f} us, this {(t - t_calls) / periods * 1e6:.1f} "
          f"us; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
