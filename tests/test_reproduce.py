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
    for f in ["fig6.png", "fig7.png", "fig8.png", "fig9.png", "fig9.gif", "metrics.json", "robot.yaml", "report.md",
              "sweep.png", "sweep.json", "workspace.png", "cable_break.png"] + [f"{c}.csv" for c in PAPER_CASES]:
        assert f in names, f
    assert not [n for n in names if n.endswith(".tmp") or n.startswith(".")]
    for f in ["fig6.png", "fig9.png", "sweep.png", "workspace.png"]:
        assert (outdir / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (outdir / "fig9.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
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
        assert m["min_commanded_tension_n"] == pytest.approx(tens.min())
        assert m["max_commanded_tension_n"] == pytest.approx(tens.max())
        assert m["min_stiffness_eig"] == pytest.approx(data[:, col["lam_min"]].min())
        for key in ["max_error_m", "final_error_m", "min_commanded_tension_n", "max_commanded_tension_n",
                    "min_actual_tension_n", "slack_fraction", "min_stiffness_eig",
                    "solver_failures", "paper"]:
            assert key in m


def test_paper_claims(outdir):
    c = json.loads((outdir / "metrics.json").read_text())["cases"]
    for case in PAPER_CASES:
        assert c[case]["min_commanded_tension_n"] > 0  # commanded tensions always positive
        assert c[case]["solver_failures"] == 0
    for case in ["tracking_lbsc", "disturbance_lbsc"]:
        assert c[case]["min_stiffness_eig"] >= 50.0 - 1e-6  # the bound holds all along
    assert c["tracking"]["min_stiffness_eig"] < 50.0  # ... and would not without LBSC
    assert c["tracking_lbsc"]["mean_commanded_tension_n"] > 5 * c["tracking"]["mean_commanded_tension_n"]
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
    assert sweep["length"]["mean_commanded_tension_n"][1] > sweep["length"]["mean_commanded_tension_n"][0]


# --- issue 9, item 20: commanded and actual tensions, slack ------------------------------------------------------

def test_item20_actual_tensions_and_slack_in_metrics(outdir):
    metrics = json.loads((outdir / "metrics.json").read_text())
    for case in PAPER_CASES:
        header, data = read_csv(outdir / f"{case}.csv")
        col = {h: i for i, h in enumerate(header)}
        t = data[:, col["t"]]
        w = (t >= 0.5 - 1e-12) & (t <= 1.7 + 1e-12)
        actual = data[:, [col[f"t{i}_actual"] for i in range(1, 5)]]
        commanded = data[:, [col[f"t{i}"] for i in range(1, 5)]]
        slack = data[:, [col[f"slack{i}"] for i in range(1, 5)]] > 0.5
        m = metrics["cases"][case]
        assert m["min_commanded_tension_n"] == pytest.approx(commanded.min())
        w[0] = False  # the first step logs the plant before any command
        assert m["min_actual_tension_n"] == pytest.approx(actual[w].min())
        assert m["min_actual_tension_run_n"] == pytest.approx(actual[1:].min())
        # a step counts as slack when at least one cable is slack (not the mean over cable-steps)
        assert m["slack_fraction"] == pytest.approx(slack[w].any(axis=1).mean())
        assert m["slack_fraction_run"] == pytest.approx(slack[1:].any(axis=1).mean())
    c = metrics["cases"]
    # the paper's mechanism, as the numbers show it: without LBSC cables go slack under the disturbance
    assert c["disturbance"]["slack_fraction"] > 0.3
    assert c["disturbance_lbsc"]["slack_fraction"] == 0.0
    assert c["disturbance"]["min_actual_tension_n"] == 0.0 < c["disturbance"]["min_commanded_tension_n"]


def test_item20_report_states_commanded_and_actual(outdir):
    text = (outdir / "report.md").read_text()
    m = json.loads((outdir / "metrics.json").read_text())["cases"]
    assert "tensions always positive: commanded" in text and "tensions always positive: actual (plant)" in text
    assert "Tensions always positive: yes" not in text
    assert f"{m['disturbance']['slack_fraction'] * 100:.0f}% of the window's steps" in text
    assert "at least one cable slack" in text


# --- issue 9, item 19: the report follows its numbers --------------------------------------------------------------

@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The reproduction as the issue ran it: ``cdpr reproduce paper --duration 0.3``."""
    from click.testing import CliRunner

    from cdpr.cli import main

    out = tmp_path_factory.mktemp("short")
    r = CliRunner().invoke(main, ["reproduce", "paper", "--duration", "0.3", "--out", str(out), "--quiet"],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    return out, r.stdout


def test_item19_short_run_report_does_not_claim_the_papers_window(short_run):
    out, stdout = short_run
    text = (out / "report.md").read_text()
    assert "peak position error, 0.5-1.7 s (m)" not in text and "0.5–1.7 s" not in text
    assert "agrees closely" not in text
    assert "peak position error, 0-0.299 s (the whole run" in text  # the window actually used
    assert "not comparable with the paper's" in text


def test_item19_closing_lines_follow_the_numbers(short_run):
    out, stdout = short_run
    metrics = json.loads((out / "metrics.json").read_text())
    from cdpr.reproduce import summary_lines

    lines = summary_lines(metrics)
    assert any("LBSC bound 50" in ln and "held" in ln and "NOT" not in ln for ln in lines)
    assert "\n".join(lines) in stdout
    bad = json.loads(json.dumps(metrics))
    bad["cases"]["disturbance_lbsc"]["min_stiffness_eig"] = 12.5
    bad["cases"]["disturbance_lbsc"]["bound_violations"] = 7
    steps = bad["cases"]["disturbance_lbsc"]["steps"]
    bad["cases"]["disturbance_lbsc"]["bound_held_steps"] = steps - 7
    text = "\n".join(summary_lines(bad))
    assert f"disturbance_lbsc NOT held on 7 of {steps} steps" in text and "12.5" in text


def test_item19_report_sentences_change_with_the_numbers(short_run):
    out, _ = short_run
    from cdpr.cases import load_case
    from cdpr.reproduce import EXTRA_CASES, report_text

    metrics = json.loads((out / "metrics.json").read_text())
    cases = {n: load_case(n) for n in PAPER_CASES + EXTRA_CASES}
    bounds = json.loads((out / "sweep.json").read_text())["bounds"]
    # make the numbers those of a full run in which LBSC did not help and the bound failed
    bad = json.loads(json.dumps(metrics))
    for mode in ("cases", "force_mode"):
        for n in ("disturbance", "disturbance_lbsc"):
            bad[mode][n]["window_s"] = [0.5, 1.7]
            bad[mode][n]["window_is_case_window"] = True
            bad[mode][n]["disturbance_covered"] = True
        bad[mode]["disturbance"]["max_error_m"] = 2e-3
        bad[mode]["disturbance_lbsc"]["max_error_m"] = 3e-3
    bad["cases"]["disturbance_lbsc"]["min_stiffness_eig"] = 20.0
    bad["cases"]["disturbance_lbsc"]["bound_violations"] = 300
    steps = bad["cases"]["disturbance_lbsc"]["steps"]
    bad["cases"]["disturbance_lbsc"]["bound_held_steps"] = steps - 300
    text = report_text(bad, cases, bounds)
    assert "agrees closely" not in text
    assert "LBSC raises the peak error" in text
    assert f"disturbance_lbsc NOT held on 300 of {steps} steps" in text and "stays at or above 50" not in text
    assert "peak position error, 0.5-1.7 s (m)" in text


def _failing_run(failed: slice, slack_steps: slice) -> cdpr.sim.SimulationResult:
    """100 steps of 10 ms with an LBSC bound of 50 held (lam_min 60) where solved; the steps of
    ``failed`` fail (no stiffness: NaN), cable 1 breaks at 0.5 s, cable 2 is slack on ``slack_steps``."""
    k, n = 100, 4
    actual = np.full((k, n), 10.0)
    actual[50:, 1] = 0.0
    actual[slack_steps, 2] = 0.0
    lam = np.full(k, 60.0)
    lam[failed] = np.nan
    status = np.zeros(k, dtype=np.int64)
    status[failed] = 1
    z = np.zeros((k, 2))
    return cdpr.sim.SimulationResult(
        "2T", ["c1", "c2", "c3", "c4"], np.arange(k) * 0.01, z, z, z, z, np.full((k, n), 10.0), actual,
        actual <= 0.0, lam, lam, status, completed=True,
        metadata={"sigma_min": 50.0, "control_period": 0.01,
                  "events": [{"time": 0.5, "cable": 1, "kind": "cable_break"}]})


def test_issue18_item7_report_says_what_was_measured_of_the_bound_and_a_broken_cable_is_not_slack():
    """A run with 20 failed steps: the report (and ``cdpr simulate``, through the same
    function) says the bound held on the 80 steps that succeeded, not "at every step"; the
    broken cable is not counted as slack, nor as the plant's smallest tension."""
    from pathlib import Path

    from cdpr.cli.runs import summary_lines as simulate_lines
    from cdpr.reproduce import case_metrics
    from cdpr.reproduce.report import _actual_cell, _eig_cell, _events_sentence

    res = _failing_run(slice(10, 30), slice(5, 10))
    m = case_metrics(res, (0.0, 1.0))
    assert (m["steps"], m["solved_steps"], m["bound_held_steps"], m["solver_failures"]) == (100, 80, 80, 20)
    verdict = "held on 80 of 80 steps that succeeded; 20 of 100 failed"
    assert _eig_cell(m) == f"60 (bound 50: {verdict})"
    m["events"] = res.metadata["events"]
    assert f"smallest eigenvalue 60 (LBSC bound 50: {verdict})." in _events_sentence("cable_break", m)
    assert "every step" not in _eig_cell(m) + _events_sentence("cable_break", m)
    text = "\n".join(simulate_lines("run", res, m, [], Path("out")))
    assert f"(LBSC bound 50: {verdict}); controller failures (wrench not produced) on 20 of 100 steps" in text
    # slack: the 5 steps of cable 2 among the 99 under a command, not the 50 after cable 1 broke
    assert m["slack_fraction"] == pytest.approx(5 / 99) and m["slack_fraction_run"] == pytest.approx(5 / 99)
    assert "at least one cable slack in 5% of the window's steps" in text
    whole = case_metrics(_failing_run(slice(0, 0), slice(0, 0)), (0.0, 1.0))
    assert whole["slack_fraction"] == 0.0 and whole["min_actual_tension_n"] == 10.0  # the broken cable's 0 N is not it
    assert _actual_cell(whole, True) == "yes (min 10 N)"
    assert _eig_cell(whole) == "60 (bound 50: held on all 100 steps)"
    none = case_metrics(_failing_run(slice(0, 100), slice(0, 0)), (0.0, 1.0))
    assert _eig_cell(none).endswith("(bound 50: not measured: none of the 100 steps succeeded)")


# --- issue 9, item 13: the reproduction's run length -----------------------------------------------------------------

@pytest.mark.parametrize("duration,match", [(1e-4, "shorter than one control period"), (float("inf"), "finite"),
                                            (0, "finite, positive"), (1e9, "at most 1,000,000 control steps")])
def test_item13_reproduce_refuses_bad_durations_before_writing(tmp_path, duration, match):
    out = tmp_path / "o"
    with pytest.raises(ValueError, match=match):
        reproduce_paper(out, duration=duration, sweep_bounds=[0.0], progress=False)
    assert not out.exists()


def test_item13_one_control_period_reproduces(tmp_path):
    # before: --duration 0.0001 gave zero steps and an IndexError; the shortest run allowed is one step
    m = reproduce_paper(tmp_path, duration=0.001, sweep_bounds=[0.0], progress=False)
    assert m["cases"]["disturbance"]["steps"] == 1
    assert "not comparable with the paper's" in (tmp_path / "report.md").read_text()


# --- issue 8: the runs in worker processes give the same outputs -----------------------------------------------------

def _comparable_metrics(path):
    m = json.loads(path.read_text())
    m["workspace"].pop("time_s")
    m["workspace"].pop("figure")
    return m


def test_runs_in_worker_processes_equal_the_runs_in_one(short_run, tmp_path):
    """``cdpr reproduce`` (worker processes, one per core) and ``reproduce_paper(jobs=1)``."""
    out, _ = short_run
    reproduce_paper(tmp_path, duration=0.3, progress=False, jobs=1)
    assert _comparable_metrics(out / "metrics.json") == _comparable_metrics(tmp_path / "metrics.json")
    assert (out / "report.md").read_text() == (tmp_path / "report.md").read_text()


def test_jobs_must_be_a_whole_number(tmp_path):
    with pytest.raises(ValueError, match="jobs 0: expected a whole number"):
        reproduce_paper(tmp_path, duration=0.3, jobs=0)


def test_cli_refuses_bad_jobs(tmp_path):
    from click.testing import CliRunner

    from cdpr.cli import main

    r = CliRunner().invoke(main, ["reproduce", "paper", "--jobs", "0", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--jobs 0" in r.output and not (tmp_path / "o").exists()


def test_compile_jobs_compile_the_signatures_the_runs_use():
    """In a fresh process: after the compile jobs, a run of the compiled loop (LBSC at
    r = 1) and one of the Python loop compile no other signature of the kernels they compiled."""
    import subprocess
    import sys

    code = """
from cdpr.cases import load_case, run_case
from cdpr.reproduce.run import COMPILE_GROUPS, compile_ahead
from cdpr.sim._loop_kernels import closed_loop_1d
from cdpr.sim._plant_kernels import advance_checked
from cdpr.tensions._lbsc_kernels import lbsc_1d
from cdpr.tensions._problem_kernels import factor_structure
from cdpr._dynamics_kernels import dynamics_terms
from cdpr._kinematics_kernels import position_from_coords, structure
from cdpr.control._step_kernels import pose_error
from cdpr._stiffness_kernels import derivative_blocks
kernels = (advance_checked, lbsc_1d, factor_structure, dynamics_terms, structure, pose_error, position_from_coords,
           derivative_blocks)
for g in COMPILE_GROUPS:
    compile_ahead(g)
ahead = [list(k.signatures) for k in kernels]
res = run_case(load_case("tracking_lbsc"), duration=0.05)  # the compiled loop
assert res.completed and closed_loop_1d._compiled, res.message
run_case(load_case("spatial_lbsc"), duration=0.05)  # the Python loop (its first steps fail: cables slack)
assert [list(k.signatures) for k in kernels] == ahead, (ahead, [k.signatures for k in kernels])
assert all(len(a) == 1 for a in ahead), ahead
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-3000:]


def test_unknown_compile_group():
    from cdpr.reproduce.run import compile_ahead

    with pytest.raises(ValueError, match="compile group 'nope': expected one of plant and structure, lbsc r=1"):
        compile_ahead("nope")


def _drain(schedule, workers=2):
    """Simulated workers: each takes the next ready job, the earliest started finishes
    first; returns the events ("start" or "end", key) in order."""
    events, running = [], []
    while True:
        while len(running) < workers:
            j = schedule.take()
            if j is None:
                break
            events.append(("start", j.key))
            running.append(j)
        if not running:
            return events
        j = running.pop(0)
        events.append(("end", j.key))
        schedule.finished(j)


def test_schedule_waits_for_the_compile_jobs_and_draws_first(tmp_path):
    from cdpr.reproduce.run import JobSchedule, check_reproduction, reproduction_jobs

    jobs = reproduction_jobs(check_reproduction(), [0.0, 50.0], None, None, tmp_path)
    events = _drain(JobSchedule(jobs))
    order = [k for e, k in events if e == "start"]
    assert sorted(order) == sorted(j.key for j in jobs)  # every job, once
    at = {e: i for i, e in enumerate(events)}
    assert order[:2] == ["compile plant and structure", "compile lbsc r=1"]
    # nothing starts to compile what a compile job is compiling, a run with cable events
    # starts once the first runs of both loops are done
    for run, before in [("spatial_lbsc", ["compile plant and structure"]),
                        ("tracking", ["compile plant and structure", "compile lbsc r=1"]),
                        ("workspace", ["compile plant and structure", "compile lbsc r=1"]),
                        ("cable_break", ["tracking", "spatial_lbsc"]),
                        ("point_mass_lbsc", ["spatial_lbsc"]), ("sweep length 0", ["tracking"])]:
        assert all(at[("start", run)] > at[("end", b)] for b in before), (run, events)
    # of a family's other runs, the animated one first, then those that draw, then the rest
    rest = [k for k in order if k in {"disturbance_lbsc", "tracking_lbsc", "disturbance", "sweep length 0",
                                      "tracking (force)"}]
    assert rest == ["disturbance_lbsc", "tracking_lbsc", "disturbance", "tracking (force)", "sweep length 0"]


def test_schedule_without_the_own_plant_has_no_plant_compile_job():
    from cdpr.reproduce.run import JobSchedule, check_reproduction, reproduction_jobs

    jobs = reproduction_jobs(check_reproduction(), [0.0], "mujoco", None, None)
    assert [j.key for j in jobs if j.compile] == ["compile lbsc r=1"]
    order = [k for e, k in _drain(JobSchedule(jobs), workers=3) if e == "start"]
    assert sorted(order) == sorted(j.key for j in jobs)
    assert order[:2] == ["compile lbsc r=1", "spatial_lbsc"]  # the Python loop waits for no plant compile


def test_workers_come_from_a_fork_server_with_the_runs_modules_or_are_spawned(monkeypatch):
    import multiprocessing

    from cdpr.reproduce import run

    ctx = run._worker_context()
    assert ctx.get_start_method() == "forkserver"
    assert "cdpr.reproduce.run" in run._WORKER_PRELOAD and "cdpr.plotting" in run._WORKER_PRELOAD
    real = multiprocessing.get_context

    def no_fork_server(method=None):
        if method == "forkserver":
            raise ValueError("cannot find context for 'forkserver'")
        return real(method)

    monkeypatch.setattr(multiprocessing, "get_context", no_fork_server)
    assert run._worker_context().get_start_method() == "spawn"


def test_item11_workspace_figure_takes_the_cases_trajectory():
    """The workspace figure's trajectory is read from the tracking case, not typed: change the
    case and it follows; a trajectory it cannot draw is refused by name."""
    from dataclasses import replace

    from cdpr.cases import load_case
    from cdpr.control.trajectories import LinearTrajectory
    from cdpr.reproduce.run import paper_trajectory

    case = load_case("tracking")
    ends = case.trajectory.sample([0.0, case.duration])
    got = paper_trajectory(case)
    assert got["x"] == ends[0, 0] == ends[1, 0] and got["y_start"] == ends[0, 1] and got["duration"] == case.duration
    assert got["y_start"] + got["speed"] * got["duration"] == pytest.approx(ends[1, 1], abs=1e-12)
    other = replace(case, duration=1.25, trajectory=LinearTrajectory(case.robot.motion, np.array([0.6, 0.4, 0.0]),
                                                                     np.array([0.0, 0.05, 0.0])))
    assert paper_trajectory(other) == {"x": 0.6, "y_start": 0.4, "speed": 0.05, "duration": 1.25}
    with pytest.raises(ValueError, match="case 'spatial_lbsc'.*1R2T line"):
        paper_trajectory(load_case("spatial_lbsc"))


def test_item11_report_gives_the_trajectory_of_the_case_everywhere(outdir):
    """report.md gave y = 0.5 ... 0.75 m once (a typed note) and 0.5 ... 0.7 m elsewhere."""
    import re

    from cdpr.cases import load_case

    case = load_case("tracking")
    y0, y1 = case.trajectory.sample([0.0, case.duration])[:, 1]
    text = (outdir / "report.md").read_text()
    ranges = re.findall(r"y = ([0-9.]+) \.\.\. ([0-9.]+) m", text)
    assert ranges, "the report states the trajectory"
    assert set(ranges) == {(f"{y0:g}", f"{y1:g}")}


def test_item11_circle_titles_say_how_much_of_the_circle_runs():
    """spatial_lbsc runs 2 s of a 4 s circle: its title says half a circle, not a circle."""
    from cdpr.cases import list_cases, load_case
    from cdpr.control.trajectories import CircleTrajectory

    circles = [load_case(n) for n in list_cases() if isinstance(load_case(n).trajectory, CircleTrajectory)]
    assert "spatial_lbsc" in [c.name for c in circles]
    for c in circles:
        turns = c.duration / c.trajectory.period
        words = "half a circle" if turns == 0.5 else "a full circle" if turns == 1 else None
        assert words is not None and words in c.title, (c.name, turns, c.title)


# --- issue 20: what an unmodelled pulley costs ----------------------------------------------------------------------

def test_pulley_studies_are_written_and_measured_from_their_files(outdir):
    """pulleys.png and the six runs' files; the metrics recomputed from the CSV and the robot
    files: the tension error from the logged tensions, the bound in the plant from cdpr.stiffness
    of the plant's robot at each step (a slack cable's stiffness 0), step by step."""
    from cdpr.reproduce import PULLEY_CASES
    from cdpr.sim import SimulationResult

    assert (outdir / "pulleys.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    metrics = json.loads((outdir / "metrics.json").read_text())["pulleys"]
    assert list(metrics) == PULLEY_CASES
    for name in PULLEY_CASES:
        res = SimulationResult.load(outdir, name)
        m = metrics[name]
        distinct = not name.endswith("_pulleys")  # the pulley model is the plant's robot itself
        assert (outdir / f"{name}.plant-robot.yaml").exists() == distinct
        real = res.plant_robot if distinct else res.robot
        assert real.has_pulleys and m["plant_robot"] == real.name and m["controller_model"] == res.robot.name
        w = res.window(0.5, 1.7)
        w[0] = False
        s = np.flatnonzero(w)
        err = np.abs(res.actual[s] - res.commanded[s - 1])
        assert m["max_tension_error_n"] == pytest.approx(err.max(), rel=1e-12)
        assert m["rms_tension_error_n"] == pytest.approx(np.sqrt(np.mean(err ** 2)), rel=1e-12)
        lam = []
        for i in s[::7]:
            taut = res.actual[i] > 0
            S = cdpr.stiffness(real, res.pose[i], res.actual[i], cable_stiffness=real.cable_stiffness * taut)
            lam.append(np.linalg.eigvalsh(0.5 * (S.K + S.K.T))[0])
        assert m["plant_min_eig"] <= min(lam) + 1e-9 and m["plant_min_eig"] >= min(lam) - 0.05 * abs(min(lam))
        assert m["max_error_m"] == pytest.approx(res.position_error[res.window(0.5, 1.7)].max(), rel=1e-12)


def test_pulley_studies_what_modelling_the_pulleys_buys(outdir):
    """The measured effect, as the report states it: with the pulley model the peak error and the
    tension error are smaller than ignoring the pulleys, on both robots; on IPAnema 2 the unmodelled
    pulleys drive the plant's tensions past the limits the commands keep to."""
    m = json.loads((outdir / "metrics.json").read_text())["pulleys"]
    for stem in ("pulleys_tracking", "pulleys_spatial"):
        point, homed, pulleys = (m[f"{stem}_{v}"] for v in ("point", "homed", "pulleys"))
        assert pulleys["max_error_m"] < 0.5 * point["max_error_m"], stem
        assert pulleys["rms_tension_error_n"] < point["rms_tension_error_n"], stem
        assert pulleys["max_error_m"] < homed["max_error_m"], stem
        assert all(x["completed"] and x["solver_failures"] < 50 for x in (point, homed, pulleys))
    sp = m["pulleys_spatial_point"]
    assert sp["max_actual_tension_window_n"] > sp["tension_max_n"] >= m["pulleys_spatial_pulleys"][
        "max_actual_tension_window_n"]
    text = (outdir / "report.md").read_text()
    assert "## Beyond the paper: what an unmodelled pulley costs" in text and "`pulleys.png`" in text
    for name, x in m.items():
        assert f"| `{name}` |" in text
        assert f"{x['max_tension_error_n']:.3g}, {x['rms_tension_error_n']:.3g}" in text
    assert f"over the {sp['tension_max_n']:g} N the controller keeps its commands within" in text


def test_pulley_section_follows_its_numbers():
    from cdpr.reproduce.pulleys import PULLEY_STUDIES, pulley_section

    def fake(variant, err, tens, lam):
        return {"variant": variant, "controller_model": variant, "plant_robot": "real", "max_error_m": err,
                "final_error_m": err, "max_tension_error_n": tens, "rms_tension_error_n": tens / 2,
                "max_actual_tension_window_n": 50.0, "tension_max_n": 100.0, "min_stiffness_eig": 50.0,
                "plant_min_eig": lam, "plant_bound_shortfall": max(0.0, (50.0 - lam) / 50.0), "bound": 50.0,
                "steps": 10, "solved_steps": 10, "bound_held_steps": 10, "window_s": [0.5, 1.7],
                "case_window_s": [0.5, 1.7], "window_is_case_window": True, "window_whole_run": False}
    names = PULLEY_STUDIES["paper"][1]
    lines: list[str] = []
    pulley_section(lines.append, {names[0]: fake("point", 2e-3, 4.0, 51.0), names[1]: fake("homed", 1e-3, 2.0, 49.0),
                                  names[2]: fake("pulleys", 0.5e-3, 1.0, 50.0)})
    text = "\n".join(lines)
    assert "it is 2 mm (4 times that)" in text and "homing recovers 67% of what the pulley model gains" in text
    assert "it falls below the bound (a') by up to 2.00%" in text and "49 (a')" in text
    lines = []
    pulley_section(lines.append, {names[0]: fake("point", 1e-3, 4.0, 51.0), names[1]: fake("homed", 1.2e-3, 2.0, 50.0),
                                  names[2]: fake("pulleys", 0.5e-3, 1.0, 50.0)})
    text = "\n".join(lines)
    assert "homing does not lower the peak error here" in text and "stays at or above the bound in all three" in text


def test_cli_reproduces_the_pulley_studies_alone(tmp_path):
    from click.testing import CliRunner

    from cdpr.cli import main

    out = tmp_path / "p"
    r = CliRunner().invoke(main, ["reproduce", "pulleys", "--duration", "0.2", "--out", str(out), "--quiet",
                                  "--jobs", "1"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    names = {p.name for p in out.iterdir()}
    assert {"pulleys.png", "pulleys.md", "pulleys.json", "pulleys_spatial_point.csv"} <= names
    assert "metrics.json" not in names and "fig6.png" not in names  # only the pulley studies ran
    m = json.loads((out / "pulleys.json").read_text())
    assert f"pulleys_tracking_point     peak error {m['pulleys_tracking_point']['max_error_m']:.3g} m" in r.output
    assert "## Beyond the paper: what an unmodelled pulley costs" in (out / "pulleys.md").read_text()
    bad = CliRunner().invoke(main, ["reproduce", "pulley", "--out", str(tmp_path / "q")])
    assert bad.exit_code == 2 and "the ones there are: paper, pulleys" in bad.output
