"""Simulation results as files and as objects.

Issue 18, item 1: a result carries its robot (``<name>.robot.yaml`` beside the log, and
``SimulationResult.robot``), so viewing, animating and loading a run on a user's own robot
work anywhere.  Issue 19, item 7: every stored result is checked when it is read (finite
numbers, increasing time, bounded sizes and JSON depth, regular files only) and read with
bounded memory.  Issue 19, item 10: a case event after a shortened run is said, not dropped
silently.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import cdpr
from cdpr.cases import load_case, run_case
from cdpr.cli import main
from cdpr.sim import result as result_module
from cdpr.sim.result import SimulationResult, find_results
from cdpr.viewer.sources import NoRobotError, resolve_view_source, robot_for_result

HANGING = textwrap.dedent("""\
    name: hanging-point
    motion: 3T
    gravity: [0.0, 0.0, -9.81]
    platform: {mass: 0.5}
    tension_limits: [0.5, 100.0]
    cables:
      - {anchor: [0.0, 0.0, 1.0], stiffness: 2000.0, name: south-west}
      - {anchor: [1.0, 0.0, 1.0], stiffness: 2000.0, name: south-east}
      - {anchor: [1.0, 1.0, 1.0], stiffness: 2000.0, name: north-east}
      - {anchor: [0.0, 1.0, 1.0], stiffness: 2000.0, name: north-west}
    home_pose: [0.5, 0.5, 0.5]
    """)


def hanging_case(folder: Path, duration: float = 0.05, events: str = "") -> Path:
    """A user's own robot (a point mass hung from four cables) and a case of it, in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "my_robot.yaml").write_text(HANGING)
    (folder / "my_case.yaml").write_text(textwrap.dedent(f"""\
        name: my_case
        title: a hanging point on a small circle
        robot: my_robot.yaml
        trajectory: {{type: circle, center: [0.5, 0.5, 0.5], radius: 0.02, period: 2.0}}
        initial_pose: [0.52, 0.5, 0.5]
        duration: {duration}
        control_period: 0.001
        metrics_window: [0.0, {duration}]
        plant: {{type: own, step: 0.0001, winch_mode: force}}
        controller: {{kp: 100.0, kd: 20.0, tension_method: lbsc, tension_options: {{sigma_min: 10.0}}}}
        """) + events)
    return folder / "my_case.yaml"


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def one_line_error(r, *fragments):
    assert r.exit_code == 2, r.output
    err = r.stderr.strip()
    assert err.count("\n") == 0 and err.startswith("cdpr: error:"), err
    for f in fragments:
        assert f in err, err


@pytest.fixture(scope="module")
def own_run(tmp_path_factory):
    """``cdpr simulate my_case.yaml --out run`` on the user's own robot, far from the shipped ones."""
    base = tmp_path_factory.mktemp("own")
    case = hanging_case(base / "user")
    r = cli("simulate", case, "--out", base / "run", "--quiet")
    assert r.exit_code == 0, r.output
    return base / "run", r.stdout


# --- issue 18, item 1: the result carries its robot -----------------------------------------
def test_item1_simulate_writes_the_robot_beside_the_result(own_run):
    run, out = own_run
    assert sorted(p.name for p in run.iterdir()) == ["my_case.csv", "my_case.json", "my_case.png",
                                                     "my_case.robot.yaml"]
    res = SimulationResult.load(run)  # the folder's one result, without naming it
    mine = cdpr.load_robot(run.parent / "user" / "my_robot.yaml")
    assert res.robot is not None and cdpr.robot_to_dict(res.robot) == cdpr.robot_to_dict(mine)
    assert res.robot.cable_names == ["south-west", "south-east", "north-east", "north-west"]
    assert "my_case.robot.yaml" in json.loads((run / "my_case.json").read_text())["robot"]["file"]


