"""Torque winches across processes (issue 21, "Across processes"; docs/protocol.md, version 4):
the torque HELLO's and COMMAND's bytes, hostile torque commands, the version negotiation (an
older peer against a torque session), and the two-process run of the paper's planar torque
case (``tracking_torque``, and ``tracking_torque_encoders``) against the in-process run with
``delay_steps=1``.

Everything runs on 127.0.0.1; every socket read has a timeout, every session ends by itself
(a BYE, the plant's ``wait`` or safe hold, ``--duration``), every thread is joined with a
timeout and every subprocess killed at the end of its test.  Nothing asserts a timing.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import cdpr
from cdpr.cases import load_case
from cdpr.cli import main
from cdpr.control import FeedbackLinearizationController
from cdpr.messages import Command
from cdpr.realtime import PlantServer, PlantServerConfig, safe_command
from cdpr.realtime import protocol as P
from cdpr.realtime.runs import case_controller, make_served_plant, plant_spec
from cdpr.sim import SimulationResult, make_plant, simulate
from cdpr.sim.plant import Plant
from test_realtime import PATIENT, STARTUP, Proc, disturbed, matched, skip_if_the_load_decided, two_processes
from test_realtime_protocol import NAN, F, h

ROBOT = cdpr.models.load("paper_planar_winches")
POSE = np.array([0.5, 0.5, 0.0])
PERIOD = 0.005  # s: 50 plant steps of 0.1 ms per tick
STEP = 1e-4
M, N = ROBOT.dof, ROBOT.n_cables
WINCH = np.asarray(ROBOT.winches)
RATIO = WINCH[:, 0] / WINCH[:, 1]  # r / G, m (the torque that holds a tension t statically: (r/G) t)
TORQUE_MAX = WINCH[:, 5]
TENSION = 20.0  # N: within the robot's limits [1, 100] N
NAN_F, INF = math.nan, math.inf

# COMMAND of a torque session, n = 2: 48 + 32 = 80 bytes (0x50), version 4, written from the table
TORQUE_CMD = h("43 44 50 52  04 00  03  00  02  00  50 00  07 00 00 00" + F[0.5]
               + "03 00 00 00  06 00 00 00" + F[0.0001]
               + "02 00 00 00  00 00 00 00"                 # winch mode 2 (torque), status 0
               + F[1.0] + F[2.0]                            # tensions, N
               + F[0.25] + "00 00 00 00 00 00 e0 bf")       # motor torques, N m: 0.25, -0.5
# HELLO of a torque session with encoder sensing: version 4, winch mode 2, sensing 1
HELLO_TORQUE = h("43 44 50 52  04 00  01  03  04  00  28 00  01 00 00 00" + F[0.25]
                 + F[0.001] + "02 00 00 00  01 00 00 00")


# --- the layouts -------------------------------------------------------------------------------
def test_torque_command_bytes():
    msg = P.decode(TORQUE_CMD, n=2)
    assert isinstance(msg, P.CommandMessage) and msg.winch_mode == "torque"
    assert (msg.seq, msg.stamp, msg.for_step, msg.state_seq, msg.hold, msg.status) == (7, 0.5, 3, 6, 0.0001, 0)
    assert msg.tensions.tolist() == [1.0, 2.0] and msg.torques is not None and msg.torques.tolist() == [0.25, -0.5]
    assert np.all(np.isnan(msg.rest_lengths)) and msg.rest_lengths.shape == (2,)
    assert P.encode(msg) == TORQUE_CMD
    assert len(TORQUE_CMD) == P.message_size(P.Kind.COMMAND, 0, 2, winch_mode="torque") == 80
    # the paper's robot: the torque COMMAND has the size of the others, as docs/protocol.md says
    assert P.message_size(P.Kind.COMMAND, 0, 4, winch_mode="torque") == P.message_size(P.Kind.COMMAND, 0, 4) == 112
    doc = Path(P.__file__).resolve().parents[3].joinpath("docs", "protocol.md").read_text()
    assert "COMMAND — controller → plant, kind 3, version 4" in doc and "torques at 80" in doc


def test_torque_hello_and_the_other_layouts_are_unchanged():
    hello = P.decode(HELLO_TORQUE)
    assert hello == P.Hello(1, 0.25, 3, 4, 0.001, "torque", "encoders") and hello.version == 4
    assert P.encode(hello) == HELLO_TORQUE
    assert P.encode(P.Hello(1, 0.25, 3, 4, 0.001, "torque"))[4:6] == b"\x04\x00"  # either sensing: version 4
    assert P.encode(P.Hello(1, 0.25, 3, 4, 0.001, "length"))[4:6] == b"\x02\x00"  # as before
    assert P.encode(P.Hello(1, 0.25, 3, 4, 0.001, "force", "encoders"))[4:6] == b"\x03\x00"
    length_cmd = P.encode(P.CommandMessage(1, 0.0, 0, 0, 0.0, "length", 0, np.ones(2), np.ones(2)))
    assert length_cmd[4:6] == b"\x02\x00" and length_cmd[40:44] == b"\x01\x00\x00\x00"
    assert P.VERSION == P.TORQUE_VERSION == 4 and P.VERSIONS == (2, 3, 4)


def test_torque_messages_that_do_not_fit_their_layout_are_not_encoded():
    with pytest.raises(ValueError, match="needs its motor torques"):
        P.encode(P.CommandMessage(1, 0.0, 0, 0, 0.0, "torque", 0, np.ones(2), np.full(2, NAN_F)))
    with pytest.raises(ValueError, match="torque mode only"):
        P.encode(P.CommandMessage(1, 0.0, 0, 0, 0.0, "force", 0, np.ones(2), np.full(2, NAN_F), np.ones(2)))
    with pytest.raises(ValueError, match="torques must have shape"):
        P.encode(P.CommandMessage(1, 0.0, 0, 0, 0.0, "torque", 0, np.ones(2), np.full(2, NAN_F), np.ones(3)))


def _with_version(data: bytes, version: int) -> bytes:
    return data[:4] + version.to_bytes(2, "little") + data[6:]


@pytest.mark.parametrize("data,reason", [
    (TORQUE_CMD[:64] + h(NAN) + TORQUE_CMD[72:], "value"),                        # NaN torque
    (TORQUE_CMD[:72] + h("00 00 00 00 00 00 f0 7f"), "value"),                    # +inf torque
    (TORQUE_CMD[:64] + h("00 00 00 00 00 00 f0 ff") + TORQUE_CMD[72:], "value"),  # -inf torque
    (TORQUE_CMD[:48] + h(NAN) + TORQUE_CMD[56:], "value"),                        # NaN tension
    (TORQUE_CMD[:32] + h(NAN) + TORQUE_CMD[40:], "value"),                        # NaN hold
    (TORQUE_CMD[:40] + b"\x01\x00\x00\x00" + TORQUE_CMD[44:], "value"),           # version 4 for length winches
    (TORQUE_CMD[:40] + b"\x03\x00\x00\x00" + TORQUE_CMD[44:], "value"),           # an unknown winch mode
    (_with_version(TORQUE_CMD, 2), "value"),                                      # a torque COMMAND of version 2
    (_with_version(TORQUE_CMD, 3), "value"),                                      # ... or 3
    (TORQUE_CMD[:-8], "length"),                                                  # one torque short
    (TORQUE_CMD + h(F[0.0]), "length"),                                           # one number too many
    (_with_version(TORQUE_CMD, 5), "version"),
    (_with_version(HELLO_TORQUE, 5), "version"),
])
def test_malformed_torque_datagrams(data, reason):
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(data, n=2)
    assert exc.value.reason == reason


def test_a_torque_command_for_other_dimensions_and_a_version_4_state_are_malformed():
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(TORQUE_CMD, 3, 4)
    assert exc.value.reason == "dimensions"
    state = P.encode(P.State(1, 0.0, 0, 1, 0.0, 0, 0, NAN_F, P.LinkCounters(), np.zeros(2), np.zeros(2), np.ones(3),
                             np.ones(3)))
    with pytest.raises(P.ProtocolError, match="STATE of version 4") as exc:
        P.decode(_with_version(state, 4), 2, 3)
    assert exc.value.reason == "version"


def test_garbage_torque_datagrams_never_raise_anything_else():
    rng = np.random.default_rng(4)
    refused = 0
    for i in range(3000):
        data = bytearray(TORQUE_CMD if i % 2 else HELLO_TORQUE)
        for _ in range(int(rng.integers(1, 4))):
            data[int(rng.integers(len(data)))] = int(rng.integers(256))
        if i % 3 == 0:
            data = data[: int(rng.integers(len(data) + 1))]
        try:
            msg = P.decode(bytes(data), n=2)
        except P.ProtocolError:
            refused += 1
            continue
        if isinstance(msg, P.CommandMessage) and msg.winch_mode == "torque":
            assert msg.torques is not None and np.all(np.isfinite(msg.torques)) and np.all(np.isfinite(msg.tensions))
    assert 300 < refused < 3000


# --- the plant server in torque mode -------------------------------------------------------------
class RecordingPlant(Plant):
    """A plant that keeps the motor torques of every command it was asked to integrate."""

    def __init__(self, inner: Plant) -> None:
        self.inner = inner
        self.robot, self.winch_mode, self.step = inner.robot, inner.winch_mode, inner.step
        self.max_cable_length = inner.max_cable_length
        self.applied: list[tuple[float, ...]] = []

    @property  # type: ignore[override]
    def time(self) -> float:
        return self.inner.time

    @property
    def winch_state(self):
        return self.inner.winch_state  # type: ignore[attr-defined]

    def reset(self, pose, twist=None, time=0.0):
        self.inner.reset(pose, twist, time)

    def state(self):
        return self.inner.state()

    def advance(self, duration, command):
        assert command.mode == "torque" and command.torques is not None
        self.applied.append(tuple(float(v) for v in command.torques))
        self.inner.advance(duration, command)

    def cable_tensions(self):
        return self.inner.cable_tensions()


class Served:
    """A :class:`PlantServer` of paper_planar_winches in torque mode in a thread."""

    def __init__(self, plant: str = "own", *, timeout: float = 2.0, safe_hold: float = 0.05,
                 wait: float = 20.0, safe_tension: float | None = None) -> None:
        self.plant = RecordingPlant(make_plant(plant, ROBOT, "torque", STEP))
        self.lines: list[str] = []
        config = PlantServerConfig(port=0, timeout=timeout, safe_hold=safe_hold, wait=wait, realtime=False,
                                   safe_tension=safe_tension)
        self.server = PlantServer(self.plant, config, POSE, say=self.lines.append)
        self.address = self.server.address
        self.record = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        try:
            self.record = self.server.serve()
        except BaseException as exc:  # reported by finish()
            self.error = exc
        finally:
            self.server.close()

    def finish(self, timeout: float = 60.0):
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "the plant server did not end by itself"
        assert self.error is None, repr(self.error)
        assert self.record is not None
        return self.record


class Peer:
    """The test's end of a torque session: a socket on 127.0.0.1 sending crafted datagrams."""

    def __init__(self, address: tuple[str, int]) -> None:
        self.address = address
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.seq = 0
        self.valid: set[tuple[float, ...]] = set()
        self.valid_seqs: set[int] = set()

    def close(self) -> None:
        self.sock.close()

    def next_seq(self) -> int:
        self.seq += 1
        return self.seq

    def send(self, data: bytes) -> None:
        self.sock.sendto(data, self.address)

    def receive(self, timeout: float = 5.0) -> P.Message | None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                data, _ = self.sock.recvfrom(65536)
            except socket.timeout:
                return None
            try:
                return P.decode(data, M, N)
            except P.ProtocolError:
                continue
        return None

    def hello(self, mode: str = "torque", version: int | None = None) -> P.Message | None:
        self.send(P.encode(P.Hello(self.next_seq(), time.monotonic(), M, N, PERIOD, mode, "pose", version)))
        return self.receive()

    def command(self, state: P.State, *, torques=None, tensions=None, for_step: int | None = None,
                valid: bool = False) -> bytes:
        """A torque COMMAND answering ``state`` for its next step: by default TENSION on every
        cable and the torques that hold it statically."""
        tens = np.full(N, TENSION) if tensions is None else np.asarray(tensions, dtype=float)
        tau = RATIO * tens if torques is None else np.asarray(torques, dtype=float)
        seq = self.next_seq()
        if valid:
            self.valid.add(tuple(float(v) for v in tau))
            self.valid_seqs.add(seq)
        step = state.step + 1 if for_step is None else for_step
        return P.encode(P.CommandMessage(seq, time.monotonic(), step, state.seq, 0.0, "torque", 0, tens,
                                         np.full(N, NAN_F), tau))

    def bye(self) -> None:
        data = P.encode(P.Bye(self.next_seq(), time.monotonic(), 0, M, N))
        for _ in range(3):
            self.send(data)


