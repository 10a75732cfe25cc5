"""The whole reproduction at reduced duration; the claims are checked from the files written."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import cdpr
from cdpr.reproduce import PAPER_CASES, reproduce_paper


@pytest.fixture(scope="module")
def outdir(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    reproduce_paper(out, duration=1.7, sweep_bounds=[0.0, 50.0], progress=False)
    return out


def test_every_promised_file_is_written(outdir):
    names = {p.name for p in outdir.iterdir()}
    for f in ["fig6.png", "fig7.png", "fig8.png", "fig9.png", "metrics.json", "robot.yaml", "report.md",
              "sweep.png", "sweep.json"] + [f"{c}.csv" for c in PAPER_CASES]:
        assert f in names, f
    assert not [n for n in names if n.endswith(".tmp") or n.startswith(".")]
    for f in ["fig6.png", "fig9.png", "sweep.png"]:
        assert (outdir / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert cdpr.load_robot(outdir / "robot.yaml").n_cables == 4


def read_csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_csv_columns_and_metrics_agree(outdir):
    metrics = json.loads((outdir / "metrics.json").read_text())
    for case in PAPER_CASES:
        header, data = read_csv(outdir / f"{case}.csv")
        assert header[:11] == ["t", "x", "y", "phi", "x_ref", "y_ref", "phi_ref", "t1", "t2", "t3", "t4"]
        col = {h: i for i, h in enumerate(header)}
        t = data[:, col["t"]]
        err = np.hypot(data[:, col["x_ref"]] - data[:, col["x"]], data[:, col["y_ref"]] - data[:, col["y"]])
        w = (t >= 0.5) & (t <= 1.7)
        m = metrics["cases"][case]
        assert m["max_error_m"] == pytest.approx(err[w].max(), rel=1e-9)
        assert m["final_error_m"] == pytest.approx(err[-1], rel=1e-9)
        tens = data[:, [col[f"t{i}"] for i in range(1, 5)]]
        assert m["min_tension_n"] == pytest.approx(tens.min())
        assert m["max_tension_n"] == pytest.approx(tens.max())
        assert m["min_stiffness_eig"] == pytest.approx(data[:, col["lam_min"]].min())
        for key in ["max_error_m", "final_error_m", "min_tension_n", "max_tension_n", "min_stiffness_eig",
                    "solver_failures", "paper"]:
            assert key in m


def test_paper_claims(outdir):
    c = json.loads((outdir / "metrics.json").read_text())["cases"]
    for case in PAPER_CASES:
        assert c[case]["min_tension_n"] > 0  # tensions always positive
        assert c[case]["solver_failures"] == 0
    for case in ["tracking_lbsc", "disturbance_lbsc"]:
        assert c[case]["min_stiffness_eig"] >= 50.0 - 1e-6  # the bound holds all along
    assert c["tracking"]["min_stiffness_eig"] < 50.0  # ... and would not without LBSC
    assert c["tracking_lbsc"]["mean_tension_n"] > 5 * c["tracking"]["mean_tension_n"]
    assert c["disturbance_lbsc"]["max_error_m"] < 0.75 * c["disturbance"]["max_error_m"]
    assert c["disturbance"]["paper"]["max_error_m"] == 6e-3
    assert c["disturbance_lbsc"]["paper"]["max_error_m"] == 2.3e-3


def test_force_winches_make_lbsc_irrelevant(outdir):
    f = json.loads((outdir / "metrics.json").read_text())["force_mode"]
    a, b = f["disturbance"]["max_error_m"], f["disturbance_lbsc"]["max_error_m"]
    assert abs(a - b) < 0.02 * a


def test_report_and_sweep(outdir):
    text = (outdir / "report.md").read_text()
    for phrase in ["| disturbance | peak position error", "6e-3", "2.3e-3", "## Choices", "plate", "sweep"]:
        assert phrase in text
    sweep = json.loads((outdir / "sweep.json").read_text())
    assert sweep["bounds"] == [0.0, 50.0]
    assert sweep["length"]["max_error_m"][1] < sweep["length"]["max_error_m"][0]
    assert sweep["length"]["mean_tension_n"][1] > sweep["length"]["mean_tension_n"][0]
