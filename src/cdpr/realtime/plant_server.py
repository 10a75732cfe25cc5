"""The plant server: a plant (own or MuJoCo) paced to the wall clock, serving one
controller session over UDP (protocol in ``docs/protocol.md``).

Session.  The server binds (``127.0.0.1`` unless told otherwise) and waits for a HELLO.
The first acceptable HELLO opens the session and fixes the peer: from then on a datagram
from any other address is counted (``foreign``) and dropped.  The plant is placed at its
initial pose and answers with a READY state (step 0); its clock starts when the
controller's first command (for step 0) arrives.

Tick ``k`` (at ``t0 + k T`` on the monotonic clock, ``T`` the HELLO's control period):
the command to apply is chosen (the newest received whose ``for_step <= k``; none new:
the last one is held, zero-order hold), the state at step ``k`` is sent (with the
sequence number of the command applied from now on, and the actual cable tensions under
the previous one, as the in-process runner logs them), and the plant integrates one
period with its own step.  Between ticks the server sleeps and spins
(:class:`~.timing.DatagramPump`), stamping each command on arrival: a command for a
step that has already begun is counted ``late`` (and still applied at the next tick if it
is the newest); duplicates and older sequence numbers are counted and dropped.  A tick
that starts more than one period late is counted as an ``overrun``; the clock is not
re-based (the plant catches up, so its time stays the wall clock's).

Sensing.  Served with ``sensing`` (an :class:`~cdpr.sensing.EncoderSensing`: the case's
``sensing: {type: encoders, ...}``), the server accepts only a HELLO that asks for encoder
sensing (and refuses one that asks for the pose, and the other way round: ``SENSING``) and
sends :class:`~.protocol.EncoderState` datagrams: the counts of an
:class:`~cdpr.sim.sensors.EncoderSensor` on the plant's robot (``plant.robot``: the case's
``plant.robot`` where it has one) at each tick, the latest pose measurement that has arrived
(taken every ``round(1 / (rate T))`` ticks, delivered ``round(latency / T)`` later, seeded by
``sensing.seed``: the in-process runner's numbers) and the tensions; the true pose never
leaves the plant, which keeps it per tick in its record (``pose``, ``twist``).

Torque winches.  A plant in ``torque`` mode (docs/winches.md) accepts only a HELLO that asks
for torque winches in protocol version 4 (a torque HELLO of an older version is refused,
``VERSION``: that peer's COMMAND cannot carry torques; a force or length HELLO is refused,
``WINCH_MODE``) and applies the motor torques of the version-4 COMMAND (the drives saturate
them at their ``torque_max``; a command asking for more is applied, and counted in the record's
``torque_saturated``).  Its states are those of its sensing (the true pose, or the encoder
counts): the motors' angles and speeds do not leave the plant, which keeps them per tick in its
record (``motor_angles``, ``motor_speeds``).

Faults.  No command for ``timeout`` s: the plant applies its safe command (``hold``: the
last command — rest lengths in ``length`` mode, tensions in ``force`` mode, motor torques in
``torque`` mode; or a named safe tension, in ``length`` mode as rest lengths
``l_i(X) - t / k_i`` at the pose where it engages, in ``torque`` mode as the motor torques
``(r_i / G_i) t`` that hold it statically), says so on stderr, sets the SAFE flag in every
later state and ignores the controller from then on (latched); it ends the session ``safe_hold`` s later.  A plant
that diverges sends one state with DIVERGED and ENDED and ends.  A malformed datagram is
counted and dropped.  A BYE from the peer ends the session.

Trust nothing that arrives (the rules are in ``docs/protocol.md``).  A HELLO whose period
is outside ``[MIN_CONTROL_PERIOD, timeout)`` or needs more than ``MAX_STEPS_PER_PERIOD``
plant steps is refused (``PERIOD_RANGE``).  A COMMAND is refused — counted (``refused``,
by reason in the record), never applied, and no sign of life for the silence timer — when
its sequence number jumps more than :func:`~.link.jump_window` ahead, when it is for a step
more than ``PENDING_STEPS`` ahead, when a tension is outside the cable's limits, or (length
mode) a rest length is not in ``(0, max_cable_length]``; the plant holds its last command
(and, after ``timeout`` s without an acceptable one, applies its safe command).  A command
with a non-finite number is malformed (:func:`~.protocol.decode`).  The pending commands
are those for the next steps only: a newer command for a step at or before a pending
one's replaces it, so the list never holds more than ``PENDING_STEPS + 1``.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import socket
import sys
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from .._kinematics_kernels import cable_lengths_at
from .._model import robot_model
from ..messages import Command
from ..sensing import EncoderSensing
from ..sim.plant import Plant, PlantDiverged
from ..sim.sensors import EncoderSensor
from .link import Counters, SequenceTracker, jump_window
from .protocol import (
    HEADER_SIZE,
    MAGIC,
    TORQUE_VERSION,
    VERSIONS,
    AnyState,
    Bye,
    CommandMessage,
    EncoderState,
    Hello,
    Kind,
    Refuse,
    RefuseReason,
    State,
    StateFlag,
    encode,
)
from .timing import DatagramPump, clock, setup_realtime

__all__ = ["PlantServerConfig", "PlantServer", "PlantRecord", "safe_command", "MIN_CONTROL_PERIOD",
           "MAX_STEPS_PER_PERIOD", "PENDING_STEPS", "TENSION_TOLERANCE"]

_RING = 1024  # sent-state times kept for the round trip (by sequence number modulo this)

#: the shortest control period served, s (the controller's highest rate, 100 kHz)
MIN_CONTROL_PERIOD = 1e-5
#: the most plant steps one tick integrates (so what a tick allocates and computes is bounded
#: whatever period a HELLO asks for: at most a few MB, for 3R3T)
MAX_STEPS_PER_PERIOD = 100_000
#: a command is kept for at most this many steps ahead of the step in progress (a bounded
#: window); one for a later step is refused
PENDING_STEPS = 16
#: a commanded tension may be outside its limits by this much, relative to max(1, |limit|) N,
#: and still be within them (the tension solvers certify their answers to the same)
TENSION_TOLERANCE = 1e-9


@dataclass
class PlantServerConfig:
    """Settings of a plant server (times in s).

    ``host``, ``port`` (0: any free port); ``timeout``: controller silence before the safe
    command; ``safe_tension`` N (None: hold the last command); ``safe_hold``: how long
    the safe command is applied before the session ends; ``wait``: how long to wait for
    a HELLO (and then for the first command); ``spin``: the spinning part of each wait;
    ``realtime``, ``cpu``, ``priority``: see :func:`~.timing.setup_realtime`; ``lockstep``:
    a tick also waits for its command (at most ``timeout``), and the wall-clock schedule
    slips by that wait: the plant is never ahead of the wall clock and never steps without
    the command for the step, so the run is the in-process runner's ``delay_steps=1``
    exactly, whatever the machine's load (real time where the machine keeps up).
    """

    host: str = "127.0.0.1"
    port: int = 0
    timeout: float = 0.1
    safe_tension: float | None = None
    safe_hold: float = 0.5
    wait: float = 60.0
    spin: float = 150e-6
    realtime: bool = True
    cpu: int | None = None
    priority: int = 20
    lockstep: bool = False

    def __post_init__(self) -> None:
        for name in ("timeout", "safe_hold", "wait"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of seconds; got {v!r}")
        if not (math.isfinite(self.spin) and 0 <= self.spin < 0.01):
            raise ValueError(f"spin must be 0 to 0.01 s; got {self.spin!r}")
        if self.safe_tension is not None and not (math.isfinite(self.safe_tension) and self.safe_tension >= 0):
            raise ValueError(f"safe tension must be a finite tension >= 0 N; got {self.safe_tension!r}")
        if not 0 <= int(self.port) <= 65535:
            raise ValueError(f"port {self.port} is not in 0..65535")


@dataclass
class PlantRecord:
    """What the plant server kept of one session (times s; ``wall``: since its clock started).

    ``outcome``: ``bye`` (the controller ended it), ``safe`` (controller silent), ``diverged``,
    ``no session`` (no HELLO, or no first command, within ``wait``); per tick: ``steps``,
    ``wall``, ``lateness`` (tick start minus its schedule), ``applied`` (sequence number of
    the command applied; 0 for a safe tension), ``flags``; ``safe``: when the safe command
    engaged (``last_command``, ``previous_tick``, ``engaged`` on the same clock, and the
    command), ``events``: lines said on stderr; ``counters``: the final link counters;
    ``reasons``: the malformed and refused datagrams by reason; ``sensing``: ``pose`` or
    ``encoders``; under encoder sensing, per tick, the true ``pose`` and ``twist`` (m,) (the
    controller only gets the counts, so the truth is kept here) and ``counts`` (n,) sent;
    ``winch_mode``; in ``torque`` mode, per tick, the ``motor_angles`` (n,) rad and
    ``motor_speeds`` (n,) rad/s (positive reeling in; the states do not carry them) and
    ``torques`` (n,) N m applied from that tick on, and ``torque_saturated``: the accepted
    commands with a torque beyond its motor's ``torque_max`` (applied saturated); ``lockstep``:
    whether each tick waited for its command (``lateness`` then includes that wait; the
    schedule slips by it, so it does not make the ticks after it late), ``slipped``: by how
    much in all, s.
    """

    outcome: str = "no session"
    message: str = ""
    peer: str = ""
    control_period: float = math.nan
    plant_step: float = math.nan
    steps: list[int] = field(default_factory=list)
    wall: list[float] = field(default_factory=list)
    lateness: list[float] = field(default_factory=list)
    applied: list[int] = field(default_factory=list)
    flags: list[int] = field(default_factory=list)
    safe: dict = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    counters: dict = field(default_factory=dict)
    scheduling: list[str] = field(default_factory=list)
    refused: int = 0
    ignored_after_safe: int = 0
    reasons: dict = field(default_factory=dict)
    sensing: str = "pose"
    pose: list[list[float]] = field(default_factory=list)
    twist: list[list[float]] = field(default_factory=list)
    counts: list[list[int]] = field(default_factory=list)
    winch_mode: str = ""
    motor_angles: list[list[float]] = field(default_factory=list)
    motor_speeds: list[list[float]] = field(default_factory=list)
    torques: list[list[float]] = field(default_factory=list)
    torque_saturated: int = 0
    lockstep: bool = False
    slipped: float = 0.0

    def as_dict(self) -> dict:
        """A JSON-ready dict (per-tick lists included)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def safe_command(plant: Plant, held: Command, safe_tension: float | None) -> Command:
    """The safe command: ``held`` (hold it) or ``safe_tension`` N on every cable (in
    ``length`` mode as rest lengths ``l_i(X) - t / k_i`` at the plant's current pose; in
    ``torque`` mode as the motor torques ``(r_i / G_i) t`` that hold it statically: 0, the
    motors off, for 0 N)."""
    if safe_tension is None:
        return held
    robot = plant.robot
    tens = np.full(robot.n_cables, float(safe_tension))
    if plant.winch_mode == "force":
        return Command(tens, None, "force")
    if plant.winch_mode == "torque":
        w = np.asarray(robot.winches, dtype=float)
        return Command(tens, None, "torque", tens * w[:, 0] / w[:, 1])
    model = robot_model(robot)
    rest = cable_lengths_at(model, plant.state().pose) - tens / model.stiffness
    return Command(tens, rest, "length")


