"""The command line: every command has --help; bad input gives one line and exit 2, no traceback."""

from __future__ import annotations

import subprocess
import sys

import mujoco
import pytest
from click.testing import CliRunner

from cdpr.cli import main

COMMANDS = ["models", "cases", "info", "simulate", "reproduce", "export-mjcf"]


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
    (["simulate", "tracking", "--duration", "-1"], "--duration must be positive"),
    (["export-mjcf", "paper_planar", "--step", "0"], "--step must be positive"),
])
def test_bad_input_is_one_line(args, match):
    r = run(*args)
    assert r.exit_code == 2
    assert match in r.output
    assert "Traceback" not in r.output


def test_malformed_robot_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nmotion: 1R2T\nplatform: {mass: -1, inertia: 1}\ncables: []\n")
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