def test_item1_view_and_animate_a_run_of_an_own_robot_anywhere(own_run, tmp_path):
    run, _ = own_run
    os.rename(run.parent / "user", run.parent / "moved")  # the robot file the case named is gone
    try:
        src = resolve_view_source(str(run))
        assert src.robot.name == "hanging-point" and src.result is not None
        r = cli("animate", run, "--out", tmp_path / "c.gif", "--fps", 5, "--size", "160x120")
        assert r.exit_code == 0, r.output
        assert (tmp_path / "c.gif").is_file() and "frames" in r.stdout
    finally:
        os.rename(run.parent / "moved", run.parent / "user")


def test_item1_in_memory_result_holds_its_robot_and_animates(tmp_path):
    case = load_case(hanging_case(tmp_path / "user", duration=0.03))
    res = run_case(case)
    assert res.robot is case.robot
    info = res.animate(tmp_path / "a.gif", fps=10, width=160, height=120)  # no robot argument, no case name needed
    assert info.frames >= 1 and (tmp_path / "a.gif").is_file()


def test_item1_no_robot_anywhere_names_no_command_line_flag(tmp_path):
    res = run_case(load_case(hanging_case(tmp_path / "user", duration=0.02)))
    res.robot = None
    res.metadata["case"] = "not-shipped"
    with pytest.raises(NoRobotError) as info:
        robot_for_result(res, tmp_path)
    assert "--" not in str(info.value)
    with pytest.raises(ValueError) as info:
        res.animate(tmp_path / "a.gif")
    assert "--" not in str(info.value)
    res.save(tmp_path / "bare", "run")  # saved without a robot: the command line asks for one, by its flag
    one_line_error(cli("animate", tmp_path / "bare", "--out", tmp_path / "a.gif"), "--robot MODEL|FILE")
    ok = cli("animate", tmp_path / "bare", "--out", tmp_path / "a.gif", "--robot", tmp_path / "user" / "my_robot.yaml",
             "--fps", 5, "--size", "160x120")
    assert ok.exit_code == 0, ok.output


def test_item1_robot_file_checked_against_its_result(own_run, tmp_path):
    run, _ = own_run
    bad = tmp_path / "run"
    bad.mkdir()
    for p in run.iterdir():
        (bad / p.name).write_bytes(p.read_bytes())
    (bad / "my_case.robot.yaml").write_text(HANGING.replace("mass: 0.5", "mass: 0.6"))
    with pytest.raises(ValueError, match="my_case.robot.yaml: does not match its result"):
        SimulationResult.load(bad)
    (bad / "my_case.robot.yaml").unlink()
    with pytest.raises(ValueError, match="my_case.robot.yaml: no such robot file"):
        SimulationResult.load(bad)


# --- issue 19, item 7: stored results are checked when read -------------------------------
def small_result(k: int = 6) -> SimulationResult:
    rng = np.random.default_rng(7)
    m, n = 3, 4
    return SimulationResult(
        motion="1R2T", cable_names=[f"c{i}" for i in range(n)], time=np.arange(k) * 1e-3,
        pose=rng.normal(size=(k, m)), reference=rng.normal(size=(k, m)), error=rng.normal(size=(k, m)),
        twist=rng.normal(size=(k, m)), commanded=rng.uniform(1, 9, (k, n)), actual=rng.uniform(0, 9, (k, n)),
        slack=rng.uniform(size=(k, n)) < 0.3, lam_min=rng.normal(size=k), lam_max=rng.normal(size=k) + 5,
        status=np.zeros(k, dtype=np.int64), metadata={"case": "disturbance_lbsc"},
    )


def rewrite(folder: Path, name: str, csv_text: str | None = None, meta_change=None) -> None:
    """Change a saved result and fix its manifest (the attack a checksum alone does not stop)."""
    json_path, csv_path = folder / f"{name}.json", folder / f"{name}.csv"
    meta = json.loads(json_path.read_text())
    if csv_text is not None:
        csv_path.write_text(csv_text)
        meta["csv"]["sha256"] = hashlib.sha256(csv_path.read_bytes()).hexdigest()
        meta["csv"]["rows"] = len(csv_text.splitlines()) - 1
    if meta_change is not None:
        meta_change(meta)
    json_path.write_text(json.dumps(meta))


