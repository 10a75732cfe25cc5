"""Workspace sizes and forms: chunks bounded by poses, grids that cannot fit in memory, figures
of large results from a subsample, empty panels, the summary before the figure, and the
command-line form of wrench sets and stiffness weights."""

from __future__ import annotations

import importlib
import json

import numpy as np
import pytest
from click.testing import CliRunner

import cdpr
from cdpr import workspace as ws
from cdpr.cli import main
from cdpr.workspace.result import WorkspaceResult

ev = importlib.import_module("cdpr.workspace.evaluate")


@pytest.fixture(scope="module")
def paper():
    return cdpr.models.load("paper_planar")


def _one_line_exit_2(r, needle):
    lines = r.output.strip().splitlines()
    assert r.exit_code == 2, r.output
    assert len(lines) == 1 and lines[0].startswith("cdpr: error:") and needle in lines[0], r.output
    assert "Traceback" not in r.output


# --- chunks count poses ------------------------------------------------------------------------
def test_a_chunk_of_a_total_orientation_grid_is_bounded_by_poses(paper, monkeypatch):
    seen = []
    real = ev.evaluate_poses

    def spy(robot, X, spec):
        seen.append(X.shape[0])
        return real(robot, X, spec)

    monkeypatch.setattr(ev, "evaluate_poses", spy)
    grid = ws.Grid([0.3, 0.3], [0.7, 0.7], 0.1, orientation=np.linspace(-0.3, 0.3, 300))  # 25 x 300
    res = ws.evaluate(paper, grid, ["wrench-closure"], ["condition-number"], chunk_size=1000)
    assert max(seen) <= 1000 and sum(seen) == 25 * 300  # 3 positions (900 poses) per chunk
    seen.clear()
    one = ws.evaluate(paper, grid, ["wrench-closure"], ["condition-number"], chunk_size=100)
    assert max(seen) == 300  # fewer poses than orientations: one position per chunk
    np.testing.assert_array_equal(res.masks["wrench-closure"], one.masks["wrench-closure"])
    np.testing.assert_array_equal(res.metrics["condition-number"], one.metrics["condition-number"])
    assert 0 < res.count("wrench-closure") < 25


def test_a_grid_that_cannot_fit_in_memory_is_refused_with_the_limit_named(tmp_path):
    r = CliRunner().invoke(main, ["workspace", "planar_point", "--step", "1e-5", "--out", str(tmp_path / "o"),
                                  "--quiet"])
    _one_line_exit_2(r, "MAX_IN_MEMORY_BYTES = 1 GiB")
    assert "--zarr" in r.output and not (tmp_path / "o" / "summary.json").exists()
    with pytest.raises(ValueError, match="MAX_GRID_POSES"):
        ws.Grid([0, 0], [1, 1], 1e-7)
    with pytest.raises(ValueError, match="MAX_GRID_POSES"):  # poses, not positions
        ws.Grid([0, 0], [1, 1], 1e-5, orientation=np.zeros(2000))


# --- figures of large results --------------------------------------------------------------------
class _Spy:
    """A stored mask of a large grid that counts what is read and refuses being read whole."""

    def __init__(self, n):
        self.shape, self.dtype, self.chunks = (n,), np.dtype(bool), (65536,)
        self.read = 0

    def __len__(self):
        return self.shape[0]

    def _values(self, idx):
        return (idx % 7) < 3

    def get_coordinate_selection(self, idx):
        idx = np.asarray(idx)
        self.read += idx.size
        return self._values(idx)

    def __getitem__(self, key):
        assert isinstance(key, slice)
        idx = np.arange(*key.indices(self.shape[0]))
        self.read += idx.size
        return self._values(idx)

    def __array__(self, *args, **kwargs):
        raise AssertionError("the whole mask was read")


