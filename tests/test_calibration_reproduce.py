"""The reproduction's calibration study (cdpr.reproduce.calibration): the plant's anchors off
by millimetres, calibrated from simulated encoder readings at suggested poses, and the
tracking case with the nominal and the calibrated model (shortened runs)."""

from __future__ import annotations

import numpy as np

from cdpr.reproduce.calibration import ANCHOR_ERROR, calibration_section, calibration_study, plot_calibration


def test_calibration_study_measures_the_anchors_and_the_tracking(tmp_path):
    m, runs = calibration_study(duration=1.0)
    assert m["calibration_success"] and m["unidentifiable"] == []
    assert m["anchor_error_before_rms_m"] > ANCHOR_ERROR  # several millimetres off (3 coordinates)
    assert m["anchor_error_after_max_m"] < 0.1 * m["anchor_error_before_max_m"]
    assert m["observability_o1"] > m["observability_o1_random_median"]  # the suggested poses observe better
    nominal, calibrated = m["runs"]["nominal"], m["runs"]["calibrated"]
    assert calibrated["max_error_m"] < 0.5 * nominal["max_error_m"]
    lines: list[str] = []
    calibration_section(lines.append, m)
    text = "\n".join(lines)
    assert f"{1e3 * nominal['max_error_m']:.3g} mm" in text and f"{1e3 * calibrated['max_error_m']:.3g} mm" in text
    assert f"{1e3 * m['anchor_error_after_max_m']:.3g} mm" in text
    from cdpr.plotting import save_png

    save_png(plot_calibration(m, runs, title="test"), tmp_path / "calibration.png")
    assert (tmp_path / "calibration.png").stat().st_size > 10_000
    assert np.all(np.isfinite(runs["after"]))
