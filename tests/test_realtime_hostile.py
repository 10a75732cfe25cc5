"""Hostile peers (issue 19, items 1-4; issue 18, item 20): a plant server and a controller
client fed crafted datagrams, built with the protocol's own encoder, on 127.0.0.1.

The plant server and the fake plant run in threads of this process; every socket read has
a timeout, every session ends by itself (a BYE, the plant's ``wait`` or its safe hold),
and every thread is joined with a timeout. Nothing here asserts a timing: what is checked
is what each side counted, recorded and applied.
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
from cdpr._kinematics_kernels import cable_lengths_at
from cdpr._model import robot_model
from cdpr.cases import load_case
from cdpr.cli import main
from cdpr.realtime import PlantServer, PlantServerConfig
from cdpr.realtime import protocol as P
from cdpr.realtime.plant_server import PENDING_STEPS
from cdpr.sim import SimulationResult, make_plant
from cdpr.sim.plant import Plant

ROBOT = cdpr.models.load("paper_planar")
MODEL = robot_model(ROBOT)
POSE = np.array([0.5, 0.5, 0.0])
PERIOD = 0.005  # s: 50 plant steps of 0.1 ms per tick
STEP = 1e-4
M, N = ROBOT.dof, ROBOT.n_cables
TENSION = 20.0  # N: within the paper robot's limits [1, 100] N
NAN, INF = math.nan, math.inf


class RecordingPlant(Plant):
    """A plant that keeps every command it was asked to integrate (and passes it on)."""

    def __init__(self, inner: Plant) -> None:
        self.inner = inner
        self.robot, self.winch_mode, self.step = inner.robot, inner.winch_mode, inner.step
        self.max_cable_length = inner.max_cable_length
        self.applied: list[tuple[tuple[float, ...], tuple[float, ...] | None]] = []

    @property  # type: ignore[override]
    def time(self) -> float:
        return self.inner.time

    def reset(self, pose, twist=None, time=0.0):
        self.inner.reset(pose, twist, time)

    def state(self):
        return self.inner.state()

    def advance(self, duration, command):
        rest = None if command.rest_lengths is None else tuple(float(v) for v in command.rest_lengths)
        self.applied.append((tuple(float(v) for v in command.tensions), rest))
        self.inner.advance(duration, command)

    def cable_tensions(self):
        return self.inner.cable_tensions()


class Served:
    """A :class:`PlantServer` of the paper's robot in a thread; :meth:`finish` joins it."""

    def __init__(self, plant: str = "own", mode: str = "length", *, timeout: float = 2.0,
                 safe_hold: float = 0.05, wait: float = 20.0, lockstep: bool = False) -> None:
        self.plant = RecordingPlant(make_plant(plant, ROBOT, mode, STEP))
        self.lines: list[str] = []
        config = PlantServerConfig(port=0, timeout=timeout, safe_hold=safe_hold, wait=wait, realtime=False,
                                   lockstep=lockstep)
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
    """The test's end of a session: a socket on 127.0.0.1 sending crafted datagrams."""

    def __init__(self, address: tuple[str, int], mode: str = "length") -> None:
        self.address, self.mode = address, mode
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.seq = 0
        self.valid: set[tuple[tuple[float, ...], tuple[float, ...] | None]] = set()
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

    def hello(self, period: float = PERIOD) -> P.Message | None:
        self.send(P.encode(P.Hello(self.next_seq(), time.monotonic(), M, N, period, self.mode)))
        return self.receive()

    def command(self, state: P.State, *, seq: int | None = None, for_step: int | None = None,
                tensions=None, rest=None, hold: float = 0.0, valid: bool = False) -> bytes:
        """A COMMAND answering ``state``: by default for its next step, TENSION on every cable
        (length mode: the rest lengths that pull it at the state's pose)."""
        tens = np.full(N, TENSION) if tensions is None else np.asarray(tensions, dtype=float)
        if rest is None:
            rest = (cable_lengths_at(MODEL, state.pose) - tens / MODEL.stiffness if self.mode == "length"
                    else np.full(N, NAN))
        rest = np.asarray(rest, dtype=float)
        seq = self.next_seq() if seq is None else seq
        step = state.step + 1 if for_step is None else for_step
        if valid:
            self.valid.add((tuple(float(v) for v in tens), tuple(float(v) for v in rest) if self.mode == "length"
                            else None))
            self.valid_seqs.add(seq)
        return P.encode(P.CommandMessage(seq, time.monotonic(), step, state.seq, hold, self.mode, 0, tens, rest))

    def bye(self) -> None:
        data = P.encode(P.Bye(self.next_seq(), time.monotonic(), 0, M, N))
        for _ in range(3):
            self.send(data)


