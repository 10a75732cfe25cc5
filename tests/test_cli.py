"""The command line: every command has --help; bad input gives one line and exit 2, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from click.testing import CliRunner

from cdpr.cli import main

COMMANDS = ["models", "cases", "info", "simulate", "reproduce", "export-mjcf", "import-caspr", "view", "animate",
            "serve-plant", "control", "workspace"]


def run(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


@pytest.mark.parametrize("cmd", COMMANDS)
def test_help(cmd):
    r = run(cmd, "--help")
    assert r.exit_code == 0 and "Usage" in r.output


def test_version_and_listings():
    assert "0.1.0" in run("--version").output
    assert "paper_planar" in run("models").output
    assert "disturbance_lbsc" in run("cases").output


def test_info(tmp_path):
    r = run("info", "paper_planar")
    assert r.exit_code == 0
    assert "degree of redundancy 1" in r.output and "closure:      yes" in r.output


@pytest.mark.parametrize("args,match", [
    (["info", "missing.yaml"], "no such robot file"),
    (["info", "nonsense"], "no such robot file or model"),
    (["simulate", "nocase"], "no such case file or shipped case"),
    (["reproduce", "other"], "unknown study 'other'"),
    (["simulate", "tracking", "--duration", "-1"], "--duration -1 s: expected a finite, positive number"),
    (["export-mjcf", "paper_planar", "--step", "0"], "--step must be positive"),
])
def test_bad_input_is_one_line(args, match):
    r = run(*args)
    assert r.exit_code == 2
    assert match in r.output
    assert "Traceback" not in r.output


def test_malformed_robot_file(tmp_path):
    p = tmp_path / "bad.yaml"
    cables = "".join(f"  - {{anchor: [{a}], attachment: [0.0, 0.0], stiffness: 1000.0}}\n"
                     for a in ("0.0, 0.0", "1.0, 0.0", "1.0, 1.0", "0.0, 1.0"))
    p.write_text("name: x\nmotion: 1R2T\nplatform: {mass: -1, inertia: 1}\ntension_limits: [1.0, 100.0]\n"
                 "cables:\n" + cables)
    r = run("info", str(p))
    assert r.exit_code == 2 and "platform.mass" in r.output and str(p) in r.output


def test_malformed_case_file(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_text("name: c\nrobot: paper_planar\ntrajectory: {type: line, start: [0,0,0], velocity: [0,0,0]}\n"
                 "duration: 1\ncontrol_period: 0.001\nplant: {type: own, winch_mode: sideways}\n"
                 "controller: {kp: 1, kd: 1}\n")
    r = run("simulate", str(p))
    assert r.exit_code == 2 and "plant.winch_mode" in r.output


def test_bad_option_value():
    r = CliRunner().invoke(main, ["reproduce", "paper", "--plant", "nastran"])
    assert r.exit_code == 2 and "nastran" in r.output


def test_export_mjcf_loads_in_mujoco(tmp_path):
    out = tmp_path / "robot.xml"
    r = run("export-mjcf", "ipanema2", "--mode", "length", "--out", str(out))
    assert r.exit_code == 0, r.output
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.ntendon == 8 and model.nu == 8


def test_simulate_writes_files(tmp_path):
    r = run("simulate", "disturbance_lbsc", "--duration", "0.2", "--out", str(tmp_path), "--quiet")
    assert r.exit_code == 0, r.output
    assert {p.name for p in tmp_path.iterdir()} >= {"disturbance_lbsc.csv", "disturbance_lbsc.json",
                                                     "disturbance_lbsc.png"}


def test_console_script_runs_as_a_program():
    r = subprocess.run([sys.executable, "-m", "cdpr", "info", "missing.yaml"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "cdpr: error:" in r.stderr


# --- issue 9 -----------------------------------------------------------------------------------------------------

def run_split(*args):
    """Invoke the CLI; stdout and stderr apart (click >= 8.2 keeps them separate)."""
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def assert_one_line_error(r, *fragments):
    assert r.exit_code == 2, r.output
    err = r.stderr.strip()
    assert err.startswith("cdpr: error:") and "\n" not in err, err
    assert r.stdout == "", r.stdout  # nothing printed before the error
    for f in fragments:
        assert f in err, (f, err)


CASE_TEXT = ("name: {name}\nrobot: paper_planar\n"
             "trajectory: {{type: line, start: [0.55, 0.5, 0.0], velocity: [0.0, 0.1, 0.0]}}\n"
             "duration: 0.01\ncontrol_period: 0.001\nplant: {{type: own, step: 0.0001, winch_mode: length}}\n"
             "controller: {{kp: 100.0, kd: 20.0, tension_method: lp}}\n")


@pytest.mark.parametrize("name", ["../../escape", "/tmp/cdpr_escape_abs", "sub/dir"])
def test_item10_case_name_cannot_write_outside_out(tmp_path, name):
    case = tmp_path / "cases" / "c.yaml"
    case.parent.mkdir()
    case.write_text(CASE_TEXT.format(name=f'"{name}"'))
    out = tmp_path / "a" / "b" / "out"
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    r = run_split("simulate", str(case), "--out", str(out), "--quiet")
    assert_one_line_error(r, "field 'name'", name)
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    assert not (tmp_path / "escape.csv").exists() and not (tmp_path / "a" / "escape.csv").exists()


@pytest.mark.parametrize("args,fragments", [
    (["simulate", "tracking", "--duration", "inf"], ["--duration inf", "finite"]),
    (["simulate", "tracking", "--duration", "nan"], ["--duration nan", "finite"]),
    (["simulate", "tracking", "--duration", "1e9"], ["--duration 1e+09", "at most 1,000,000 control steps"]),
    (["simulate", "tracking", "--duration", "0.0001"], ["--duration 0.0001", "one control period (0.001 s)"]),
    (["simulate", "tracking", "--duration", "0"], ["--duration 0", "finite, positive"]),
    (["reproduce", "paper", "--duration", "inf"], ["--duration inf", "finite"]),
    (["reproduce", "paper", "--duration", "1e9"], ["--duration 1e+09", "at most 1,000,000 control steps"]),
    (["reproduce", "paper", "--duration", "0.0001"], ["--duration 0.0001", "one control period"]),
])
def test_item13_durations_are_one_line_errors(tmp_path, args, fragments):
    r = run_split(*args, "--out", str(tmp_path / "o"), "--quiet")
    assert_one_line_error(r, *fragments)
    assert not (tmp_path / "o").exists()


def test_item13_tiny_plant_step_in_a_case_file(tmp_path):
    case = tmp_path / "c.yaml"
    case.write_text(CASE_TEXT.format(name="c").replace("step: 0.0001", "step: 1.0e-9").replace(
        "duration: 0.01", "duration: 2.0"))
    r = run_split("simulate", str(case), "--out", str(tmp_path / "o"), "--quiet")
    assert_one_line_error(r, "plant.step", "at most 10,000,000 plant steps")


@pytest.mark.parametrize("args,fragments", [
    (["info", "paper_planar", "--pose", "a,b,c"], ["--pose", "'a,b,c'", "3 comma-separated numbers"]),
    (["info", "paper_planar", "--pose", "1,2"], ["--pose", "'1,2'", "3 comma-separated numbers", "1R2T", "got 2"]),
    (["info", "paper_planar", "--pose", "0.5,0.5,nan"], ["--pose", "finite"]),
    (["info", "planar_point", "--pose", "0,0"], ["--pose", "'0,0'"]),  # on an anchor: a zero-length cable
    (["info", "paper_planar", "--tension", "-5"], ["--tension -5", "N"]),
    (["info", "paper_planar", "--tension", "inf"], ["--tension inf"]),
    (["info", "paper_planar", "--tension", "nan"], ["--tension nan"]),
])
def test_item14_info_bad_values_print_nothing_but_one_line(args, fragments):
    assert_one_line_error(run_split(*args), *fragments)


def test_item14_info_good_pose_and_tension():
    r = run_split("info", "paper_planar", "--pose", "0.55,0.6,0.05", "--tension", "10")
    assert r.exit_code == 0, r.output
    assert "stiffness at 10 N per cable" in r.stdout and "0.05" in r.stdout


def test_item14_binary_file_and_directory_given_to_simulate(tmp_path):
    binary = tmp_path / "blob.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    assert_one_line_error(run_split("simulate", str(binary), "--quiet", "--out", str(tmp_path / "o")), str(binary))
    d = tmp_path / "folder.yaml"
    d.mkdir()
    assert_one_line_error(run_split("simulate", str(d), "--quiet", "--out", str(tmp_path / "o")), str(d),
                          "directory")
    assert not (tmp_path / "o").exists()


def test_item19_simulate_closing_lines_follow_the_run(tmp_path):
    r = run_split("simulate", "disturbance_lbsc", "--duration", "0.05", "--out", str(tmp_path), "--quiet")
    assert r.exit_code == 0, r.output
    out = r.stdout
    # a 0.05 s run does not reach the case's 0.5-1.7 s window: the label says what was measured
    assert "over 0.5-1.7 s" not in out and "over 0-0.049 s (the whole run" in out
    assert "commanded tensions" in out and "actual (plant) tensions" in out
    assert "LBSC bound 50: held" in out


@pytest.mark.parametrize("args,fragment", [
    (["simulate", "tracking", "--plant", "foo"], "Invalid value for '--plant'"),
    (["info", "paper_planar", "--tension", "abc"], "Invalid value for '--tension'"),
    (["nosuchcommand"], "No such command"),
])
def test_usage_errors_are_one_line_too(args, fragment):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "cdpr", *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("cdpr: error: ") and fragment in lines[0], proc.stderr


# --- issue 18, items 7 and 10: the summary says what was measured, and which plant ran -----------
_HANGING = """\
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
"""


def _hanging_case(tmp_path, robot=_HANGING, extra="", sigma=10.0):
    (tmp_path / "r.yaml").write_text(robot)
    (tmp_path / "c.yaml").write_text(f"""\
