"""The controller client: the feedback-linearisation controller at a fixed wall-clock rate,
commanding a plant server over UDP (protocol in ``docs/protocol.md``).

Handshake.  HELLO (repeated every 50 ms until the plant answers, within
``connect_timeout``); on READY (the plant's state at step 0) the command for step 0 is
computed from it and sent (repeated until the plant's clock runs).  A REFUSE ends the run
with the plant's reason.

Cycle ``j`` (scheduled at ``d_j = c0 + j T`` on the monotonic clock, where the plant's
state for step ``j`` is due): the client sleeps in ``select()`` until ``spin`` s before
``d_j`` and then polls the socket, until a state newer than the last one answered has
arrived or ``late_limit`` periods have passed (an empty slot: no command).  It computes the command for step
``s + 1`` from the newest state ``s`` (reference at ``(s + 1) T``: the command is applied
from the plant's next tick, one period after the state was measured — the one-period
delay of the in-process runner's ``delay_steps=1``) and sends it.  ``c0`` is locked to
the arrivals of the states (a first-order tracking loop, gain 0.02, at most 10 us per
cycle), so the client neither drifts from a plant on
another machine's clock nor spins longer than it must.

Every cycle is timed (:class:`~.timing.TimingRecord`): period error (interval between
cycle starts minus ``T``), compute time (state taken up to command sent), round trip
(measured by the plant: from its sending the state to its receiving the command, less
the time the controller held the state, so that only the two trips through the network
stacks count) and deadline misses (no command, or a command that left after the next
cycle's scheduled start).

Faults.  A state that never arrives leaves its cycle without a command (the plant holds
the last one); duplicates are counted and dropped, older sequence numbers counted, logged
and not answered; a state that arrives more than ``late_limit`` periods after it was due
is counted ``late`` and still answered if it is the newest.  No state for
``timeout`` s stops the run with its log (``completed=False`` and a message), as does a
plant that reports DIVERGED, SAFE or ENDED.  A malformed datagram is counted and dropped.

Sensing.  With ``sensing`` (an :class:`~cdpr.sensing.EncoderSensing`) the client asks for
encoder states (a version-3 HELLO) and steps the controller from the estimate of an
:class:`~cdpr.control.estimation.EncoderEstimator` on its own robot: every state is
estimated once, in step order, from its counts (a READY's and the running state of step 0
are one estimate); a gap of lost states is bridged as periods without counts (the
twist is the difference over them).  A pose measurement is fused at the step it arrives
(``measurement_step + latency == step``, once); one whose state was lost is missed
(counted).  The log's pose and twist are then the estimate — the controller does not know
the truth across processes; the plant server keeps it in its record — and its metadata say
so (``realtime.pose``) with the estimator's record (``estimation``).

Torque winches.  A controller in ``torque`` mode (docs/winches.md) asks for a torque session
(a version-4 HELLO) and sends the motor torques its step computes (the version-4 COMMAND: the
tensions it wants and the torques, ``(r/G) t`` plus the drives' inertia and friction
feed-forward), as the in-process runner hands them to the plant.  It steps from the state of
its sensing, as in the other modes: the motors' angles and speeds are not in the states (the
controller does not use them; the plant's record keeps them).  A plant that speaks only
versions 2 and 3 drops a version-4 HELLO unanswered (as malformed): the connect timeout's
message then says that a torque session needs a plant that speaks version 4.

Trust nothing that arrives (``docs/protocol.md``).  A state with a non-finite number is
malformed (:func:`~.protocol.decode`).  A state is refused (counted ``refused``, by reason
in the log's metadata, and dropped, its flags too) when its sequence number jumps more than
:func:`~.link.jump_window` ahead, when its step is one the plant cannot have reached
(``step T > (1 + CLOCK_RATE_TOLERANCE) (t - c) + T``, ``t`` its arrival and ``c`` when the
command for step 0 was first sent: the plant's clock starts when that command arrives), or
when its time is not ``step T`` (to half a period); under encoder sensing also when a count
gives a cable length outside ``(0, L]`` (``counts``; ``L`` the longest cable physically
possible, as the plant's ``max_cable_length``) or a new pose measurement cannot be one
(``measurement``: taken after the state's step, or whose taking and arrival are not the
sensing's latency apart, or a position outside the region a run may reach).  A controller step that fails on a
state (a ``ValueError`` or arithmetic error) stops the run with its log (``completed=False``).
"""