def start(peer: Peer) -> P.State:
    """HELLO, READY, the command for step 0; returns the first running state."""
    ready = peer.hello()
    assert isinstance(ready, P.State) and ready.has(P.StateFlag.READY), ready
    peer.send(peer.command(ready, for_step=0, valid=True))
    first = peer.receive()
    assert isinstance(first, P.State) and first.has(P.StateFlag.RUNNING), first
    return first


def drive(peer: Peer, state: P.State, periods: int, answer, seen: list | None = None) -> P.State | None:
    """Answer ``periods`` states with the datagrams ``answer(state)`` gives; returns the last
    state (None: the plant ended the session first); the states received go to ``seen``."""
    for _ in range(periods):
        for data in answer(state):
            peer.send(data)
        nxt = peer.receive()
        if not isinstance(nxt, P.State):
            return None
        state = nxt
        if seen is not None:
            seen.append(state)
        if state.has(P.StateFlag.ENDED):
            return None
    return state


def valid_answer(peer: Peer):
    return lambda s: [peer.command(s, valid=True)]


def assert_applied_only_valid(served: Served, peer: Peer) -> None:
    """Every command the plant integrated is one the peer sent as valid, or the server's own
    initial command (before the first command of the session)."""
    initial = served.plant.applied[0]
    for cmd in served.plant.applied[1:]:
        assert cmd in peer.valid or cmd == initial, cmd
    rec = served.record
    assert set(rec.applied) <= peer.valid_seqs | {0}, sorted(set(rec.applied) - peer.valid_seqs)


# --- item 1: a HELLO with a huge period --------------------------------------------------
@pytest.mark.parametrize("period", [1e6, 3600.0, 1e300, 2.0, 1e-6])
def test_a_period_out_of_bounds_is_refused(period):
    """1e6 s asked the plant for a 74.5 GiB tick, 3600 s for 2.4 GiB, 1e300 s for more than
    NumPy allows; 2 s is not shorter than the plant's 2 s timeout; 1e-6 s is under 10 us."""
    served = Served()
    peer = Peer(served.address)
    try:
        reply = peer.hello(period)
        assert isinstance(reply, P.Refuse), reply
        assert reply.reason == P.RefuseReason.PERIOD_RANGE and "period" in reply.text
        first = start(peer)  # the plant is still there for a sane HELLO from the same peer
        drive(peer, first, 5, valid_answer(peer))
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye" and rec.refused == 1 and rec.control_period == PERIOD


def test_refusals_before_the_session_do_not_number_its_states():
    """Sequence numbers are per session: after 300 refused HELLOs (more than the controller's
    jump window) from someone else, READY is still 1, so the session's states are adopted."""
    served = Served()
    other, peer = Peer(served.address), Peer(served.address)
    try:
        for _ in range(300):
            assert isinstance(other.hello(1e6), P.Refuse)
        ready = peer.hello()
        assert isinstance(ready, P.State) and ready.seq == 1
        peer.send(peer.command(ready, for_step=0, valid=True))
        first = peer.receive()
        assert isinstance(first, P.State) and first.seq == 2
        peer.bye()
        rec = served.finish()
    finally:
        other.close()
        peer.close()
    assert rec.refused == 300 and rec.outcome == "bye"


# --- item 2: impossible values in well-formed commands -----------------------------------
HOSTILE = [  # (field, cable, value, counted as)
    ("rest", 0, -1.0, "rest_length"),
    ("rest", 0, 0.0, "rest_length"),
    ("rest", 0, 1e6, "rest_length"),
    ("rest", 3, NAN, "value"),
    ("rest", 3, -INF, "value"),
    ("tension", 0, 5000.0, "tension"),
    ("tension", 0, -5.0, "tension"),
    ("tension", 2, 1e300, "tension"),
    ("tension", 1, NAN, "value"),
    ("tension", 1, INF, "value"),
    ("hold", 0, NAN, "value"),
]