def set_cell(folder: Path, name: str, row: int, column: str, value: str) -> None:
    lines = (folder / f"{name}.csv").read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = value
    lines[row] = ",".join(cells)
    rewrite(folder, name, "\n".join(lines) + "\n")


@pytest.mark.parametrize("column", ["t", "x", "phi_ref", "t1", "e_y", "v_phi", "t4_actual", "slack2", "lam_min",
                                    "status"])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_item7_non_finite_numbers_are_refused_where_the_format_promises_finite(tmp_path, column, value):
    small_result().save(tmp_path, "run")
    set_cell(tmp_path, "run", 3, column, value)
    if column == "lam_min" and value == "nan":  # a step without stiffness: NaN is part of the format
        assert np.isnan(SimulationResult.load(tmp_path, "run").lam_min[2])
        return
    if column == "t1" and value == "nan":  # a command the controller did not send (a plant's safe command)
        assert np.isnan(SimulationResult.load(tmp_path, "run").commanded[2, 0])
        return
    with pytest.raises(ValueError, match=f"run.csv: data row 3, column '{column}'"):
        SimulationResult.load(tmp_path, "run")


def test_item7_property_no_loaded_result_holds_a_forbidden_number(tmp_path):
    """Random cells set to random non-finite or odd values: what loads holds only finite
    numbers (NaN only in lam_min, lam_max and the commanded tensions), time strictly increasing,
    slack 0/1, integer status."""
    rng = np.random.default_rng(19)
    base = small_result(k=8)
    cols = result_module._column_names("1R2T", 4)
    values = ["nan", "inf", "-inf", "1e309", "0.5", "-1", "2", "1e-3", "0"]
    loaded = 0
    for trial in range(60):
        folder = tmp_path / f"t{trial}"
        base.save(folder, "run")
        for _ in range(int(rng.integers(1, 4))):
            set_cell(folder, "run", int(rng.integers(1, 9)), cols[int(rng.integers(len(cols)))],
                     values[int(rng.integers(len(values)))])
        try:
            r = SimulationResult.load(folder, "run")
        except ValueError as exc:
            assert "run.csv" in str(exc)
            continue
        loaded += 1
        for f in ("time", "pose", "reference", "error", "twist", "actual"):
            assert np.all(np.isfinite(getattr(r, f))), f
        assert not np.any(np.isinf(r.commanded))  # NaN: a command this controller did not send
        assert not np.any(np.isinf(r.lam_min)) and not np.any(np.isinf(r.lam_max))
        assert np.all(np.diff(r.time) > 0)
    assert 0 < loaded < 60


def test_item7_time_must_increase(tmp_path):
    small_result().save(tmp_path, "run")
    set_cell(tmp_path, "run", 4, "t", "0.001")  # equal to row 2's time
    with pytest.raises(ValueError, match="data row 4, column 't'.*increase strictly"):
        SimulationResult.load(tmp_path, "run")


def test_item7_animate_of_a_result_ending_at_inf_is_one_line(tmp_path):
    small_result().save(tmp_path, "run")
    set_cell(tmp_path, "run", 6, "t", "inf")
    one_line_error(cli("animate", tmp_path, "--out", tmp_path / "a.gif"), "column 't'")


def test_item7_zero_row_result_is_refused_by_view_and_animate(tmp_path):
    small_result(k=0).save(tmp_path, "run")
    assert len(SimulationResult.load(tmp_path, "run").time) == 0  # a valid file: a run stopped before its first step
    one_line_error(cli("view", tmp_path, "--port", 0), "no steps")
    one_line_error(cli("animate", tmp_path, "--out", tmp_path / "a.gif"), "no steps")


def nested(depth: int) -> str:
    return "[" * depth + "]" * depth


