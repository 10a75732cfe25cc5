"""Sweeps over perturbed plants (issue 21): in process, in worker processes and on a Dask
LocalCluster of two worker processes, bit for bit the same for the same seed."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import cdpr
from cdpr import sweep
from cdpr.cases import case_from_dict, load_case

PERTURB = {"anchors": 0.005, "stiffness": 0.1, "mass": 0.1}


@pytest.fixture(scope="module")
def case():
    return load_case("disturbance_lbsc")


@pytest.fixture(scope="module")
def local(case):
    return sweep.run(case, 3, 11, perturb=PERTURB, duration=0.3)


def same_rows(a, b):
    assert [r["sample"] for r in a.rows] == [r["sample"] for r in b.rows]
    for x, y in zip(a.rows, b.rows):
        for k in sweep.METRICS:
            assert (x[k] == y[k]) or (np.isnan(x[k]) and np.isnan(y[k])), (k, x[k], y[k])


def test_the_plants_differ_and_the_table_says_how_they_did(case, local):
    assert len(local.rows) == 3 and local.scheduler == "in process" and local.bound == 50.0
    lam = local.column("plant_min_stiffness_eig")
    assert np.all(np.isfinite(lam)) and len(set(lam.tolist())) == 3  # three different plants
    assert all(r["completed"] for r in local.rows)
    again = sweep.run(case, 3, 11, perturb=PERTURB, duration=0.3)
    same_rows(local, again)
    other = sweep.run(case, 1, 12, perturb=PERTURB, duration=0.3)
    assert other.rows[0]["plant_min_stiffness_eig"] != local.rows[0]["plant_min_stiffness_eig"]
    unperturbed = sweep.run(case, 1, 11, perturb={}, duration=0.3)
    plain = cdpr.cases.run_case(case, duration=0.3)
    assert unperturbed.rows[0]["min_stiffness_eig"] == pytest.approx(float(np.nanmin(plain.lam_min)), abs=1e-12)


def test_worker_processes_give_the_same_table(case, local):
    same_rows(local, sweep.run(case, 3, 11, perturb=PERTURB, duration=0.3, jobs=2))


def test_a_local_cluster_gives_the_same_table(case, local):
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, worker_dashboard_address=None, silence_logs=40)
    client = distributed.Client(cluster, timeout=60)
    try:
        seen = []
        remote = sweep.run(case, 3, 11, perturb=PERTURB, duration=0.3, client=client, timeout=240,
                           progress=lambda d, t: seen.append((d, t)))
    finally:
        client.close(timeout=30)
        cluster.close(timeout=30)
    same_rows(local, remote)
    assert remote.scheduler.startswith("tcp://127.0.0.1") and seen[-1] == (3, 3)


def test_summary_and_files(local, tmp_path):
    s = local.summary()
    assert s["runs"] == 3 and s["completed"] == 3
    v = local.column("max_error_m")
    assert s["max_error_m"]["q50"] == pytest.approx(float(np.median(v)))
    written = local.save(tmp_path / "sw")
    assert sorted(p.name for p in written) == ["sweep.csv", "sweep.json", "sweep.png"]
    meta = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert meta["seed"] == 11 and meta["perturbation"] == PERTURB
    rows = (tmp_path / "sw" / "sweep.csv").read_text().splitlines()
    assert len(rows) == 4 and rows[0].startswith("sample,max_error_m")


def test_the_case_file_gives_the_perturbation(tmp_path):
    data = yaml.safe_load(cdpr.cases.case_path("disturbance_lbsc").read_text())
    data["plant"]["perturb"] = {"anchors": 0.002, "mass": 0.05}
    case = case_from_dict(data, "c.yaml", base=cdpr.cases.case_path("disturbance_lbsc").parent)
    assert case.plant_perturb == {"anchors": 0.002, "mass": 0.05}
    res = sweep.run(case, 1, 0, duration=0.1)
    assert res.perturbation == {"anchors": 0.002, "mass": 0.05}
    data["plant"]["perturb"] = {"anchor": 0.002}
    with pytest.raises(ValueError, match=r"c.yaml: field 'plant.perturb.anchor': expected no such perturbation"):
        case_from_dict(data, "c.yaml", base=cdpr.cases.case_path("disturbance_lbsc").parent)


@pytest.mark.parametrize("kwargs,match", [
    ({"samples": 0}, "samples: expected an integer from 1"),
    ({"samples": 2, "seed": -1}, "seed: expected an integer >= 0"),
    ({"samples": 2, "jobs": 0}, "jobs: expected a positive integer"),
    ({"samples": 2, "perturb": {"anchors": -1}}, r"field 'perturb.anchors'"),
])
def test_bad_arguments(case, kwargs, match):
    args = {"seed": 0, "perturb": PERTURB, **kwargs}
    with pytest.raises(ValueError, match=match):
        sweep.run(case, args.pop("samples"), args.pop("seed"), **args)


def test_a_case_without_a_perturbation_needs_one(case):
    with pytest.raises(ValueError, match="gives no plant.perturb"):
        sweep.run(case, 1, 0)


def test_cli(tmp_path):
    from click.testing import CliRunner

    from cdpr.cli import main

    data = yaml.safe_load(cdpr.cases.case_path("disturbance_lbsc").read_text())
    data["robot"] = "paper_planar"
    data["plant"]["perturb"] = {"anchors": 0.003}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data))
    res = CliRunner().invoke(main, ["sweep", str(path), "--samples", "2", "--duration", "0.1", "--quiet",
                                    "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    assert "2 of 2 runs completed" in res.output
    assert (tmp_path / "o" / "sweep.png").exists()
    bad = CliRunner().invoke(main, ["sweep", "disturbance_lbsc", "--samples", "2", "--out", str(tmp_path / "p")])
    assert bad.exit_code == 2 and "gives no plant.perturb" in bad.output and "Traceback" not in bad.output
