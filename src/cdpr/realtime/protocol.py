"""The datagram protocol between a controller and a plant: the only module that encodes
and decodes it (layouts in ``docs/protocol.md``).

Every datagram is one little-endian record: a 24-byte header (magic ``b"CDPR"``,
version, kind, the sender's number of coordinates ``m`` and cables ``n``, total length,
sequence number, the sender's monotonic time stamp in s) and a payload fixed by the kind
and by ``m`` and ``n``.  The layouts are NumPy structured dtypes (no padding, explicit
``<`` byte order), so the offsets in the document are the dtypes' own
(``tests/test_realtime_protocol.py`` checks both against each other and against byte
strings written by hand from the tables); the packing and unpacking use ``struct``
layouts derived from those dtypes (a few microseconds a datagram).

Kinds: ``HELLO`` (controller -> plant: open a session), ``STATE`` (plant -> controller:
one per control period, and ``READY`` before the clock starts), ``COMMAND`` (controller ->
plant), ``BYE`` (either way: the session ends), ``REFUSE`` (plant -> controller: a
``HELLO`` that cannot be served, with the reason as text).

Versions.  A datagram's version is the protocol revision that defined its layout: 2 for
every layout of a session with ``pose`` sensing (the plant's true pose in :class:`State`,
byte for byte what version 2 always was), 3 for the two layouts of ``encoders`` sensing: a
HELLO that asks for it (:class:`Hello` with ``sensing="encoders"``) and the STATE that
carries the encoder counts and the latest pose measurement instead of the true pose
(:class:`EncoderState`), 4 for the two layouts of ``torque`` winches: a HELLO that asks for
them (winch mode code 2, either sensing) and the COMMAND that carries the motor torques
instead of the rest lengths (:class:`CommandMessage` with ``winch_mode="torque"``).  The
STATE of a torque session is the STATE of its sensing (version 2 or 3: the drives report what
they report in the other modes); BYE and REFUSE are the same in every version (sent as
version 2).  :func:`decode` accepts every version of :data:`VERSIONS` for the kinds it
defines (:data:`KIND_VERSIONS`); a torque HELLO of an older version is decoded (so that the
plant can refuse it, ``RefuseReason.VERSION``), a torque COMMAND of an older version is not.

:func:`decode` refuses anything that is not exactly such a record with a
:class:`ProtocolError` whose ``reason`` is one of :data:`MALFORMED_REASONS` (a receiver
counts it and drops it); it never raises anything else for any byte string.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field, fields
from enum import IntEnum
from functools import lru_cache
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._model import WINCH_CODES

__all__ = [
    "MAGIC", "VERSION", "HEADER_SIZE", "MAX_DATAGRAM", "Kind", "StateFlag", "ByeReason", "RefuseReason",
    "MALFORMED_REASONS", "ProtocolError", "LinkCounters", "Hello", "State", "EncoderState", "CommandMessage", "Bye",
    "Refuse", "Message", "AnyState", "encode", "decode", "header_dtype", "hello_dtype", "state_dtype",
    "encoder_state_dtype", "command_dtype", "bye_dtype", "refuse_dtype", "message_size", "COUNTER_MAX",
    "VERSIONS", "POSE_VERSION", "ENCODER_VERSION", "TORQUE_VERSION", "SENSING_CODES", "KIND_VERSIONS",
    "torque_command_dtype", "hello_version",
]

MAGIC = b"CDPR"
#: the protocol's current version (4: torque winches, the torque HELLO and COMMAND; 3: encoder
#: sensing, the HELLO's ``sensing`` word and the encoder STATE; 2: STATE carries the ``refused``
#: counter, every number must be finite)
VERSION = 4
#: the version of the layouts of a pose-sensing session (and of COMMAND, BYE, REFUSE always)
POSE_VERSION = 2
#: the version of the layouts that encoder sensing added: its HELLO and its STATE
ENCODER_VERSION = 3
#: the version of the layouts that torque winches added: their HELLO and their COMMAND
TORQUE_VERSION = 4
#: the versions :func:`decode` accepts; a datagram of another version is malformed
VERSIONS = (POSE_VERSION, ENCODER_VERSION, TORQUE_VERSION)
#: the HELLO's ``sensing`` word: what the STATE carries (a version-2 HELLO always means ``pose``)
SENSING_CODES = {"pose": 0, "encoders": 1}
HEADER_SIZE = 24
#: the largest datagram any robot can need (m <= 6, n <= 255), s. ``message_size``
MAX_DATAGRAM = 104 + 16 * 6 + 16 * 255
#: text bytes in a REFUSE datagram (UTF-8, NUL padded)
REFUSE_TEXT_BYTES = 64

#: the winch modes the protocol carries (torque commands in version 4 only)
_WINCH_NAMES = {code: name for name, code in WINCH_CODES.items()}


class Kind(IntEnum):
    """Message kinds (header byte 6)."""

    HELLO = 1
    STATE = 2
    COMMAND = 3
    BYE = 4
    REFUSE = 5


class StateFlag(IntEnum):
    """Bits of a STATE's ``status`` word (the plant's status)."""

    READY = 1      #: the session is open; the clock starts with the first command (step 0)
    RUNNING = 2    #: the plant's clock runs; this is the state at ``step``
    SAFE = 4       #: the controller went silent: the plant applies its safe command (latched)
    DIVERGED = 8   #: the plant diverged; the session ends
    ENDED = 16     #: the plant ends the session (after BYE, or after its safe hold)
    LOCKSTEP = 32  #: the plant steps on each command: its clock slips while it waits for one


class ByeReason(IntEnum):
    """BYE reasons."""

    DONE = 0       #: the run is complete
    STOPPED = 1    #: the sender stopped early (an error, a signal)


class RefuseReason(IntEnum):
    """REFUSE reasons; the datagram also carries a one-line explanation."""

    BUSY = 1           #: a session with another peer is open
    DIMENSIONS = 2     #: the HELLO's m or n are not the plant's
    WINCH_MODE = 3     #: the HELLO's winch mode is not the plant's
    PERIOD = 4         #: the control period is not a whole number of plant steps
    PERIOD_RANGE = 5   #: the control period is outside the plant's bounds (too short, too long)
    SENSING = 6        #: the HELLO's sensing is not the plant's (pose against encoders)
    VERSION = 7        #: the HELLO's version cannot carry what it asks for (torque below 4) or is unknown here


#: reasons :class:`ProtocolError` gives for a datagram a receiver must count and drop
MALFORMED_REASONS = ("size", "magic", "version", "kind", "length", "dimensions", "value", "sensing")


class ProtocolError(ValueError):
    """A datagram that is not a valid message; ``reason`` is one of :data:`MALFORMED_REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


_HEADER_FIELDS = [("magic", "S4"), ("version", "<u2"), ("kind", "u1"), ("m", "u1"), ("n", "u1"),
                  ("flags", "u1"), ("length", "<u2"), ("seq", "<u4"), ("stamp", "<f8")]
_COUNTER_NAMES = ("received", "lost", "duplicated", "out_of_order", "late", "malformed", "foreign", "overruns",
                  "refused")
#: the largest value a counter can carry (a larger count is sent as this: counters saturate, never wrap)
COUNTER_MAX = 2 ** 32 - 1


def header_dtype() -> np.dtype:
    """The 24-byte header, common to every kind."""
    return np.dtype(_HEADER_FIELDS)


def hello_dtype() -> np.dtype:
    """HELLO: header, control period (s), winch mode code, sensing code (version 3; in
    version 2 a reserved word, 0: pose); 40 bytes."""
    return np.dtype(_HEADER_FIELDS + [("control_period", "<f8"), ("winch_mode", "<u4"), ("sensing", "<u4")])


@lru_cache(maxsize=64)
def state_dtype(m: int, n: int) -> np.dtype:
    """STATE for ``m`` coordinates and ``n`` cables: ``96 + 16 m + 16 n`` bytes."""
    return np.dtype(_HEADER_FIELDS + [
        ("step", "<u4"), ("status", "<u4"), ("time", "<f8"), ("applied_seq", "<u4"), ("echo_seq", "<u4"),
        ("echo_rtt", "<f8")] + [(c, "<u4") for c in _COUNTER_NAMES] + [("reserved", "<u4"),
        ("pose", "<f8", (m,)), ("twist", "<f8", (m,)), ("lengths", "<f8", (n,)), ("tensions", "<f8", (n,))])


@lru_cache(maxsize=64)
def encoder_state_dtype(m: int, n: int) -> np.dtype:
    """STATE of an encoder-sensing session (version 3) for ``m`` coordinates and ``n`` cables:
    the pose-sensing STATE's first 92 bytes, then whether a pose measurement is carried, the
    control step it was taken at, the measurement (m,), the encoder counts (n,) int64 and the
    tensions (n,): ``104 + 8 m + 16 n`` bytes."""
    return np.dtype(_HEADER_FIELDS + [
        ("step", "<u4"), ("status", "<u4"), ("time", "<f8"), ("applied_seq", "<u4"), ("echo_seq", "<u4"),
        ("echo_rtt", "<f8")] + [(c, "<u4") for c in _COUNTER_NAMES] + [
        ("measured", "<u4"), ("measurement_step", "<u4"), ("reserved", "<u4"),
        ("measurement", "<f8", (m,)), ("counts", "<i8", (n,)), ("tensions", "<f8", (n,))])


@lru_cache(maxsize=64)
def command_dtype(n: int) -> np.dtype:
    """COMMAND for ``n`` cables (versions 2 and 3: ``force`` and ``length`` winches): ``48 + 16 n`` bytes."""
    return np.dtype(_HEADER_FIELDS + [
        ("for_step", "<u4"), ("state_seq", "<u4"), ("hold", "<f8"), ("winch_mode", "<u4"), ("status", "<u4"),
        ("tensions", "<f8", (n,)), ("rest_lengths", "<f8", (n,))])


@lru_cache(maxsize=64)
def torque_command_dtype(n: int) -> np.dtype:
    """COMMAND of a ``torque`` session (version 4) for ``n`` cables: the first 48 bytes of the
    other COMMAND, then the tensions the controller wants (n,) N and the motor torques (n,)
    N m in place of the rest lengths: ``48 + 16 n`` bytes."""
    return np.dtype(_HEADER_FIELDS + [
        ("for_step", "<u4"), ("state_seq", "<u4"), ("hold", "<f8"), ("winch_mode", "<u4"), ("status", "<u4"),
        ("tensions", "<f8", (n,)), ("torques", "<f8", (n,))])


def bye_dtype() -> np.dtype:
    """BYE: header, reason, a reserved word; 32 bytes."""
    return np.dtype(_HEADER_FIELDS + [("reason", "<u4"), ("reserved", "<u4")])


def refuse_dtype() -> np.dtype:
    """REFUSE: header, reason, a reserved word, 64 bytes of UTF-8 text; 96 bytes."""
    return np.dtype(_HEADER_FIELDS + [("reason", "<u4"), ("reserved", "<u4"), ("text", f"S{REFUSE_TEXT_BYTES}")])


#: the versions in which each kind is defined (a STATE of version 4 does not exist: a torque
#: session's STATE is its sensing's, version 2 or 3)
KIND_VERSIONS = {Kind.HELLO: VERSIONS, Kind.STATE: (POSE_VERSION, ENCODER_VERSION), Kind.COMMAND: VERSIONS,
                 Kind.BYE: VERSIONS, Kind.REFUSE: VERSIONS}


def _dtype(kind: int, m: int, n: int, version: int = POSE_VERSION) -> np.dtype:
    if kind == Kind.HELLO:
        return hello_dtype()
    if kind == Kind.STATE:
        return encoder_state_dtype(m, n) if version == ENCODER_VERSION else state_dtype(m, n)
    if kind == Kind.COMMAND:
        return torque_command_dtype(n) if version == TORQUE_VERSION else command_dtype(n)
    if kind == Kind.BYE:
        return bye_dtype()
    return refuse_dtype()


def message_size(kind: Kind | int, m: int = 0, n: int = 0, sensing: str = "pose", winch_mode: str = "force") -> int:
    """Bytes of a datagram of ``kind`` for ``m`` coordinates and ``n`` cables in a session of
    ``sensing`` (``pose`` | ``encoders``: only the STATE differs) and ``winch_mode`` (the
    torque COMMAND has the size of the others)."""
    if int(kind) == Kind.COMMAND:
        return int(_dtype(int(kind), m, n, TORQUE_VERSION if winch_mode == "torque" else POSE_VERSION).itemsize)
    return int(_dtype(int(kind), m, n, _sensing_version(sensing)).itemsize)


def hello_version(winch_mode: str, sensing: str) -> int:
    """The version of the HELLO that asks for ``winch_mode`` and ``sensing``: the lowest that
    defines both (4 for ``torque``, 3 for ``encoders``, else 2)."""
    if winch_mode not in WINCH_CODES:
        raise ValueError(f"winch_mode must be one of {sorted(WINCH_CODES)}; got {winch_mode!r}")
    return TORQUE_VERSION if winch_mode == "torque" else _sensing_version(sensing)


def _sensing_version(sensing: str) -> int:
    if sensing not in SENSING_CODES:
        raise ValueError(f"sensing must be one of {sorted(SENSING_CODES)}; got {sensing!r}")
    return ENCODER_VERSION if sensing == "encoders" else POSE_VERSION


@dataclass(frozen=True)
class LinkCounters:
    """What a receiver counts about the datagrams it got (all since the session opened).

    ``received``: valid datagrams from the peer; ``lost``: sequence numbers never seen
    (gaps below the highest one); ``duplicated``: a sequence number seen before;
    ``out_of_order``: older than the newest one seen (dropped); ``late``: arrived after the
    step it was for had begun; ``malformed``: refused by :func:`decode` (or of the wrong
    kind or dimensions); ``foreign``: from an address other than the peer's (dropped);
    ``overruns``: the receiver's own periods that started more than one period late;
    ``refused``: well-formed datagrams of the session refused for what they say (a value out
    of range, a step outside the window, a sequence number too far ahead; see
    ``docs/protocol.md``).  Each counts from 0 and saturates at :data:`COUNTER_MAX`.
    """

    received: int = 0
    lost: int = 0
    duplicated: int = 0
    out_of_order: int = 0
    late: int = 0
    malformed: int = 0
    foreign: int = 0
    overruns: int = 0
    refused: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: int(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class Hello:
    """Controller -> plant: open a session for a robot of ``m`` coordinates and ``n`` cables,
    at ``control_period`` s, with winches in ``winch_mode`` (``force`` | ``length`` | ``torque``), whose
    states carry what ``sensing`` says (``pose``: the true pose, :class:`State`;
    ``encoders``: the encoder counts, :class:`EncoderState`).

    ``version``: the datagram's (decoded) or the one to write (None: :func:`hello_version`,
    the lowest that defines what it asks for: 2, 3 with encoders, 4 with torque winches); not
    compared (two HELLOs that ask for the same are equal)."""

    seq: int
    stamp: float
    m: int
    n: int
    control_period: float
    winch_mode: str
    sensing: str = "pose"
    version: int | None = field(default=None, compare=False)


@dataclass(frozen=True)
class State:
    """Plant -> controller: the state at plant step ``step`` (plant time ``time`` s).

    ``status``: :class:`StateFlag` bits; ``applied_seq``: the sequence number of the command
    the plant applies from this step on (0: none yet); ``echo_seq``, ``echo_rtt``: the
    last command received and the round trip it measured (s; NaN when none), see
    ``docs/protocol.md``; ``counters``: the plant's :class:`LinkCounters`; ``pose``,
    ``twist`` (m,) in the robot's array form (m, rad; m/s, rad/s); measured cable
    ``lengths`` (n,) m and ``tensions`` (n,) N.
    """

    seq: int
    stamp: float
    step: int
    status: int
    time: float
    applied_seq: int
    echo_seq: int
    echo_rtt: float
    counters: LinkCounters
    pose: NDArray[np.float64]
    twist: NDArray[np.float64]
    lengths: NDArray[np.float64]
    tensions: NDArray[np.float64]

    def has(self, flag: StateFlag) -> bool:
        """Whether ``flag`` is set in ``status``."""
        return bool(self.status & flag)


@dataclass(frozen=True)
class EncoderState:
    """Plant -> controller in an encoder-sensing session (version 3): the state at plant step
    ``step`` as a robot's drives report it, without the true pose.

    ``seq`` .. ``counters`` as :class:`State`; ``measured``: whether a pose measurement is
    carried: then ``measurement`` (m,) (array form, m and rad) is the latest one that has
    arrived at or before this step and ``measurement_step`` the control step it was taken at
    (its time is ``measurement_step T``); when not, both are unused (sent as 0 and NaN:
    ``measurement`` is still (m,), it gives the datagram's ``m``).  ``counts`` (n,) int64:
    the encoder count of every winch relative to its calibration
    (:class:`~cdpr.sim.sensors.EncoderSensor`); ``tensions`` (n,) N: the actual cable
    tensions at this state under the previous command (the drives' force measurement).
    """

    seq: int
    stamp: float
    step: int
    status: int
    time: float
    applied_seq: int
    echo_seq: int
    echo_rtt: float
    counters: LinkCounters
    measured: bool
    measurement_step: int
    measurement: NDArray[np.float64]
    counts: NDArray[np.int64]
    tensions: NDArray[np.float64]

    def has(self, flag: StateFlag) -> bool:
        """Whether ``flag`` is set in ``status``."""
        return bool(self.status & flag)


@dataclass(frozen=True)
class CommandMessage:
    """Controller -> plant: apply from plant step ``for_step`` on (zero-order hold).

    ``state_seq``: the STATE it answers; ``hold``: s between the controller receiving that
    state and sending this (its own clock); ``winch_mode``; ``status``: the controller's
    tension-solver status for this step (0 optimal, see ``cdpr.tensions.Status``);
    ``tensions`` (n,) N; ``rest_lengths`` (n,) m in ``length`` mode (NaN in ``force`` and
    ``torque`` mode); ``torques`` (n,) N m, the motor torques, in ``torque`` mode (version 4;
    None in the other modes).  In ``torque`` mode ``tensions`` are those the controller wants
    (its log's ``commanded``), the torques what the drives apply.
    """

    seq: int
    stamp: float
    for_step: int
    state_seq: int
    hold: float
    winch_mode: str
    status: int
    tensions: NDArray[np.float64]
    rest_lengths: NDArray[np.float64]
    torques: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class Bye:
    """Either way: the session ends (``reason``: :class:`ByeReason`)."""

    seq: int
    stamp: float
    reason: int = ByeReason.DONE
    m: int = 0
    n: int = 0


@dataclass(frozen=True)
class Refuse:
    """Plant -> controller: the HELLO is refused (``reason``: :class:`RefuseReason`, ``text``
    a one-line explanation, at most 64 bytes of UTF-8); ``m``, ``n`` the plant's robot."""

    seq: int
    stamp: float
    reason: int
    text: str
    m: int = 0
    n: int = 0


Message = Union[Hello, State, EncoderState, CommandMessage, Bye, Refuse]
#: a STATE of either sensing
AnyState = Union[State, EncoderState]


_STRUCT_CODES = {"<u2": "H", "|u1": "B", "<u4": "I", "<f8": "d", "<i8": "q"}


@lru_cache(maxsize=256)
def _layout(kind: int, m: int, n: int,
            version: int = POSE_VERSION) -> tuple[struct.Struct, tuple[tuple[str, int], ...]]:
    """The ``struct`` equivalent of a kind's dtype (the dtype is the definition) and its
    fields as (name, k): k = 0 a scalar (or a byte string), k > 0 an array of k numbers
    (float64; the counts int64)."""
    dt = _dtype(kind, m, n, version)
    fmt, out = "<", []
    for name in dt.names or ():
        sub = dt.fields[name][0]  # type: ignore[index]
        if sub.subdtype is not None:
            count = int(sub.subdtype[1][0])
            fmt += f"{count}{_STRUCT_CODES[sub.subdtype[0].str]}"
            out.append((name, count))
        elif sub.kind == "S":
            fmt += f"{sub.itemsize}s"
            out.append((name, 0))
        else:
            fmt += _STRUCT_CODES[sub.str]
            out.append((name, 0))
    layout = struct.Struct(fmt)
    assert layout.size == dt.itemsize, (fmt, dt)
    return layout, tuple(out)


def _u32(value: int, what: str) -> int:
    v = int(value)
    if not 0 <= v < 2 ** 32:
        raise ValueError(f"{what} must fit an unsigned 32-bit word; got {value}")
    return v


def _vector(value: ArrayLike, size: int, what: str) -> list[float]:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (size,):
        raise ValueError(f"{what} must have shape ({size},); got {a.shape}")
    return a.tolist()


def _counts(value: ArrayLike, size: int) -> list[int]:
    a = np.asarray(value)
    if a.shape != (size,):
        raise ValueError(f"counts must have shape ({size},); got {a.shape}")
    if a.dtype.kind not in "iu" or (a.size and (int(a.max()) >= 2 ** 63 or int(a.min()) < -2 ** 63)):
        raise ValueError(f"counts must be integers of 64 bits; got {a.dtype} {a!r}")
    return [int(v) for v in a.tolist()]


def _pack(kind: Kind, m: int, n: int, seq: int, stamp: float, fields_: dict, version: int = POSE_VERSION) -> bytes:
    if not (0 <= m < 256 and 0 <= n < 256):
        raise ValueError(f"m and n must be 0..255; got {m}, {n}")
    layout, names = _layout(int(kind), m, n, version)
    values = {"magic": MAGIC, "version": version, "kind": int(kind), "m": m, "n": n, "flags": 0,
              "length": layout.size, "seq": _u32(seq, "seq"), "stamp": float(stamp), **fields_}
    flat: list = []
    for name, k in names:
        v = values.get(name, 0)
        if name == "counts":
            flat.extend(_counts(v, k))
        elif k:
            flat.extend(_vector(v, k, name))
        else:
            flat.append(v)
    return layout.pack(*flat)


def encode(msg: Message) -> bytes:
    """The datagram of ``msg`` (bytes); ``ValueError`` for a field that does not fit its layout."""
    if isinstance(msg, State):
        m, n = len(msg.pose), len(msg.lengths)
        f = {"step": _u32(msg.step, "step"), "status": _u32(msg.status, "status"), "time": float(msg.time),
             "applied_seq": _u32(msg.applied_seq, "applied_seq"), "echo_seq": _u32(msg.echo_seq, "echo_seq"),
             "echo_rtt": float(msg.echo_rtt), "pose": msg.pose, "twist": msg.twist, "lengths": msg.lengths,
             "tensions": msg.tensions}
        for name in _COUNTER_NAMES:  # saturate, never wrap (nor fail) on a count beyond 32 bits
            f[name] = min(max(int(getattr(msg.counters, name)), 0), COUNTER_MAX)
        return _pack(Kind.STATE, m, n, msg.seq, msg.stamp, f)
    if isinstance(msg, EncoderState):
        m, n = len(msg.measurement), len(msg.counts)
        f = {"step": _u32(msg.step, "step"), "status": _u32(msg.status, "status"), "time": float(msg.time),
             "applied_seq": _u32(msg.applied_seq, "applied_seq"), "echo_seq": _u32(msg.echo_seq, "echo_seq"),
             "echo_rtt": float(msg.echo_rtt), "measured": 1 if msg.measured else 0,
             "measurement_step": _u32(msg.measurement_step, "measurement_step") if msg.measured else 0,
             "measurement": msg.measurement if msg.measured else np.full(m, math.nan), "counts": msg.counts,
             "tensions": msg.tensions}
        for name in _COUNTER_NAMES:  # saturate, never wrap
            f[name] = min(max(int(getattr(msg.counters, name)), 0), COUNTER_MAX)
        return _pack(Kind.STATE, m, n, msg.seq, msg.stamp, f, ENCODER_VERSION)
    if isinstance(msg, CommandMessage):
        n = len(msg.tensions)
        head = {"for_step": _u32(msg.for_step, "for_step"), "state_seq": _u32(msg.state_seq, "state_seq"),
                "hold": float(msg.hold), "winch_mode": WINCH_CODES[msg.winch_mode],
                "status": _u32(msg.status, "status"), "tensions": msg.tensions}
        if msg.winch_mode == "torque":
            if msg.torques is None:
                raise ValueError("a torque-mode COMMAND needs its motor torques (torques)")
            return _pack(Kind.COMMAND, 0, n, msg.seq, msg.stamp, {**head, "torques": msg.torques}, TORQUE_VERSION)
        if msg.torques is not None:
            raise ValueError(f"torques are carried in torque mode only; this COMMAND is for {msg.winch_mode} winches")
        return _pack(Kind.COMMAND, 0, n, msg.seq, msg.stamp, {**head, "rest_lengths": msg.rest_lengths})
    if isinstance(msg, Hello):
        version = hello_version(msg.winch_mode, msg.sensing) if msg.version is None else int(msg.version)
        if version not in VERSIONS:
            raise ValueError(f"HELLO version {version}: this side writes {', '.join(map(str, VERSIONS))}")
        _sensing_version(msg.sensing)
        return _pack(Kind.HELLO, msg.m, msg.n, msg.seq, msg.stamp, {
            "control_period": float(msg.control_period), "winch_mode": WINCH_CODES[msg.winch_mode],
            "sensing": SENSING_CODES[msg.sensing]}, version)
    if isinstance(msg, Bye):
        return _pack(Kind.BYE, msg.m, msg.n, msg.seq, msg.stamp, {"reason": _u32(msg.reason, "reason")})
    if isinstance(msg, Refuse):
        text = msg.text.encode("utf-8")[:REFUSE_TEXT_BYTES].decode("utf-8", "ignore").encode("utf-8")
        return _pack(Kind.REFUSE, msg.m, msg.n, msg.seq, msg.stamp,  # never cut a character in two
                     {"reason": _u32(msg.reason, "reason"), "text": text})
    raise TypeError(f"not a protocol message: {type(msg).__name__}")


_HEADER = struct.Struct("<4sHBBBBHId")
assert _HEADER.size == HEADER_SIZE == header_dtype().itemsize


def decode(data: bytes | bytearray | memoryview, m: int | None = None, n: int | None = None,
           sensing: str | None = None) -> Message:
    """The message in one datagram; :class:`ProtocolError` for anything else.

    Every number a message carries must be finite (reason ``value`` otherwise): the stamp,
    a STATE's time, pose, twist, lengths and tensions (its ``echo_rtt`` may be NaN: none
    measured), an encoder STATE's time and tensions and its measurement when it carries one
    (``measured`` must be 0 or 1), a COMMAND's hold and tensions, its rest lengths in
    ``length`` mode (in ``force`` mode they are not used and may be NaN) and its torques in
    ``torque`` mode (version 4; a torque COMMAND of another version, or a version-4 COMMAND
    of another winch mode, is malformed too: reason ``value``); a HELLO's period must be
    positive and (version 3 and 4) its sensing code known.  A kind of a version that does not
    define it (a STATE of version 4) is malformed (reason ``version``).  Whether a value is in range
    for the session (an encoder count, say) is the receiver's to check.

    ``m``, ``n``: the session's dimensions; a STATE or COMMAND for other dimensions is
    refused (reason ``dimensions``).  HELLO, BYE and REFUSE carry the sender's and are not
    checked here.  ``sensing``: the session's (``pose`` | ``encoders``); a STATE of the other
    layout is refused (reason ``sensing``); None: either is decoded.
    """
    buf = bytes(data)
    if len(buf) < HEADER_SIZE:
        raise ProtocolError("size", f"datagram of {len(buf)} bytes is shorter than the {HEADER_SIZE}-byte header")
    magic, version, kind, hm, hn, _flags, length, _seq, _stamp = _HEADER.unpack_from(buf)
    if magic != MAGIC:
        raise ProtocolError("magic", f"magic {magic!r} is not {MAGIC!r}")
    if version not in VERSIONS:
        raise ProtocolError("version", f"protocol version {version}; this side speaks "
                            f"{', '.join(map(str, VERSIONS))}")
    if kind not in Kind._value2member_map_:
        raise ProtocolError("kind", f"unknown message kind {kind}")
    if version not in KIND_VERSIONS[Kind(kind)]:
        raise ProtocolError("version", f"{Kind(kind).name} of version {version}: it is defined in versions "
                            f"{', '.join(map(str, KIND_VERSIONS[Kind(kind)]))} only")
    layout, names = _layout(kind, hm, hn, version)
    if length != len(buf) or len(buf) != layout.size:
        raise ProtocolError("length", f"{Kind(kind).name} of {len(buf)} bytes (header says {length}); "
                            f"expected {layout.size} for m = {hm}, n = {hn}")
    bad_m = kind == Kind.STATE and m is not None and hm != m
    bad_n = kind in (Kind.STATE, Kind.COMMAND) and n is not None and hn != n
    if bad_m or bad_n:
        raise ProtocolError("dimensions", f"{Kind(kind).name} for m = {hm}, n = {hn}; the session has m = {m}, n = {n}")
    if kind == Kind.STATE and sensing is not None and version != _sensing_version(sensing):
        carried = "encoder counts" if version == ENCODER_VERSION else "the true pose"
        raise ProtocolError("sensing", f"STATE of version {version} ({carried}); the session's sensing is {sensing}")
    flat = layout.unpack(buf)
    r: dict = {}
    raw: dict = {}  # the float64 arrays as tuples of floats (checked much faster than as arrays)
    i = 0
    for name, k in names:
        if k:
            raw[name] = flat[i:i + k]
            r[name] = np.array(raw[name], dtype=np.int64 if name == "counts" else np.float64)
            i += k
        else:
            r[name] = flat[i]
            i += 1
    seq, stamp = r["seq"], r["stamp"]
    _finite(kind, "stamp", (stamp,))
    if kind == Kind.STATE and version == ENCODER_VERSION:
        _finite(kind, "time", (r["time"],))
        _finite(kind, "tensions", raw["tensions"])
        if r["measured"] not in (0, 1):
            raise ProtocolError("value", f"STATE with measured = {r['measured']}; expected 0 or 1")
        if r["measured"]:  # (without a measurement its fields are not used: 0 and NaN by convention)
            _finite(kind, "measurement", raw["measurement"])
        if math.isinf(r["echo_rtt"]):
            raise ProtocolError("value", f"STATE with echo_rtt {r['echo_rtt']!r} s; expected a number or NaN")
        return EncoderState(seq, stamp, r["step"], r["status"], r["time"], r["applied_seq"], r["echo_seq"],
                            r["echo_rtt"], LinkCounters(*(r[c] for c in _COUNTER_NAMES)), bool(r["measured"]),
                            r["measurement_step"], r["measurement"], r["counts"], r["tensions"])
    if kind == Kind.STATE:
        _finite(kind, "time", (r["time"],))
        for name in ("pose", "twist", "lengths", "tensions"):
            _finite(kind, name, raw[name])
        if math.isinf(r["echo_rtt"]):  # NaN: no round trip measured
            raise ProtocolError("value", f"STATE with echo_rtt {r['echo_rtt']!r} s; expected a number or NaN")
        return State(seq, stamp, r["step"], r["status"], r["time"], r["applied_seq"], r["echo_seq"], r["echo_rtt"],
                     LinkCounters(*(r[c] for c in _COUNTER_NAMES)), r["pose"], r["twist"], r["lengths"],
                     r["tensions"])
    if kind == Kind.COMMAND:
        winch = _winch(r["winch_mode"])
        if (winch == "torque") != (version == TORQUE_VERSION):
            raise ProtocolError("value", f"COMMAND of version {version} for {winch} winches: a torque COMMAND is "
                                f"version {TORQUE_VERSION} (its layout carries the motor torques), the others "
                                f"version {POSE_VERSION} or {ENCODER_VERSION}")
        _finite(kind, "hold", (r["hold"],))
        _finite(kind, "tensions", raw["tensions"])
        if winch == "torque":
            _finite(kind, "torques", raw["torques"])
            return CommandMessage(seq, stamp, r["for_step"], r["state_seq"], r["hold"], winch, r["status"],
                                  r["tensions"], np.full(hn, math.nan), r["torques"])
        if winch == "length":  # (in force mode the rest lengths are not used: NaN by convention)
            _finite(kind, "rest_lengths", raw["rest_lengths"])
        return CommandMessage(seq, stamp, r["for_step"], r["state_seq"], r["hold"], winch,
                              r["status"], r["tensions"], r["rest_lengths"])
    if kind == Kind.HELLO:
        period = r["control_period"]
        if not (math.isfinite(period) and period > 0):
            raise ProtocolError("value", f"HELLO with control period {period!r} s; expected a positive number")
        sensing_code = r["sensing"] if version >= ENCODER_VERSION else 0  # (version 2: a reserved word)
        names_ = [k for k, v in SENSING_CODES.items() if v == sensing_code]
        if not names_:
            raise ProtocolError("value", f"HELLO with sensing code {sensing_code} (known: "
                                f"{', '.join(f'{v} {k}' for k, v in SENSING_CODES.items())})")
        # (a torque HELLO of version 2 or 3 is decoded: the plant refuses it, saying why)
        return Hello(seq, stamp, hm, hn, period, _winch(r["winch_mode"]), names_[0], version)
    if kind == Kind.BYE:
        return Bye(seq, stamp, r["reason"], hm, hn)
    text = r["text"].rstrip(b"\0").decode("utf-8", "replace")
    return Refuse(seq, stamp, r["reason"], text, hm, hn)


def _finite(kind: int, name: str, values: tuple[float, ...]) -> None:
    """``ProtocolError`` (reason ``value``) unless every number of a field is finite."""
    if all(map(math.isfinite, values)):
        return
    i = next(j for j, v in enumerate(values) if not math.isfinite(v))
    where = name if len(values) == 1 and name in ("stamp", "time", "hold") else f"{name}[{i}]"
    raise ProtocolError("value", f"{Kind(kind).name} with {where} = {values[i]!r}; expected a finite number")


def _winch(code: int) -> str:
    try:
        return _WINCH_NAMES[code]
    except KeyError:
        raise ProtocolError("value", f"unknown winch mode code {code} (known: {sorted(_WINCH_NAMES)})") from None
