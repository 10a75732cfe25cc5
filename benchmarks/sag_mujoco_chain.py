"""Benchmark of the MuJoCo plant with sagging cables (docs/sag.md, "The MuJoCo plant with
sagging cables"): ``MujocoChainPlant.advance`` holding the zoo's ``cogiro_steel`` and
``cogiro_sag`` at home (length winches, the ``qp`` lengths, 0.5 ms plant step, 10 ms control
period) against the own plant on the same robot and commands, in the same run: wall time per
simulated second (its inverse is the speed in times real time).

Run: ``python benchmarks/sag_mujoco_chain.py`` (``--seconds S`` simulated per plant, default 1;
``--segments N``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cdpr
from cdpr.control import Command
from cdpr.dynamics import gravity_term
from cdpr.sim.mujoco_chain import DEFAULT_SEGMENTS, MujocoChainPlant
from cdpr.sim.plant import OwnPlant


def per_simulated_second(plant, command: Command, seconds: float, period: float = 0.01) -> float:
    """Wall seconds per simulated second of ``plant`` holding ``command``."""
    steps = max(1, int(round(seconds / period)))
    start = time.perf_counter()
    for _ in range(steps):
        plant.advance(period, command)
    return (time.perf_counter() - start) / (steps * period)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--segments", type=int, default=DEFAULT_SEGMENTS)
    args = parser.parse_args()
    for name in ("cogiro_steel", "cogiro_sag"):
        robot = cdpr.models.load(name)
        x = robot.home()
        res = cdpr.distribute_tensions(robot, x, gravity_term(robot, x), method="qp")
        command = Command(res.tensions, res.unstrained_lengths, "length")
        chain = MujocoChainPlant(robot, "length", 5e-4, segments=args.segments)
        own = OwnPlant(robot, "length", 5e-4)
        own.reset(x)
        t_chain = per_simulated_second(chain, command, args.seconds)
        t_own = per_simulated_second(own, command, args.seconds)
        drift = float(np.abs(chain.state().pose - x).max())
        print(f"{name}: chain plant ({args.segments} segments, {chain.model.nv} dof, {chain.substeps} MuJoCo steps "
              f"per plant step) {t_chain:.3f} s per simulated s ({1 / t_chain:.2f} x real time); own plant "
              f"{t_own:.3f} s ({t_chain / t_own:.0f} x faster); chain drift {drift:.2e} m")


if __name__ == "__main__":
    main()