@pytest.mark.parametrize("depth", [40, 100_000])
def test_item7_deeply_nested_json(tmp_path, depth):
    small_result().save(tmp_path, "run")
    (tmp_path / "other.json").write_text(nested(depth))  # next to the result: skipped
    assert find_results(tmp_path) == ["run"]
    assert len(SimulationResult.load(tmp_path).time) == 6
    rewrite(tmp_path, "run", meta_change=lambda m: m["metadata"].update(deep="DEEP"))
    text = (tmp_path / "run.json").read_text()
    (tmp_path / "run.json").write_text(text.replace('"DEEP"', nested(depth)))  # the metadata itself nested
    with pytest.raises(ValueError, match=f"run.json: .*nested deeper than {result_module.MAX_JSON_DEPTH}"):
        SimulationResult.load(tmp_path, "run")
    one_line_error(cli("animate", tmp_path, "--out", tmp_path / "a.gif"), "nested deeper")
    one_line_error(cli("view", tmp_path, "--port", 0), "nested deeper")


def test_item7_sizes_are_checked_before_allocating(tmp_path, monkeypatch):
    small_result().save(tmp_path, "run")
    rewrite(tmp_path, "run", meta_change=lambda m: m["csv"].update(rows=10**12))
    with pytest.raises(ValueError, match="field 'csv': expected at most 2,000,000 rows"):
        SimulationResult.load(tmp_path, "run")
    rewrite(tmp_path, "run", meta_change=lambda m: m["csv"].update(rows=10**6))
    with pytest.raises(ValueError, match="says 1000000 data rows, more than a file of"):
        SimulationResult.load(tmp_path, "run")
    small_result().save(tmp_path, "run")
    monkeypatch.setattr(result_module, "MAX_RESULT_BYTES", 500)
    with pytest.raises(ValueError, match=r"run.csv: the result file is .* over the limit of"):
        SimulationResult.load(tmp_path, "run")
    monkeypatch.setattr(result_module, "MAX_METADATA_BYTES", 100)
    with pytest.raises(ValueError, match=r"run.json: the result metadata file is .* over the limit of"):
        SimulationResult.load(tmp_path, "run")
    with pytest.raises(ValueError, match="over the limit"):
        small_result().save(tmp_path / "new", "run")
    assert not (tmp_path / "new" / "run.csv").exists()


def test_item7_save_refuses_what_load_would_refuse(tmp_path):
    r = small_result()
    r.pose[2, 1] = np.nan
    with pytest.raises(ValueError, match="data row 3, column 'y'"):
        r.save(tmp_path, "run")
    assert not any(tmp_path.iterdir())


def test_item7_many_failure_messages_are_bounded(tmp_path, monkeypatch):
    monkeypatch.setattr(result_module, "MAX_SAVED_MESSAGES", 3)
    r = small_result()
    r.status[:] = 2
    r.messages = {k: f"infeasible at step {k}" for k in range(6)}
    r.save(tmp_path, "run")
    back = SimulationResult.load(tmp_path, "run")
    assert back.messages == {0: "infeasible at step 0", 1: "infeasible at step 1", 2: "infeasible at step 2"}
    assert json.loads((tmp_path / "run.json").read_text())["messages_omitted"] == 3
    assert back.solver_failures == 6


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
@pytest.mark.parametrize("which", ["run.csv", "run.json", "run.robot.yaml", "other.json"])
def test_item7_a_fifo_never_blocks_view_or_animate(tmp_path, which):
    res = small_result()
    res.robot = cdpr.models.load("paper_planar")
    res.cable_names = list(res.robot.cable_names)
    res.save(tmp_path, "run")
    (tmp_path / which).unlink(missing_ok=True)
    os.mkfifo(tmp_path / which)
    script = ("import sys; from cdpr.cli import main; "
              "sys.exit(main(['animate', sys.argv[1], '--out', sys.argv[2], '--fps', '5', '--size', '160x120']))")
    proc = subprocess.run([sys.executable, "-c", script, str(tmp_path), str(tmp_path / "a.gif")],
                          capture_output=True, text=True, timeout=120)
    if which == "other.json":  # not a result: skipped without being opened for reading
        assert proc.returncode == 0, proc.stderr
        return
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stdout + proc.stderr
    if which == "run.json":  # in a folder or named, a FIFO where a result's metadata would be is named as a FIFO
        assert "run.json: is a FIFO (named pipe), not a result metadata file" in proc.stderr
        with pytest.raises(ValueError, match="run.json: is a FIFO"):
            resolve_view_source(str(tmp_path / "run.json"))
        return
    assert f"{which}: is a FIFO" in proc.stderr
    with pytest.raises(ValueError, match="is a FIFO"):
        resolve_view_source(str(tmp_path))