def test_figure_of_a_large_result_reads_a_subsample(paper):
    import matplotlib.pyplot as plt

    from cdpr.workspace.plot import MAX_PIXELS

    grid = ws.Grid([0, 0], [1, 1], 1e-4, orientation=0.0)  # 10001 x 10001 = 1e8 positions
    spy = _Spy(len(grid))
    res = WorkspaceResult(paper, grid, None, {"wrench-closure": spy}, {})
    fig = res.plot()
    assert 0 < spy.read <= MAX_PIXELS ** 2
    assert "1 in 21 x, 1 in 21 y points drawn" in fig.axes[0].get_title()
    img = fig.axes[0].images[0].get_array()
    assert img.shape == (477, 477)
    plt.close(fig)


def test_spatial_figure_of_a_large_result_reads_a_subsample():
    import matplotlib.pyplot as plt

    ip = cdpr.models.load("ipanema2")
    grid = ws.Grid([-3, -2, 2], [3, 2, 4], [1e-3, 1e-3, 0.5])  # 6001 x 4001 x 5
    spy = _Spy(len(grid))
    res = WorkspaceResult(ip, grid, None, {"wrench-closure": spy}, {})
    fig = res.plot()
    assert 0 < spy.read <= 3 * 500 ** 2 + 40 ** 3
    assert "3D view (subsampled)" in fig.axes[-1].get_title()
    plt.close(fig)


def test_empty_panels_say_so_instead_of_a_colour_bar(paper):
    import matplotlib.pyplot as plt

    grid = ws.Grid([0.1, 0.1], [0.9, 0.9], 0.1, orientation=0.0)
    res = ws.evaluate(paper, grid, ["wrench-closure", "stiffness-feasible:1e6"], ["lbsc-cost", "condition-number"])
    assert res.count("stiffness-feasible") == 0 and res.summary()["lbsc-cost"]["finite"] == 0
    fig = res.plot()
    panels = [ax for ax in fig.axes if ax.get_title()]
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(panels) == 4 and len(bars) == 1  # one colour bar: condition-number's only
    texts = {ax.get_title().split()[0]: " ".join(t.get_text() for t in ax.texts) for ax in panels}
    assert "no poses satisfy stiffness-feasible here" in texts["stiffness-feasible"]
    assert "no poses satisfy" in texts["lbsc-cost"] and "1e+06 N/m" in texts["lbsc-cost"]
    assert texts["wrench-closure"] == "" and texts["condition-number"] == ""
    plt.close(fig)


def test_summary_is_written_before_the_figure(tmp_path, monkeypatch):
    def broken_plot(self, *a, **k):
        raise MemoryError("the figure failed")

    monkeypatch.setattr(WorkspaceResult, "plot", broken_plot)
    robot = cdpr.models.load("paper_planar")
    from cdpr.workspace.command import run_workspace

    with pytest.raises(MemoryError):
        run_workspace(robot, tmp_path / "o", step="0.1")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["files"] == ["workspace.npz", "summary.json"] and summary["results"]["wrench-closure"]["count"] > 0
    assert not (tmp_path / "o" / "workspace.png").exists()


