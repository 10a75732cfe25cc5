"""``cdpr workspace`` as a new user meets it: the default box (never flat without a word),
every bad option one line on stderr before any progress bar, messages that quote the option
as typed and show plain lists, the orientation's form, one number for every axis, a second
run into the same folder, and the figure's clipped colour scale said on its colour bar."""

from __future__ import annotations

import json
import os
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy.optimize import linprog

import cdpr
from cdpr import workspace as ws
from cdpr.cli import main
from cdpr.workspace.command import prepare_workspace, run_workspace
from cdpr.workspace.grid import default_box

#: the tester's robot: a 3T point mass hung from the four top corners of a 2 m cube
PM3T = {"name": "pm3t", "motion": "3T", "gravity": [0.0, 0.0, -9.81], "platform": {"mass": 2.0},
        "tension_limits": [1.0, 100.0],
        "cables": [{"anchor": a, "stiffness": 1e4} for a in ([0.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 2.0, 2.0],
                                                             [0.0, 2.0, 2.0])]}


@pytest.fixture()
def pm3t_file(tmp_path):
    p = tmp_path / "pm3t.yaml"
    p.write_text(yaml.safe_dump(PM3T))
    return p


def _robot(data):
    return cdpr.robot_file.robot_from_dict(data, "test robot")


def _lp_feasible(anchors, p, wrench, t_min, t_max):
    """Whether ``sum_i t_i u_i = wrench`` for some ``t_min <= t <= t_max`` (u_i the unit vector
    from p to anchor i): the definition, decided by SciPy's generic LP solver."""
    U = anchors - p
    U = U / np.linalg.norm(U, axis=1, keepdims=True)
    r = linprog(np.zeros(len(anchors)), A_eq=U.T, b_eq=wrench, bounds=[(t_min, t_max)] * len(anchors),
                method="highs")
    return r.status == 0


