"""Controller and plant in separate processes, on the loopback interface only: the paper's
disturbance case against the in-process runner, fault injection, killed peers, CLI errors.

Every process is started with a bounded lifetime (``--wait``, ``--connect-timeout``,
``--duration``, and a kill at the end of each test); every wait here has a timeout.
Wall-clock pacing is noisy on a shared 2-core machine, so nothing here asserts a
timing: logs are compared by their time stamps and the ordering of recorded events.
"""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cdpr.cases import load_case
from cdpr.cli import main
from cdpr.control import FeedbackLinearizationController
from cdpr.realtime import FaultyLink
from cdpr.realtime import protocol as P
from cdpr.robot_file import robot_to_dict
from cdpr.sim import SimulationResult, make_plant, simulate
from cdpr.viewer.sources import resolve_view_source, robot_for_result

CASE = "disturbance_lbsc"
STARTUP = 240.0  # s: a cold numba cache compiles the kernels first (cached afterwards)
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
#: the silence either side of a real-time comparison bears before it stops: 1 s, not the 0.1 s
#: default, so a load spike on a shared machine delays the run instead of ending it (the faults
#: and the timeouts have tests of their own)
PATIENT = ("--timeout", "1")


class Proc:
    """A ``cdpr`` subprocess whose output lines are read by threads (never blocking a test)."""

    def __init__(self, *args: str) -> None:
        self.args = args
        self.p = subprocess.Popen([sys.executable, "-m", "cdpr", *args], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, env=ENV)
        self.lines: queue.Queue[str] = queue.Queue()
        self.out: list[str] = []
        self.err: list[str] = []
        for pipe, store in ((self.p.stdout, self.out), (self.p.stderr, self.err)):
            threading.Thread(target=self._read, args=(pipe, store), daemon=True).start()

    def _read(self, pipe, store) -> None:
        for line in pipe:
            store.append(line)
            self.lines.put(line)

    def wait_for(self, pattern: str, timeout: float = STARTUP) -> re.Match:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                if self.p.poll() is not None and self.lines.empty():
                    break
                continue
            m = re.search(pattern, line)
            if m:
                return m
        self.kill()
        raise AssertionError(f"no line matching {pattern!r} from {self.args}: {''.join(self.out + self.err)}")

    def wait(self, timeout: float = STARTUP) -> int:
        try:
            rc = self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"{self.args} did not end by itself within {timeout} s") from None
        time.sleep(0.05)  # let the reader threads take the last lines
        return rc

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(timeout=10)

    @property
    def text(self) -> str:
        return "".join(self.out + self.err)


def start_plant(tmp: Path, *extra: str) -> tuple[Proc, int]:
    plant = Proc("serve-plant", *extra, "--port", "0", "--no-realtime", "--wait", str(STARTUP),
                 "--out", str(tmp / "plant"))
    m = plant.wait_for(r"listening on udp://127\.0\.0\.1:(\d+)")
    return plant, int(m.group(1))


def control(tmp: Path, port: int, *extra: str) -> Proc:
    return Proc("control", *extra, "--plant", f"udp://127.0.0.1:{port}", "--no-realtime",
                "--connect-timeout", str(STARTUP), "--out", str(tmp / "ctl"))


def two_processes(out: Path, case: str, plant_args: tuple[str, ...] = (), control_args: tuple[str, ...] = ()
                  ) -> tuple[SimulationResult, dict, Proc, Proc]:
    """``cdpr serve-plant CASE`` and ``cdpr control CASE`` against it (any free port, the
    product's default scheduling, the extra arguments given), both run to their end with exit
    status 0; returns the controller's log, the plant's record and both processes (their text)."""
    plant = Proc("serve-plant", case, *plant_args, "--port", "0", "--wait", str(STARTUP), "--out", str(out / "plant"))
    port = int(plant.wait_for(r"listening on udp://127\.0\.0\.1:(\d+)").group(1))
    ctl = Proc("control", case, *control_args, "--plant", f"udp://127.0.0.1:{port}", "--connect-timeout",
               str(STARTUP), "--out", str(out / "ctl"))
    try:
        assert ctl.wait() == 0, ctl.text
        assert plant.wait() == 0, plant.text
    finally:
        ctl.kill()
        plant.kill()
    res = SimulationResult.load(out / "ctl", case)
    return res, json.loads((out / "plant" / "plant.json").read_text()), plant, ctl


def in_process(plant: str, duration: float | None = None) -> SimulationResult:
    c = load_case(CASE)
    ctl = FeedbackLinearizationController(c.robot, c.trajectory, c.kp, c.kd, tension_method=c.tension_method,
                                          tension_options=c.tension_options, winch_mode=c.winch_mode)
    pl = make_plant(plant, c.robot, c.winch_mode, c.plant_step, c.disturbance)
    return simulate(ctl, pl, duration or c.duration, c.control_period, initial_pose=c.initial_pose, delay_steps=1)