def start(peer: Peer) -> P.State:
    ready = peer.hello()
    assert isinstance(ready, P.State) and ready.has(P.StateFlag.READY), ready
    peer.send(peer.command(ready, for_step=0, valid=True))
    first = peer.receive()
    assert isinstance(first, P.State) and first.has(P.StateFlag.RUNNING), first
    return first


def drive(peer: Peer, state: P.State, periods: int, answer) -> P.State | None:
    for _ in range(periods):
        for data in answer(state):
            peer.send(data)
        nxt = peer.receive()
        if not isinstance(nxt, P.State):
            return None
        state = nxt
        if state.has(P.StateFlag.ENDED):
            return None
    return state


def valid_answer(peer: Peer):
    return lambda s: [peer.command(s, valid=True)]


@pytest.mark.parametrize("plant", ["own", "mujoco"])
def test_a_torque_session_applies_the_torques_and_keeps_the_motors_in_its_record(plant):
    """Both plants serve torque winches (MuJoCo: the reel construction of docs/winches.md)."""
    served = Served(plant)
    peer = Peer(served.address)
    try:
        state = start(peer)
        state = drive(peer, state, 20, valid_answer(peer))
        assert state is not None and isinstance(state, P.State)  # the pose sensing's STATE, version 2
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye" and rec.winch_mode == "torque" and rec.sensing == "pose"
    assert rec.counters["malformed"] == rec.counters["refused"] == 0 and rec.torque_saturated == 0
    # every command integrated is one the peer sent, or the motors off before the first
    assert set(served.plant.applied[1:]) <= peer.valid | {(0.0,) * N}
    assert served.plant.applied[-1] == tuple(float(v) for v in RATIO * TENSION)
    ticks = len(rec.steps)
    assert len(rec.motor_angles) == len(rec.motor_speeds) == len(rec.torques) == ticks > 20
    assert rec.torques[-1] == pytest.approx((RATIO * TENSION).tolist(), abs=0)
    # the motors turned (the held 20 N pulls the cables in against the drives' start at 1 N)
    assert np.all(np.isfinite(rec.motor_angles)) and np.any(np.array(rec.motor_angles) != 0)


