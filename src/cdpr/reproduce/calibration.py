"""Beyond the paper: calibrating IPAnema 2's anchors, and what it buys the tracking (issue 24).

The plant is IPAnema 2 with its exit pulleys (``ipanema2_pulleys``) whose anchors are off the
nominal ones by :data:`ANCHOR_ERROR` m (standard deviation per coordinate, seeded); the
controller's model is the nominal robot.  A campaign at :data:`POSES` poses chosen by
:func:`cdpr.calibration.suggest_poses` among wrench-feasible candidates records the plant's
encoder readings (exact lengths over the pulleys, unknown offsets of about 1 cm, 20 um noise,
quantised to 10 um counts) and the poses as a laser tracker would measure them (0.1 mm):
:func:`cdpr.calibration.calibrate` identifies the anchors and the offsets.  Then the case
:data:`CASE` (the pulley model tracking half a circle with LBSC, own plant, length winches)
runs twice on the perturbed plant: with the nominal and with the calibrated model.
:func:`calibration_study` measures it, :func:`plot_calibration` draws ``calibration.png``
and :func:`calibration_section` states the numbers.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Mapping

import numpy as np

__all__ = ["CASE", "ANCHOR_ERROR", "POSES", "SEED", "calibration_study", "plot_calibration", "calibration_section"]

#: the tracking case (controller: the pulley model) run with the nominal and the calibrated model
CASE = "pulleys_spatial_pulleys"
#: m, the standard deviation of the plant's anchor errors per coordinate
ANCHOR_ERROR = 0.005
#: poses of the campaign
POSES = 30
#: the seed of the plant's errors, the offsets and the noise
SEED = 24
#: m, the readings' noise and their quantisation (the length per encoder count)
LENGTH_STD, LENGTH_RESOLUTION = 2e-5, 1e-5
#: m (and rad), the external pose measurement's standard deviation (a laser tracker)
POSE_STD = 1e-4


def calibration_study(duration: float | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run the study: ``(metrics, runs)``.  ``metrics``: the plant's anchor errors before and
    after (largest and RMS, m), the estimates' largest standard deviation, the offsets' errors,
    the campaign (poses, O1 of the suggested against random poses), the calibration's
    iterations and residual; per model (``nominal``, ``calibrated``) the tracking run's
    :func:`~.metrics.case_metrics`.  ``runs``: what :func:`plot_calibration` draws.
    ``duration`` shortens the runs (s; the case's otherwise)."""
    from .._metrics import measured_window
    from ..calibration import calibrate, candidate_poses, observability, simulate_measurements, suggest_poses
    from ..cases import load_case, run_case
    from .metrics import case_metrics

    case = load_case(CASE)
    nominal = case.robot
    rng = np.random.default_rng(SEED)
    n = nominal.n_cables
    plant = dataclasses.replace(nominal, name=nominal.name + "-anchors-off",
                                anchors=nominal.anchors + rng.normal(0.0, ANCHOR_ERROR, (n, 3)))
    names = ["anchors", "offsets"]
    candidates = candidate_poses(nominal, 150, seed=SEED, max_rotation=0.2)
    poses = suggest_poses(nominal, names, POSES, candidates=candidates, poses_known=True)
    o1 = observability(nominal, names, poses, poses_known=True)
    o1_random = float(np.median([observability(nominal, names, candidates[rng.choice(len(candidates), POSES, False)],
                                               poses_known=True) for _ in range(10)]))
    offsets = rng.normal(0.0, 0.01, n)
    meas = simulate_measurements(plant, poses, offsets=offsets, length_std=LENGTH_STD,
                                 length_resolution=LENGTH_RESOLUTION, pose_std=POSE_STD, seed=SEED)
    # the readings' error: the noise and the quantisation's uniform error (resolution / sqrt 12)
    length_std = float(np.hypot(LENGTH_STD, LENGTH_RESOLUTION / np.sqrt(12.0)))
    res = calibrate(nominal, meas, names, length_std=length_std)
    calibrated = dataclasses.replace(res.robot, name=nominal.name + "-calibrated")
    before = np.linalg.norm(nominal.anchors - plant.anchors, axis=1)
    after = np.linalg.norm(calibrated.anchors - plant.anchors, axis=1)
    metrics: dict[str, Any] = {
        "case": CASE, "seed": SEED, "anchor_error_std_m": ANCHOR_ERROR, "poses": POSES,
        "length_std_m": LENGTH_STD, "length_resolution_m": LENGTH_RESOLUTION, "pose_std": POSE_STD,
        "observability_o1": o1, "observability_o1_random_median": o1_random,
        "anchor_error_before_max_m": float(before.max()),
        "anchor_error_before_rms_m": float(np.sqrt(np.mean(before ** 2))),
        "anchor_error_after_max_m": float(after.max()), "anchor_error_after_rms_m": float(np.sqrt(np.mean(after ** 2))),
        "anchor_std_max_m": float(np.nanmax(res.std["anchors"])),
        # the errors in units of their reported standard deviations: about 1 where the std are right
        "anchor_error_rms_in_std": float(np.sqrt(np.mean(((calibrated.anchors - plant.anchors)
                                                          / res.std["anchors"]) ** 2))),
        "anchor_error_max_in_std": float(np.max(np.abs(calibrated.anchors - plant.anchors) / res.std["anchors"])),
        "offset_error_max_m": float(np.max(np.abs(res.offsets - offsets))),
        "calibration_success": res.success, "calibration_message": res.message,
        "calibration_iterations": res.iterations, "unidentifiable": list(res.unidentifiable),
        "rms_residual_m": float(np.sqrt(np.mean(res.residuals ** 2))), "runs": {},
    }
    runs: dict[str, Any] = {"before": before, "after": after, "std": res.std["anchors"], "residuals": res.residuals}
    for label, model in (("nominal", nominal), ("calibrated", calibrated)):
        c = dataclasses.replace(case, robot=model, plant_robot=plant, plant_robot_spec=None)
        sim = run_case(c, duration=duration)
        m = case_metrics(sim, c.metrics_window)
        metrics["runs"][label] = {k: m[k] for k in ("max_error_m", "rms_error_m", "final_error_m") if k in m}
        metrics["runs"][label]["full_window"] = bool(measured_window(sim, c.metrics_window)[3])
        metrics["runs"][label]["window_s"] = [float(v) for v in c.metrics_window]
        runs[label] = sim
    return metrics, runs