def peak(res: SimulationResult, start: float, end: float) -> float:
    return float(res.position_error[res.window(start, end)].max())


def matched(a: SimulationResult, b: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """Row indices of ``a`` and ``b`` with the same time stamp (to 1 us)."""
    ka = np.round(a.time * 1e6).astype(np.int64)
    kb = np.round(b.time * 1e6).astype(np.int64)
    common, ia, ib = np.intersect1d(ka, kb, return_indices=True)
    return ia, ib


def disturbed(rec: dict) -> bool:
    """Whether the machine's load disturbed a run: more than 1 % of the plant's ticks late or
    of the commands late (each costs the loop one more period of delay at that step)."""
    ticks = max(1, len(rec["steps"]))
    return rec["counters"]["overruns"] > 0.01 * ticks or rec["counters"]["late"] > 0.01 * ticks


def skip_if_the_load_decided(met: bool, rec: dict, what: str) -> None:
    """A real-time run that missed its tolerance on its last try while the machine's load
    disturbed it (``disturbed``) says nothing about the link: skipped, saying so with the
    counters. Undisturbed, it must meet it; test_realtime_lockstep.py checks the same runs
    bit for bit whatever the load."""
    if not met and disturbed(rec):
        pytest.skip(f"{what}: the machine's load disturbed every try (plant counters {rec['counters']}); "
                    "the lockstep runs check the two-process loop exactly")


@pytest.mark.parametrize("plant_kind", ["own", "mujoco"])
def test_two_processes_match_the_in_process_run(tmp_path, plant_kind):
    """The issue's check, with the product's default scheduling (SCHED_FIFO and pinning where
    allowed). A run the machine's load visibly disturbed (see ``disturbed``) and that misses
    the 0.3 mm gets one more try; the last try must meet it, unless the load disturbed it too
    (then skipped, saying so: ``skip_if_the_load_decided``)."""
    ref = in_process(plant_kind)
    c = load_case(CASE)
    for attempt in range(2):
        out = tmp_path / f"try{attempt}"
        res, rec, plant, ctl = two_processes(out, CASE, ("--plant", plant_kind, *PATIENT), PATIENT)
        # the summary says what was measured of the bound, as `cdpr simulate` does
        assert "LBSC bound 50 (at the commanded tensions): held on" in ctl.text, ctl.text
        gap = abs(peak(res, *c.metrics_window) - peak(ref, *c.metrics_window))
        if gap <= 0.3e-3 or not disturbed(rec) or attempt == 1:
            break
    skip_if_the_load_decided(gap <= 0.3e-3, rec, f"{plant_kind} plant, gap {gap * 1e3:.3f} mm")
    assert gap <= 0.3e-3, (gap, rec["counters"])
    assert res.completed and len(res.time) == len(ref.time) == 2000
    ia, ib = matched(res, ref)
    assert len(ia) == 2000
    np.testing.assert_allclose(res.reference[ia], ref.reference[ib], atol=1e-12)
    # the timing spans the states taken up, to the one that ended the run (under load, a step past 1999)
    assert 2000 <= res.metadata["realtime"]["timing"]["steps"] <= 2000 + rec["counters"]["late"] + 1
    assert res.metadata["realtime"]["controller_counters"]["malformed"] == 0
    timing = (out / "ctl" / f"{CASE}_timing.csv").read_text().splitlines()
    assert timing[0].startswith("step,scheduled,start")
    assert len(timing) == 1 + res.metadata["realtime"]["timing"]["cycles"]  # one row per cycle
    assert "period error" in ctl.text and "round trip" in ctl.text and "deadline misses" in ctl.text
    counts = rec["counters"]
    assert rec["outcome"] == "bye" and counts["received"] > 0
    assert counts["lost"] == counts["duplicated"] == counts["out_of_order"] == counts["foreign"] == 0
    assert "SCHED_FIFO" in plant.text and "SCHED_FIFO" in ctl.text  # what it did about scheduling is said


def _faulty_run(tmp_path: Path) -> tuple[SimulationResult, dict, FaultyLink]:
    """1.2 s of the case through a lossy relay, with garbage, an intruder and its command."""
    plant, port = start_plant(tmp_path, CASE)
    link = FaultyLink(("127.0.0.1", port), drop=0.05, duplicate=0.03, reorder=0.03, seed=5).start()
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        ctl = control(tmp_path, link.address[1], CASE, "--duration", "1.2")
        ctl.wait_for("running: session")
        time.sleep(0.2)
        link.inject("to_plant", b"\x00garbage" * 5)
        link.inject("to_controller", b"CDPR\x01\x00\x07" + b"\x00" * 30)  # an unknown kind
        hello = P.encode(P.Hello(1, 0.0, 3, 4, 0.001, "length"))
        intruder.sendto(hello, ("127.0.0.1", port))  # another address: counted and dropped
        cmd = P.encode(P.CommandMessage(10 ** 6, 0.0, 0, 0, 0.0, "length", 0, np.full(4, 100.0), np.zeros(4)))
        intruder.sendto(cmd, ("127.0.0.1", port))
        assert ctl.wait() == 0, ctl.text
        assert plant.wait() == 0, plant.text
    finally:
        intruder.close()
        link.stop()
        ctl.kill()
        plant.kill()
    res = SimulationResult.load(tmp_path / "ctl", CASE)
    return res, json.loads((tmp_path / "plant" / "plant.json").read_text()), link


def test_faults_are_counted_and_the_loop_holds(tmp_path):
    """A run the machine's load visibly disturbed (see ``disturbed``) and whose peak error
    misses the in-process one by more than 0.5 mm gets one more try; the last must meet it (or
    is skipped on the gap, saying so, when the load disturbed it too)."""
    ref = in_process("own", 1.2)
    for attempt in range(2):
        res, rec, link = _faulty_run(tmp_path / f"try{attempt}")
        gap = abs(peak(res, 0.5, 1.2) - peak(ref, 0.5, 1.2))
        if gap <= 0.5e-3 or not disturbed(rec) or attempt == 1:
            break
    rt = res.metadata["realtime"]
    mine, theirs = rt["controller_counters"], rt["plant_counters"]
    final = rec["counters"]
    for counts in (mine, final):
        assert counts["lost"] > 0 and counts["duplicated"] > 0 and counts["out_of_order"] > 0
        assert counts["malformed"] >= 1
    assert final["foreign"] >= 2 and theirs["received"] <= final["received"]
    assert link.counts["to_plant"]["dropped"] > 0 and link.counts["to_controller"]["dropped"] > 0
    assert res.completed and 0.9 * 1200 <= len(res.time) < 1200  # states were lost, most came
    assert 10 ** 6 not in rec["applied"]  # the intruder's command (100 N, seq 10**6) was never applied
    skip_if_the_load_decided(gap <= 0.5e-3, rec, f"lossy link, gap {gap * 1e3:.3f} mm")
    assert gap <= 0.5e-3, (gap, final)  # the loop holds
    assert np.all(np.diff(res.time) > 0)


def test_killed_controller_gets_the_safe_command(tmp_path):
    plant, port = start_plant(tmp_path, CASE, "--timeout", "0.05", "--safe-hold", "0.2")
    ctl = control(tmp_path, port, CASE, "--duration", "20")
    try:
        ctl.wait_for("running: session")
        time.sleep(1.0)
        ctl.p.send_signal(signal.SIGKILL)
        assert plant.wait(60) == 1, plant.text
    finally:
        ctl.kill()
        plant.kill()
    assert "safe command applied (holding the last rest lengths)" in plant.text
    rec = json.loads((tmp_path / "plant" / "plant.json").read_text())
    assert rec["outcome"] == "safe"
    safe = rec["safe"]
    # engaged at the first tick after the timeout ran out: compare the recorded stamps
    assert safe["previous_tick"] < safe["last_command"] + safe["timeout"] <= safe["engaged"]
    assert safe["command"] == safe["command_before"] and safe["command"]["mode"] == "length"
    flags = np.array(rec["flags"])
    engaged = int(np.argmax(flags & P.StateFlag.SAFE))
    # (how many steps ran before depends on the machine's load; some did)
    assert engaged > 10 and np.all(flags[engaged:] & P.StateFlag.SAFE) and not np.any(flags[:engaged] & 4)
    assert rec["steps"][engaged] == safe["step"] and flags[-1] & P.StateFlag.ENDED


def test_killed_plant_stops_the_controller_with_its_log(tmp_path):
    plant, port = start_plant(tmp_path, CASE)
    ctl = control(tmp_path, port, CASE, "--duration", "20", "--timeout", "0.1")
    try:
        ctl.wait_for("running: session")
        time.sleep(1.5)  # a cold numba cache compiles the first steps' kernels first: give it time
        plant.p.send_signal(signal.SIGKILL)
        assert ctl.wait(60) == 1, ctl.text
    finally:
        ctl.kill()
        plant.kill()
    assert "no state from the plant" in ctl.text and "Traceback" not in ctl.text
    res = SimulationResult.load(tmp_path / "ctl", CASE)
    assert not res.completed and "no state from the plant" in res.message and "log up to then is kept" in res.message
    # the log up to the plant's death is kept (how many steps depends on the machine's load)
    assert len(res.time) >= 10 and np.all(np.isfinite(res.pose))
    timing = (tmp_path / "ctl" / f"{CASE}_timing.csv").read_text().splitlines()
    assert len(timing) >= 10
    # the log carries the robot it ran on (issue 18: a result carries its robot), so that
    # `cdpr view DIR` and `cdpr animate DIR` find it with no case name to look it up by
    assert (tmp_path / "ctl" / f"{CASE}.robot.yaml").is_file() and res.robot is not None
    assert robot_to_dict(res.robot) == robot_to_dict(load_case(CASE).robot)
    res.metadata["case"] = "not-shipped"
    assert robot_for_result(res, None) is res.robot
    assert resolve_view_source(str(tmp_path / "ctl")).robot.name == res.robot.name
    out = CliRunner().invoke(main, ["animate", str(tmp_path / "ctl"), "--out", str(tmp_path / "a.gif"), "--fps", "5",
                                    "--size", "160x120"])
    assert out.exit_code == 0, out.output
    assert (tmp_path / "a.gif").is_file()


def test_refused_session_is_one_line_exit_2(tmp_path):
    plant, port = start_plant(tmp_path, CASE, "--winch-mode", "force", "--wait", "30")
    try:
        r = CliRunner().invoke(main, ["control", CASE, "--plant", f"udp://127.0.0.1:{port}", "--no-realtime",
                                      "--connect-timeout", "30", "--out", str(tmp_path / "c")])
    finally:
        plant.kill()
    errors = [ln for ln in r.output.splitlines() if ln.startswith("cdpr: error:")]
    assert r.exit_code == 2 and len(errors) == 1 and "refused the session" in errors[0] and "force" in errors[0]
    assert "Traceback" not in r.output


def test_a_period_the_plant_cannot_serve_is_refused_in_one_line(tmp_path):
    """--rate 5 asks for 0.2 s periods, longer than the plant's 0.1 s silence timeout."""
    plant, port = start_plant(tmp_path, CASE, "--wait", "30")
    try:
        r = CliRunner().invoke(main, ["control", CASE, "--plant", f"udp://127.0.0.1:{port}", "--no-realtime",
                                      "--rate", "5", "--connect-timeout", "30", "--out", str(tmp_path / "c")])
    finally:
        plant.kill()
    errors = [ln for ln in r.output.splitlines() if ln.startswith("cdpr: error:")]
    assert r.exit_code == 2 and len(errors) == 1 and "period 0.2 s is outside" in errors[0], r.output


@pytest.mark.parametrize("args,match", [
    (["serve-plant", "nope"], "no such case, robot file or model"),
    (["serve-plant", CASE, "--port", "70000"], "--port"),
    (["serve-plant", CASE, "--bind", "example.com"], "--bind"),
    (["serve-plant", CASE, "--timeout", "0"], "--timeout"),
    (["serve-plant", CASE, "--safe-tension", "-1"], "--safe-tension"),
    (["serve-plant", CASE, "--safe-tension", "1e4"], "within every cable's limits"),  # the plant would refuse it
    (["control", CASE, "--plant", "http://127.0.0.1:5"], "udp://HOST:PORT"),
    (["control", CASE, "--plant", "udp://127.0.0.1:5005", "--rate", "-5"], "--rate"),
    (["control", CASE, "--plant", "udp://127.0.0.1:5005", "--duration", "nan"], "--duration"),
    (["control", "nope", "--plant", "udp://127.0.0.1:5005"], "no such case"),
])
def test_bad_input_is_one_line_exit_2(args, match):
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, r.output
    assert match in r.output and len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_no_plant_listening_is_one_line_exit_2(tmp_path):
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))  # a port of ours that answers nothing
    port = probe.getsockname()[1]
    try:
        r = CliRunner().invoke(main, ["control", CASE, "--plant", f"udp://127.0.0.1:{port}", "--no-realtime",
                                      "--connect-timeout", "0.3", "--out", str(tmp_path)])
    finally:
        probe.close()
    errors = [ln for ln in r.output.splitlines() if ln.startswith("cdpr: error:")]
    assert r.exit_code == 2 and len(errors) == 1 and "no answer from a plant" in errors[0]
    assert not (tmp_path / f"{CASE}.csv").exists()


def test_plant_without_a_controller_ends_by_itself():
    r = CliRunner().invoke(main, ["serve-plant", "paper_planar", "--port", "0", "--no-realtime", "--wait", "0.3"])
    assert r.exit_code == 1 and "listening on udp://127.0.0.1:" in r.output and "no HELLO within 0.3 s" in r.output


@pytest.mark.parametrize("cmd", ["serve-plant", "control"])
def test_help(cmd):
    r = CliRunner().invoke(main, [cmd, "--help"])
    assert r.exit_code == 0 and "Usage" in r.output and "--no-realtime" in r.output