HOSTILE_TORQUES = [  # (field, cable, value, counted as)
    ("torque", 0, NAN_F, "malformed", "value"),
    ("torque", 3, INF, "malformed", "value"),
    ("torque", 1, -INF, "malformed", "value"),
    ("tension", 2, NAN_F, "malformed", "value"),
    ("tension", 0, 5000.0, "refused", "tension"),      # outside the cable's [1, 100] N
    ("tension", 1, -5.0, "refused", "tension"),
]


def _hostile(peer: Peer, state: P.State, field: str, cable: int, value: float) -> bytes:
    tens = np.full(N, TENSION)
    tau = RATIO * tens
    if field == "torque":
        tau[cable] = value
    else:
        tens[cable] = value
    return peer.command(state, torques=tau, tensions=tens)


@pytest.mark.parametrize("field,cable,value,counter,reason", HOSTILE_TORQUES)
def test_hostile_torque_commands_are_counted_and_not_applied(field, cable, value, counter, reason):
    served = Served()
    peer = Peer(served.address)
    try:
        state = start(peer)
        state = drive(peer, state, 10, valid_answer(peer))
        held = max(peer.valid_seqs)
        state = drive(peer, state, 30, lambda s: [_hostile(peer, s, field, cable, value)])
        assert state is not None
        state = drive(peer, state, 10, valid_answer(peer))
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye", rec.message
    assert rec.counters[counter] == 30 and rec.reasons[counter] == {reason: 30}, (rec.counters, rec.reasons)
    assert set(served.plant.applied[1:]) <= peer.valid | {(0.0,) * N}
    assert set(rec.applied) <= peer.valid_seqs | {0}
    assert np.sum(np.array(rec.applied) == held) >= 30  # it held the last good command