def _hostile(peer: Peer, state: P.State, field: str, cable: int, value: float, valid: bool = False) -> bytes:
    """The usual command answering ``state`` with one ``field`` (tension, rest, hold) set to ``value``."""
    tens = np.full(N, TENSION)
    rest = cable_lengths_at(MODEL, state.pose) - tens / MODEL.stiffness
    hold = 0.0
    if field == "rest":
        rest[cable] = value
    elif field == "tension":
        tens[cable] = value
    else:
        hold = value
    return peer.command(state, tensions=tens, rest=rest if peer.mode == "length" else np.full(N, NAN), hold=hold,
                        valid=valid)


def _verdict(field: str, value: float, longest: float) -> str | None:
    """How the plant must count a command with ``field`` set to ``value`` (None: acceptable),
    by the rule of docs/protocol.md, written out here from the document."""
    if not math.isfinite(value):
        return "value"
    if field == "tension" and not 1.0 <= value <= 100.0:  # the paper robot's limits
        return "tension"
    if field == "rest" and not 0.0 < value <= longest:
        return "rest_length"
    return None  # a finite hold is acceptable (a negative one: no round trip measured)


@pytest.mark.parametrize("field,cable,value,reason", HOSTILE)
def test_impossible_commands_are_counted_and_not_applied(field, cable, value, reason):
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
    counter = "malformed" if reason == "value" else "refused"
    kind = "malformed" if reason == "value" else "refused"
    assert rec.counters[counter] == 30 and rec.reasons[kind] == {reason: 30}, (rec.counters, rec.reasons)
    assert_applied_only_valid(served, peer)
    applied = np.array(rec.applied)
    assert np.sum(applied == held) >= 30  # it held the last good command through the 30 periods
    if reason != "value":
        said = [ln for ln in served.lines if "refused a command" in ln]
        assert len(said) == 1 and str(cable) in said[0]  # said once, naming the cable


@pytest.mark.parametrize("hold", [1e300, -1.0])
def test_a_hold_longer_than_the_round_trip_measures_nothing(hold):
    """A finite hold is no reason to refuse a command, but one longer than the round trip (or
    negative) gave an echo_rtt of -1e300 s: now the plant measures nothing for it."""
    served = Served()
    peer = Peer(served.address)
    seen: list[P.State] = []
    try:
        state = start(peer)
        state = drive(peer, state, 5, valid_answer(peer))
        state = drive(peer, state, 5, lambda s: [_hostile(peer, s, "hold", 0, hold, valid=True)], seen)
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye" and rec.counters["refused"] == rec.counters["malformed"] == 0
    assert_applied_only_valid(served, peer)
    rtt = np.array([st.echo_rtt for st in seen])
    assert np.all((rtt >= 0) & (rtt < 1.0))  # the last good measurement, never the hostile one


def test_only_impossible_commands_engage_the_safe_command():
    """A refused command is no sign of life: 0.3 s of them after a 0.1 s timeout is silence."""
    served = Served(timeout=0.1, safe_hold=0.05)
    peer = Peer(served.address)
    try:
        state = start(peer)
        state = drive(peer, state, 10, valid_answer(peer))
        last = drive(peer, state, 60, lambda s: [_hostile(peer, s, "tension", 0, 5000.0)])
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert last is None  # the plant ended the session
    assert rec.outcome == "safe" and rec.counters["refused"] >= 15
    assert_applied_only_valid(served, peer)


# --- item 3: sequence numbers --------------------------------------------------------------
def test_a_sequence_jump_is_refused_not_adopted():
    """One command with seq 2^32 - 1 made every later one out of order (150 periods with
    nothing applied, ``lost`` 4,294,967,242); it is refused and the session goes on."""
    served = Served(timeout=0.1)
    peer = Peer(served.address)
    try:
        state = start(peer)
        state = drive(peer, state, 5, valid_answer(peer))
        state = drive(peer, state, 1, lambda s: [peer.command(s, seq=2 ** 32 - 1)])
        state = drive(peer, state, 60, valid_answer(peer))
        assert state is not None and not state.has(P.StateFlag.SAFE)
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    c = rec.counters
    assert rec.outcome == "bye" and c["refused"] == 1 and rec.reasons["refused"] == {"sequence": 1}
    assert c["lost"] == 0 and c["out_of_order"] == 0
    assert 2 ** 32 - 1 not in rec.applied and max(rec.applied) == max(peer.valid_seqs)
    assert_applied_only_valid(served, peer)
    assert sum("sequence number 4294967295" in ln for ln in served.lines) == 1