from __future__ import annotations

import copy
import gc
import math
import socket
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..control.controller import FeedbackLinearizationController, pose_error
from ..control.estimation import EncoderEstimator
from ..messages import MeasuredState
from ..sensing import EncoderSensing
from ..sim.result import SimulationResult
from ..sim.runner import distinct_plant_robot, step_ranges
from .link import Counters, SequenceTracker, is_loopback, jump_window
from .protocol import (
    ENCODER_VERSION,
    POSE_VERSION,
    TORQUE_VERSION,
    AnyState,
    Bye,
    ByeReason,
    CommandMessage,
    EncoderState,
    Hello,
    LinkCounters,
    Refuse,
    State,
    StateFlag,
    encode,
)
from .timing import DatagramPump, TimingRecord, clock, setup_realtime

__all__ = ["ControllerConfig", "ControllerClient", "PlantRefused", "PlantUnreachable", "RealtimeRun",
           "CLOCK_RATE_TOLERANCE"]

#: how much faster than this machine's clock the plant's may run, relative (crystal clocks
#: differ by well under 1e-4); a state for a step further ahead than that allows is refused
CLOCK_RATE_TOLERANCE = 1e-3


class PlantRefused(ValueError):
    """The plant refused the session; the message gives its reason."""


class PlantUnreachable(OSError):
    """No answer from the plant within the connect timeout."""