@pytest.mark.parametrize("what", ["length command", "force command", "other dimensions"])
def test_commands_of_another_layout_in_a_torque_session_are_malformed(what):
    served = Served()
    peer = Peer(served.address)

    def other(s: P.State) -> list[bytes]:
        if what == "other dimensions":  # a torque COMMAND for 3 cables
            return [P.encode(P.CommandMessage(peer.next_seq(), 0.0, s.step + 1, s.seq, 0.0, "torque", 0,
                                              np.full(3, TENSION), np.full(3, NAN_F), np.full(3, 0.05)))]
        mode = what.split()[0]
        rest = np.full(N, 0.5) if mode == "length" else np.full(N, NAN_F)
        return [P.encode(P.CommandMessage(peer.next_seq(), 0.0, s.step + 1, s.seq, 0.0, mode, 0,
                                          np.full(N, TENSION), rest))]

    try:
        state = start(peer)
        state = drive(peer, state, 5, valid_answer(peer))
        state = drive(peer, state, 10, other)
        assert state is not None
        state = drive(peer, state, 5, valid_answer(peer))
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    reason = "dimensions" if what == "other dimensions" else "value"
    assert rec.outcome == "bye" and rec.counters["malformed"] == 10 and rec.reasons["malformed"] == {reason: 10}
    assert set(served.plant.applied[1:]) <= peer.valid | {(0.0,) * N}