def test_out_of_order_commands_are_no_sign_of_life():
    served = Served(timeout=0.1, safe_hold=0.05)
    peer = Peer(served.address)
    try:
        state = start(peer)
        skipped = []

        def every_other(s):  # leaves a gap in the numbers before each command
            skipped.append(peer.next_seq())
            return [peer.command(s, valid=True)]

        state = drive(peer, state, 70, every_other)
        last = drive(peer, state, 60, lambda s: [peer.command(s, seq=skipped.pop())])  # older: out of order
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert last is None and rec.outcome == "safe", rec.message
    assert rec.counters["out_of_order"] >= 15
    assert_applied_only_valid(served, peer)


def test_counters_saturate_never_wrap():
    big = P.LinkCounters(*(2 ** 40 + i for i in range(9)))
    st = P.State(1, 0.0, 0, 2, 0.0, 0, 0, NAN, big, np.zeros(2), np.zeros(2), np.ones(3), np.ones(3))
    back = P.decode(P.encode(st), 2, 3)
    assert isinstance(back, P.State) and set(back.counters.as_dict().values()) == {P.COUNTER_MAX}


# --- issue 18, item 20: commands for future steps --------------------------------------------
def test_commands_for_far_future_steps_are_refused_and_the_pending_list_stays_bounded():
    served = Served()
    peer = Peer(served.address)
    longest = []
    try:
        state = start(peer)

        def flood(s):
            longest.append(len(served.server.pending))
            far = [peer.command(s, for_step=2 ** 32 - 1) for _ in range(10)]
            near = [peer.command(s, for_step=s.step + 1 + (i % PENDING_STEPS), valid=True) for i in range(10)]
            return far + near + [peer.command(s, valid=True)]

        state = drive(peer, state, 40, flood)
        assert state is not None
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye", rec.message
    assert rec.counters["refused"] == 400 and rec.reasons["refused"] == {"step": 400}
    assert max(longest) <= PENDING_STEPS + 1
    assert_applied_only_valid(served, peer)


# --- the fuzz test: values, on both plants ------------------------------------------------
POOL = [NAN, INF, -INF, 1e300, -1e300, -1.0, 0.0, 5000.0, 1e6, -5.0, 1e-300]


@pytest.mark.parametrize("plant", ["own", "mujoco"])
def test_fuzzed_command_values(plant):
    """Seeded random commands, one field each made hostile (NaN, inf, huge, negative, huge
    sequence numbers and steps): the plant never crashes, never applies one, and counts each."""
    rng = np.random.default_rng(19)
    served = Served(plant)
    peer = Peer(served.address)
    expected = {"malformed": 0, "refused": {}}

    def count(reason: str) -> None:
        if reason == "value":
            expected["malformed"] += 1
        else:
            expected["refused"][reason] = expected["refused"].get(reason, 0) + 1

    def answer(s):
        out = []
        for _ in range(int(rng.integers(1, 4))):
            what = int(rng.integers(0, 6))
            if what == 0:
                out.append(peer.command(s, valid=True))
            elif what == 1:
                out.append(peer.command(s, seq=int(rng.choice([2 ** 32 - 1, peer.seq + 10 ** 6, 0]))))
                count("sequence")
            elif what == 2:
                out.append(peer.command(s, for_step=int(rng.choice([2 ** 32 - 1, s.step + 1000]))))
                count("step")
            else:
                field, cable = ("tension", "rest", "hold")[what - 3], int(rng.integers(N))
                value = float(POOL[int(rng.integers(len(POOL)))])
                reason = _verdict(field, value, served.plant.max_cable_length)
                out.append(_hostile(peer, s, field, cable, value, valid=reason is None))
                if reason is not None:
                    count(reason)
        out.append(peer.command(s, valid=True))  # the period's good command, last
        return out

    seen: list[P.State] = []
    try:
        state = start(peer)
        state = drive(peer, state, 120, answer, seen)
        assert state is not None
        peer.bye()
        rec = served.finish()
    finally:
        peer.close()
    assert rec.outcome == "bye", rec.message
    assert rec.counters["malformed"] == expected["malformed"] > 0
    assert rec.reasons["refused"] == expected["refused"] and len(expected["refused"]) == 4
    assert rec.counters["refused"] == sum(expected["refused"].values())
    assert_applied_only_valid(served, peer)
    rtt = np.array([st.echo_rtt for st in seen])  # a hostile hold (1e300 s, -1 s) measures nothing
    assert np.all(np.isnan(rtt) | ((rtt >= 0) & (rtt < 1.0))) and np.any(np.isfinite(rtt))
    for tens, rest in served.plant.applied[1:]:
        assert all(1.0 <= t <= 100.0 for t in tens)
        assert rest is not None and all(0 < r <= served.plant.max_cable_length for r in rest)


