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

Then ``lbsc`` near the edge of reach on the zoo's ``cogiro_sag`` (its fibre rope as published
in the zoo; docs/sag.md, "LBSC with sag"): seeded poses home + U(-0.3, 0.3) m, rotations
U(-0.1, 0.1) rad, the gravity load, bound 30 kN/m (about a quarter of the poses cannot meet
it), where the linearisation alone does not always settle and the SLSQP fallback takes over:
the statuses, how many of each are certified (a success: the bound in statics.stiffness and
the wrench; an INFEASIBLE: the wrench, its lambda_min below the bound), and the CPU time per
pose (median, mean, largest) by status.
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
    edge_of_reach(10 if args.quick else 30)


def edge_of_reach(count: int) -> None:
    """The ``lbsc`` sweep near the edge of reach on cogiro_sag (module doc)."""
    robot = cdpr.models.load("cogiro_sag")
    sigma = 3.0e4
    home = robot.home()
    distribute_tensions(robot, home, gravity_term(robot, home), "lbsc", sigma_min=sigma)  # compile
    distribute_tensions(robot, home, gravity_term(robot, home), "lbsc", sigma_min=1e9)
    rng = np.random.default_rng(0)
    rows: dict[str, list[tuple[float, bool, bool]]] = {}
    for _ in range(count):
        x = home.copy()
        x[:3] += rng.uniform(-0.3, 0.3, 3)
        x[3:] += rng.uniform(-0.1, 0.1, 3)
        w = gravity_term(robot, x)
        t0 = time.process_time()
        r = distribute_tensions(robot, x, w, "lbsc", sigma_min=sigma)
        dt = time.process_time() - t0
        certified = False
        fallback = "SLSQP" in r.message
        if r.unstrained_lengths is not None:
            st = statics.cable_statics(robot, x, r.unstrained_lengths, with_stiffness=True)
            lam = float(np.linalg.eigvalsh(0.5 * (st.K + st.K.T))[0])
            met = np.linalg.norm(st.wrench - w) < 1e-7 * max(1.0, float(np.linalg.norm(w)))
            certified = bool(met and (lam >= sigma * (1 - 1e-6) if r.success else lam < sigma))
        rows.setdefault(r.status.name, []).append((dt, certified, fallback))
    print(f"\ncogiro_sag lbsc near the edge of reach: {count} poses, sigma_min {sigma:g} N/m (CPU time per pose)")
    print(f"{'status':12s} {'poses':>5s} {'certified':>9s} {'by SLSQP':>8s} {'median':>9s} {'mean':>9s} "
          f"{'largest':>9s}")
    for name, got in rows.items():
        ts = [g[0] for g in got]
        print(f"{name:12s} {len(got):5d} {sum(g[1] for g in got):9d} {sum(g[2] for g in got):8d} "
              f"{1e3 * statistics.median(ts):7.0f}ms {1e3 * statistics.fmean(ts):7.0f}ms {1e3 * max(ts):7.0f}ms")


if __name__ == "__main__":
    main()