def test_item7_reading_a_large_result_needs_memory_for_its_numbers_only(tmp_path):
    """The CSV is read in blocks: the peak is the result's arrays plus a block, not several
    copies of the text (a 150 MB CSV peaked at 1.9 GB before)."""
    k = 60_000
    rng = np.random.default_rng(5)
    r = small_result(k=1)
    big = SimulationResult(
        motion="1R2T", cable_names=r.cable_names, time=np.arange(k) * 1e-3, pose=rng.normal(size=(k, 3)),
        reference=rng.normal(size=(k, 3)), error=rng.normal(size=(k, 3)), twist=rng.normal(size=(k, 3)),
        commanded=rng.uniform(1, 9, (k, 4)), actual=rng.uniform(0, 9, (k, 4)), slack=np.zeros((k, 4), bool),
        lam_min=rng.normal(size=k), lam_max=rng.normal(size=k), status=np.zeros(k, np.int64))
    csv_path, _ = big.save(tmp_path, "big")
    size = csv_path.stat().st_size
    arrays = k * 28 * 8  # the parsed table (28 columns of float64)
    tracemalloc.start()
    try:
        back = SimulationResult.load(tmp_path, "big")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    np.testing.assert_array_equal(back.pose, big.pose)
    assert size > 20e6
    # the table, the result's columns copied out of it, and a block of text and its numbers
    print(f"peak {peak / 1e6:.1f} MB for a CSV of {size / 1e6:.1f} MB, arrays {arrays / 1e6:.1f} MB")
    assert peak < 2.2 * arrays + 16 * result_module._BLOCK_BYTES, (peak, arrays, size)


# --- issue 19, item 10: an event after the run's end is said ------------------------------------
def test_item10_event_after_a_shortened_run_is_said(tmp_path):
    case = hanging_case(tmp_path / "user", duration=0.2,
                        events="events:\n  - {time: 0.15, cable: north-east, kind: cable_break}\n")
    r = cli("simulate", case, "--out", tmp_path / "run", "--quiet", "--duration", "0.02")
    assert r.exit_code == 0, r.output
    line = "warning: 1 cable event(s) at or after the run's end (t = 0.02 s) not applied: north-east (index 2) breaks"
    assert line in r.stdout
    meta = SimulationResult.load(tmp_path / "run").metadata
    assert any("not applied: north-east (index 2) breaks at t = 0.15 s" in w for w in meta["warnings"])
    assert "events" not in meta


def test_item10_simulate_says_so_too(tmp_path):
    from cdpr.sim import CableEvent

    case = load_case(hanging_case(tmp_path / "user", duration=0.02))
    from cdpr.control import FeedbackLinearizationController
    from cdpr.sim import OwnPlant, simulate

    ctl = FeedbackLinearizationController(case.robot, case.trajectory, case.kp, case.kd)
    res = simulate(ctl, OwnPlant(case.robot), 0.02, 1e-3, initial_pose=case.initial_pose,
                   events=[CableEvent(0.01, 0, "cable_break"), CableEvent(0.5, 1, "cable_break")])
    assert [e["cable"] for e in res.metadata["events"]] == [0]
    assert res.metadata["warnings"] == ["1 cable event(s) at or after the run's end (t = 0.02 s) not applied: "
                                        "south-east (index 1) breaks at t = 0.5 s"]
    np.testing.assert_array_equal(res.broken[:, 0], res.time >= 0.01 - 1e-12)
    assert res.broken[:, 0].any() and not res.broken[:, 1:].any()