def test_a_finite_torque_beyond_the_motor_limit_is_applied_saturated_and_counted():
    """The drives saturate any finite torque at their torque_max (docs/winches.md); the controller's
    feed-forward may ask for more on top of a tension at the limit: applied, counted."""
    served = Served()
    peer = Peer(served.address)
    big = RATIO * TENSION
    big[2] = 1e300
    try:
        state = start(peer)
        state = drive(peer, state, 5, valid_answer(peer))
        state = drive(peer, state, 3, lambda s: [peer.command(s, torques=big, valid=True)])
        state = drive(peer, state, 5, valid_answer(peer))
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye" and rec.counters["refused"] == rec.counters["malformed"] == 0
    assert rec.torque_saturated == 3 and tuple(big.tolist()) in served.plant.applied
    assert np.all(np.isfinite(rec.motor_speeds)) and np.all(np.abs(rec.motor_speeds) < 2 * WINCH[:, 6])


def test_the_safe_command_in_torque_mode():
    """Hold: the last torques; a safe tension t: the torques (r/G) t that hold it statically."""
    plant = make_plant("own", ROBOT, "torque", STEP)
    held = Command(np.full(N, TENSION), None, "torque", np.full(N, 0.1))
    assert safe_command(plant, held, None) is held
    safe = safe_command(plant, held, 10.0)
    assert safe.mode == "torque" and safe.torques is not None and safe.rest_lengths is None
    np.testing.assert_allclose(safe.torques, 10.0 * WINCH[:, 0] / WINCH[:, 1], rtol=1e-15)
    assert np.all(safe_command(plant, held, 0.0).torques == 0.0)  # type: ignore[union-attr]
    plant.advance(0.001, safe)  # the plant takes it


def test_a_silent_controller_gets_the_safe_torques():
    served = Served(timeout=0.05, safe_hold=0.05, safe_tension=10.0)
    peer = Peer(served.address)
    try:
        state = start(peer)
        drive(peer, state, 5, valid_answer(peer))
        rec = served.finish()  # silent from here: the safe command, then the end
    finally:
        peer.close()
    assert rec.outcome == "safe" and rec.safe["command"]["torques"] == pytest.approx((10.0 * RATIO).tolist())
    assert rec.safe["command_before"]["torques"] == pytest.approx((RATIO * TENSION).tolist())
    assert rec.torques[-1] == pytest.approx((10.0 * RATIO).tolist())
    assert "the motor torques that hold it" in rec.safe["what"]


# --- the version negotiation ---------------------------------------------------------------------
def test_older_and_other_helloes_are_refused_saying_why_and_a_torque_hello_is_served():
    served = Served()
    peer = Peer(served.address)
    try:
        for version in (2, 3):  # a torque HELLO in a version whose COMMAND cannot carry torques
            reply = peer.hello("torque", version)
            assert isinstance(reply, P.Refuse) and reply.reason == P.RefuseReason.VERSION, reply
            assert reply.text == f"torque winches need protocol v4; HELLO is v{version}"
        reply = peer.hello("length")  # a version-2 controller of length winches
        assert isinstance(reply, P.Refuse) and reply.reason == P.RefuseReason.WINCH_MODE
        assert reply.text == "plant winches are torque, not length"
        # a HELLO of a version this plant does not speak: a REFUSE naming those it speaks
        future = _with_version(P.encode(P.Hello(peer.next_seq(), 0.0, M, N, PERIOD, "torque")), 9)
        peer.send(future)
        reply = peer.receive()
        assert isinstance(reply, P.Refuse) and reply.reason == P.RefuseReason.VERSION
        assert reply.text == "HELLO of protocol v9; this plant speaks v2, v3, v4"
        first = start(peer)  # and a version-4 torque HELLO from the same peer opens the session
        drive(peer, first, 3, valid_answer(peer))
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye" and rec.refused == 4
    assert rec.counters["malformed"] == 1 and rec.reasons["malformed"] == {"version": 1}  # the v9 HELLO