def plot_calibration(metrics: Mapping[str, Any], runs: Mapping[str, Any], title: str = "") -> Any:
    """``calibration.png``: the anchor errors before and after with the reported standard
    deviations (mm, per cable); the position error of the tracking run with the nominal and
    with the calibrated model (mm, log axis) against time."""
    from ..plotting import plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    before, after, std = runs["before"], runs["after"], runs["std"]
    idx = np.arange(1, before.size + 1)
    ax1.bar(idx - 0.2, 1e3 * before, 0.4, label="nominal model")
    ax1.bar(idx + 0.2, 1e3 * after, 0.4, label="calibrated")
    ax1.errorbar(idx + 0.2, 1e3 * after, yerr=1e3 * np.linalg.norm(std, axis=1), fmt="none", ecolor="k", lw=0.8,
                 capsize=2, label="|std| of the estimate")
    ax1.set_yscale("log")
    ax1.set_xlabel("cable")
    ax1.set_ylabel("anchor error |a - a_plant| (mm)")
    ax1.set_title(f"anchors from {metrics['poses']} suggested poses (O1 {metrics['observability_o1']:.3g}, "
                  f"random {metrics['observability_o1_random_median']:.3g})", fontsize=9)
    ax1.legend(fontsize=7)
    for label in ("nominal", "calibrated"):
        sim = runs[label]
        err = np.linalg.norm(sim.pose[:, :3] - sim.reference[:, :3], axis=1)
        ax2.semilogy(sim.time, 1e3 * np.maximum(err, 1e-6), lw=1.0,
                     label=f"{label} model: peak {1e3 * metrics['runs'][label]['max_error_m']:.3g} mm")
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("position error (mm)")
    ax2.set_title(f"tracking on the plant ({metrics['case']})", fontsize=9)
    ax2.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def calibration_section(a: Callable[[str], None], m: Mapping[str, Any]) -> None:
    """The report's section, every number from ``m`` (:func:`calibration_study`'s metrics)."""
    mm = 1e3
    a("## Beyond the paper: calibrating the anchors\n")
    a(f"The plant is IPAnema 2 with its exit pulleys whose anchors are off the nominal ones by "
      f"{mm * m['anchor_error_std_m']:g} mm per coordinate (standard deviation; seed {m['seed']}). A campaign at "
      f"{m['poses']} poses chosen by `cdpr.calibration.suggest_poses` (observability index O1 "
      f"{m['observability_o1']:.3g}, against {m['observability_o1_random_median']:.3g} for random candidate poses, "
      f"median of 10) records the plant's encoder readings (noise {1e6 * m['length_std_m']:g} um, counts of "
      f"{1e6 * m['length_resolution_m']:g} um, unknown offsets of about 1 cm) and the poses as a laser tracker would "
      f"({mm * m['pose_std']:g} mm); `cdpr.calibration.calibrate` identifies the anchors and the offsets "
      f"({m['calibration_iterations']} iterations, {m['calibration_message']}; RMS residual "
      f"{1e6 * m['rms_residual_m']:.3g} um). Figure: `calibration.png`; data: `metrics.json` (`calibration`).\n")
    a("| | nominal model | calibrated |")
    a("|---|---|---|")
    a(f"| anchor error, largest | {mm * m['anchor_error_before_max_m']:.3g} mm | "
      f"{mm * m['anchor_error_after_max_m']:.3g} mm (largest std {mm * m['anchor_std_max_m']:.2g} mm) |")
    a(f"| anchor error, RMS | {mm * m['anchor_error_before_rms_m']:.3g} mm | "
      f"{mm * m['anchor_error_after_rms_m']:.3g} mm |")
    nom, cal = m["runs"]["nominal"], m["runs"]["calibrated"]
    window = nom.get("window_s", [0.0, 0.0])
    short = "" if nom.get("full_window", True) else " (shortened runs: the window is not reached)"
    a(f"| tracking `{m['case']}`: peak position error, {window[0]:g}-{window[1]:g} s{short} | "
      f"{mm * nom['max_error_m']:.3g} mm | {mm * cal['max_error_m']:.3g} mm |")
    if "rms_error_m" in nom and "rms_error_m" in cal:
        a(f"| tracking: RMS position error | {mm * nom['rms_error_m']:.3g} mm | {mm * cal['rms_error_m']:.3g} mm |")
    a("")
    within = (f"the anchors' errors in units of their reported standard deviations have RMS "
              f"{m['anchor_error_rms_in_std']:.2g} (about 1 where the deviations are right) and largest "
              f"{m['anchor_error_max_in_std']:.2g}")
    a(f"The offsets are recovered to {1e6 * m['offset_error_max_m']:.3g} um; {within}. "
      + ("Everything asked for is identifiable: the measured poses fix the frame."
         if not m["unidentifiable"] else "Not identifiable: " + "; ".join(m["unidentifiable"]) + ".") + "\n")