class PlantServer:
    """Serves ``plant`` to one controller session; see the module docstring.

    ``initial_pose`` (m,) and ``initial_twist`` (m,) (default: rest) are where the plant is
    placed when the session opens; ``say(line)`` reports events (default: stderr);
    ``sensing``: None (the states carry the true pose) or the encoder sensing whose counts
    (of the plant's robot) they carry instead.
    """

    def __init__(self, plant: Plant, config: PlantServerConfig, initial_pose: NDArray[np.float64],
                 initial_twist: NDArray[np.float64] | None = None,
                 say: Callable[[str], None] | None = None, sensing: EncoderSensing | None = None) -> None:
        if sensing is not None and not isinstance(sensing, EncoderSensing):
            raise TypeError(f"sensing must be an EncoderSensing or None; got {type(sensing).__name__}")
        self.plant = plant
        self.torque_mode = plant.winch_mode == "torque"
        self.sensing = sensing
        self.sensing_name = "pose" if sensing is None else "encoders"
        self.sensor: EncoderSensor | None = None
        if sensing is not None:  # a bad calibration (a cable without geometry there) says so now
            self.sensor = EncoderSensor(plant.robot, sensing, plant.step, sensing.seed, plant.winch_mode)
        self.config = config
        self.initial_pose = np.asarray(initial_pose, dtype=float)
        self.initial_twist = None if initial_twist is None else np.asarray(initial_twist, dtype=float)
        self._say = say or (lambda line: print(line, file=sys.stderr, flush=True))
        robot = plant.robot
        self.m, self.n = robot.dof, robot.n_cables
        self._model = robot_model(robot)
        lo, hi = self._model.tension_min, self._model.tension_max
        self._torque_max = np.asarray(robot.winches, dtype=float)[:, 5].tolist() \
            if plant.winch_mode == "torque" else []
        self._tension_lo = (lo - TENSION_TOLERANCE * np.maximum(1.0, np.abs(lo))).tolist()  # (lists: checked
        self._tension_hi = (hi + TENSION_TOLERANCE * np.maximum(1.0, np.abs(hi))).tolist()  # faster than arrays)
        st = config.safe_tension
        if st is not None and st != 0 and not (float(lo.max()) <= st <= float(hi.min())):
            # the safe command goes to the plant as it is: 0 (winches off) or a tension every cable may carry
            raise ValueError(f"safe tension {st:g} N: expected 0 (winches off) or a tension within every cable's "
                             f"limits, {float(lo.max()):g} to {float(hi.min()):g} N")
        self._reset_session()
        self._warm_up()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            self.sock.bind((config.host, int(config.port)))
        except OSError:
            self.sock.close()
            raise
        self.address: tuple[str, int] = self.sock.getsockname()
        self.record = PlantRecord()
        self._reset_session()

    # --- setup -------------------------------------------------------------------------
    @property
    def _lockstep_flag(self) -> int:
        return int(StateFlag.LOCKSTEP) if self.config.lockstep else 0

    def _warm_up(self) -> None:
        """Compile (or load) every kernel a tick uses before the clock can start."""
        p = self.plant
        p.reset(self.initial_pose, self.initial_twist)
        cmd = self._initial_command()
        p.advance(p.step, cmd)
        p.cable_tensions()
        st = p.state()
        self.period = p.step
        encode(self._state_message(0, 0, StateFlag.RUNNING, st, np.zeros(self.n)))
        if self.sensor is not None and self.sensor.measurement_every > 0:  # the measurement's kernel too
            self.sensor.arriving(self.sensor.latency_steps)
        p.reset(self.initial_pose, self.initial_twist)

    def _initial_command(self) -> Command:
        n = self.n
        if self.plant.winch_mode == "length":  # slack, as the plants start
            return Command(np.zeros(n), cable_lengths_at(self._model, self.initial_pose) + 1.0, "length")
        if self.plant.winch_mode == "torque":  # the motors off
            return Command(np.zeros(n), None, "torque", np.zeros(n))
        return Command(np.zeros(n), None, "force")

    def _reset_session(self) -> None:
        self.peer: tuple[str, int] | None = None
        self.period = math.nan
        self.started = False
        self.k = -1                      # the step in progress (-1: the clock has not started)
        self.seq_out = 0
        self.cmd_seq = SequenceTracker()
        self.counters = Counters()
        self.pending: list[CommandMessage] = []
        self.held: Command | None = None
        self.held_seq = 0
        self.last_command_at = math.nan
        self.echo_seq, self.echo_rtt = 0, math.nan
        self.sent_seq = np.zeros(_RING, dtype=np.int64) - 1
        self.sent_at = np.zeros(_RING)
        self.bye = False
        self.safe = False
        self.ready_bytes = b""
        self.measurement: tuple[int, NDArray[np.float64]] | None = None  # the latest arrived (taken at, pose)

    # --- datagrams ---------------------------------------------------------------------
    def _send(self, data: bytes, addr: tuple[str, int] | None = None) -> None:
        dest = addr or self.peer
        if dest is None:
            return
        try:
            self.sock.sendto(data, dest)
        except OSError:  # a full buffer or an unreachable peer: a lost datagram, as on a real link
            pass

    def _next_seq(self) -> int:
        self.seq_out += 1
        return self.seq_out

    def _refuse(self, addr: tuple[str, int], reason: RefuseReason, text: str) -> None:
        self.record.refused += 1
        self._send(encode(Refuse(self._next_seq(), clock(), int(reason), text, self.m, self.n)), addr)

    def _hello(self, msg: Hello, addr: tuple[str, int]) -> bool:
        plant = self.plant
        if (msg.m, msg.n) != (self.m, self.n):
            self._refuse(addr, RefuseReason.DIMENSIONS, f"plant has m={self.m}, n={self.n}; HELLO m={msg.m}, n={msg.n}")
            return False
        if msg.winch_mode == "torque" and msg.version is not None and msg.version < TORQUE_VERSION:
            self._refuse(addr, RefuseReason.VERSION, f"torque winches need protocol v{TORQUE_VERSION}; "
                                                     f"HELLO is v{msg.version}")
            return False
        if msg.winch_mode != plant.winch_mode:
            self._refuse(addr, RefuseReason.WINCH_MODE, f"plant winches are {plant.winch_mode}, not {msg.winch_mode}")
            return False
        if msg.sensing != self.sensing_name:
            self._refuse(addr, RefuseReason.SENSING, f"plant sends {self.sensing_name} states, not {msg.sensing}")
            return False
        period = msg.control_period
        longest = MAX_STEPS_PER_PERIOD * plant.step  # and shorter than the silence timeout
        if not (MIN_CONTROL_PERIOD <= period < self.config.timeout and period <= longest * (1 + 1e-9)):
            self._refuse(addr, RefuseReason.PERIOD_RANGE,
                         f"period {period:.3g} s is outside [{MIN_CONTROL_PERIOD:g}, "
                         f"{min(longest, self.config.timeout):.3g}) s here")
            return False
        sub = round(period / plant.step)
        if sub < 1 or abs(sub * plant.step - msg.control_period) > 1e-9 * msg.control_period:
            self._refuse(addr, RefuseReason.PERIOD,
                         f"period {msg.control_period:g} s is not a multiple of the step {plant.step:g} s")
            return False
        self.peer, self.period = addr, float(msg.control_period)
        self.seq_out = 0  # the session's own numbering (refusals to others before it do not count)
        self.cmd_seq = SequenceTracker(jump_window(self.config.timeout, self.period))
        self.record.peer, self.record.control_period, self.record.plant_step = f"{addr[0]}:{addr[1]}", self.period, \
            plant.step
        plant.reset(self.initial_pose, self.initial_twist)
        self.held = self._initial_command()
        if self.sensing is not None:  # a fresh sensor for the session's period (its noise from step 0)
            self.sensor = EncoderSensor(plant.robot, self.sensing, self.period, self.sensing.seed, plant.winch_mode)
            self.measurement = None
        self.record.sensing = self.sensing_name
        self.record.winch_mode = plant.winch_mode
        st = plant.state()
        ready = self._state_message(0, 0, StateFlag.READY | self._lockstep_flag, st, plant.cable_tensions())
        self.ready_bytes = encode(ready)
        self._remember_sent(ready.seq, clock())
        self._send(self.ready_bytes)
        self._event(f"session opened by {addr[0]}:{addr[1]} at {1.0 / self.period:g} Hz "
                    f"({sub} plant steps of {plant.step:g} s per period)")
        return True

    def _on_datagram(self, data: bytes, addr: tuple, t: float) -> bool:
        c = self.counters
        msg = c.decode_from(data, addr, self.peer, self.m, self.n)
        if msg is None:
            if self.peer is None:
                self._unknown_version_hello(data, addr)
            return False
        if self.peer is None:
            if isinstance(msg, Hello):
                return self._hello(msg, addr)
            c.foreign += 1  # not a session opener from anyone: dropped
            return False
        if isinstance(msg, Hello):  # the peer did not hear READY: say it again
            if not self.started:
                self._send(self.ready_bytes)
            return False
        if isinstance(msg, Bye):
            self.bye = True
            return True
        if not isinstance(msg, CommandMessage):
            c.count_malformed("kind")  # a plant accepts commands only
            return False
        if msg.winch_mode != self.plant.winch_mode:
            c.count_malformed("value")
            return False
        verdict = self.cmd_seq.observe(msg.seq)
        if verdict == "duplicate":
            return False
        c.received += 1
        if verdict == "refused":
            if self.cmd_seq.refused == 1:
                self._event(f"refused a command with sequence number {msg.seq}, more than "
                            f"{self.cmd_seq.max_jump} ahead of {self.cmd_seq.highest or 0} (counted; said once)")
            return False
        i = msg.state_seq % _RING
        if self.sent_seq[i] == msg.state_seq:  # round trip without the controller's hold (its own clock)
            rtt = t - self.sent_at[i] - msg.hold
            if msg.hold >= 0 and rtt >= 0:  # (a hold longer than the round trip is no measurement)
                self.echo_seq, self.echo_rtt = msg.seq, rtt
        if self.safe:
            self.record.ignored_after_safe += 1
            return False
        if verdict == "out_of_order":
            return False
        problem = self._command_problem(msg)
        if problem is not None:
            reason, text = problem
            if c.count_refused(reason):
                self._event(f"refused a command: {text} (not applied; counted; said once per reason)")
            return False
        self.last_command_at = t  # only an acceptable command is a sign of life
        if msg.torques is not None:
            self._count_saturation(msg)
        if self.started and (msg.for_step < self.k if self.config.lockstep else msg.for_step <= self.k):
            c.late += 1  # (a lockstep tick waits for the command of its own step: that one is on time)
        # a newer command for a step at or before a pending one's is chosen wherever that one would be
        self.pending = [p for p in self.pending if p.for_step < msg.for_step]
        self.pending.append(msg)
        if self.config.lockstep and self.started:
            return msg.for_step >= self.k  # the command the plant waits for
        return not self.started and msg.for_step == 0

    def _unknown_version_hello(self, data: bytes, addr: tuple[str, int]) -> None:
        """Answer a HELLO of a protocol version this plant does not speak (counted malformed
        already) with a REFUSE that names the versions it speaks, so that a newer controller
        hears why instead of waiting for its connect timeout."""
        if len(data) < HEADER_SIZE or data[:4] != MAGIC or data[6] != Kind.HELLO:
            return
        version = int.from_bytes(data[4:6], "little")
        if version not in VERSIONS:
            self._refuse(addr, RefuseReason.VERSION, f"HELLO of protocol v{version}; this plant speaks v"
                                                     + ", v".join(map(str, VERSIONS)))

    def _command_problem(self, msg: CommandMessage) -> tuple[str, str] | None:
        """Why ``msg`` (finite, in sequence) cannot be applied, as (reason, text); None if it can."""
        base = max(self.k, 0)
        if msg.for_step > base + PENDING_STEPS:
            return "step", f"for step {msg.for_step}, more than {PENDING_STEPS} steps ahead of step {base}"
        for i, (v, lo, hi) in enumerate(zip(msg.tensions.tolist(), self._tension_lo, self._tension_hi)):
            if not lo <= v <= hi:
                lo, hi = self._model.tension_min[i], self._model.tension_max[i]
                return "tension", f"tension {v:.6g} N on cable {i} is outside its limits [{lo:g}, {hi:g}] N"
        if self.plant.winch_mode == "length":
            longest = self.plant.max_cable_length
            for i, v in enumerate(msg.rest_lengths.tolist()):
                if not 0.0 < v <= longest:
                    return "rest_length", (f"rest length {v:.6g} m of cable {i} is outside (0, {longest:.4g}] m, "
                                           "what a cable here can have")
        return None

    def _count_saturation(self, msg: CommandMessage) -> None:
        """Torque mode: count an accepted command that asks a motor for more than its
        ``torque_max`` (the drive saturates it; not refused: the controller's feed-forward of
        inertia and friction may ask for more than the limit on top of a tension at it)."""
        assert msg.torques is not None
        if any(abs(v) > hi for v, hi in zip(msg.torques.tolist(), self._torque_max)):
            self.record.torque_saturated += 1

    def _remember_sent(self, seq: int, t: float) -> None:
        i = seq % _RING
        self.sent_seq[i], self.sent_at[i] = seq, t

    def _state_message(self, step: int, applied: int, flags: int, st, tensions) -> AnyState:
        """The state of ``step`` (the plant's state ``st``, the actual ``tensions``): the true pose
        and the cable lengths, or under encoder sensing the counts and the latest pose measurement."""
        time = float(step * self.period) if self.started else 0.0
        counters = self.counters.snapshot(self.cmd_seq)
        if self.sensor is None:
            return State(self._next_seq(), clock(), step, int(flags), time, applied, self.echo_seq, self.echo_rtt,
                         counters, st.pose, st.twist, cable_lengths_at(self._model, st.pose), tensions)
        sensor = self.sensor
        sensor.record(step, st.pose)
        counts = sensor.read(self.plant, st.pose, step)  # torque winches: the drums' counts (docs/sensing.md)
        arrived = sensor.arriving(step)
        if arrived is not None:
            self.measurement = (step - sensor.latency_steps, arrived)
        meas = self.measurement
        return EncoderState(self._next_seq(), clock(), step, int(flags), time, applied, self.echo_seq, self.echo_rtt,
                            counters, meas is not None, 0 if meas is None else meas[0],
                            np.full(self.m, math.nan) if meas is None else meas[1], counts, tensions)

    def _event(self, line: str) -> None:
        self.record.events.append(line)
        self._say(f"cdpr serve-plant: {line}")

    # --- the session -------------------------------------------------------------------
    def serve(self) -> PlantRecord:
        """Serve one session to its end; returns the record (also :attr:`record`)."""
        cfg = self.config
        rec = self.record
        rec.scheduling = setup_realtime(cfg.realtime, cfg.cpu, cfg.priority)
        for line in rec.scheduling:
            self._say(f"cdpr serve-plant: {line}")
        pump = DatagramPump(self.sock, self._on_datagram)
        gc.collect()
        gc.freeze()  # no collector pauses in the session: what exists now is never scanned again
        gc.disable()
        try:
            return self._session(pump)
        finally:
            gc.enable()
            gc.unfreeze()

    def _session(self, pump: DatagramPump) -> PlantRecord:
        cfg, rec = self.config, self.record
        give_up = clock() + cfg.wait
        while self.peer is None:
            if not pump.wait_until(give_up, 0.0) and self.peer is None:
                rec.outcome, rec.message = "no session", f"no HELLO within {cfg.wait:g} s"
                return self._finish()
        give_up = clock() + cfg.wait
        while not any(c.for_step == 0 for c in self.pending):
            stopped = pump.wait_until(give_up, 0.0)
            if self.bye or not (stopped or any(c.for_step == 0 for c in self.pending)):
                rec.outcome = "no session"
                rec.message = "the session ended before it started" if self.bye else \
                    f"no first command within {cfg.wait:g} s of READY"
                return self._finish()
        return self._run(pump)

    def _run(self, pump: DatagramPump) -> PlantRecord:
        cfg, rec, plant = self.config, self.record, self.plant
        T = self.period
        self.started = True
        rec.lockstep = lockstep = cfg.lockstep
        t0 = clock()
        k = 0
        safe_until = math.inf
        while True:
            scheduled = t0 + k * T
            self.k = k
            if lockstep and k > 0 and not self._await_command(pump, k):
                slipped = max(t0, clock() - k * T)  # the schedule slips by the wait for the command
                rec.slipped += slipped - t0
                t0 = slipped
            now = clock()
            pump.drain()
            if now - max(scheduled, t0 + k * T) > T:
                self.counters.overruns += 1
            if not self.safe and now - self.last_command_at > cfg.timeout:
                self._engage_safe(now, rec.wall[-1] + t0 if rec.wall else t0)
                safe_until = now + cfg.safe_hold
            if not self.safe:
                chosen = None
                keep = []
                for msg in self.pending:
                    if msg.for_step <= k:
                        chosen = msg
                    else:
                        keep.append(msg)
                self.pending = keep
                if chosen is not None:
                    rest = chosen.rest_lengths if plant.winch_mode == "length" else None
                    self.held = Command(chosen.tensions, rest, chosen.winch_mode, chosen.torques)
                    self.held_seq = chosen.seq
            ending = self.bye or now >= safe_until
            flags = StateFlag.RUNNING | self._lockstep_flag | (StateFlag.SAFE if self.safe else 0) | \
                (StateFlag.ENDED if ending else 0)
            st = plant.state()
            out = self._state_message(k, self.held_seq, flags, st, plant.cable_tensions())
            self._remember_sent(out.seq, clock())
            self._send(encode(out))
            if isinstance(out, EncoderState):  # the truth stays here: the controller gets the counts only
                rec.pose.append(st.pose.tolist())
                rec.twist.append(st.twist.tolist())
                rec.counts.append(out.counts.tolist())
            if self.torque_mode:  # nor do the motors' angles and speeds: a drive reports its encoder
                angles, speeds = plant.winch_state  # type: ignore[attr-defined]
                rec.motor_angles.append(angles.tolist())
                rec.motor_speeds.append(speeds.tolist())
                assert self.held is not None and self.held.torques is not None
                rec.torques.append(self.held.torques.tolist())
            rec.steps.append(k)
            rec.wall.append(now - t0)
            rec.lateness.append(now - scheduled)
            rec.applied.append(self.held_seq)
            rec.flags.append(int(flags))
            if ending:
                if self.bye:
                    rec.outcome, rec.message = "bye", f"the controller ended the session after step {k}"
                else:
                    rec.outcome = "safe"
                    rec.message = (f"ended {cfg.safe_hold:g} s after the safe command engaged "
                                   "(the controller went silent)")
                return self._finish()
            assert self.held is not None
            try:
                plant.advance(T, self.held)
            except PlantDiverged as exc:  # the state of step k again (finite), now with DIVERGED and ENDED
                last = dataclasses.replace(out, seq=self._next_seq(), stamp=clock(),
                                           status=int(StateFlag.RUNNING | StateFlag.DIVERGED | StateFlag.ENDED))
                self._send(encode(last))
                rec.outcome, rec.message = "diverged", str(exc)
                self._event(f"the plant diverged: {exc}")
                return self._finish()
            k += 1
            pump.wait_until(t0 + k * T, cfg.spin, stop_early=False)

    def _await_command(self, pump: DatagramPump, k: int) -> bool:
        """Lockstep: serve the socket until the command for step ``k`` (or a later one) has
        come, or a BYE, or the controller has been silent for the timeout (the tick then
        engages the safe command); True if there was nothing to wait for."""
        def ready() -> bool:
            return self.safe or self.bye or any(p.for_step >= k for p in self.pending)

        if ready():
            return True
        while not ready():
            deadline = self.last_command_at + self.config.timeout
            if clock() >= deadline:
                break
            pump.wait_until(deadline, 0.0)
        return False

    def _engage_safe(self, now: float, previous_tick: float) -> None:
        cfg, plant = self.config, self.plant
        assert self.held is not None
        before = self.held
        self.held = safe_command(plant, before, cfg.safe_tension)
        if cfg.safe_tension is not None:
            self.held_seq = 0
        self.safe = True
        self.pending = []
        held_what = {"length": "rest lengths", "torque": "motor torques"}.get(plant.winch_mode, "tensions")
        what = f"holding the last {held_what}" if cfg.safe_tension is None else \
            f"{cfg.safe_tension:g} N on every cable" + (" (the motor torques that hold it)" if self.torque_mode else "")
        silent = now - self.last_command_at
        self.record.safe = {
            "timeout": cfg.timeout, "last_command": self.last_command_at, "previous_tick": previous_tick,
            "engaged": now, "step": self.k, "time": self.k * self.period, "silent_for": silent, "what": what,
            "command_before": _command_dict(before), "command": _command_dict(self.held)}
        self._event(f"no command for {silent * 1e3:.1f} ms (timeout {cfg.timeout * 1e3:g} ms) at plant time "
                    f"{self.k * self.period:.4f} s: safe command applied ({what})")

    def _finish(self) -> PlantRecord:
        rec = self.record
        rec.counters = self.counters.snapshot(self.cmd_seq).as_dict()
        rec.reasons = self.counters.reasons(self.cmd_seq)
        if rec.outcome == "bye" or rec.outcome == "safe":
            self._event(rec.message)
        elif rec.outcome == "no session":
            self._event(rec.message)
        if self.peer is not None and rec.outcome != "bye":
            self._send(encode(Bye(self._next_seq(), clock(), 1, self.m, self.n)))
        return rec

    def close(self) -> None:
        self.sock.close()


def _command_dict(cmd: Command) -> dict:
    return {"mode": cmd.mode, "tensions": [float(v) for v in cmd.tensions],
            "rest_lengths": None if cmd.rest_lengths is None else [float(v) for v in cmd.rest_lengths],
            "torques": None if cmd.torques is None else [float(v) for v in cmd.torques]}