def test_a_torque_controller_against_a_plant_of_versions_2_and_3_says_why_there_is_no_answer(tmp_path):
    """A plant that speaks versions 2 and 3 only drops a version-4 HELLO unanswered (as malformed):
    this one does what it does, and ``cdpr control`` of a torque case says why nothing came."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    seen: list[int] = []
    stop = threading.Event()

    def old_plant() -> None:
        while not stop.is_set():
            try:
                data, _ = sock.recvfrom(65536)
            except socket.timeout:
                continue
            seen.append(int.from_bytes(data[4:6], "little"))  # version 4: not one it speaks, dropped

    thread = threading.Thread(target=old_plant, daemon=True)
    thread.start()
    try:
        r = CliRunner().invoke(main, ["control", "tracking_torque", "--plant", f"udp://127.0.0.1:"
                                      f"{sock.getsockname()[1]}", "--no-realtime", "--connect-timeout", "0.5",
                                      "--out", str(tmp_path)])
    finally:
        stop.set()
        thread.join(10)
        sock.close()
    errors = [ln for ln in r.output.splitlines() if ln.startswith("cdpr: error:")]
    assert r.exit_code == 2 and len(errors) == 1, r.output
    assert "no answer from a plant" in errors[0] and "version-4 HELLO" in errors[0]
    assert "only versions 2 and 3 drops it unanswered" in errors[0]
    assert seen and set(seen) == {4}


def test_cli_a_controller_of_another_winch_mode_is_refused_in_one_line(tmp_path):
    """``cdpr control tracking`` (length winches, a version-2 HELLO) against the torque case's plant,
    and the torque controller against the length case's plant: REFUSE 3, one line, exit status 2."""
    for served, controlled, says in (("tracking_torque", "tracking", "plant winches are torque, not length"),
                                     ("tracking", "tracking_torque", "plant winches are length, not torque")):
        plant = Proc("serve-plant", served, "--port", "0", "--no-realtime", "--wait", str(STARTUP),
                     "--out", str(tmp_path / served))
        port = int(plant.wait_for(r"listening on udp://127\.0\.0\.1:(\d+)").group(1))
        try:
            r = CliRunner().invoke(main, ["control", controlled, "--plant", f"udp://127.0.0.1:{port}",
                                          "--no-realtime", "--connect-timeout", str(STARTUP),
                                          "--out", str(tmp_path / "c")])
        finally:
            plant.kill()
        errors = [ln for ln in r.output.splitlines() if ln.startswith("cdpr: error:")]
        assert r.exit_code == 2 and len(errors) == 1 and "refused the session" in errors[0], r.output
        assert says in errors[0] and "Traceback" not in r.output


def test_the_two_process_path_takes_torque_cases_and_the_winch_mode_options():
    spec = plant_spec("tracking_torque")
    plant = make_served_plant(spec)
    assert plant.winch_mode == "torque" and spec.sensing is None
    assert case_controller(load_case("tracking_torque")).winch_mode == "torque"
    enc = plant_spec("tracking_torque_encoders")
    assert enc.winch_mode == "torque" and enc.sensing is not None
    assert make_served_plant(plant_spec("paper_planar_winches", winch_mode="torque")).winch_mode == "torque"
    with pytest.raises(ValueError, match="torque winch mode needs a winch on every cable"):
        make_served_plant(plant_spec("paper_planar", winch_mode="torque"))
    with pytest.raises(ValueError, match="winch_mode must be one of"):
        plant_spec("tracking_torque", winch_mode="speed")
    r = CliRunner().invoke(main, ["control", "tracking", "--winch-mode", "torque", "--plant", "udp://127.0.0.1:5005"])
    assert r.exit_code == 2 and "torque winch mode needs a winch on every cable" in r.output
    assert len(r.output.strip().splitlines()) == 1