# --- issue 18, item 7: a broken cable is shown as broken -----------------------------------------
def test_item7_viewer_and_animation_say_broken_not_slack(tmp_path, monkeypatch):
    case = hanging_case(tmp_path / "user", duration=0.05,
                        events="events:\n  - {time: 0.02, cable: south-west, kind: cable_break}\n")
    c = load_case(case)
    c.initial_pose = np.array([0.6, 0.6, 0.5])
    from cdpr.control.trajectories import LinearTrajectory

    c.trajectory = LinearTrajectory(c.robot.motion, np.array([0.6, 0.6, 0.5]), np.zeros(3))
    res = run_case(c)
    assert res.completed and res.slack[-1, 0] and res.broken[-1, 0] and not res.slack[-1, 1:].any()
    from cdpr import animation

    kept = []
    monkeypatch.setattr(animation.plt, "close", lambda fig: kept.append(fig))
    res.animate(tmp_path / "a.gif", fps=100, width=640, height=480)  # its last frame at t = 0.04 s
    title = kept[0].axes[0].title.get_text()
    assert title.endswith("1 broken") and "slack" not in title, title
    monkeypatch.undo()
    pytest.importorskip("viser")
    from cdpr.viewer.server import Viewer

    res.save(tmp_path / "run")
    v = Viewer(resolve_view_source(str(tmp_path / "run")), port=0)
    try:
        v.time_slider.value = 0.04
        table = v._table.content
        assert "south-west" in table and "broken" in table and " slack" not in table
    finally:
        v.close()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_item7_a_fifo_robot_yaml_beside_an_older_result_or_named_is_refused(tmp_path):
    res = small_result()
    res.metadata["case"] = "not-shipped"
    res.save(tmp_path, "run")  # no robot of its own: the folder's robot.yaml would be read
    os.mkfifo(tmp_path / "robot.yaml")
    script = ("import sys\nfrom cdpr.viewer.sources import resolve_view_source\n"
              "try:\n    resolve_view_source(sys.argv[1])\nexcept ValueError as exc:\n    print(exc)\n")
    for target in (tmp_path, tmp_path / "robot.yaml"):  # beside the result; a robot file named on its own
        proc = subprocess.run([sys.executable, "-c", script, str(target)], capture_output=True, text=True,
                              timeout=120)  # a FIFO opened for reading would block here for ever
        assert "robot.yaml: is a FIFO (named pipe), not a robot file" in proc.stdout, proc.stdout + proc.stderr


def test_time_message_shows_plain_numbers(tmp_path):
    """It read "np.float64(0.0) after np.float64(0.048)"."""
    small_result().save(tmp_path, "run")
    set_cell(tmp_path, "run", 4, "t", "0.001")
    with pytest.raises(ValueError) as exc:
        SimulationResult.load(tmp_path, "run")
    assert "np.float64" not in str(exc.value) and "0.001 after" in str(exc.value)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_in_place_of_the_metadata_is_named_not_called_no_result(tmp_path):
    """A folder whose run.json is a FIFO said "no simulation result in this directory"."""
    small_result().save(tmp_path, "run")
    (tmp_path / "run.json").unlink()
    os.mkfifo(tmp_path / "run.json")
    with pytest.raises(ValueError, match=r"run\.json: is a FIFO \(named pipe\), not a result metadata file"):
        SimulationResult.load(tmp_path)


def test_commanded_minimum_leaves_out_a_broken_cable():
    """cable_break printed "commanded tensions 0 to 85.16 N": the 0 was the broken cable's."""
    from cdpr.reproduce import case_metrics

    res = small_result(k=8)
    res.commanded[:, :] = 12.0
    res.commanded[4:, 1] = 0.0
    res.metadata["events"] = [{"time": float(res.time[4]), "cable": 1, "kind": "cable_break"}]
    assert case_metrics(res, (0.0, float(res.time[-1])))["min_commanded_tension_n"] == 12.0