@dataclass
class ControllerConfig:
    """Settings of a controller client (times in s).

    ``control_period``; ``duration`` of the run; ``timeout``: plant silence before the run
    stops; ``connect_timeout``: for the handshake; ``spin``: the spinning part of each
    wait; ``late_limit``: how long past its schedule a cycle waits for its state, in
    periods; ``realtime``, ``cpu``, ``priority``: see :func:`~.timing.setup_realtime`.
    """

    control_period: float
    duration: float
    timeout: float = 0.1
    connect_timeout: float = 10.0
    spin: float = 150e-6
    late_limit: float = 0.5
    realtime: bool = True
    cpu: int | None = None
    priority: int = 20

    def __post_init__(self) -> None:
        for name in ("control_period", "duration", "timeout", "connect_timeout"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of seconds; got {v!r}")
        if not (math.isfinite(self.spin) and 0 <= self.spin < self.control_period):
            raise ValueError(f"spin must be 0 s or more and less than the control period; got {self.spin!r}")
        if not 0 < self.late_limit < 1:
            raise ValueError(f"late_limit must be between 0 and 1 period; got {self.late_limit!r}")

    @property
    def steps(self) -> int:
        """The plant steps the run logs, 0 to ``steps - 1`` (the in-process runner's count)."""
        return max(1, int(round(self.duration / self.control_period)))


@dataclass
class RealtimeRun:
    """The outcome of a run: the log (a :class:`SimulationResult`, the realtime summary in
    ``metadata["realtime"]``), the timing record, and the link counters of both ends."""

    result: SimulationResult
    timing: TimingRecord
    counters: dict[str, int]
    plant_counters: dict[str, int]
    scheduling: list[str] = field(default_factory=list)


def longest_cable(robot: Any) -> float:
    """The longest cable physically possible for ``robot``, m: ten times its frame's span plus
    its platform's size (the plants' ``max_cable_length``); a longer one means the platform
    has escaped."""
    a = np.asarray(robot.anchors, dtype=float)
    span = float(np.max(np.linalg.norm(a[:, None] - a[None], axis=-1))) if len(a) > 1 else 1.0
    return 10.0 * (span + float(np.max(np.linalg.norm(robot.attachments, axis=1), initial=0.0)) + 1.0)


def reachable_box(robot: Any) -> tuple[np.ndarray, np.ndarray]:
    """The positions a platform can be at in a run: the anchors' bounding box grown by its size
    on every side (where the runner judges that the platform left the workspace)."""
    d = 2 if robot.motion.name in ("2T", "1R2T") else 3
    a = np.asarray(robot.anchors, dtype=float)[:, :d]
    lo, hi = a.min(axis=0), a.max(axis=0)
    size = np.maximum(hi - lo, 1e-3)
    return lo - size, hi + size


@dataclass
class _Estimate:
    pose: np.ndarray
    twist: np.ndarray
    code: int


@dataclass
class _Sent:
    tensions: np.ndarray
    lam_min: float
    lam_max: float
    status: int
    message: str | None
    cycle: int



class ControllerClient:
    """Runs ``controller`` against the plant server at ``address`` (IPv4, port).

    ``plant_robot``: the robot the plant server runs when it is not the controller's (a
    case's ``plant.robot``); the log records it as
    :attr:`~cdpr.sim.SimulationResult.plant_robot` (``ValueError`` when it does not have the
    controller's motion pattern and cables; the same robot is recorded as none).
    ``sensing``: None (the states carry the true pose) or the encoder sensing of the case: the
    states carry counts and the controller steps from its own estimate (see the module docstring)."""

    def __init__(self, controller: FeedbackLinearizationController, address: tuple[str, int],
                 config: ControllerConfig, *, metadata: dict[str, Any] | None = None,
                 say: Callable[[str], None] | None = None, plant_robot: Any = None,
                 sensing: EncoderSensing | None = None) -> None:
        if sensing is not None and not isinstance(sensing, EncoderSensing):
            raise TypeError(f"sensing must be an EncoderSensing or None; got {type(sensing).__name__}")
        self.ctl = controller
        self.sensing = sensing
        self.sensing_name = "pose" if sensing is None else "encoders"
        robot0 = controller.robot
        if sensing is not None:
            est = EncoderEstimator.for_controller(controller, sensing, config.control_period)
            home = est.params.home_lengths
            longest = longest_cable(robot0)
            res = self._resolution = float(sensing.length_resolution)
            self._home = home.tolist()
            # the counts whose lengths are in (0, longest]: count > -home / res, count <= (longest - home) / res
            self._count_lo = [math.floor(-h / res) + 1 for h in home.tolist()]
            self._count_hi = [math.floor((longest - h) / res) for h in home.tolist()]
            self._longest = longest
            self._box = reachable_box(robot0)
        #: the plant server's robot when it is not the controller's (a case's ``plant.robot``),
        #: recorded in the log as :attr:`SimulationResult.plant_robot`; None: the controller's
        self.plant_robot = None if plant_robot is None else distinct_plant_robot(controller.robot, plant_robot)
        self.address = address
        self.config = config
        self.metadata = dict(metadata or {})
        self._say = say or (lambda line: None)
        robot = controller.robot
        self.m, self.n = robot.dof, robot.n_cables
        self._warm_up()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            self.sock.bind((self._local_address(address[0]), 0))
        except OSError:
            self.sock.close()
            raise
        self._reset_session()

    def _reset_session(self) -> None:
        self.estimator = None if self.sensing is None else \
            EncoderEstimator.for_controller(self.ctl, self.sensing, self.config.control_period)
        self.estimates: dict[int, _Estimate] = {}
        self.to_estimate: dict[int, EncoderState] = {}
        self.estimated_step = -1
        self.applied_measurement = -1     # the step the last fused pose measurement was taken at
        self.measurements_fused = 0
        self.measurements_missed = 0
        self.periods_without_counts = 0
        self.seq_out = 0
        self.counters = Counters()
        self.state_seq = SequenceTracker(jump_window(self.config.timeout, self.config.control_period))
        self.plant_counters = LinkCounters()
        self.timing = TimingRecord(self.config.control_period)
        self.sent: dict[int, _Sent] = {}
        self.rows: dict[int, AnyState] = {}
        self.newest: tuple[AnyState, float] | None = None
        self.ready: tuple[AnyState, float] | None = None
        self.lockstep = False            # the plant steps on each command (its READY says so)
        self.refused: Refuse | None = None
        self.plant_bye = False
        self.stop_flags = 0
        self.answered = -1               # the newest plant step answered with a command
        self.cmd0_sent_at: float | None = None  # when the command for step 0 first left (the plant starts after)
        self.c0: float | None = None     # the schedule: state of step s due at c0 + s T

    @staticmethod
    def _local_address(host: str) -> str:
        """The local address that reaches ``host`` (loopback stays on loopback), so the
        client's socket listens on one interface only."""
        if is_loopback(host):
            return "127.0.0.1"
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            probe.connect((host, 9))
            return str(probe.getsockname()[0])
        finally:
            probe.close()

    def _warm_up(self) -> None:
        """Compile (or load) the controller's kernels on a copy before any clock runs."""
        c = copy.deepcopy(self.ctl)
        x, v, _ = c.trajectory.evaluate(0.0)
        c.step(0.0, MeasuredState(x, np.zeros_like(v)))
        if self.sensing is not None:
            est = EncoderEstimator.for_controller(c, self.sensing, self.config.control_period)
            est.estimate(np.zeros(self.n, dtype=np.int64), x if self.sensing.pose_measurement else None)
            est.estimate(np.zeros(self.n, dtype=np.int64), None, periods=2)
        torque = c.winch_mode == "torque"
        encode(CommandMessage(1, 0.0, 0, 0, 0.0, c.winch_mode, 0, np.zeros(self.n), np.full(self.n, math.nan),
                              np.zeros(self.n) if torque else None))

    # --- datagrams -----------------------------------------------------------------------
    def _send(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, self.address)
        except OSError:
            pass

    def _next_seq(self) -> int:
        self.seq_out += 1
        return self.seq_out

    def _on_datagram(self, data: bytes, addr: tuple, t: float) -> bool:
        c = self.counters
        msg = c.decode_from(data, addr, self.address, self.m, self.n, self.sensing_name)
        if msg is None:
            return False
        if isinstance(msg, Refuse):
            if self.ready is not None:  # the session is open: a stray refusal says nothing
                c.count_malformed("kind")
                return False
            self.refused = msg
            return True
        if isinstance(msg, Bye):
            self.plant_bye = True
            return True
        if not isinstance(msg, (State, EncoderState)):
            c.count_malformed("kind")
            return False
        if msg.has(StateFlag.READY) and not msg.has(StateFlag.RUNNING):
            if self.ready is not None:  # a repeated READY: already answered
                return False
            if isinstance(msg, EncoderState):
                problem = self._sensing_problem(msg) if msg.step == 0 else \
                    ("step", f"a READY state for step {msg.step}; expected step 0")
                if problem is not None:
                    if c.count_refused(problem[0]):
                        self._say(f"refused a state: {problem[1]} (dropped; counted; said once per reason)")
                    return False
                self.to_estimate[0] = msg
            self.ready = (msg, t)
            self.lockstep = msg.has(StateFlag.LOCKSTEP)
            return True
        verdict = self.state_seq.observe(msg.seq)
        if verdict == "duplicate":
            return False
        c.received += 1
        if verdict == "refused":
            return False
        problem = self._state_problem(msg, t)
        if problem is not None:
            reason, text = problem
            if c.count_refused(reason):
                self._say(f"refused a state: {text} (dropped; counted; said once per reason)")
            return False
        self.plant_counters = msg.counters
        sent = self.sent.get(msg.echo_seq)
        if sent is not None and sent.cycle >= 0 and self.cmd0_sent_at is not None \
                and 0.0 <= msg.echo_rtt <= t - self.cmd0_sent_at:  # (NaN: none; never longer than the session)
            self.timing.set_rtt(sent.cycle, msg.echo_rtt)
        if msg.has(StateFlag.DIVERGED) or msg.has(StateFlag.ENDED) or msg.has(StateFlag.SAFE):
            self.stop_flags = msg.status
        if msg.step not in self.rows:
            self.rows[msg.step] = msg
        if isinstance(msg, EncoderState) and msg.step > self.estimated_step:
            self.to_estimate.setdefault(msg.step, msg)
        if verdict == "out_of_order":
            return False
        if self.c0 is not None and t > self.c0 + (msg.step + self.config.late_limit) * self.config.control_period:
            c.late += 1
        if self.newest is None or msg.step > self.newest[0].step:
            self.newest = (msg, t)
        return self.newest[0].step > self.answered or self.stop_flags != 0

    def _state_problem(self, msg: AnyState, t: float) -> tuple[str, str] | None:
        """Why a running state ``msg`` (finite, in sequence) that arrived at ``t`` cannot be
        the plant's, as (reason, text); None if it can."""
        T = self.config.control_period
        if self.cmd0_sent_at is None:
            return "step", f"a running state (step {msg.step}) before the plant's clock could start"
        reachable = (1.0 + CLOCK_RATE_TOLERANCE) * (t - self.cmd0_sent_at) / T + 1.0
        if msg.step > reachable:
            return "step", (f"step {msg.step}, which the plant cannot have reached {t - self.cmd0_sent_at:.4g} s "
                            f"after its clock could start (at most step {math.floor(reachable)})")
        if not abs(msg.time - msg.step * T) <= 0.5 * T:
            return "time", f"time {msg.time!r} s at step {msg.step}; expected {msg.step * T:.6g} s (step x period)"
        if isinstance(msg, EncoderState):
            return self._sensing_problem(msg)
        return None

    def _sensing_problem(self, msg: EncoderState) -> tuple[str, str] | None:
        """Why the counts or the pose measurement of ``msg`` cannot be the plant's (reason, text); None if
        they can.  A measurement already fused (or older) is not looked at: it is not used again."""
        for i, (v, lo, hi) in enumerate(zip(msg.counts.tolist(), self._count_lo, self._count_hi)):
            if not lo <= v <= hi:
                length = self._home[i] + v * self._resolution
                return "counts", (f"count {v} of cable {i}: a cable length of {length:.6g} m, outside (0, "
                                  f"{self._longest:.4g}] m, what a cable here can have")
        if msg.measured and msg.measurement_step > self.applied_measurement:
            assert self.estimator is not None
            lat = self.estimator.latency_steps
            if msg.measurement_step > msg.step or msg.step - msg.measurement_step < lat:
                return "measurement", (f"a pose measurement taken at step {msg.measurement_step} in the state of "
                                       f"step {msg.step}, with a latency of {lat} steps: it cannot have arrived")
            lo, hi = self._box
            p = msg.measurement[:len(lo)]
            if not (np.all(p >= lo) and np.all(p <= hi)):
                return "measurement", (f"a pose measurement at {p.tolist()} m, outside the region a platform of "
                                       f"this robot can reach")
        return None

    def _estimate_through(self, step: int) -> None:
        """Estimate every state not yet estimated up to ``step``, in step order (once each)."""
        est = self.estimator
        if est is None:
            return
        for s in sorted(k for k in self.to_estimate if k <= step):
            msg = self.to_estimate.pop(s)
            if s <= self.estimated_step:
                continue
            periods = s - self.estimated_step if self.estimated_step >= 0 else 1
            self.periods_without_counts += periods - 1
            z = None
            if msg.measured and msg.measurement_step > self.applied_measurement:
                if msg.measurement_step + est.latency_steps == s:
                    z = msg.measurement
                    self.applied_measurement = msg.measurement_step
                    self.measurements_fused += 1
                else:  # it arrived in a state that was lost: its period has passed
                    self.applied_measurement = msg.measurement_step
                    self.measurements_missed += 1
            state = est.estimate(msg.counts, z, periods=periods, tensions=self._tensions_before(s))
            self.estimates[s] = _Estimate(state.pose, state.twist, est.codes[-1])
            self.estimated_step = s

    def _tensions_before(self, step: int) -> np.ndarray | None:
        """The commanded tensions the plant applied over the period before its state of ``step``
        (what stretched the cables to it, as the in-process runner hands them to the estimator):
        those of the command its state of ``step - 1`` says it applied; without that state, the
        controller's last command (None before the first)."""
        before = self.rows.get(step - 1)
        if before is not None:
            sent = self.sent.get(before.applied_seq)
            if sent is not None:
                return sent.tensions
        return self.ctl.previous_tensions

    def _measured(self, state: AnyState) -> MeasuredState:
        """What the controller steps from at ``state``: its pose and twist, or the estimate."""
        if isinstance(state, State):
            return MeasuredState(state.pose, state.twist)
        self._estimate_through(state.step)
        e = self.estimates.get(state.step)
        if e is None:
            raise ValueError(f"the state of step {state.step} came after a later one had been estimated")
        return MeasuredState(e.pose, e.twist)

    # --- the run -------------------------------------------------------------------------
    def run(self) -> RealtimeRun:
        """Open the session, run for the configured duration (or until a fault stops it),
        end it; returns the log and timing (the socket is closed)."""
        cfg = self.config
        self._reset_session()
        scheduling = setup_realtime(cfg.realtime, cfg.cpu, cfg.priority)
        for line in scheduling:
            self._say(line)
        pump = DatagramPump(self.sock, self._on_datagram)
        gc.collect()
        gc.freeze()  # no collector pauses in the loop: what exists now is never scanned again
        gc.disable()
        try:
            self._handshake(pump)
            completed, message = self._loop(pump)
        finally:
            if self.ready is not None:
                bye = encode(Bye(self._next_seq(), clock(), int(ByeReason.DONE), self.m, self.n))
                for _ in range(3):
                    self._send(bye)
            gc.enable()
            gc.unfreeze()
            self.sock.close()
        result = self._result(completed, message, scheduling)
        return RealtimeRun(result, self.timing, self.counters.snapshot(self.state_seq).as_dict(),
                           self.plant_counters.as_dict(), scheduling)

    def _handshake(self, pump: DatagramPump) -> None:
        cfg = self.config
        give_up = clock() + cfg.connect_timeout
        hello = encode(Hello(self._next_seq(), clock(), self.m, self.n, cfg.control_period, self.ctl.winch_mode,
                             self.sensing_name))
        where = f"udp://{self.address[0]}:{self.address[1]}"
        while self.ready is None:
            self._send(hello)
            pump.wait_until(min(give_up, clock() + 0.05), 0.0)
            if self.refused is not None:
                raise PlantRefused(f"the plant at {where} refused the session: {self.refused.text}")
            if self.ready is None and clock() >= give_up:
                why = "" if self.ctl.winch_mode != "torque" else (
                    f" (a torque-winch session opens with a protocol version-{TORQUE_VERSION} HELLO: a plant that "
                    f"speaks only versions {POSE_VERSION} and {ENCODER_VERSION} drops it unanswered)")
                raise PlantUnreachable(f"no answer from a plant at {where} within {cfg.connect_timeout:g} s{why}")
        ready, t_ready = self.ready
        cmd0 = self._command(ready, 0, t_ready, cycle=-1)
        self.cmd0_sent_at = clock()
        while self.newest is None:
            self._send(cmd0)
            pump.wait_until(min(give_up, clock() + 0.05), 0.0)
            if self.newest is None and (clock() >= give_up or self.plant_bye):
                raise PlantUnreachable(f"the plant at {where} answered HELLO but did not start its clock "
                                       f"within {cfg.connect_timeout:g} s")
        self._say(f"running: session with the plant at {where}")

    def _command(self, state: AnyState, for_step: int, arrived: float, cycle: int) -> bytes:
        """Compute and encode the command for plant step ``for_step`` from ``state``."""
        ctl = self.ctl
        before = len(ctl.log.status)
        cmd = ctl.step(for_step * self.config.control_period, self._measured(state))
        log = ctl.log
        seq = self._next_seq()
        self.sent[seq] = _Sent(cmd.tensions, log.lam_min[before], log.lam_max[before], log.status[before],
                               log.messages.get(before), cycle)
        rest = cmd.rest_lengths if cmd.rest_lengths is not None else np.full(self.n, math.nan)
        now = clock()
        return encode(CommandMessage(seq, now, for_step, state.seq, now - arrived, cmd.mode,
                                     int(log.status[before]), cmd.tensions, rest, cmd.torques))

    def _loop(self, pump: DatagramPump) -> tuple[bool, str]:
        cfg = self.config
        T = cfg.control_period
        steps = cfg.steps
        assert self.newest is not None
        first, arrived = self.newest
        self.c0 = c0 = arrived - first.step * T
        j = first.step
        where = f"udp://{self.address[0]}:{self.address[1]}"
        while True:
            d = c0 + j * T
            if self.newest[0].step <= self.answered:
                if self.lockstep:  # the plant waits for this command: no slots, the schedule is its states'
                    pump.wait_until(self.newest[1] + cfg.timeout + 1e-3, cfg.spin)
                else:
                    pump.wait_until(d + cfg.late_limit * T, cfg.spin + cfg.late_limit * T)
            start = clock()
            if self.stop_flags:
                return False, self._plant_stopped_message()
            if self.plant_bye:
                return False, f"the plant at {where} ended the session (BYE) after plant step {self.answered}"
            state, arrived = self.newest
            if state.step <= self.answered:  # nothing new in this slot: no command (the plant holds the last)
                if not self.lockstep:
                    self.timing.add(-1, d, math.nan, math.nan, True)
                if start - arrived > cfg.timeout:
                    return False, (f"no state from the plant at {where} for {(start - arrived) * 1e3:.0f} ms "
                                   f"(timeout {cfg.timeout * 1e3:g} ms) after plant time {state.time:.4f} s: "
                                   "the controller stopped; the log up to then is kept")
                j += 1  # (the run is complete only once a state of its last step or later came: a
                continue  # plant that ticks on sends one; one that stopped ends the run on the timeout)
            s = state.step
            err = arrived - (c0 + s * T)  # track the plant's clock, at most 10 us per cycle: a late
            c0 += max(-10e-6, min(10e-6, 0.02 * err)) if not self.lockstep else err  # state moves it little,
            # a lasting offset is followed (a lockstep plant's clock slips whenever it waits: followed at once)
            self.c0 = c0
            d = c0 + s * T
            self.answered = s
            if s >= steps - 1:  # the last step of the run has been measured
                self.timing.add(s, d, start, math.nan, False)
                return True, "completed"
            try:
                data = self._command(state, s + 1, arrived, len(self.timing.step))
            except (ValueError, ArithmeticError) as exc:  # the log up to then is kept
                self.timing.add(s, d, start, math.nan, True)
                return False, (f"the controller failed on the state of plant step {s} from {where}: {exc}; "
                               "the controller stopped; the log up to then is kept")
            self._send(data)
            sent = clock()
            self.timing.add(s, d, start, sent, sent > d + T)
            j = s + 1

    def _plant_stopped_message(self) -> str:
        f = self.stop_flags
        where = f"udp://{self.address[0]}:{self.address[1]}"
        if f & StateFlag.DIVERGED:
            return f"the plant at {where} diverged and ended the session; the log up to then is kept"
        if f & StateFlag.SAFE:
            return (f"the plant at {where} applied its safe command (it heard no command for its timeout); "
                    "the controller stopped; the log up to then is kept")
        return f"the plant at {where} ended the session"

    # --- the log -------------------------------------------------------------------------
    def _result(self, completed: bool, message: str, scheduling: list[str]) -> SimulationResult:
        robot = self.ctl.robot
        m, n = self.m, self.n
        last = self.config.steps - 1  # states of later steps (a plant that ticked on) are not the run's
        if self.estimator is not None:  # the states not answered (the last, say) are estimated too
            self._estimate_through(min(last, max(self.to_estimate, default=-1)))
            order = sorted(s for s in self.rows if s <= last and s in self.estimates)
        else:
            order = sorted(s for s in self.rows if s <= last)
        k = len(order)
        states = [self.rows[s] for s in order]
        time = np.array([s.time for s in states], dtype=float)
        if self.estimator is not None:
            pose = np.array([self.estimates[s].pose for s in order]).reshape(k, m)
            twist = np.array([self.estimates[s].twist for s in order]).reshape(k, m)
        else:
            pose = np.array([s.pose for s in states]).reshape(k, m)  # type: ignore[union-attr]
            twist = np.array([s.twist for s in states]).reshape(k, m)  # type: ignore[union-attr]
        actual = np.array([s.tensions for s in states]).reshape(k, n)
        reference = np.array([self.ctl.trajectory.evaluate(float(t))[0] for t in time]).reshape(k, m)
        error = np.array([pose_error(robot.motion.name, reference[i], pose[i]) for i in range(k)]).reshape(k, m)
        commanded = np.full((k, n), math.nan)
        lam_min, lam_max = np.full(k, math.nan), np.full(k, math.nan)
        status = np.full(k, -1, dtype=np.int64)
        messages: dict[int, str] = {}
        for i, s in enumerate(states):
            sent = self.sent.get(s.applied_seq)
            if sent is None:
                messages[i] = "the plant applied a command this controller did not send (its safe command)"
                continue
            commanded[i], lam_min[i], lam_max[i], status[i] = sent.tensions, sent.lam_min, sent.lam_max, sent.status
            if sent.message is not None:
                messages[i] = sent.message
        summary = self.timing.summary()
        meta = dict(self.metadata)
        meta["realtime"] = {
            "plant": f"udp://{self.address[0]}:{self.address[1]}", "control_period": self.config.control_period,
            "spin_s": self.config.spin, "late_limit_periods": self.config.late_limit, "timeout_s": self.config.timeout,
            "scheduling": scheduling, "timing": summary, "controller_counters": self.counters.snapshot(
                self.state_seq).as_dict(), "plant_counters": self.plant_counters.as_dict(),
            "controller_reasons": self.counters.reasons(self.state_seq), "one_period_delay": True,
            "sensing": self.sensing_name, "lockstep": self.lockstep,
            "pose": "the plant's (true) pose" if self.estimator is None else (
                "the controller's estimate from the encoder counts: the controller does not know the true pose "
                "across processes (the plant server's record keeps it per tick: plant.json 'pose', 'twist')")}
        if self.estimator is not None:
            assert self.sensing is not None
            meta["sensing"] = self.sensing.as_dict()
            meta["estimation"] = self._estimation_record(order, messages)
        return SimulationResult(
            motion=robot.motion.name, cable_names=list(robot.cable_names), time=time, pose=pose, reference=reference,
            error=error, twist=twist, commanded=commanded, actual=actual, slack=actual <= 0.0, lam_min=lam_min,
            lam_max=lam_max, status=status, messages=messages, completed=completed, message=message, metadata=meta,
            robot=robot,  # the controller's robot: saved beside the log, so it is viewed and animated anywhere
            plant_robot=self.plant_robot)

    def _estimation_record(self, order: list[int], messages: dict[int, str]) -> dict[str, Any]:
        """The estimator's record for the log's rows ``order`` (plant steps), with a message at each
        row whose forward kinematics failed (where the row has none of its own)."""
        est = self.estimator
        assert est is not None
        codes = [self.estimates[s].code for s in order]
        failed = [i for i, c in enumerate(codes) if c != 0]
        for i in failed:
            messages.setdefault(i, f"forward kinematics from the encoder counts failed (status {codes[i]}): the "
                                   "controller stepped from its last estimate moved on by the estimated twist")
        done = len(est.codes)
        return {"steps": len(order), "estimated_states": done, "fk_failures": len(failed),
                "fk_failed_steps": step_ranges(failed, len(order)),
                "fk_iterations_per_step": float(est.iterations / max(1, done)),
                "periods_without_counts": int(self.periods_without_counts),
                "measurements_fused": int(self.measurements_fused),
                "measurements_missed": int(self.measurements_missed),
                "truth": "not known to the controller (two processes): no estimation error here"}