U32 = [0, 1, 2 ** 31, 2 ** 32 - 2, 2 ** 32 - 1]


def test_fuzzed_decoder_values():
    """STATE and COMMAND datagrams with random values in every field: a non-finite number
    where a finite one is required is refused (reason ``value``), anything else decodes to
    exactly the values sent."""
    rng = np.random.default_rng(18)

    def number() -> float:
        return float(POOL[int(rng.integers(len(POOL)))]) if rng.random() < 0.5 else float(rng.normal() * 10)

    def vector(k: int) -> np.ndarray:
        v = rng.normal(size=k)
        if rng.random() < 0.2:
            v[int(rng.integers(k))] = number()
        return v

    refused = 0
    for _ in range(2000):
        u = [int(rng.choice(U32)) if rng.random() < 0.5 else int(rng.integers(0, 1000)) for _ in range(4)]
        if rng.random() < 0.5:
            st = P.State(max(u[0], 1), number() if rng.random() < 0.1 else 1.0, u[1], u[2],
                         number() if rng.random() < 0.3 else 0.5, u[3], u[0], number(),
                         P.LinkCounters(*(int(rng.choice(U32)) for _ in range(9))),
                         vector(3), vector(3), vector(4), vector(4))
            finite = all(np.all(np.isfinite(x)) for x in (st.stamp, st.time, st.pose, st.twist, st.lengths,
                                                          st.tensions)) and not math.isinf(st.echo_rtt)
            msg: P.Message = st
        else:
            mode = "length" if rng.random() < 0.5 else "force"
            cm = P.CommandMessage(max(u[0], 1), number() if rng.random() < 0.1 else 1.0, u[1], u[2],
                                  number() if rng.random() < 0.3 else 0.0, mode, u[3] % 5, vector(4), vector(4))
            finite = all(np.all(np.isfinite(x)) for x in (cm.stamp, cm.hold, cm.tensions)) and (
                mode == "force" or bool(np.all(np.isfinite(cm.rest_lengths))))
            msg = cm
        data = P.encode(msg)
        try:
            back = P.decode(data, 3, 4)
        except P.ProtocolError as exc:
            assert exc.reason == "value" and not finite, (exc, msg)
            refused += 1
            continue
        assert finite, msg
        assert P.encode(back) == data  # the very values sent (bit for bit)
    assert 300 < refused < 1700


# --- item 4: the controller against a hostile plant ------------------------------------------
CASE = "disturbance_lbsc"


class FakePlant:
    """A plant paced to the wall clock that sends states of a platform at rest at the case's
    start pose, and the crafted ``extra[k]`` state (built from the state at step k) just
    before the genuine state of step k; ends after ``steps`` states or the controller's BYE."""

    def __init__(self, steps: int, extra: dict, period: float = 0.001) -> None:
        self.steps, self.extra, self.period = steps, extra, period
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.0005)
        self.port = self.sock.getsockname()[1]
        self.seq = 0
        self.pose = np.array(load_case(CASE).initial_pose, dtype=float)
        self.lengths = cable_lengths_at(MODEL, self.pose)
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _state(self, step: int, flags: int) -> P.State:
        self.seq += 1
        return P.State(self.seq, time.monotonic(), step, flags, step * self.period, 0, 0, NAN, P.LinkCounters(),
                       self.pose, np.zeros(3), self.lengths, np.full(4, 10.0))

    def _receive(self, until: float):
        while time.monotonic() < until:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (socket.timeout, BlockingIOError):
                continue
            try:
                msg = P.decode(data, 3, 4)
            except P.ProtocolError:
                continue
            return msg, addr
        return None, None

    def _run(self) -> None:
        try:
            end = time.monotonic() + 240
            msg, peer = self._receive(end)
            assert isinstance(msg, P.Hello)
            self.sock.sendto(P.encode(self._state(0, P.StateFlag.READY)), peer)
            while True:
                msg, _ = self._receive(end)
                if isinstance(msg, P.CommandMessage) and msg.for_step == 0:
                    break
            t0 = time.monotonic()
            for k in range(self.steps):
                while time.monotonic() < t0 + k * self.period:
                    msg, _ = self._receive(t0 + k * self.period)
                    if isinstance(msg, P.Bye):
                        return
                genuine = self._state(k, P.StateFlag.RUNNING)
                if k in self.extra:
                    self.seq += 1
                    fake = self.extra[k](genuine, self.seq)
                    self.sock.sendto(P.encode(fake), peer)
                    genuine = P.State(self.seq + 1, *list(genuine.__dict__.values())[1:])
                    self.seq += 1
                self.sock.sendto(P.encode(genuine), peer)
        finally:
            self.sock.close()