# --- item 1: the default box ------------------------------------------------------------------------
def test_default_box_of_a_robot_hung_from_top_anchors_is_a_box_below_them(tmp_path, pm3t_file):
    """The reproducer: before, the grid was the anchor plane z = 2 ([41, 41, 1]) and nothing held."""
    out = tmp_path / "wspm"
    r = CliRunner().invoke(main, ["workspace", str(pm3t_file), "--condition", "wrench-feasible", "--metric",
                                  "capacity-margin", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["grid"]["lower"] == [0.0, 0.0, 0.0] and summary["grid"]["upper"] == [2.0, 2.0, 2.0]
    assert summary["shape"] == [41, 41, 41]
    assert "home-reach box" in summary["box"]["source"] and "down to z = 0 m" in summary["box"]["source"]
    # the output says which box was used, before the numbers
    first = r.stdout.splitlines()[0]
    assert first.startswith("pm3t: box: lower [0, 0, 0] m, upper [2, 2, 2] m") and "home-reach box" in first
    row = summary["results"]["wrench-feasible"]
    assert 0 < row["count"] < row["poses"]
    # the mask is the definition: hold the weight within [1, 100] N (SciPy's LP at seeded grid points
    # away from the boundary)
    res = ws.load(out / "workspace.npz")
    robot = cdpr.load_robot(pm3t_file)
    rng = np.random.default_rng(7)
    P, mask, margin = res.positions, res.masks["wrench-feasible"], res.metrics["capacity-margin"]
    picked = [i for i in rng.permutation(len(mask)) if abs(margin[i]) > 1e-6][:60]
    assert any(mask[picked]) and not all(mask[picked])
    for i in picked:
        assert mask[i] == _lp_feasible(robot.anchors, P[i], [0.0, 0.0, 2.0 * 9.81], 1.0, 100.0), P[i]


def test_default_box_rules(tmp_path):
    # fully constrained: the anchors' cube (point platform: not grown), the bottom anchors bound it
    box = default_box(cdpr.models.load("spatial_point"))
    np.testing.assert_array_equal(box.lower, [0, 0, 0])
    np.testing.assert_array_equal(box.upper, [1, 1, 1])
    assert "the lowest anchor's reach" in box.source
    # a plate: grown by the largest attachment distance (the home-pose rule's box)
    paper = cdpr.models.load("paper_planar")
    grow = float(np.linalg.norm(paper.attachments, axis=1).max())
    box = default_box(paper)
    np.testing.assert_allclose(box.lower, [-grow, -grow], rtol=1e-15)
    np.testing.assert_allclose(box.upper, [1 + grow, 1 + grow], rtol=1e-15)
    # every home position the robot-file rule accepts lies in the box (within the depth)
    from cdpr._robot_validation import home_reach

    lo, hi = home_reach(paper.anchors, paper.attachments, paper.gravity)
    np.testing.assert_array_equal(lo, box.lower)
    np.testing.assert_array_equal(hi, box.upper)
    # a planar point hung from two top anchors: down along gravity as deep as the box is wide
    hung = _robot({"name": "hung", "motion": "2T", "gravity": [0.0, -9.81], "platform": {"mass": 1.0},
                   "tension_limits": [1.0, 50.0],
                   "cables": [{"anchor": [0.0, 3.0], "stiffness": 1e3}, {"anchor": [4.0, 3.0], "stiffness": 1e3}]})
    box = default_box(hung)
    np.testing.assert_array_equal(box.lower, [0.0, -1.0])
    np.testing.assert_array_equal(box.upper, [4.0, 3.0])
    assert "down to y = -1 m (as deep as the box is wide)" in box.source
    # a flat axis across gravity is widened and said so
    line = _robot({"name": "line", "motion": "2T", "platform": {"mass": 1.0}, "tension_limits": [1.0, 50.0],
                   "cables": [{"anchor": [1.0, 0.0], "stiffness": 1e3}, {"anchor": [1.0, 2.0], "stiffness": 1e3},
                              {"anchor": [1.0, 1.0], "stiffness": 1e3}]})
    box = default_box(line)
    np.testing.assert_array_equal(box.lower, [0.0, 0.0])
    np.testing.assert_array_equal(box.upper, [2.0, 2.0])
    assert "flat along x" in box.source
    # the robot's workspace_box wins; a flat one is kept and said so
    flat = cdpr.models.load("paper_planar")
    flat.workspace_box = [[0.2, 0.5], [0.8, 0.5]]
    box = default_box(flat)
    np.testing.assert_array_equal(box.lower, [0.2, 0.5])
    assert box.source == "the robot's workspace_box (flat along y: the grid is a slice there)"
    run = prepare_workspace(flat, tmp_path / "o", step="0.1")
    assert run.grid.shape == (7, 1) and "flat along y" in run.box_line()
    # all anchors at one point and a point platform (no robot file passes as such; a robot-like
    # object): no default box, and the message says what to give
    point = SimpleNamespace(motion=line.motion, anchors=np.ones((3, 2)), attachments=np.zeros((3, 2)),
                            gravity=np.zeros(2), workspace_box=None)
    with pytest.raises(ValueError, match="no default box; give one"):
        default_box(point)
    assert ws.box_of(hung)[1].tolist() == [4.0, 3.0]


# --- item 2: every option checked before the progress bar ---------------------------------------------
@pytest.mark.parametrize("args", [
    ["--condition", "bogus"],
    ["--condition", "stiffness-feasible:50:weights=0,1,1"],
    ["--condition", "wrench-feasible:wrench=1,2"],
    ["--metric", "margin"],
    ["--step", "1e-7", "--zarr"],
    ["--step", "1e-5"],
    ["--orientation", "1,2,3"],
    ["--lower", "2"],
    ["--metric", "lbsc-cost"],
])
def test_bad_option_is_exactly_one_line_on_stderr_and_no_progress_bar(tmp_path, args):
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["workspace", "paper_planar", *args, "--out", str(out)])  # no --quiet
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("cdpr: error: "), r.stderr
    assert "pose" not in r.stderr.split("error:")[0] and "\r" not in r.stderr  # no progress bar
    assert "array(" not in r.stderr
    assert not out.exists()  # nothing made


def test_bad_output_folder_is_refused_before_the_run(tmp_path):
    (tmp_path / "file").write_text("x")
    r = CliRunner().invoke(main, ["workspace", "paper_planar", "--out", str(tmp_path / "file" / "o")])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1 and "is not a folder" in r.stderr, r.stderr
    (tmp_path / "o" / "workspace.zarr").mkdir(parents=True)
    (tmp_path / "o" / "workspace.zarr" / "mine.txt").write_text("not a store")
    r = CliRunner().invoke(main, ["workspace", "paper_planar", "--zarr", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1 and "is not a Zarr store" in r.stderr, r.stderr
    assert (tmp_path / "o" / "workspace.zarr" / "mine.txt").read_text() == "not a store"


def test_library_run_checks_everything_before_writing(tmp_path, monkeypatch):
    robot = cdpr.models.load("paper_planar")
    with pytest.raises(ValueError, match="condition 'wrench-feasible:weights=1,0,1': weights: expected 3 positive"):
        run_workspace(robot, tmp_path / "o", conditions=["wrench-closure", "wrench-feasible:weights=1,0,1"])
    assert not (tmp_path / "o").exists()


# --- item 3: messages quote the option as typed, values as plain lists -------------------------------
@pytest.mark.parametrize("args,message", [
    (["--condition", "stiffness-feasible:50:weights=0,1,1"],
     "cdpr: error: condition 'stiffness-feasible:50:weights=0,1,1': weights: expected 3 positive numbers; "
     "got [0.0, 1.0, 1.0]"),
    (["--condition", "wrench-feasible:wrench=1,2"],
     "cdpr: error: condition 'wrench-feasible:wrench=1,2': wrench: expected 3 numbers per wrench (a (k, 3) array, "
     "one wrench per row); got [[1.0, 2.0]] (shape [1, 2])"),
    (["--condition", "interference-free:-1"],
     "cdpr: error: condition 'interference-free:-1': the distance D: expected a finite distance >= 0 m; got -1.0"),
    (["--step", "1e-7", "--zarr", "--lower", "0,0", "--upper", "1,1"],
     "cdpr: error: --step '1e-7': 1e+14 positions x 1 orientation(s) in the box [0, 0] to [1, 1] m, more than "
     "MAX_GRID_POSES = 1e+13 poses"),
    (["--step", "0,1"], "cdpr: error: --step '0,1': expected positive steps (m)"),
    (["--lower", "0.8,0.8", "--upper", "0.2,0.2"],
     "cdpr: error: --lower '0.8,0.8' exceeds --upper '0.2,0.2' along x (0.8 > 0.2 m)"),
    (["--metric", "margin"],
     "cdpr: error: --metric 'margin': unknown metric; known: condition-number, capacity-margin, max-min-eigenvalue, "
     "lbsc-cost"),
])
def test_cli_messages_quote_the_option_and_show_plain_values(tmp_path, args, message):
    r = CliRunner().invoke(main, ["workspace", "paper_planar", *args, "--out", str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 2 and r.stderr.strip() == message, r.stderr


def test_library_messages_show_arrays_as_lists():
    robot = cdpr.models.load("paper_planar")
    calls = [
        lambda: ws.StiffnessFeasible(sigma_min=50, weights=np.array([0.0, 1.0, 1.0])).check(robot),
        lambda: ws.WrenchFeasible(wrenches=np.array([1.0, 2.0])).check(robot),
        lambda: ws.WrenchFeasible(wrenches=np.array([[1.0, np.inf, 0.0]])).check(robot),
        lambda: ws.StiffnessFeasible(sigma_min=np.float64(-1.0)).sigma(),
        lambda: ws.Grid(np.zeros(2), np.ones(2), np.array([1e-7, 1e-7])),
        lambda: ws.Grid(np.ones(2), np.zeros(2), 0.1),
        lambda: ws.Grid(np.zeros(2), np.ones(2), np.array([0.1, np.nan])),
        lambda: ws.Grid(np.zeros(2), np.ones(2), 0.1, orientation=np.zeros((2, 2))),
        lambda: ws.wrench_box(np.ones(3), np.zeros(3)),
        lambda: ws.verify_trajectory(robot, np.zeros((2, 3)), ["wrench-closure"], times=np.array([1.0, 0.0])),
    ]
    for call in calls:
        with pytest.raises(ValueError) as info:
            call()
        text = str(info.value)
        assert "array(" not in text and "np.float64" not in text, text
    big = np.zeros(10**6)
    with pytest.raises(ValueError) as info:
        ws.Grid(big, big, 0.1)
    assert "array(" not in str(info.value) and len(str(info.value)) < 200


# --- item 4: the orientation's form --------------------------------------------------------------------
@pytest.mark.parametrize("model,value,message", [
    ("paper_planar", "1,2,3",
     "--orientation '1,2,3': a 1R2T robot's orientation is one angle phi (rad); got 3 numbers"),
    ("ipanema2", "1,2", "--orientation '1,2': a 3R3T robot's orientation is a rotation vector rx,ry,rz (3 numbers, "
                        "rad); got 2 numbers"),
    ("ipanema2", "0.1", "--orientation '0.1': a 3R3T robot's orientation is a rotation vector rx,ry,rz (3 numbers, "
                        "rad); got 1 number"),
])
def test_orientation_message_names_the_form(tmp_path, model, value, message):
    r = CliRunner().invoke(main, ["workspace", model, "--orientation", value, "--out", str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 2 and r.stderr.strip() == f"cdpr: error: {message}", r.stderr


# --- item 5: one number for every axis -----------------------------------------------------------------
def test_one_number_is_every_axis_and_the_help_says_so(tmp_path):
    robot = cdpr.models.load("ipanema2")
    run = prepare_workspace(robot, tmp_path / "o", lower="-1", upper="1", step="0.5")
    np.testing.assert_array_equal(run.grid.lower, [-1, -1, -1])
    np.testing.assert_array_equal(run.grid.upper, [1, 1, 1])
    assert run.grid.shape == (5, 5, 5) and run.box_source == "given: --lower, --upper"
    # one corner given, the other from the default box (and the line says so)
    run = prepare_workspace(robot, tmp_path / "o", upper="1", step="0.5")
    np.testing.assert_array_equal(run.grid.lower, default_box(robot).lower)
    assert run.box_source.startswith("--upper given, the other corner from the home-reach box")
    text = "".join(CliRunner().invoke(main, ["workspace", "--help"]).output.split())
    assert text.count("X,Y[,Z]m,oronenumberforeveryaxis") == 2 and "(default:as--lower)" in text
    with pytest.raises(ValueError, match=r"--lower '1,2': expected 3 comma-separated numbers \(x,y,z, m\), or one "
                                         "number for every axis; got 2 numbers"):
        prepare_workspace(robot, tmp_path / "o", lower="1,2")


# --- item 6: a second run into the same folder ---------------------------------------------------------
def test_second_zarr_run_says_it_replaces_and_an_interrupted_one_keeps_the_first(tmp_path, monkeypatch):
    pytest.importorskip("zarr")
    out = tmp_path / "z"
    base = ["workspace", "paper_planar", "--step", "0.1", "--lower", "0", "--upper", "1", "--zarr", "--quiet",
            "--out", str(out)]
    r = CliRunner().invoke(main, base)
    assert r.exit_code == 0 and "replacing" not in r.stdout, r.output
    first = ws.load(out / "workspace.zarr").count("wrench-closure")
    r = CliRunner().invoke(main, [*base, "--condition", "wrench-closure", "--condition", "stiffness-feasible:50"])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[1] == (f"  replacing {out / 'workspace.zarr'}, {out / 'summary.json'}, {out / 'workspace.png'} "
                        "of an earlier run (each when its new version is complete)")
    second = ws.load(out / "workspace.zarr")
    assert second.count("wrench-closure") == first and "stiffness-feasible" in second.names

    # an interrupted third run leaves the second store whole and no partial folder
    def interrupt(done, total):
        raise KeyboardInterrupt

    robot = cdpr.models.load("paper_planar")
    with pytest.raises(KeyboardInterrupt):
        run_workspace(robot, out, conditions=["interference-free"], lower="0", upper="1", step="0.1",
                      zarr_store=True, chunk_size=10, progress=interrupt)
    kept = ws.load(out / "workspace.zarr")
    assert kept.names == second.names and kept.count("stiffness-feasible") == second.count("stiffness-feasible")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "workspace.png", "workspace.zarr"]

    # a store that cannot be moved into place: the earlier one is put back, whole
    ev = __import__("importlib").import_module("cdpr.workspace.evaluate")
    real = os.replace

    def failing(src, dst):
        if os.path.basename(src).startswith(".workspace.zarr.partial-"):  # the move into place
            raise OSError("disk full")
        return real(src, dst)

    monkeypatch.setattr(ev.os, "replace", failing)
    with pytest.raises(OSError, match="disk full"):
        run_workspace(robot, out, conditions=["interference-free"], lower="0", upper="1", step="0.1", zarr_store=True)
    monkeypatch.undo()
    kept = ws.load(out / "workspace.zarr")
    assert kept.names == second.names and kept.count("stiffness-feasible") == second.count("stiffness-feasible")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "workspace.png", "workspace.zarr"]


def test_a_result_of_the_other_format_is_named_as_not_this_runs(tmp_path):
    pytest.importorskip("zarr")
    out = tmp_path / "o"
    base = ["workspace", "paper_planar", "--step", "0.2", "--quiet", "--out", str(out)]
    assert CliRunner().invoke(main, base).exit_code == 0
    r = CliRunner().invoke(main, [*base, "--zarr"])
    assert r.exit_code == 0, r.output
    assert f"  note: {out / 'workspace.npz'} is from an earlier run, not this one (left as it is)" in r.stdout


# --- item 7: the colour scale is clipped, and the colour bar says so -----------------------------------
def test_colour_bar_label_says_the_percentile_clipping():
    import matplotlib.pyplot as plt

    robot = cdpr.models.load("paper_planar")
    res = ws.evaluate(robot, ws.Grid([0, 0], [1, 1], 0.05, orientation=0.0), ["wrench-closure"],
                      ["capacity-margin", "condition-number"])
    fig = res.plot()
    try:
        labels = {ax.get_ylabel(): ax for ax in fig.axes if "colour scale" in ax.get_ylabel()}
        assert set(labels) == {"N, N m\n(colour scale: 1st\u201399th percentile)",
                               "colour scale: min\u201395th percentile"}
        # the range drawn is the percentile range of the finite values, and clipped ends have arrows
        margin = res.metrics["capacity-margin"]
        fin = margin[np.isfinite(margin)]
        images = [im for ax in fig.axes for im in ax.get_images() if im.get_array().dtype.kind == "f"]
        clims = sorted(im.get_clim() for im in images if im.colorbar is not None)
        assert any(np.allclose(c, (np.percentile(fin, 1), np.percentile(fin, 99))) for c in clims)
        bars = [im.colorbar for im in images if im.colorbar is not None]
        assert any(b.extend != "neither" for b in bars)
    finally:
        plt.close(fig)
