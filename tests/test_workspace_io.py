"""Workspace grids, bad input, result files, trajectories, the command line and the figure."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

import cdpr
from cdpr import workspace as ws
from cdpr.cli import main
from conftest import random_robot


@pytest.fixture(scope="module")
def paper():
    return cdpr.models.load("paper_planar")


# --- grids ---------------------------------------------------------------------------------
def test_caspr_timing_grid_has_14823_poses():
    g = ws.Grid([-4, -3, 2], [4, 3, 4], [0.1, 0.1, 1.0])
    assert g.shape == (81, 61, 3) and len(g) == 14_823
    P = g.positions(14_820, 14_823)
    np.testing.assert_allclose(P, [[4, 3, 2], [4, 3, 3], [4, 3, 4]], atol=1e-12)
    # chunks tile the grid exactly
    parts = np.vstack([g.positions(s, s + 1000) for s in range(0, len(g), 1000)])
    np.testing.assert_array_equal(parts, g.positions())
    assert g.cell == pytest.approx(0.1 * 0.1 * 1.0)


def test_grid_poses_repeat_positions_for_each_orientation():
    g = ws.Grid([0, 0], [1, 1], 0.5, orientation=[0.0, 0.2])
    X = g.poses(0, 2, "1R2T")
    np.testing.assert_allclose(X, [[0, 0, 0], [0, 0, 0.2], [0, 0.5, 0], [0, 0.5, 0.2]])
    assert ws.Grid([0, 0, 0], [1, 1, 1], 1.0, orientation=[0.1, 0.2, 0.3]).n_orientations == 1


@pytest.mark.parametrize("kwargs,needle", [
    (dict(lower=[0, 0], upper=[1, 1], step=0.0), "Grid.step"),
    (dict(lower=[0, 0], upper=[1, 1], step=-0.1), "Grid.step"),
    (dict(lower=[0, 2], upper=[1, 1], step=0.1), "Grid.lower"),
    (dict(lower=[0, 0], upper=[1, np.nan], step=0.1), "Grid.upper"),
    (dict(lower=[0], upper=[1], step=0.1), "Grid.lower"),
    (dict(lower=[0, 0, 0], upper=[1, 1, 1], step=0.1, orientation=[[0, 0]]), "Grid.orientation"),
])
def test_bad_grid_is_refused_naming_the_field(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        ws.Grid(**kwargs)


def test_bad_conditions_and_metrics(paper):
    grid = ws.Grid([0.4, 0.4], [0.6, 0.6], 0.1, orientation=0.0)
    point = cdpr.models.load("planar_point")
    with pytest.raises(ValueError, match="interference-free does not apply to motion pattern 2T"):
        ws.evaluate(point, np.array([[0.5, 0.5]]), ["interference-free"])
    with pytest.raises(ValueError, match="sigma_min.*nan"):
        ws.evaluate(paper, grid, [ws.StiffnessFeasible(sigma_min=float("nan"))])
    with pytest.raises(ValueError, match="not a finite number"):
        ws.parse_condition("stiffness-feasible:nan")
    with pytest.raises(ValueError, match="unknown condition 'closure'"):
        ws.evaluate(paper, grid, ["closure"])
    with pytest.raises(ValueError, match="unknown metric 'margin'"):
        ws.evaluate(paper, grid, ["wrench-closure"], ["margin"])
    with pytest.raises(ValueError, match="lbsc-cost.*stiffness bound"):
        ws.evaluate(paper, grid, ["wrench-closure"], ["lbsc-cost"])
    with pytest.raises(ValueError, match="wrench-feasible.wrenches"):
        ws.evaluate(paper, grid, [ws.WrenchFeasible(wrenches=np.zeros((2, 2)))])
    with pytest.raises(ValueError, match="Grid.orientation.*point mass"):
        ws.evaluate(point, ws.Grid([0, 0], [1, 1], 0.5, orientation=0.1), ["wrench-closure"])
    with pytest.raises(ValueError, match="poses"):
        ws.evaluate(paper, np.zeros((3, 2)), ["wrench-closure"])
    with pytest.raises(ValueError, match="chunk_size"):
        ws.evaluate(paper, grid, ["wrench-closure"], chunk_size=0)
    with pytest.raises(ValueError, match="out: a Zarr store is written for a Grid"):
        ws.evaluate(paper, np.array([[0.5, 0.5, 0.0]]), ["wrench-closure"], out="x.zarr")
    with pytest.raises(ValueError, match="out: expected a path ending in .zarr"):
        ws.evaluate(paper, grid, ["wrench-closure"], out="x.npz")


def test_gravity_wrench_is_the_one_distribute_tensions_needs():
    """The default required wrench holds the platform: closure poses feasible iff the LP
    tension distribution of the gravity term succeeds (COM offset included)."""
    rng = np.random.default_rng(11)
    robot = random_robot(rng, "3R3T", 8)
    ip = cdpr.models.load("ipanema2")
    X = np.c_[rng.uniform(-1.5, 1.5, (40, 2)), rng.uniform(2.0, 4.0, 40), rng.uniform(-0.2, 0.2, (40, 3))]
    res = ws.evaluate(ip, X, ["wrench-feasible"], ["capacity-margin"])
    for k, x in enumerate(X):
        r = cdpr.distribute_tensions(ip, x, cdpr.gravity_term(ip, x), method="lp")
        if abs(res.metrics["capacity-margin"][k]) < 1e-6:
            continue
        assert bool(r.success) == bool(res.masks["wrench-feasible"][k])
    assert robot.n_cables == 8


# --- total orientation, trajectories ---------------------------------------------------------
def test_total_orientation_is_every_orientation(paper):
    phis = [-0.1, 0.0, 0.15]
    g = ws.Grid([0.2, 0.2], [0.8, 0.8], 0.05, orientation=phis)
    res = ws.evaluate(paper, g, ["stiffness-feasible:40"], ["lbsc-cost", "max-min-eigenvalue"])
    each = [ws.evaluate(paper, ws.Grid([0.2, 0.2], [0.8, 0.8], 0.05, orientation=p),
                        ["stiffness-feasible:40"], ["lbsc-cost", "max-min-eigenvalue"]) for p in phis]
    expect = np.logical_and.reduce([e.masks["stiffness-feasible"] for e in each])
    np.testing.assert_array_equal(res.masks["stiffness-feasible"], expect)
    np.testing.assert_array_equal(res.metrics["lbsc-cost"], np.max([e.metrics["lbsc-cost"] for e in each], axis=0))
    np.testing.assert_array_equal(res.metrics["max-min-eigenvalue"],
                                  np.min([e.metrics["max-min-eigenvalue"] for e in each], axis=0))
    assert 0 < expect.sum() < expect.size
    assert res.poses.shape == (len(g), 2)


def test_verify_trajectory_against_evaluate(paper):
    from cdpr.control.trajectories import LinearTrajectory

    traj = LinearTrajectory(paper.motion, np.array([0.2, 0.5, 0.0]), np.array([0.3, 0.0, 0.0]))
    t = np.linspace(0, 2, 81)
    chk = ws.verify_trajectory(paper, traj, ["wrench-closure", "stiffness-feasible:50"], times=t,
                               metrics=["lbsc-cost"])
    X = traj.sample(t)
    res = ws.evaluate(paper, X, ["wrench-closure", "stiffness-feasible:50"], ["lbsc-cost"])
    for n in res.masks:
        np.testing.assert_array_equal(chk.masks[n], res.masks[n])
    np.testing.assert_array_equal(chk.metrics["lbsc-cost"], res.metrics["lbsc-cost"])
    bad = np.flatnonzero(~res.masks["stiffness-feasible"])
    assert bad.size and chk.first_failure["stiffness-feasible"] == pytest.approx(t[bad[0]])
    assert not chk.ok and chk.holds.sum() < t.size
    assert any("fails at" in line for line in chk.report())
    with pytest.raises(ValueError, match="times"):
        ws.verify_trajectory(paper, X, ["wrench-closure"], times=t[:5])


def test_paper_trajectory_inside_and_figure(tmp_path):
    out = ws.paper_figure(tmp_path / "paper.png", step=0.02)
    assert out["trajectory_inside"] and not out["trajectory_failures"]
    assert 0.2 < out["fraction"] < 0.9
    assert (tmp_path / "paper.png").stat().st_size > 10_000
    assert len(out["sentences"]) == 2 and "lies inside" in out["sentences"][1]


# --- files -----------------------------------------------------------------------------------
def test_save_load_round_trip(tmp_path, paper):
    g = ws.Grid([0.2, 0.2], [0.8, 0.8], 0.1, orientation=0.0)
    res = ws.evaluate(paper, g, ["wrench-closure", "stiffness-feasible:50"], ["capacity-margin", "lbsc-cost"])
    p = res.save(tmp_path / "r.npz")
    back = ws.load(p)
    for n in res.masks:
        np.testing.assert_array_equal(back.masks[n], res.masks[n])
    for n in res.metrics:
        np.testing.assert_array_equal(back.metrics[n], res.metrics[n])
    assert back.grid.shape == g.shape and back.robot.n_cables == 4
    assert back.volume("stiffness-feasible") == pytest.approx(res.volume("stiffness-feasible"))
    X = np.array([[0.5, 0.5, 0.0], [0.1, 0.1, 0.0]])
    r2 = ws.evaluate(paper, X, ["wrench-closure"])
    b2 = ws.load(r2.save(tmp_path / "poses.npz"))
    np.testing.assert_array_equal(b2.poses, X)
    with pytest.raises(ValueError, match="volume"):
        b2.volume("wrench-closure")


def _rewrite(src, dst, change):
    z = dict(np.load(src, allow_pickle=False))
    change(z)
    np.savez(dst, **z)


@pytest.mark.parametrize("change,needle", [
    (lambda z: z.pop("mask:wrench-closure"), "mask:wrench-closure"),
    (lambda z: z.__setitem__("mask:wrench-closure", np.zeros(3, bool)), "mask:wrench-closure"),
    (lambda z: z.__setitem__("metric:capacity-margin", np.zeros(49, np.float32)), "metric:capacity-margin"),
    (lambda z: z.__setitem__("meta", np.array("{nope")), "meta"),
    (lambda z: z.__setitem__("meta", np.array(json.dumps({**json.loads(str(z["meta"])), "format": "x"}))),
     "format"),
    (lambda z: z.__setitem__("meta", np.array(json.dumps({**json.loads(str(z["meta"])), "n": 5}))), "'n'"),
    (lambda z: z.__setitem__("meta", np.array(json.dumps({**json.loads(str(z["meta"])),
                                                          "conditions": ["wrench-closure", "bogus"]}))),
     "conditions"),
    (lambda z: z.__setitem__("meta", np.array(json.dumps({**json.loads(str(z["meta"])),
                                                          "grid": {"lower": [0, 0], "upper": [1, 1], "step": 0,
                                                                   "orientation": None}}))), "grid"),
    (lambda z: z.__setitem__("meta", np.array(json.dumps({**json.loads(str(z["meta"])), "robot": {"name": 3}}))),
     "robot"),
])
def test_load_refuses_malformed_files_naming_file_and_field(tmp_path, paper, change, needle):
    g = ws.Grid([0.2, 0.2], [0.8, 0.8], 0.1, orientation=0.0)
    src = ws.evaluate(paper, g, ["wrench-closure"], ["capacity-margin"]).save(tmp_path / "good.npz")
    bad = tmp_path / "bad.npz"
    _rewrite(src, bad, change)
    with pytest.raises(ValueError, match=needle) as exc:
        ws.load(bad)
    assert "bad.npz" in str(exc.value)


def test_load_refuses_non_files(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz"):
        ws.load(tmp_path / "junk.npz")


def test_zarr_store_in_process_and_interrupted_run_leaves_nothing(tmp_path, paper):
    pytest.importorskip("zarr")
    g = ws.Grid([0.0, 0.0], [1.0, 1.0], 0.02, orientation=0.0)
    conds, mets = ["wrench-closure", "stiffness-feasible:50"], ["lbsc-cost"]
    ref = ws.evaluate(paper, g, conds, mets)
    res = ws.evaluate(paper, g, conds, mets, out=tmp_path / "g.zarr", chunk_size=500)
    for n in ref.masks:
        np.testing.assert_array_equal(np.asarray(res.masks[n][:]), ref.masks[n])
    np.testing.assert_array_equal(np.asarray(res.metrics["lbsc-cost"][:]), ref.metrics["lbsc-cost"])
    assert ws.load(tmp_path / "g.zarr").count("stiffness-feasible") == ref.count("stiffness-feasible")

    def interrupt(done, total):
        if done >= 1000:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ws.evaluate(paper, g, conds, mets, out=tmp_path / "h.zarr", chunk_size=500, progress=interrupt)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.zarr"]


# --- the command line ------------------------------------------------------------------------
def test_cli_workspace_writes_result_summary_and_figure(tmp_path):
    out = tmp_path / "ws"
    r = CliRunner().invoke(main, ["workspace", "paper_planar", "--condition", "wrench-closure", "--condition",
                                  "stiffness-feasible:50", "--metric", "lbsc-cost", "--step", "0.05",
                                  "--lower", "0", "--upper", "1",  # one number: every axis
                                  "--orientation", "0", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    row = summary["results"]["stiffness-feasible"]
    assert row["poses"] == 21 * 21 and 0 < row["count"] < row["poses"]
    assert row["volume"] == pytest.approx(row["count"] * 0.05 ** 2)
    res = ws.load(out / "workspace.npz")
    assert res.count("stiffness-feasible") == row["count"]
    assert (out / "workspace.png").stat().st_size > 10_000


@pytest.mark.parametrize("args,needle", [
    (["--condition", "stiffness-feasible:nan"], "stiffness-feasible:nan"),
    (["--condition", "closure"], "unknown condition"),
    (["--metric", "margin"], "unknown metric"),
    (["--step", "0"], "--step '0': expected positive steps"),
    (["--lower", "0.8,0.8", "--upper", "0.2,0.2"], "--lower '0.8,0.8' exceeds --upper '0.2,0.2' along x"),
    (["--lower", "a,b"], "--lower"),
    (["--orientation", "0,1"], "--orientation"),
])
def test_cli_bad_input_one_line_exit_2(tmp_path, args, needle):
    r = CliRunner().invoke(main, ["workspace", "paper_planar", *args, "--out", str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("cdpr: error:")
    assert not (tmp_path / "o" / "workspace.npz").exists()


def test_cli_interference_on_point_robot_exit_2(tmp_path):
    r = CliRunner().invoke(main, ["workspace", "planar_point", "--condition", "interference-free", "--out",
                                  str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 2 and "does not apply" in r.output


def test_figures_planar_spatial_and_poses(tmp_path):
    import matplotlib.pyplot as plt

    ip = cdpr.models.load("ipanema2")
    g = ws.Grid([-3, -2, 2], [3, 2, 4], [0.5, 0.5, 1.0])
    res = ws.evaluate(ip, g, ["wrench-closure"], ["capacity-margin"])
    fig = res.plot(heights=[2.0, 4.0], trajectory=[[0, 0, 2], [1, 1, 3]])
    # per name: two slices and a 3D view, plus one colour bar per metric slice
    assert len(fig.axes) == 2 * 3 + 2
    assert "z = 2 m" in fig.axes[0].get_title() and "z = 4 m" in fig.axes[1].get_title()
    plt.close(fig)
    X = np.c_[np.random.default_rng(0).uniform(-2, 2, (50, 2)), np.full(50, 3.0), np.zeros((50, 3))]
    fig = ws.evaluate(ip, X, ["wrench-closure"]).plot()
    assert fig.axes[0].name == "3d"
    plt.close(fig)
    paper = cdpr.models.load("paper_planar")
    fig = ws.evaluate(paper, np.array([[0.5, 0.5, 0.0], [0.1, 0.9, 0.0]]), ["wrench-closure"]).plot()
    assert len(fig.axes) == 1
    plt.close(fig)
    with pytest.raises(ValueError, match="names: no 'lbsc-cost'"):
        res.plot("lbsc-cost")


def test_cli_zarr_store(tmp_path):
    pytest.importorskip("zarr")
    out = tmp_path / "z"
    r = CliRunner().invoke(main, ["workspace", "paper_planar", "--condition", "wrench-closure", "--step", "0.1",
                                  "--zarr", "--chunk-size", "17", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["files"][0] == "workspace.zarr"
    assert ws.load(out / "workspace.zarr").count("wrench-closure") == summary["results"]["wrench-closure"]["count"]
