"""Encoder sensing across processes (issue 21, "Across processes"; docs/protocol.md, version 3):
the encoder STATE's bytes, hostile encoder states, the plant server's counts against the
definition, the estimator's bridge over lost states, and the two-process run of
``disturbance_lbsc_encoders`` against the in-process run with ``delay_steps=1``.

Everything runs on 127.0.0.1; every socket read has a timeout, every session ends by itself
(a BYE, the plant's ``wait``, ``--duration``), every thread is joined with a timeout and every
subprocess killed at the end of its test.  Nothing asserts a timing.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cdpr._kinematics_kernels import cable_lengths_at
from cdpr._model import robot_model
from cdpr.cases import load_case
from cdpr.cli import main
from cdpr.control import FeedbackLinearizationController
from cdpr.control.estimation import EncoderEstimator, calibration_lengths
from cdpr.realtime import FaultyLink, PlantServer, PlantServerConfig
from cdpr.realtime import protocol as P
from cdpr.realtime.runs import case_controller, make_served_plant, plant_spec
from cdpr.sensing import EncoderSensing, PoseMeasurement
from cdpr.sim import SimulationResult, make_plant, simulate
from test_realtime import PATIENT, STARTUP, Proc, disturbed, matched, skip_if_the_load_decided, two_processes
from test_realtime_hostile import control_against
from test_realtime_protocol import NAN, F, h

CASE = "disturbance_lbsc_encoders"
NAN_F = math.nan

# ENCODER STATE, m = 2, n = 3: 104 + 16 + 48 = 168 bytes (0xa8), version 3, written from the table
ENC_STATE = h("43 44 50 52  03 00  02  02  03  00  a8 00  05 00 00 00" + F[1.0]
              + "03 00 00 00  02 00 00 00" + F[0.5] + "04 00 00 00  04 00 00 00" + F[0.25]
              + "0a 00 00 00  01 00 00 00  02 00 00 00  03 00 00 00  04 00 00 00  05 00 00 00  06 00 00 00"
              + "07 00 00 00  08 00 00 00"
              + "01 00 00 00  02 00 00 00  00 00 00 00"      # measured, measurement_step, reserved
              + F[1.0] + F[-1.0]                            # measurement (m = 2)
              + "05 00 00 00 00 00 00 00" + "ff ff ff ff ff ff ff ff" + "00 00 00 00 00 01 00 00"  # 5, -1, 2^40
              + F[4.0] + F[0.5] + F[1.5])                   # tensions
# the same without a measurement: measured 0, step 0, NaN
ENC_STATE_NONE = ENC_STATE[:92] + h("00 00 00 00  00 00 00 00  00 00 00 00" + NAN + NAN) + ENC_STATE[120:]
# HELLO asking for encoder states: version 3, sensing 1
HELLO_ENC = h("43 44 50 52  03 00  01  03  04  00  28 00  01 00 00 00" + F[0.25]
              + F[0.001] + "01 00 00 00  01 00 00 00")


# --- the layout --------------------------------------------------------------------------------
def test_encoder_state_bytes():
    msg = P.decode(ENC_STATE, m=2, n=3, sensing="encoders")
    assert isinstance(msg, P.EncoderState)
    assert (msg.seq, msg.stamp, msg.step, msg.status, msg.time) == (5, 1.0, 3, P.StateFlag.RUNNING, 0.5)
    assert (msg.applied_seq, msg.echo_seq, msg.echo_rtt) == (4, 4, 0.25)
    assert msg.counters == P.LinkCounters(10, 1, 2, 3, 4, 5, 6, 7, 8)
    assert msg.measured and msg.measurement_step == 2 and msg.measurement.tolist() == [1.0, -1.0]
    assert msg.counts.dtype == np.int64 and msg.counts.tolist() == [5, -1, 2 ** 40]
    assert msg.tensions.tolist() == [4.0, 0.5, 1.5]
    assert P.encode(msg) == ENC_STATE and len(ENC_STATE) == P.message_size(P.Kind.STATE, 2, 3, "encoders") == 168
    none = P.decode(ENC_STATE_NONE, m=2, n=3)
    assert isinstance(none, P.EncoderState) and not none.measured and np.all(np.isnan(none.measurement))
    assert P.encode(none) == ENC_STATE_NONE
    # the paper's robot, as docs/protocol.md says
    assert P.message_size(P.Kind.STATE, 3, 4, "encoders") == 192
    assert "**192 bytes**" in Path(P.__file__).resolve().parents[3].joinpath("docs", "protocol.md").read_text()


def test_encoder_hello_and_the_pose_layouts_are_unchanged():
    hello = P.decode(HELLO_ENC)
    assert hello == P.Hello(1, 0.25, 3, 4, 0.001, "length", "encoders")
    assert P.encode(hello) == HELLO_ENC
    pose_hello = P.Hello(1, 0.25, 3, 4, 0.001, "length")
    data = P.encode(pose_hello)
    assert data[4:6] == b"\x02\x00" and data[36:40] == b"\x00" * 4  # version 2, as before
    v2_with_word = data[:36] + b"\x01\x00\x00\x00"  # version 2: the word is reserved, read as pose
    assert P.decode(v2_with_word).sensing == "pose"  # type: ignore[union-attr]
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(HELLO_ENC[:36] + b"\x07\x00\x00\x00")
    assert exc.value.reason == "value"


def test_the_integer_counts_round_trip_at_their_limits_and_only_integers_are_sent():
    counts = np.array([-2 ** 63, 2 ** 63 - 1, 0], dtype=np.int64)
    st = P.EncoderState(1, 0.0, 0, 1, 0.0, 0, 0, NAN_F, P.LinkCounters(), False, 0, np.full(2, NAN_F), counts,
                        np.zeros(3))
    back = P.decode(P.encode(st), 2, 3, "encoders")
    assert isinstance(back, P.EncoderState) and back.counts.tolist() == counts.tolist()
    with pytest.raises(ValueError, match="counts"):
        P.encode(P.EncoderState(1, 0.0, 0, 1, 0.0, 0, 0, NAN_F, P.LinkCounters(), False, 0, np.zeros(2),
                                np.array([0.5, 1.0, 2.0]), np.zeros(3)))
    with pytest.raises(ValueError, match="tensions must have shape"):  # n is the counts'
        P.encode(P.EncoderState(1, 0.0, 0, 1, 0.0, 0, 0, NAN_F, P.LinkCounters(), False, 0, np.zeros(2),
                                np.zeros(2, dtype=np.int64), np.zeros(3)))


@pytest.mark.parametrize("data,reason", [
    (ENC_STATE[:32] + h(NAN) + ENC_STATE[40:], "value"),                       # NaN time
    (ENC_STATE[:-8] + h(NAN), "value"),                                         # NaN tension
    (ENC_STATE[:104] + h(NAN) + ENC_STATE[112:], "value"),                      # NaN measurement, measured
    (ENC_STATE[:104] + h("00 00 00 00 00 00 f0 7f") + ENC_STATE[112:], "value"),  # +inf measurement
    (ENC_STATE[:92] + b"\x02\x00\x00\x00" + ENC_STATE[96:], "value"),           # measured neither 0 nor 1
    (ENC_STATE[:48] + h("00 00 00 00 00 00 f0 ff") + ENC_STATE[56:], "value"),  # -inf echo_rtt
    (ENC_STATE[:-8], "length"),
    (ENC_STATE[:4] + b"\x04\x00" + ENC_STATE[6:], "version"),
])
def test_malformed_encoder_states(data, reason):
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(data, 2, 3)
    assert exc.value.reason == reason


def test_a_state_of_the_other_sensing_is_malformed():
    pose_state = P.State(1, 0.0, 0, 1, 0.0, 0, 0, NAN_F, P.LinkCounters(), np.zeros(2), np.zeros(2), np.ones(3),
                         np.ones(3))
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(P.encode(pose_state), 2, 3, "encoders")
    assert exc.value.reason == "sensing"
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(ENC_STATE, 2, 3, "pose")
    assert exc.value.reason == "sensing" and "sensing" in P.MALFORMED_REASONS


def test_garbage_encoder_states_never_raise_anything_else():
    rng = np.random.default_rng(21)
    refused = 0
    for i in range(3000):
        data = bytearray(ENC_STATE if i % 2 else ENC_STATE_NONE)
        for _ in range(int(rng.integers(1, 4))):
            data[int(rng.integers(len(data)))] = int(rng.integers(256))
        if i % 3 == 0:
            data = data[: int(rng.integers(len(data) + 1))]
        try:
            msg = P.decode(bytes(data), m=2, n=3, sensing="encoders")
        except P.ProtocolError as exc:
            assert exc.reason in P.MALFORMED_REASONS
            refused += 1
            continue
        assert isinstance(msg, P.EncoderState)
        assert np.isfinite(msg.time) and np.all(np.isfinite(msg.tensions))
        assert not msg.measured or np.all(np.isfinite(msg.measurement))
    assert refused > 500


# --- the estimator's bridge over lost states (the hook in cdpr.control.estimation) -------------
def test_a_gap_of_periods_is_the_difference_over_the_periods_that_passed():
    """From rest, the counts of a platform at x0 and then (the states between lost) at x2 two
    periods later: the twist is the low-pass of (x2 - x0) / 2T with the weight of 2T, in closed form."""
    c = load_case(CASE)
    robot, T = c.robot, c.control_period
    sensing = EncoderSensing(1e-9)
    model = robot_model(robot)
    home = calibration_lengths(robot, sensing)
    x0 = np.array([0.5, 0.5, 0.0])
    x2 = np.array([0.5003, 0.4998, 0.001])

    def counts(x):
        return np.round((cable_lengths_at(model, x) - home) / sensing.length_resolution).astype(np.int64)

    est = EncoderEstimator(robot, sensing, T)
    est.estimate(counts(x0))
    st = est.estimate(counts(x2), periods=2)
    a = sensing.velocity_filter.coefficient(2 * T)
    np.testing.assert_allclose(st.pose, x2, atol=1e-8)
    np.testing.assert_allclose(st.twist, a * (x2 - x0) / (2 * T), rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="periods"):
        est.estimate(counts(x2), periods=0)


# --- the plant server in encoder mode -----------------------------------------------------------
class _Served:
    """A plant server of ``CASE`` (or with ``sensing``) in a thread; :meth:`finish` joins it."""

    def __init__(self, sensing: EncoderSensing | None = None, *, pose_sensing: bool = False,
                 wait: float = 20.0) -> None:
        ps = plant_spec(CASE)
        self.spec = ps
        s = None if pose_sensing else (sensing or ps.sensing)
        self.lines: list[str] = []
        self.server = PlantServer(make_served_plant(ps), PlantServerConfig(port=0, timeout=2.0, safe_hold=0.05,
                                                                           wait=wait, realtime=False),
                                  ps.initial_pose, say=self.lines.append, sensing=s)
        self.address = self.server.address
        self.record = None
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        try:
            self.record = self.server.serve()
        finally:
            self.server.close()

    def finish(self, timeout: float = 60.0):
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "the plant server did not end by itself"
        assert self.record is not None
        return self.record


def _peer(address) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(5.0)
    sock.connect(address)
    return sock


def _receive(sock: socket.socket, sensing: str | None = None) -> P.Message | None:
    try:
        return P.decode(sock.recv(65536), 3, 4, sensing)
    except (socket.timeout, P.ProtocolError):
        return None


@pytest.mark.parametrize("asks,serves", [("pose", "encoders"), ("encoders", "pose")])
def test_a_hello_of_the_other_sensing_is_refused(asks, serves):
    served = _Served(pose_sensing=serves == "pose", wait=2.0)
    sock = _peer(served.address)
    try:
        sock.send(P.encode(P.Hello(1, time.monotonic(), 3, 4, 0.001, "length", asks)))
        msg = _receive(sock)
        assert isinstance(msg, P.Refuse) and msg.reason == P.RefuseReason.SENSING, msg
        assert f"sends {serves} states, not {asks}" in msg.text
    finally:
        sock.close()
    assert served.finish().outcome == "no session"


def test_the_plant_sends_the_quantised_lengths_of_its_true_pose_and_keeps_the_truth():
    """Counts = floor((l(x) + e - l(x_cal)) / resolution + 1/2) of the plant's true pose (its record),
    with length noise; pose measurements every 5 steps arriving 3 steps later, the latest one in
    every state from its arrival on, the same numbers as the in-process sensor (seeded)."""
    base = load_case(CASE).sensing
    assert base is not None
    sensing = EncoderSensing(base.length_resolution, length_noise=2e-6, seed=7,
                             pose_measurement=PoseMeasurement(200.0, np.array([1e-3, 1e-3, 1e-2]), 0.003, 0.2))
    served = _Served(sensing)
    sock = _peer(served.address)
    states: list[P.EncoderState] = []
    try:
        sock.send(P.encode(P.Hello(1, time.monotonic(), 3, 4, 0.001, "length", "encoders")))
        ready = _receive(sock, "encoders")
        assert isinstance(ready, P.EncoderState) and ready.has(P.StateFlag.READY) and not ready.measured
        tens = np.full(4, 20.0)
        seq = 1
        state: P.Message | None = ready
        for k in range(40):
            assert isinstance(state, P.EncoderState)
            rest = cable_lengths_at(robot_model(served.spec.robot), served.spec.initial_pose) - tens / 1000.0
            seq += 1
            sock.send(P.encode(P.CommandMessage(seq, time.monotonic(), k, state.seq, 0.0, "length", 0, tens, rest)))
            state = _receive(sock, "encoders")
            assert isinstance(state, P.EncoderState), state
            states.append(state)
        for _ in range(3):  # a BYE may be lost; once one arrives the plant ends and its port is closed
            try:
                sock.send(P.encode(P.Bye(seq + 1, time.monotonic(), 0, 3, 4)))
            except ConnectionRefusedError:
                break
    finally:
        sock.close()
    rec = served.finish()
    assert rec.sensing == "encoders" and len(rec.pose) == len(rec.steps) == len(rec.counts)
    model = robot_model(served.spec.robot)
    home = calibration_lengths(served.spec.robot, sensing)
    from cdpr.sim.sensors import EncoderSensor, NoiseStream

    noise = NoiseStream(7, 1, 4)
    truth = {k: np.array(x) for k, x in zip(rec.steps, rec.pose)}
    reference = EncoderSensor(served.spec.robot, sensing, 0.001, 7)
    for s in states:
        x = truth[s.step]
        e = noise.rows(s.step, s.step + 1)[0] * 2e-6
        expected = np.floor((cable_lengths_at(model, x) + e - home) / sensing.length_resolution + 0.5)
        assert s.counts.tolist() == expected.astype(np.int64).tolist(), s.step
        latest = max((j for j in range(0, s.step - 3 + 1) if j % 5 == 0), default=None)
        assert s.measured == (latest is not None), s.step
        if latest is not None:
            assert s.measurement_step == latest
            reference.record(latest, truth[latest])  # the measurement taken then, as the in-process sensor makes it
            arrived = reference.arriving(latest + 3)
            assert arrived is not None
            np.testing.assert_array_equal(s.measurement, arrived)
            assert np.abs(s.measurement[:2] - truth[latest][:2]).max() < 5e-3  # 1 mm noise, at most 5 sigma


# --- the controller against a hostile encoder plant -------------------------------------------
class FakeEncoderPlant:
    """A plant paced to the wall clock that sends encoder states of a platform at rest at the
    case's start pose (its genuine counts), and the crafted ``extra[k]`` datagram (made from the
    genuine state of step k) just before the genuine state of step k; ends after ``steps``
    states or the controller's BYE. ``late``: steps whose state is sent just after the next one's.
    """

    def __init__(self, steps: int, extra: dict, period: float = 0.001, late: tuple[int, ...] = ()) -> None:
        self.steps, self.extra, self.period, self.late = steps, extra, period, late
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.0005)
        self.port = self.sock.getsockname()[1]
        self.seq = 0
        c = load_case(CASE)
        assert c.sensing is not None
        self.pose = np.array(c.initial_pose, dtype=float)
        model = robot_model(c.robot)
        home = calibration_lengths(c.robot, c.sensing)
        self.counts = np.floor((cable_lengths_at(model, self.pose) - home) / c.sensing.length_resolution
                               + 0.5).astype(np.int64)
        self.hello: P.Hello | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def state(self, step: int, flags: int) -> P.EncoderState:
        self.seq += 1
        return P.EncoderState(self.seq, time.monotonic(), step, flags, step * self.period, 0, 0, NAN_F,
                              P.LinkCounters(), False, 0, np.full(3, NAN_F), self.counts, np.full(4, 10.0))

    def _receive(self, until: float):
        while time.monotonic() < until:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (socket.timeout, BlockingIOError):
                continue
            try:
                return P.decode(data, 3, 4), addr
            except P.ProtocolError:
                continue
        return None, None

    def _run(self) -> None:
        try:
            end = time.monotonic() + 240
            msg, peer = self._receive(end)
            assert isinstance(msg, P.Hello)
            self.hello = msg
            self.sock.sendto(P.encode(self.state(0, P.StateFlag.READY)), peer)
            while True:
                msg, _ = self._receive(end)
                if msg is None or (isinstance(msg, P.CommandMessage) and msg.for_step == 0):
                    break
            t0 = time.monotonic()
            held = None
            for k in range(self.steps):
                while time.monotonic() < t0 + k * self.period:
                    msg, _ = self._receive(t0 + k * self.period)
                    if isinstance(msg, P.Bye):
                        return
                genuine = self.state(k, P.StateFlag.RUNNING)
                if k in self.extra:
                    self.sock.sendto(self.extra[k](genuine), peer)
                    genuine = self.state(k, P.StateFlag.RUNNING)
                if k in self.late:
                    held = genuine
                    continue
                self.sock.sendto(P.encode(genuine), peer)
                if held is not None:
                    self.sock.sendto(P.encode(held), peer)
                    held = None
        finally:
            self.sock.close()


def _with(st: P.EncoderState, **changes) -> bytes:
    fields = dict(st.__dict__, **changes)
    return P.encode(P.EncoderState(**fields))


def _pose_state(st: P.EncoderState) -> bytes:
    return P.encode(P.State(st.seq, st.stamp, st.step, st.status, st.time, 0, 0, NAN_F, P.LinkCounters(),
                            np.array([0.6, 0.5, 0.0]), np.zeros(3), np.ones(4), np.full(4, 10.0)))


def _raw_measured_2(st: P.EncoderState) -> bytes:
    data = bytearray(_with(st))
    data[92:96] = b"\x02\x00\x00\x00"
    return bytes(data)


HOSTILE = {  # what it is: (how it is made, the counter, the reason)
    "count beyond the longest cable": (lambda s: _with(s, counts=np.array([0, 2 ** 40, 0, 0], dtype=np.int64)),
                                       "refused", "counts"),
    "count to a negative length": (lambda s: _with(s, counts=np.array([-10 ** 9, 0, 0, 0], dtype=np.int64)),
                                   "refused", "counts"),
    "nan tension": (lambda s: _with(s, tensions=np.array([10.0, NAN_F, 10.0, 10.0])), "malformed", "value"),
    "nan measurement": (lambda s: _with(s, measured=True, measurement_step=s.step,
                                        measurement=np.array([NAN_F, 0.5, 0.0])), "malformed", "value"),
    "measured 2": (_raw_measured_2, "malformed", "value"),
    "measurement from the future": (lambda s: _with(s, measured=True, measurement_step=s.step + 5,
                                                    measurement=np.array([0.6, 0.5, 0.0])), "refused", "measurement"),
    "measurement far away": (lambda s: _with(s, measured=True, measurement_step=s.step,
                                             measurement=np.array([50.0, 0.5, 0.0])), "refused", "measurement"),
    "a pose state": (_pose_state, "malformed", "sensing"),
}


@pytest.mark.parametrize("what", sorted(HOSTILE))
def test_the_controller_drops_hostile_encoder_states_and_never_estimates_from_them(tmp_path: Path, what):
    make, counter, reason = HOSTILE[what]
    plant = FakeEncoderPlant(200, {10: make})
    r, res = control_against(plant, CASE, tmp_path)
    assert plant.hello is not None and plant.hello.sensing == "encoders"
    assert res.completed and "Traceback" not in r.output
    steps = np.round(res.time / 0.001).astype(int)
    assert set(range(60)) <= set(steps.tolist()) and steps.max() == 59
    counts = res.metadata["realtime"]["controller_counters"]
    reasons = res.metadata["realtime"]["controller_reasons"]
    assert counts[counter] == 1 and reasons["malformed" if counter == "malformed" else "refused"] == {reason: 1}
    # the estimate is of the genuine counts only: the platform at rest at its start pose, to the resolution
    assert np.abs(res.pose - np.array([0.5, 0.5, 0.0])).max() < 1e-4, np.abs(res.pose - [0.5, 0.5, 0.0]).max()
    est = res.metadata["estimation"]
    assert est["fk_failures"] == 0 and est["measurements_fused"] == 0
    assert "encoder sensing: the log's pose is the controller's estimate" in r.output
    assert "controller's estimate" in res.metadata["realtime"]["pose"]


def test_states_that_arrive_past_the_runs_last_step_are_not_logged(tmp_path: Path):
    """A plant that ticks on past a 60-step run, its state of step 59 late (after step 60's): the
    run completes on the state of step 60 and logs steps up to 59, not the later state that ended
    it (a loaded machine delivers states so: the log once had 2001 rows for a 2000-step run)."""
    _, res = control_against(FakeEncoderPlant(200, {}, late=(59,)), CASE, tmp_path)
    assert res.completed
    steps = np.round(res.time / 0.001).astype(int)
    assert set(range(59)) <= set(steps.tolist()) and steps.max() <= 59 and len(set(steps.tolist())) == len(steps)
    assert res.metadata["estimation"]["steps"] == len(steps)


# --- the two processes against the in-process run ------------------------------------------------
def in_process_encoders(duration: float | None = None) -> SimulationResult:
    c = load_case(CASE)
    ctl = FeedbackLinearizationController(c.robot, c.trajectory, c.kp, c.kd, tension_method=c.tension_method,
                                          tension_options=c.tension_options, winch_mode=c.winch_mode)
    pl = make_plant(c.plant, c.real_robot, c.winch_mode, c.plant_step, c.disturbance)
    assert c.sensing is not None
    return simulate(ctl, pl, duration or c.duration, c.control_period, initial_pose=c.initial_pose, delay_steps=1,
                    sensing=c.sensing, seed=c.sensing.seed)


def _truth(rec: dict, case) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, true pose, position error) of the plant's record."""
    T = case.control_period
    time_ = np.array(rec["steps"], dtype=float) * T
    pose = np.array(rec["pose"], dtype=float)
    ref = np.array([case.trajectory.evaluate(float(t))[0] for t in time_])
    return time_, pose, np.linalg.norm(ref[:, :2] - pose[:, :2], axis=1)


def test_two_processes_with_encoders_match_the_in_process_run(tmp_path):
    """The case's peak error of the true pose (the plant's record) within 0.3 mm of the in-process
    run's (``delay_steps=1``), and the controller's estimates within 0.3 mm of the in-process
    estimates, step by step. A run the machine's load visibly disturbed gets one more try (and is
    skipped, saying so, if that one is disturbed too and misses)."""
    c = load_case(CASE)
    ref = in_process_encoders()
    assert ref.estimated_pose is not None
    lo, hi = c.metrics_window
    ref_peak = float(ref.position_error[ref.window(lo, hi)].max())
    for attempt in range(2):
        res, rec, plant, ctl = two_processes(tmp_path / f"try{attempt}", CASE, PATIENT, PATIENT)
        t, true_pose, err = _truth(rec, c)
        window = (t >= lo - 1e-9) & (t <= hi + 1e-9)
        gap = abs(float(err[window].max()) - ref_peak)
        ia, ib = matched(res, ref)
        est_gap = float(np.abs(res.pose[ia, :2] - ref.estimated_pose[ib, :2]).max())
        if (gap <= 0.3e-3 and est_gap <= 0.3e-3) or not disturbed(rec) or attempt == 1:
            break
    print(f"peak error of the true pose: two processes {float(err[window].max()) * 1e3:.4f} mm, in process "
          f"{ref_peak * 1e3:.4f} mm (gap {gap * 1e3:.4f} mm); estimates at most {est_gap * 1e3:.4f} mm apart; "
          f"plant counters {rec['counters']}")
    skip_if_the_load_decided(gap <= 0.3e-3 and est_gap <= 0.3e-3, rec,
                             f"gap {gap * 1e3:.3f} mm, estimates {est_gap * 1e3:.3f} mm apart")
    assert gap <= 0.3e-3, (gap, rec["counters"])
    assert est_gap <= 0.3e-3, (est_gap, rec["counters"])
    assert res.completed and len(res.time) == len(ref.time) == 2000 and len(ia) == 2000
    assert rec["sensing"] == "encoders" and rec["outcome"] == "bye"
    # the controller's estimate against the plant's truth, step by step (the estimator's own error)
    k = np.round(res.time / c.control_period).astype(int)
    truth = {s: p for s, p in zip(rec["steps"], true_pose)}
    est_err = np.array([np.linalg.norm(res.pose[i, :2] - truth[s][:2]) for i, s in enumerate(k)])
    ref_est_err = float(np.max(np.linalg.norm(ref.estimation_error[:, :2], axis=1)))
    assert est_err.max() <= ref_est_err + 0.3e-3, (est_err.max(), ref_est_err)
    meta = res.metadata
    assert meta["realtime"]["sensing"] == "encoders" and meta["sensing"]["type"] == "encoders"
    assert meta["estimation"]["fk_failures"] == 0 and meta["estimation"]["steps"] == 2000
    assert meta["realtime"]["controller_counters"]["malformed"] == 0
    assert "encoder counts in its states" in plant.text


def test_a_lossy_link_is_bridged_by_the_estimator(tmp_path):
    """0.6 s through a relay that drops 5 % of the datagrams: the lost states are bridged as
    periods without counts, and the estimate stays on the plant's true pose."""
    plant = Proc("serve-plant", CASE, "--port", "0", "--no-realtime", "--wait", str(STARTUP),
                 "--out", str(tmp_path / "plant"))
    port = int(plant.wait_for(r"listening on udp://127\.0\.0\.1:(\d+)").group(1))
    link = FaultyLink(("127.0.0.1", port), drop=0.05, seed=3).start()
    try:
        ctl = Proc("control", CASE, "--plant", f"udp://127.0.0.1:{link.address[1]}", "--no-realtime",
                   "--duration", "0.6", "--connect-timeout", str(STARTUP), "--out", str(tmp_path / "ctl"))
        assert ctl.wait() == 0, ctl.text
        assert plant.wait() == 0, plant.text
    finally:
        link.stop()
        ctl.kill()
        plant.kill()
    res = SimulationResult.load(tmp_path / "ctl", CASE)
    rec = json.loads((tmp_path / "plant" / "plant.json").read_text())
    est = res.metadata["estimation"]
    assert res.completed and est["periods_without_counts"] > 0 and est["fk_failures"] == 0
    assert est["steps"] == len(res.time) < 600
    truth = {s: np.array(p) for s, p in zip(rec["steps"], rec["pose"])}
    k = np.round(res.time / 0.001).astype(int)
    gap = max(float(np.linalg.norm(res.pose[i, :2] - truth[s][:2])) for i, s in enumerate(k) if s >= 100)
    assert gap < 0.5e-3, gap  # after the initial 5 cm transient (the twist filter's lag there: mm)


def test_case_controller_takes_encoder_cases():
    c = load_case(CASE)
    assert c.sensing is not None
    ctl = case_controller(c)
    assert ctl.robot is c.robot
    assert plant_spec(CASE).sensing == c.sensing
    assert plant_spec("disturbance_lbsc").sensing is None


@pytest.mark.parametrize("served,controlled", [(CASE, "disturbance_lbsc"), ("disturbance_lbsc", CASE)])
def test_cli_a_controller_of_the_other_sensing_is_refused_in_one_line(tmp_path, served, controlled):
    """A plant serving encoder counts and a controller of the pose case (or the other way round):
    the plant refuses the HELLO (sensing), ``cdpr control`` says so in one line, exit status 2."""
    plant = Proc("serve-plant", served, "--port", "0", "--no-realtime", "--wait", "30", "--out", str(tmp_path / "p"))
    port = int(plant.wait_for(r"listening on udp://127\.0\.0\.1:(\d+)").group(1))
    try:
        r = CliRunner().invoke(main, ["control", controlled, "--plant", f"udp://127.0.0.1:{port}", "--no-realtime",
                                      "--connect-timeout", "30", "--out", str(tmp_path / "c")])
    finally:
        plant.kill()
    errors = [ln for ln in r.output.splitlines() if ln.startswith("cdpr: error:")]
    asks, serves = ("pose", "encoders") if served == CASE else ("encoders", "pose")
    assert r.exit_code == 2 and len(errors) == 1 and "refused the session" in errors[0], r.output
    assert f"sends {serves} states, not {asks}" in errors[0] and "Traceback" not in r.output