# --- wrench sets and stiffness weights on the command line ------------------------------------------
def _cli(tmp_path, cond, name="o"):
    out = tmp_path / name
    r = CliRunner().invoke(main, ["workspace", "paper_planar", "--condition", cond, "--metric", "capacity-margin"
                                  if cond.startswith("wrench-feasible") else "max-min-eigenvalue",
                                  "--step", "0.1", "--lower", "0,0", "--upper", "1,1", "--orientation", "0",
                                  "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    return ws.load(out / "workspace.npz"), json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("cond,make", [
    ("wrench-feasible:box=-2,-2,-0.05/2,2,0.05",
     lambda: ws.WrenchFeasible(wrenches=ws.wrench_box([-2, -2, -0.05], [2, 2, 0.05]))),
    ("wrench-feasible:wrench=3,0,0:wrench=0,-3,0:gravity=no:weights=1,1,10",
     lambda: ws.WrenchFeasible(wrenches=[[3, 0, 0], [0, -3, 0]], gravity=False, weights=[1, 1, 10])),
    ("wrench-feasible:box=0,0,0/1,1,0:wrench=-1,0,0",
     lambda: ws.WrenchFeasible(wrenches=np.vstack([[[-1, 0, 0]], ws.wrench_box([0, 0, 0], [1, 1, 0])]))),
    ("stiffness-feasible:40:weights=1,1,5",
     lambda: ws.StiffnessFeasible(sigma_min=40, weights=[1, 1, 5])),
    ("stiffness-feasible:40:wrench=0,2,0:gravity=no",
     lambda: ws.StiffnessFeasible(sigma_min=40, wrench=[0, 2, 0], gravity=False)),
])
def test_cli_wrench_sets_and_weights_match_the_library(tmp_path, paper, cond, make):
    back, summary = _cli(tmp_path, cond)
    grid = ws.Grid([0, 0], [1, 1], 0.1, orientation=0.0)
    metric = back.names[-1]
    ref = ws.evaluate(paper, grid, [make()], [metric])
    name = back.names[0]
    np.testing.assert_array_equal(back.masks[name], ref.masks[name])
    np.testing.assert_allclose(back.metrics[metric], ref.metrics[metric], rtol=1e-12, equal_nan=True)
    assert summary["parameters"][name] == ref.parameters[name]
    plain = ws.evaluate(paper, grid, [name if name == "wrench-feasible" else "stiffness-feasible:40"], [metric])
    assert not np.array_equal(plain.metrics[metric], ref.metrics[metric], equal_nan=True)  # the parameters count


@pytest.mark.parametrize("cond,needle", [
    ("wrench-feasible:1,2,3", "expected KEY=VALUE"),
    ("wrench-feasible:force=1,2,3", "unknown key 'force'"),
    ("wrench-feasible:wrench=", "expected KEY=VALUE"),
    ("wrench-feasible:wrench=1,x,3", "expected comma-separated numbers"),
    ("wrench-feasible:wrench=1,inf,3", "expected finite numbers"),
    ("wrench-feasible:wrench=1,2", "condition 'wrench-feasible:wrench=1,2': wrench: expected 3 numbers per wrench"),
    ("wrench-feasible:wrench=1,2,3:wrench=1,2", "different sizes"),
    ("wrench-feasible:box=-1,-1,-1", "split by '/'"),
    ("wrench-feasible:box=1,1,1/0,0,0", "lower <= upper"),
    ("wrench-feasible:box=0,0/1,1,1", "lower <= upper"),
    ("wrench-feasible:gravity=maybe", "expected yes or no"),
    ("wrench-feasible:weights=1,1",
     "condition 'wrench-feasible:weights=1,1': weights: expected 3 numbers; got [1.0, 1.0]"),
    ("wrench-feasible:weights=1,0,1", "positive"),
    ("wrench-feasible:weights=1,1,1:weights=1,1,1", "given twice"),
    ("stiffness-feasible:weights=1,1,1", "give the bound first"),
    ("stiffness-feasible:50:box=0,0,0/1,1,1", "unknown key 'box'"),
    ("stiffness-feasible:50:wrench=1,0,0:wrench=0,1,0", "one wrench= at most"),
    ("stiffness-feasible:50:weights=1,1,-1", "positive"),
    ("wrench-closure:box=0/1", "takes no argument"),
])
def test_cli_malformed_condition_forms_one_line_exit_2(tmp_path, cond, needle):
    r = CliRunner().invoke(main, ["workspace", "paper_planar", "--condition", cond, "--step", "0.2",
                                  "--out", str(tmp_path / "o"), "--quiet"])
    _one_line_exit_2(r, needle)
    assert not (tmp_path / "o" / "workspace.npz").exists()


def test_cli_help_documents_the_forms():
    r = CliRunner().invoke(main, ["workspace", "--help"])
    text = "".join(r.output.split())  # the help is wrapped (also at hyphens)
    for part in ("wrench=W1,...,Wm", "box=LO1,...,LOm/HI1,...,HIm", "gravity=yes|no", "weights=W1,...,Wm",
                 "stiffness-feasible:SIGMA[:KEY=VALUE...]"):
        assert part in text, part