# --- issue 21: the torque winches' log (docs/winches.md, "In the log") ---------------------------
def winch_result(k: int = 6) -> SimulationResult:
    """:func:`small_result` with a winch log (motor angles, speeds, commanded and applied torques)."""
    import dataclasses

    rng = np.random.default_rng(21)
    n = 4
    return dataclasses.replace(small_result(k), winch_angle=rng.normal(size=(k, n)) * 10,
                               winch_speed=rng.normal(size=(k, n)) * 50, winch_torque=rng.normal(size=(k, n)) * 0.1,
                               winch_torque_applied=rng.normal(size=(k, n)) * 0.1)


def test_a_torque_runs_winch_log_round_trips(tmp_path):
    res = run_case(load_case("tracking_torque"), duration=0.05)
    assert res.has_winch_log and res.winch_angle.shape == (50, 4)
    res.save(tmp_path)
    back = SimulationResult.load(tmp_path)
    assert back.has_winch_log
    for f in ("winch_angle", "winch_speed", "winch_torque", "winch_torque_applied", "pose", "actual"):
        assert np.array_equal(getattr(back, f), getattr(res, f)), f
    assert json.loads((tmp_path / "tracking_torque.json").read_text())["winches"] is True
    header = (tmp_path / "tracking_torque.csv").read_text().splitlines()[0].split(",")
    assert header[-16:] == ([f"theta{i}" for i in range(1, 5)] + [f"omega{i}" for i in range(1, 5)]
                            + [f"tau{i}" for i in range(1, 5)] + [f"tau{i}_applied" for i in range(1, 5)])
    # a run of another winch mode has no winch log, and its file says so
    force = run_case(load_case("tracking_torque"), duration=0.02, winch_mode="force")
    assert not force.has_winch_log and force.winch_torque is None
    force.save(tmp_path / "f")
    assert not SimulationResult.load(tmp_path / "f").has_winch_log


@pytest.mark.parametrize("column", ["theta1", "omega3", "tau2", "tau4_applied"])
@pytest.mark.parametrize("value", ["nan", "inf", "x"])
def test_a_malformed_winch_column_is_refused_by_name(tmp_path, column, value):
    winch_result().save(tmp_path, "run")
    set_cell(tmp_path, "run", 2, column, value)
    with pytest.raises(ValueError, match=f"run.csv: data row 2, column '{column}'"):
        SimulationResult.load(tmp_path, "run")


def test_the_winches_field_is_checked(tmp_path):
    winch_result().save(tmp_path, "run")
    for value, match in (("yes", r"run\.json: field 'winches': expected true or false"),
                         (1, r"run\.json: field 'winches': expected true or false"),
                         (False, r"run\.csv: the columns .*unexpected \['theta1'")):
        rewrite(tmp_path, "run", meta_change=lambda m, v=value: m.update(winches=v))
        with pytest.raises(ValueError, match=match):
            SimulationResult.load(tmp_path, "run")
    # a result without the winch log whose file claims one: the columns are missing
    small_result().save(tmp_path / "p", "run")
    rewrite(tmp_path / "p", "run", meta_change=lambda m: m.update(winches=True))
    with pytest.raises(ValueError, match=r"run\.csv: the columns .*missing \['theta1'"):
        SimulationResult.load(tmp_path / "p", "run")
    # saving refuses a winch log of the wrong shape or one with an array left out
    import dataclasses

    bad = dataclasses.replace(winch_result(), winch_speed=np.zeros((6, 3)))
    with pytest.raises(ValueError, match="winches' arrays"):
        bad.save(tmp_path / "q", "run")
    with pytest.raises(ValueError, match="winches' arrays"):
        dataclasses.replace(winch_result(), winch_torque_applied=None).save(tmp_path / "q", "run")