name: c
title: hanging point holding a pose
robot: r.yaml
trajectory: {{type: line, start: [0.6, 0.6, 0.5], velocity: [0.0, 0.0, 0.0]}}
initial_pose: [0.6, 0.6, 0.5]
duration: 0.05
control_period: 0.001
metrics_window: [0.0, 0.05]
plant: {{type: own, step: 0.0001, winch_mode: force}}
controller: {{kp: 100.0, kd: 20.0, tension_method: lbsc, tension_options: {{sigma_min: {sigma}}}}}
""" + extra)
    return tmp_path / "c.yaml"


def test_item7_bound_held_on_the_steps_that_succeeded(tmp_path):
    weak = _HANGING.replace("[0.5, 100.0]", "[0.5, 1.0]")  # 4 x 1 N cannot hold 0.5 kg
    r = run_split("simulate", str(_hanging_case(tmp_path, weak)), "--out", str(tmp_path / "o"), "--quiet")
    assert r.exit_code == 1, r.output
    assert "LBSC bound 10: not measured: none of the 50 steps succeeded" in r.stdout
    assert "controller failures (wrench not produced) on 50 of 50 steps" in r.stdout and ": held" not in r.stdout
    assert "NOT COMPLETED: " in r.stdout.splitlines()[0]
    ok = run_split("simulate", str(_hanging_case(tmp_path)), "--out", str(tmp_path / "o"), "--quiet")
    assert ok.exit_code == 0, ok.output
    assert "LBSC bound 10: held on all 50 steps" in ok.stdout
    assert "controller failures (wrench not produced) on 0 of 50 steps" in ok.stdout
    high = run_split("simulate", str(_hanging_case(tmp_path, sigma=1e6)), "--out", str(tmp_path / "o"), "--quiet")
    # an unreachable bound: the tensions still produce the wrench (not a failure), and the bound was measured
    # on every step (it read "not measured: none of the 50 steps succeeded" beside "completed")
    assert high.exit_code == 0, high.output
    assert "LBSC bound 1e+06: NOT held on 50 of 50 steps" in high.stdout, high.stdout
    assert "controller failures (wrench not produced) on 0 of 50 steps" in high.stdout, high.stdout


def test_item7_a_broken_cable_is_reported_broken_not_slack(tmp_path):
    event = "events:\n  - {time: 0.02, cable: south-west, kind: cable_break}\n"
    r = run_split("simulate", str(_hanging_case(tmp_path, extra=event)), "--out", str(tmp_path / "o"), "--quiet")
    assert r.exit_code == 0, r.output
    assert "at least one cable slack in 0% of the window's steps (not counting the broken: south-west (index 0) " \
           "breaks at t = 0.02 s)" in r.stdout, r.stdout
    from cdpr.sim import SimulationResult

    res = SimulationResult.load(tmp_path / "o")
    assert res.slack[:, 0].sum() >= 29 and np.array_equal(res.broken[:, 0], res.time >= 0.02 - 1e-12)


def test_item10_simulate_says_which_plant_ran(tmp_path):
    r = run_split("simulate", str(_hanging_case(tmp_path)), "--out", str(tmp_path / "o"), "--quiet",
                  "--plant", "mujoco")
    assert r.exit_code == 0, r.output
    assert r.stdout.splitlines()[0] == "c: completed (mujoco plant, force winches, step 0.0001 s)"
    meta = json.loads((tmp_path / "o" / "c.json").read_text())["metadata"]
    assert meta["plant"] == "mujoco" and meta["plant_step"] == 1e-4


# --- usage errors read like every other error; file outputs need their folder ------------------
@pytest.mark.parametrize("args,message,command", [
    # click raised this one with no context: the line read 'cdpr: error: cdpr: Option ...'
    (["info", "paper_planar", "--lbsc"], "Option '--lbsc' requires an argument", "cdpr info"),
    (["info", "paper_planar", "--method", "foo"], "Invalid value for '--method': 'foo' is not one of", "cdpr info"),
    (["info"], "Missing argument 'ROBOT'", "cdpr info"),
    (["export-mjcf", "paper_planar", "--step", "abc"], "Invalid value for '--step'", "cdpr export-mjcf"),
    (["import-caspr", "b.xml", "c.xml", "--stiffness"], "Option '--stiffness' requires an argument",
     "cdpr import-caspr"),
    (["simulate", "tracking", "--bogus"], "No such option '--bogus'", "cdpr simulate"),
    (["nosuchcommand"], "No such command 'nosuchcommand'", "cdpr"),
    (["--bogus"], "No such option '--bogus'", "cdpr"),  # the group's own option: was click's 3-line usage text
])
def test_usage_errors_have_one_prefix_and_name_the_command(args, message, command):
    r = run_split(*args)
    assert_one_line_error(r, message)
    err = r.stderr.strip()
    # one prefix, 'cdpr: error: ', then click's words, then where to look; never 'python -m cdpr'
    assert err.startswith(f"cdpr: error: {message}") and err.endswith(f"(see '{command} --help')"), err
    assert err.count("cdpr: error:") == 1 and "python -m" not in err


def test_usage_error_in_a_real_process_names_cdpr_not_python():
    proc = subprocess.run([sys.executable, "-m", "cdpr", "info", "paper_planar", "--lbsc"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == "cdpr: error: Option '--lbsc' requires an argument (see 'cdpr info --help')\n"


def test_plain_cdpr_still_shows_the_help():
    r = run_split()
    assert r.exit_code in (0, 2) and "Commands:" in r.output and "error" not in r.output


@pytest.mark.parametrize("where", ["missing", "file"])
def test_export_mjcf_needs_the_folder_of_its_output(tmp_path, where):
    """``--out /nonexistent/dir/x.xml`` made the folders; a file output refuses a missing folder."""
    parent = tmp_path / "no" / "such" if where == "missing" else tmp_path / "a-file"
    if where == "file":
        parent.write_text("")
    out = parent / "x.xml"
    r = run_split("export-mjcf", "planar_point", "--out", str(out))
    assert_one_line_error(r, "--out", str(out), "does not exist" if where == "missing" else "is not a folder")
    assert not (tmp_path / "no").exists() and not out.exists()
    ok = run_split("export-mjcf", "planar_point", "--out", str(tmp_path / "x.xml"))
    assert ok.exit_code == 0 and (tmp_path / "x.xml").is_file()
