"""Benchmark: the sag-aware tension distribution per pose against the straight one, same run.

Run: ``python benchmarks/sag_tensions.py`` (``--quick`` for fewer poses and repetitions,
``--clock cpu`` to time with the process's CPU time, steadier on a shared machine).

Robots: CASPR's planar point robot in a vertical plane (3 cables, 2T, degree of redundancy
1; the paper's planar robot lies in a horizontal plane, without gravity, so its cables would
not sag) and CoGiRo (8 cables, 3R3T, degree 2) from the zoo, each given cables of mass
(chosen, not published data: 0.05 kg/m and EA 2e4 N on the planar robot; 0.1 kg/m and EA 1e5
N on CoGiRo's ~9.5 m cables; the planar robot's minimum tension raised from 1 mN to 5 N, so
that its lower cables are not held at the least tension their weight allows) for the
sagging run, and the same robot without cable mass for
the straight run.  Poses along a
small trajectory around home, wrench the platform's weight.  Each timing is the median per
call from the pose and the wrench to the tensions (``lp``, ``qp``, ``lbsc`` with the bound
half-way between the smallest eigenvalue of the sag stiffness at the sag lp tensions of the
first pose and the largest the sag LBSC reaches there, for both runs); the ratio sag / straight is
printed, with the median number of linearisations and how many poses each run certified.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

import cdpr
from cdpr import statics
from cdpr.dynamics import gravity_term
from cdpr.tensions import distribute_tensions

CLOCK = time.perf_counter

#: robot -> (mass per length kg/m, EA N, minimum tension N or None for the robot's): chosen cable data
CABLES = {"caspr_example_point_xz": (0.05, 2e4, 5.0), "cogiro": (0.1, 1e5, None)}


def trajectory(robot: cdpr.CableRobot, count: int) -> list[np.ndarray]:
    home = robot.home()
    out = []
    for s in np.linspace(0.0, 1.0, count):
        x = home.copy()
        x[: robot.motion.dim] += 0.05 * np.sin(2 * np.pi * s + np.arange(robot.motion.dim))
        out.append(x)
    return out


def median_time(fn, items, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        for it in items:
            t0 = CLOCK()
            fn(it)
            times.append(CLOCK() - t0)
    return statistics.median(times)


def main() -> None:
    global CLOCK
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    args = ap.parse_args()
    if args.clock == "cpu":
        CLOCK = time.process_time
    count, repeat = (6, 1) if args.quick else (20, 3)
    for name, (mu, ea, tmin) in CABLES.items():
        straight = cdpr.models.load(name)
        n = straight.n_cables
        if tmin is not None:
            straight = dataclasses.replace(straight, tension_min=np.full(n, tmin))
        sag = dataclasses.replace(straight, name=name + "-sag", cable_mass_per_length=np.full(n, mu),
                                  cable_ea=np.full(n, ea))
        items = [(x, gravity_term(straight, x)) for x in trajectory(straight, count)]
        lp0 = distribute_tensions(sag, items[0][0], items[0][1], "lp")
        K = statics.stiffness(sag, items[0][0], lp0.unstrained_lengths)
        lam_lp = float(np.linalg.eigvalsh(0.5 * (K + K.T))[0])
        lam_max = distribute_tensions(sag, items[0][0], items[0][1], "lbsc", sigma_min=1e12).min_eigenvalue
        sigma = lam_lp + 0.5 * (lam_max - lam_lp)
        weight = float(np.median(sag.cable_weights * sag.cable_lengths(items[0][0]) / lp0.tensions))
        print(f"\n{name}: {n} cables, degree of redundancy {straight.redundancy}; cable weight / tension "
              f"{100 * weight:.1f} % (median at the first pose); lbsc sigma_min {sigma:.4g}")
        print(f"{'method':8s} {'straight':>12s} {'sag':>12s} {'ratio':>7s} {'linearisations':>15s} {'certified':>10s}")
        for method, opts in (("lp", {}), ("qp", {}), ("lbsc", {"sigma_min": sigma})):
            for robot, x, w in ((straight, *items[0]), (sag, *items[0])):  # compile outside the timing
                distribute_tensions(robot, x, w, method, **opts)
            t_s = median_time(lambda it: distribute_tensions(straight, it[0], it[1], method, **opts), items, repeat)
            t_g = median_time(lambda it: distribute_tensions(sag, it[0], it[1], method, **opts), items, repeat)
            results = [distribute_tensions(sag, x, w, method, **opts) for x, w in items]
            ok = 0
            for (x, w), r in zip(items, results):
                if r.success:  # the claim checked on the exact sag statics
                    err = np.linalg.norm(statics.wrench(sag, x, r.unstrained_lengths) - w)
                    ok += int(err < 1e-7 * max(1.0, float(np.linalg.norm(w))))
            its = statistics.median(r.iterations for r in results)
            print(f"{method:8s} {1e3 * t_s:10.3f}ms {1e3 * t_g:10.3f}ms {t_g / t_s:7.1f} {its:15.1f} "
                  f"{ok:4d}/{len(items):d}")


if __name__ == "__main__":
    main()