# --- the two processes against the in-process run ------------------------------------------------
def in_process(case: str) -> SimulationResult:
    c = load_case(case)
    ctl = FeedbackLinearizationController(c.robot, c.trajectory, c.kp, c.kd, tension_method=c.tension_method,
                                          tension_options=c.tension_options, winch_mode=c.winch_mode)
    pl = make_plant(c.plant, c.real_robot, c.winch_mode, c.plant_step, c.disturbance)
    return simulate(ctl, pl, c.duration, c.control_period, initial_pose=c.initial_pose, delay_steps=1,
                    sensing=c.sensing, seed=0 if c.sensing is None else c.sensing.seed)


def _true_error(rec: dict, case) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, true pose, position error) of the plant's record (encoder sensing keeps the truth there)."""
    time_ = np.array(rec["steps"], dtype=float) * case.control_period
    pose = np.array(rec["pose"], dtype=float)
    ref = np.array([case.trajectory.evaluate(float(t))[0] for t in time_])
    return time_, pose, np.linalg.norm(ref[:, :2] - pose[:, :2], axis=1)


#: the largest difference allowed between the two-process and the in-process peak position error
#: over the metrics window, m: the pose-sensing and encoder-sensing cases' 0.3 mm (test_realtime.py,
#: test_realtime_encoders.py), measured 0.001-0.02 mm on undisturbed torque runs (docs/protocol.md).
#: The loop is the same; what differs is a command that arrives after its tick (held one period
#: longer), which on this 2.2 mm peak moves it by a few hundredths of a mm per late command
#: in the window: 0.3 mm is about 15 % of the peak, far below the 2.2 mm to 0.5 mm a changed
#: loop (another delay, force instead of torque mode: docs/winches.md) would make.
GAP = 0.3e-3


@pytest.mark.parametrize("case", ["tracking_torque", "tracking_torque_encoders"])
def test_two_processes_in_torque_mode_match_the_in_process_run(tmp_path, case):
    """The paper's planar torque case over two processes (the plant in torque mode, the commands
    the motor torques) within GAP of the in-process run's peak error, with ``delay_steps=1``.
    A run the machine's load visibly disturbed gets one more try; the last try must meet it
    unless the load disturbed it too (then skipped, saying so)."""
    c = load_case(case)
    ref = in_process(case)
    lo, hi = c.metrics_window
    ref_peak = float(ref.position_error[ref.window(lo, hi)].max())
    for attempt in range(2):
        res, rec, plant, ctl = two_processes(tmp_path / f"try{attempt}", case, PATIENT, PATIENT)
        if c.sensing is None:
            two_peak = float(res.position_error[res.window(lo, hi)].max())
            ia, ib = matched(res, ref)
            step_gap = float(np.abs(res.pose[ia, :2] - ref.pose[ib, :2]).max())
        else:  # the log's pose is the estimate: the truth is the plant's record
            t, true_pose, err = _true_error(rec, c)
            window = (t >= lo - 1e-9) & (t <= hi + 1e-9)
            two_peak = float(err[window].max())
            ref_pose = {int(round(tt / c.control_period)): p for tt, p in zip(ref.time, ref.pose)}
            step_gap = max(float(np.abs(p[:2] - ref_pose[s][:2]).max()) for s, p in zip(rec["steps"], true_pose)
                           if s in ref_pose)
        gap = abs(two_peak - ref_peak)
        if gap <= GAP or not disturbed(rec) or attempt == 1:
            break
    print(f"{case}: peak position error two processes {two_peak * 1e3:.4f} mm, in process {ref_peak * 1e3:.4f} mm "
          f"(gap {gap * 1e3:.4f} mm); poses at most {step_gap * 1e3:.4f} mm apart step by step; plant counters "
          f"{rec['counters']}, torque_saturated {rec['torque_saturated']}")
    skip_if_the_load_decided(gap <= GAP, rec, f"{case}, gap {gap * 1e3:.3f} mm")
    assert gap <= GAP, (gap, rec["counters"])
    assert res.completed and len(res.time) == len(ref.time) == 2000
    assert rec["outcome"] == "bye" and rec["winch_mode"] == "torque"
    assert rec["sensing"] == ("pose" if c.sensing is None else "encoders")
    assert res.metadata["winch_mode"] == "torque" and res.metadata["realtime"]["controller_counters"]["malformed"] == 0
    assert rec["counters"]["malformed"] == rec["counters"]["refused"] == 0
    # the motors stay in the plant's record, one row per tick
    assert len(rec["motor_angles"]) == len(rec["motor_speeds"]) == len(rec["torques"]) == len(rec["steps"])
    assert np.all(np.isfinite(rec["motor_speeds"]))
    assert "torque winches" in plant.text
