"""Benchmark of encoder sensing (docs/sensing.md): what the estimator costs per control period.

Run: ``python benchmarks/sensing.py`` (``--quick`` for a short run).

1. The estimator step alone (:func:`cdpr.control._estimation_kernels.estimate_step`: forward
   kinematics from the counts, warm-started from the last estimate, and the twist filter),
   called from a compiled loop over 2 s at 1 kHz of counts along a 5 cm circle at 0.1 m/s
   (quantised to 6.1 um), for the paper's robot (4 cables) and IPAnema 2 (8 cables), with
   the iterations per call; against ``scipy.optimize.least_squares`` on the same lengths
   from the same guesses (``cdpr.forward_kinematics(..., method="least-squares")``), timed
   on a sample in the same run.
2. The paper's tracking case with LBSC, 2 s at 1 kHz in the compiled closed loop, with the
   true pose (``tracking_lbsc``) and with encoders (``tracking_lbsc_encoders``): the
   difference per step is what the estimator costs inside the loop.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

import cdpr
from cdpr.cases import load_case, run_case
from cdpr.control._estimation_kernels import estimate_step
from cdpr.control.estimation import EncoderEstimator
from cdpr.sensing import EncoderSensing
from cdpr.sim.sensors import EncoderSensor


@njit(cache=True)
def _estimate_all(model, params, state, counts):
    """estimate_step over the rows of counts (k, n); returns the codes' sum."""
    bad = 0
    for k in range(counts.shape[0]):
        code, _ = estimate_step(model, params, state, counts[k], False, state.pose)
        bad += code
    return bad


def circle(robot, steps, period):
    """Poses (steps, m) on a 5 cm circle at 0.1 m/s about the home pose."""
    t = period * np.arange(steps)
    x = np.tile(robot.home(), (steps, 1))
    w = 0.1 / 0.05
    x[:, 0] += 0.05 * (np.cos(w * t) - 1.0)
    x[:, 1] += 0.05 * np.sin(w * t)
    return x


def estimator_bench(name, steps, repeat, sample):
    robot = cdpr.models.load(name)
    T = 1e-3
    sensing = EncoderSensing(6.1359e-6)
    sensor = EncoderSensor(robot, sensing, T)
    poses = circle(robot, steps, T)
    counts = np.ascontiguousarray([sensor.counts(x, k) for k, x in enumerate(poses)])
    est = EncoderEstimator(robot, sensing, T)
    _estimate_all(est.model, est.params, est.state, counts[:2])  # compile
    best = np.inf
    for _ in range(repeat):
        est.reset()
        t0 = time.perf_counter()
        bad = _estimate_all(est.model, est.params, est.state, counts)
        best = min(best, (time.perf_counter() - t0) / steps)
    its = est.iterations / steps
    err = np.abs(est.state.pose - poses[-1])[:2].max()
    # the baseline: scipy's least_squares on the same lengths, from the previous true pose
    L = est.params.home_lengths[None, :] + counts * sensing.length_resolution
    idx = np.linspace(1, steps - 1, sample).astype(int)
    t0 = time.perf_counter()
    for k in idx:
        cdpr.forward_kinematics(robot, L[k], guess=poses[k - 1], method="least-squares")
    base = (time.perf_counter() - t0) / sample
    print(f"{name:14s} {robot.n_cables} cables: estimate_step {best * 1e6:7.2f} us/call ({its:.2f} iterations, "
          f"{bad} failed codes, final error {err:.2e} m); least_squares {base * 1e6:8.1f} us/call; "
          f"ratio {base / best:6.0f}")


def loop_bench(repeat):
    cases = [load_case("tracking_lbsc"), load_case("tracking_lbsc_encoders")]
    for c in cases:
        run_case(c, duration=0.01)  # compile
    times = {c.name: np.inf for c in cases}
    for _ in range(repeat):
        for c in cases:
            t0 = time.perf_counter()
            res = run_case(c)
            times[c.name] = min(times[c.name], time.perf_counter() - t0)
            assert res.completed
    steps = len(res.time)
    a, b = times["tracking_lbsc"], times["tracking_lbsc_encoders"]
    print(f"tracking_lbsc, 2 s at 1 kHz, compiled loop: pose {a:.3f} s, encoders {b:.3f} s: the estimator costs "
          f"{(b - a) / steps * 1e6:.1f} us per control period in the loop")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    steps, repeat, sample = (500, 2, 20) if args.quick else (2000, 5, 100)
    for name in ("paper_planar", "ipanema2"):
        estimator_bench(name, steps, repeat, sample)
    loop_bench(1 if args.quick else 5)


if __name__ == "__main__":
    main()
