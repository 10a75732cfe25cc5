"""The Dask path against the in-process path, on a LocalCluster of two worker processes."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr
from cdpr import workspace as ws

distributed = pytest.importorskip("distributed")
pytest.importorskip("zarr")


@pytest.fixture(scope="module")
def client():
    """Two worker processes on loopback; closed (and the processes stopped) after the module."""
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, worker_dashboard_address=None, silence_logs=40)
    c = distributed.Client(cluster, timeout=60)
    try:
        yield c
    finally:
        c.close(timeout=30)
        cluster.close(timeout=30)


CONDS = ["wrench-closure", "wrench-feasible", "interference-free", "stiffness-feasible:50"]
METS = ["capacity-margin", "condition-number", "max-min-eigenvalue", "lbsc-cost"]


def _same(a, b):
    for n in a.masks:
        np.testing.assert_array_equal(np.asarray(b.masks[n][:]), a.masks[n])  # bit for bit
    for n in a.metrics:
        np.testing.assert_allclose(np.asarray(b.metrics[n][:]), a.metrics[n], rtol=1e-12, atol=0, equal_nan=True)


def test_cluster_matches_in_process(client, tmp_path):
    robot = cdpr.models.load("paper_planar")
    grid = ws.Grid([0.0, 0.0], [1.0, 1.0], 0.02, orientation=[0.0, 0.05])
    local = ws.evaluate(robot, grid, CONDS, METS)
    assert 0 < local.count("stiffness-feasible") < len(grid)
    seen = []
    remote = ws.evaluate(robot, grid, CONDS, METS, client=client, chunk_size=400, timeout=240,
                         progress=lambda d, t: seen.append((d, t)))
    _same(local, remote)
    assert seen[-1] == (len(grid), len(grid))
    stored = ws.evaluate(robot, grid, CONDS, METS, client=client, chunk_size=400, out=tmp_path / "g.zarr",
                         timeout=240)
    _same(local, stored)
    back = ws.load(tmp_path / "g.zarr")
    assert back.count("wrench-closure") == local.count("wrench-closure")
    assert [p.name for p in tmp_path.iterdir()] == ["g.zarr"]


def test_cluster_spatial_poses(client):
    robot = cdpr.models.load("ipanema2")
    rng = np.random.default_rng(3)
    X = np.c_[rng.uniform(-3, 3, (600, 2)), rng.uniform(1.5, 4.5, 600), rng.uniform(-0.2, 0.2, (600, 3))]
    conds = ["wrench-closure", "wrench-feasible", ws.InterferenceFree(min_distance=0.05)]
    local = ws.evaluate(robot, X, conds, ["capacity-margin", "condition-number"])
    remote = ws.evaluate(robot, X, conds, ["capacity-margin", "condition-number"], client=client, chunk_size=150,
                         timeout=240)
    _same(local, remote)


def test_cluster_solver_fallback(client):
    """A robot beyond the enumeration limit (3R3T, 50 cables): the LP fallback runs on the
    workers and gives the in-process masks bit for bit."""
    from test_workspace import make_robot, spread_poses

    robot = make_robot("3R3T", 50)
    X = spread_poses(np.random.default_rng(5), robot, 24, reach=1.6)
    conds = ["wrench-closure", "wrench-feasible"]
    local = ws.evaluate(robot, X, conds)
    assert "HiGHS LP" in local.parameters["wrench-closure"]["method"]
    assert 0 < local.count("wrench-closure") < len(X)
    remote = ws.evaluate(robot, X, conds, client=client, chunk_size=8, timeout=240)
    _same(local, remote)
    assert remote.parameters == local.parameters


def test_cli_scheduler(client, tmp_path):
    import json

    from click.testing import CliRunner

    from cdpr.cli import main

    out = tmp_path / "ws"
    r = CliRunner().invoke(main, ["workspace", "paper_planar", "--condition", "stiffness-feasible:50", "--step", "0.05",
                                  "--lower", "0,0", "--upper", "1,1",
                                  "--scheduler", client.scheduler.address, "--chunk-size", "100", "--out", str(out),
                                  "--quiet"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    local = ws.evaluate(cdpr.models.load("paper_planar"), ws.Grid([0, 0], [1, 1], 0.05), ["stiffness-feasible:50"])
    assert summary["results"]["stiffness-feasible"]["count"] == local.count("stiffness-feasible")
    assert summary["scheduler"] == client.scheduler.address


def test_documented_local_cluster_script_runs(tmp_path):
    """The LocalCluster script of docs/workspace.md, as printed (with its __main__ guard), on a
    coarse grid, in a fresh interpreter (its workers are spawned and import it again)."""
    import os
    import re
    import subprocess
    import sys
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "workspace.md").read_text()
    blocks = re.findall(r"```python\n(# ws_cluster\.py.*?)```", doc, flags=re.S)
    assert len(blocks) == 1
    script = blocks[0]
    assert 'if __name__ == "__main__":' in script and "LocalCluster(" in script
    fine = "ws.Grid([0, 0], [1, 1], 0.002, orientation=0.0)"
    assert fine in script
    (tmp_path / "ws_cluster.py").write_text(script.replace(fine, "ws.Grid([0, 0], [1, 1], 0.1, orientation=0.0)"))
    env = dict(os.environ)
    src = str(Path(cdpr.__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    r = subprocess.run([sys.executable, "ws_cluster.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    ref = ws.evaluate(cdpr.models.load("paper_planar"), ws.Grid([0, 0], [1, 1], 0.1, orientation=0.0),
                      ["stiffness-feasible:50"])
    assert f"'count': {ref.count('stiffness-feasible')}," in r.stdout, r.stdout
    assert ws.load(tmp_path / "grid.zarr").count("stiffness-feasible") == ref.count("stiffness-feasible")