def control_against(plant, case: str, out: Path):
    """``cdpr control CASE`` (0.06 s, 60 steps) against a fake plant's thread, which must end by
    itself; returns the CLI's result and the controller's log (its exit status must be 0)."""
    try:
        r = CliRunner().invoke(main, ["control", case, "--plant", f"udp://127.0.0.1:{plant.port}", "--no-realtime",
                                      "--duration", "0.06", "--spin-us", "0", "--connect-timeout", "240",
                                      "--out", str(out)])
    finally:
        plant.thread.join(30)
    assert not plant.thread.is_alive()
    assert r.exit_code == 0, r.output
    return r, SimulationResult.load(out, case)


def _replace(st: P.State, seq: int, **changes) -> P.State:
    fields = dict(st.__dict__, seq=seq, **changes)
    return P.State(**fields)


HOSTILE_STATES = {  # what it is: (how it is made, the counter, the reason)
    "nan pose": (lambda s, q: _replace(s, q, pose=np.array([NAN, 0.5, 0.0])), "malformed", "value"),
    "inf pose": (lambda s, q: _replace(s, q, pose=np.array([0.5, INF, 0.0])), "malformed", "value"),
    "nan time": (lambda s, q: _replace(s, q, time=NAN), "malformed", "value"),
    "step 2^32-2": (lambda s, q: _replace(s, q, step=2 ** 32 - 2, time=(2 ** 32 - 2) * 0.001), "refused", "step"),
    "time not step T": (lambda s, q: _replace(s, q, time=21474836.0), "refused", "time"),
}


@pytest.mark.parametrize("what", sorted(HOSTILE_STATES))
def test_the_controller_drops_impossible_states_and_keeps_its_log(tmp_path: Path, what):
    """A NaN pose ended ``cdpr control`` with exit status 2 and no log, an inf pose with
    "Array must not contain infs or NaNs", a state for step 2^32 - 2 as "completed" with 11
    of 60 states, and a NaN time was written into a "completed" log."""
    make, counter, reason = HOSTILE_STATES[what]
    r, res = control_against(FakePlant(200, {10: make}), CASE, tmp_path)
    assert res.completed and "Traceback" not in r.output
    steps = np.round(res.time / 0.001).astype(int)
    assert set(range(60)) <= set(steps.tolist()) and steps.max() == 59  # every state of the run, no other
    assert np.all(np.isfinite(res.time)) and np.all(np.isfinite(res.pose)) and np.all(np.diff(res.time) > 0)
    counts = res.metadata["realtime"]["controller_counters"]
    reasons = res.metadata["realtime"]["controller_reasons"]
    assert counts[counter] == 1 and reasons["malformed" if counter == "malformed" else "refused"] == {reason: 1}


def test_a_controller_step_that_fails_stops_the_run_with_its_log(tmp_path: Path):
    """A tension solver's error on some state: the run stops as not completed, with its log."""
    from cdpr.control import FeedbackLinearizationController
    from cdpr.realtime import ControllerClient, ControllerConfig

    class FailsLater(FeedbackLinearizationController):
        def step(self, t, state, **kw):
            if t > 0.0205:
                raise ValueError("the solver gave up")
            return super().step(t, state, **kw)

    c = load_case(CASE)
    ctl = FailsLater(c.robot, c.trajectory, c.kp, c.kd, tension_method=c.tension_method,
                     tension_options=c.tension_options, winch_mode=c.winch_mode)
    plant = FakePlant(200, {})
    try:
        client = ControllerClient(ctl, ("127.0.0.1", plant.port),
                                  ControllerConfig(0.001, 0.06, spin=0.0, realtime=False, connect_timeout=240))
        run = client.run()
    finally:
        plant.thread.join(30)
    res = run.result
    assert not res.completed and "the solver gave up" in res.message and "log up to then is kept" in res.message
    assert 15 <= len(res.time) < 60 and res.time[-1] >= 0.02 and np.all(np.isfinite(res.pose))
