"""A lockstep plant server (``serve-plant --lockstep``): each tick waits for its command, so a
two-process run is the in-process runner's ``delay_steps=1`` run exactly, whatever the machine's
load. The real-time comparisons (test_realtime*.py) check the wall-clock loop to 0.3 mm where the
load leaves it undisturbed; these check the link itself, bit for bit, on every machine.

Every process has a bounded lifetime (``--wait``, ``--connect-timeout``, ``--timeout``, a kill at
the end); everything stays on 127.0.0.1.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from cdpr.cases import load_case
from cdpr.control import FeedbackLinearizationController
from cdpr.realtime import protocol as P
from cdpr.sim import SimulationResult, make_plant, simulate
from test_realtime import Proc, matched, two_processes
from test_realtime_hostile import Peer, Served, drive, start, valid_answer

#: s: how long either side waits for the other in these runs (a loaded machine may stall a
#: process for a while; a lockstep plant waits, it does not step on without the command)
PATIENCE = "30"


def in_process(case: str, plant: str | None = None) -> SimulationResult:
    c = load_case(case)
    ctl = FeedbackLinearizationController(c.robot, c.trajectory, c.kp, c.kd, tension_method=c.tension_method,
                                          tension_options=c.tension_options, winch_mode=c.winch_mode)
    pl = make_plant(plant or c.plant, c.real_robot, c.winch_mode, c.plant_step, c.disturbance)
    return simulate(ctl, pl, c.duration, c.control_period, initial_pose=c.initial_pose, delay_steps=1,
                    sensing=c.sensing, seed=0 if c.sensing is None else c.sensing.seed)


def lockstep_run(out: Path, case: str, *plant_args: str) -> tuple[SimulationResult, dict, Proc, Proc]:
    patient = ("--no-realtime", "--timeout", PATIENCE)
    return two_processes(out, case, (*plant_args, "--lockstep", *patient), patient)


@pytest.mark.parametrize("case, plant", [("disturbance_lbsc", "own"), ("disturbance_lbsc", "mujoco"),
                                         ("disturbance_lbsc_encoders", None), ("tracking_torque", None),
                                         ("tracking_torque_encoders", None)])
def test_a_lockstep_run_over_two_processes_is_the_in_process_run(tmp_path, case, plant):
    """Pose and encoder sensing, length and torque winches, the own plant and MuJoCo: every logged
    row the in-process run's, to rounding (the datagrams carry float64: in practice bit for bit)."""
    ref = in_process(case, plant)
    res, rec, plant_proc, ctl = lockstep_run(tmp_path, case, *(["--plant", plant] if plant else []))
    c = load_case(case)
    steps = int(round(c.duration / c.control_period))
    assert res.completed and len(res.time) == len(ref.time) == steps
    ia, ib = matched(res, ref)
    assert len(ia) == steps
    true_pose = res.pose if c.sensing is None else np.array(rec["pose"], dtype=float)[:steps]
    np.testing.assert_allclose(true_pose, ref.pose[ib], rtol=0, atol=1e-12)
    if c.sensing is not None:  # the log's pose is the controller's estimate
        assert ref.estimated_pose is not None
        np.testing.assert_allclose(res.pose[ia], ref.estimated_pose[ib], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.commanded[ia], ref.commanded[ib], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.actual[ia], ref.actual[ib], rtol=0, atol=1e-9)
    assert rec["lockstep"] is True and rec["outcome"] == "bye" and rec["counters"]["late"] == 0
    assert rec["counters"]["lost"] == rec["counters"]["malformed"] == rec["counters"]["refused"] == 0
    assert res.metadata["realtime"]["lockstep"] is True
    assert "the plant steps in lockstep" in ctl.text and "0 empty slots" in ctl.text
    assert "lockstep: the clock slipped" in plant_proc.text
    # never ahead of the wall clock: tick k no earlier than k periods after the first
    wall = np.array(rec["wall"], dtype=float)
    assert np.all(wall >= np.array(rec["steps"]) * c.control_period - 1e-6)


def test_a_lockstep_plant_waits_for_the_command_of_each_step():
    """A controller that answers late (3 periods after each state): the plant steps only on each
    command, every tick applying the command for its own step, none late, none held over."""
    served = Served(lockstep=True, timeout=5.0)
    peer = Peer(served.address)
    try:
        state = start(peer)
        seen: list[P.State] = []

        def slow(s: P.State) -> list[bytes]:
            time.sleep(0.015)  # 3 periods of 5 ms
            return valid_answer(peer)(s)

        last = drive(peer, state, 8, slow, seen)
        assert last is not None
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    steps = [s.step for s in seen]
    assert steps == list(range(state.step + 1, state.step + 9))  # one state per command, no tick without one
    assert rec.lockstep and rec.counters["late"] == 0 and rec.slipped > 8 * 0.005
    # each state reports the command sent for its step as the one it applies
    assert all(s.applied_seq in peer.valid_seqs for s in seen)


def test_a_silent_controller_gets_the_safe_command_from_a_lockstep_plant_after_the_timeout():
    """The plant waits for a missing command at most ``timeout``, then holds the safe command
    (as a wall-clock plant does) and ends the session after its safe hold."""
    served = Served(lockstep=True, timeout=0.3, safe_hold=0.05)
    peer = Peer(served.address)
    try:
        state = start(peer)
        last = drive(peer, state, 3, valid_answer(peer))
        assert last is not None
        t_silent = time.monotonic()
        seen: list[P.Message] = []
        while True:  # silence: the plant's states only
            msg = peer.receive(5.0)
            assert msg is not None, "the plant neither stepped on nor ended the session"
            seen.append(msg)
            if isinstance(msg, P.Bye) or (isinstance(msg, P.State) and msg.has(P.StateFlag.ENDED)):
                break
        waited = time.monotonic() - t_silent
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "safe" and rec.safe["silent_for"] >= 0.3 and waited >= 0.3
    states = [m for m in seen if isinstance(m, P.State)]
    # no tick between the last command's and the safe command: the first state after the
    # silence is already SAFE (the plant waited for the command instead of stepping on)
    assert states and states[0].has(P.StateFlag.SAFE) and states[0].step == last.step + 1
