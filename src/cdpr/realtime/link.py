"""What both ends of a session keep about the datagrams they receive: sequence numbers
(lost, duplicated, out-of-order) and the counters of :class:`~.protocol.LinkCounters`."""

from __future__ import annotations

import ipaddress
import math
import socket
from dataclasses import dataclass, field
from typing import Any

from .protocol import LinkCounters, ProtocolError, decode

__all__ = ["SequenceTracker", "Counters", "jump_window", "parse_udp_url", "is_loopback"]


class SequenceTracker:
    """Sequence numbers of one direction of a session.

    :meth:`observe` says whether a number is ``new`` (the highest so far), ``duplicate``
    (seen before), ``out_of_order`` (not seen, but lower than the highest: it arrived
    after a newer one) or ``refused``: 0 (numbers start at 1), or more than ``max_jump``
    above the highest so far (0 before the first), a jump no loss on the link explains;
    it is not adopted, so the numbers that follow it are judged as if it never came
    (None: any jump is adopted).  ``lost`` is the count of numbers between the lowest and
    the highest never seen.  Memory is bounded: numbers more than :attr:`WINDOW` below the
    highest are forgotten, and one arriving that late is called out of order.
    """

    WINDOW = 4096

    def __init__(self, max_jump: int | None = None) -> None:
        if max_jump is not None and not max_jump >= 1:
            raise ValueError(f"max_jump must be at least 1; got {max_jump}")
        self.max_jump = max_jump
        self.first: int | None = None
        self.highest: int | None = None
        self.distinct = 0
        self.duplicated = 0
        self.out_of_order = 0
        self.refused = 0
        self._seen: set[int] = set()

    def observe(self, seq: int) -> str:
        """Record ``seq``; returns ``new``, ``duplicate``, ``out_of_order`` or ``refused``."""
        if seq < 1 or (self.max_jump is not None and seq > (self.highest or 0) + self.max_jump):
            self.refused += 1
            return "refused"
        if self.highest is None or self.first is None:
            self.first = self.highest = seq
            self._seen.add(seq)
            self.distinct = 1
            return "new"
        if seq in self._seen:
            self.duplicated += 1
            return "duplicate"
        if seq > self.highest:
            self.highest = seq
            self._seen.add(seq)
            self.distinct += 1
            if len(self._seen) > 2 * self.WINDOW:
                floor = self.highest - self.WINDOW
                self._seen = {s for s in self._seen if s >= floor}
            return "new"
        self.out_of_order += 1
        if seq >= self.highest - self.WINDOW:
            self._seen.add(seq)
            self.distinct += 1
            self.first = min(self.first, seq)
        return "out_of_order"

    @property
    def lost(self) -> int:
        """Numbers between the lowest and the highest seen that never arrived."""
        if self.highest is None or self.first is None:
            return 0
        return max(0, self.highest - self.first + 1 - self.distinct)


def jump_window(timeout: float, period: float) -> int:
    """The largest sequence jump a receiver adopts (see :class:`SequenceTracker`): twice
    the datagrams of ``timeout`` s of silence at one per ``period`` s, plus 16.  A longer
    run of lost datagrams would have ended the session on the timeout first."""
    return 2 * math.ceil(timeout / period) + 16


@dataclass
class Counters:
    """The mutable counters of one receiver (see :class:`~.protocol.LinkCounters`);
    ``malformed_reasons`` and ``refused_reasons``: the same counts by reason."""

    received: int = 0
    late: int = 0
    malformed: int = 0
    foreign: int = 0
    overruns: int = 0
    refused: int = 0
    malformed_reasons: dict[str, int] = field(default_factory=dict)
    refused_reasons: dict[str, int] = field(default_factory=dict)

    def decode_from(self, data: bytes, addr: tuple, peer: tuple | None, m: int, n: int,
                    sensing: str | None = None) -> Any:
        """The message in a datagram from ``addr``, or None after counting it: ``foreign``
        when it is not from ``peer`` (None: any address), ``malformed`` when it does not decode
        (a STATE of another ``sensing`` than the session's included)."""
        if peer is not None and addr != peer:
            self.foreign += 1
            return None
        try:
            return decode(data, m, n, sensing)
        except ProtocolError as exc:
            self.count_malformed(exc.reason)
            return None

    def count_malformed(self, reason: str) -> None:
        """One more malformed datagram, for ``reason``."""
        self.malformed += 1
        self.malformed_reasons[reason] = self.malformed_reasons.get(reason, 0) + 1

    def count_refused(self, reason: str) -> bool:
        """One more refused datagram, for ``reason``; True if it is the first for that reason."""
        self.refused += 1
        count = self.refused_reasons.get(reason, 0) + 1
        self.refused_reasons[reason] = count
        return count == 1

    def snapshot(self, seq: SequenceTracker) -> LinkCounters:
        """The counters now, with the sequence tracker's lost, duplicated, out-of-order and
        refused (sequence jumps)."""
        return LinkCounters(self.received, seq.lost, seq.duplicated, seq.out_of_order, self.late, self.malformed,
                            self.foreign, self.overruns, self.refused + seq.refused)

    def reasons(self, seq: SequenceTracker) -> dict[str, dict[str, int]]:
        """The malformed and refused counts by reason (a sequence jump: ``sequence``)."""
        refused = dict(self.refused_reasons)
        if seq.refused:
            refused["sequence"] = seq.refused
        return {"malformed": dict(self.malformed_reasons), "refused": refused}


def is_loopback(host: str) -> bool:
    """Whether the IPv4 address ``host`` is on the loopback network (127.0.0.0/8)."""
    try:
        return ipaddress.IPv4Address(host).is_loopback
    except ValueError:
        return False


def parse_udp_url(url: str) -> tuple[str, int]:
    """``udp://HOST:PORT`` as (IPv4 address, port); ``ValueError`` naming what is wrong."""
    prefix = "udp://"
    if not isinstance(url, str) or not url.startswith(prefix):
        raise ValueError(f"--plant {url!r}: expected udp://HOST:PORT (e.g. udp://127.0.0.1:5005)")
    rest = url[len(prefix):]
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host or not port_text.isdigit():
        raise ValueError(f"--plant {url!r}: expected udp://HOST:PORT with a port number")
    port = int(port_text)
    if not 1 <= port <= 65535:
        raise ValueError(f"--plant {url!r}: port {port} is not in 1..65535")
    try:
        infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise ValueError(f"--plant {url!r}: cannot resolve host {host!r} to an IPv4 address ({exc})") from None
    return str(infos[0][4][0]), port
