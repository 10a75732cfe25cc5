"""Timing for the real-time loops: a monotonic clock, a hybrid sleep/spin wait that serves a
UDP socket while it waits, real-time scheduling when allowed, and the timing record.

Clock: :func:`clock` is ``time.monotonic`` (Linux ``CLOCK_MONOTONIC``, s, ns resolution):
never stepped by NTP or the user, so periods and deadlines computed from it are honest.

Hybrid wait (:meth:`DatagramPump.wait_until`): until ``spin`` s before the deadline the
process sleeps in ``select()`` on its socket (woken at once by a datagram, which is
handled and stamped on arrival); for the last ``spin`` s it polls the socket without
blocking, yielding the CPU between polls to any process of the same priority, so it
leaves the wait within a few microseconds of the deadline instead of the 50 us or more
of timer slack a sleeping process gets.

Scheduling (:func:`setup_realtime`): ``SCHED_FIFO`` at a given priority and pinning to
one CPU, each tried and each reported in one line, said plainly when not allowed.
"""

from __future__ import annotations

import math
import os
import select
import socket
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["clock", "DatagramPump", "setup_realtime", "auto_cpu", "summarize", "summary_lines", "TimingRecord",
           "MAX_DATAGRAM_BYTES"]

#: receive buffer per datagram (bytes); longer datagrams are cut and then refused as malformed
MAX_DATAGRAM_BYTES = 8192

clock: Callable[[], float] = time.monotonic

Handler = Callable[[bytes, tuple, float], bool]
_yield: Callable[[], None] = getattr(os, "sched_yield", lambda: None)


class DatagramPump:
    """Receives every datagram waiting on ``sock`` and hands it to ``handle(data, address, t)``
    (``t``: arrival on :func:`clock`, s); ``handle`` returns True to end a wait early."""

    def __init__(self, sock: socket.socket, handle: Handler) -> None:
        sock.setblocking(False)
        self.sock = sock
        self.handle = handle

    def drain(self) -> bool:
        """Handle everything already received; True if a handler asked to stop waiting."""
        stop = False
        recv = self.sock.recvfrom
        while True:
            try:
                data, addr = recv(MAX_DATAGRAM_BYTES)
            except (BlockingIOError, InterruptedError):
                return stop
            except ConnectionRefusedError:  # an ICMP "port unreachable" for an earlier send: the peer is gone
                continue
            if self.handle(data, addr, clock()):
                stop = True

    def wait_until(self, deadline: float, spin: float, *, stop_early: bool = True) -> bool:
        """Serve the socket until ``deadline`` (s on :func:`clock`), sleeping until ``spin`` s
        before it and polling after; returns True at once when a handler asks to stop
        (``stop_early``), else False at the deadline (never before it)."""
        sock = self.sock
        while True:
            remaining = deadline - clock()
            if remaining <= 0:
                return False
            if remaining > spin:
                ready, _, _ = select.select([sock], [], [], remaining - spin)
                if ready and self.drain() and stop_early:
                    return True
            elif self.drain() and stop_early:
                return True
            else:
                _yield()  # a spinning SCHED_FIFO process lets another one on its CPU run


def setup_realtime(enable: bool, cpu: int | None = None, priority: int = 20) -> list[str]:
    """Ask for ``SCHED_FIFO`` at ``priority`` and pin to ``cpu`` (None: leave the CPUs as
    they are); returns one line per attempt saying what was done or why not."""
    if not enable:
        return ["real-time scheduling off (--no-realtime): normal priority, any CPU"]
    lines = []
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        lines.append(f"SCHED_FIFO at priority {priority}")
    except (PermissionError, OSError, AttributeError) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
        lines.append(f"SCHED_FIFO not allowed ({why}): normal priority; expect more jitter")
    if cpu is not None:
        try:
            os.sched_setaffinity(0, {cpu})
            lines.append(f"pinned to CPU {cpu}")
        except (PermissionError, OSError, AttributeError) as exc:
            why = getattr(exc, "strerror", None) or str(exc)
            lines.append(f"CPU pinning to {cpu} not allowed ({why}): any CPU")
    return lines


def auto_cpu(role: str) -> int | None:
    """The CPU to pin ``role`` (``plant`` | ``controller``) to: the plant the highest of the
    CPUs this process may use, the controller the lowest; None with a single CPU."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None
    if len(cpus) < 2:
        return None
    return cpus[-1] if role == "plant" else cpus[0]


def summarize(values: NDArray[np.float64] | list[float]) -> dict[str, float | int]:
    """Median, 99th percentile and maximum of the finite ``values`` (their unit), and how many."""
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"median": math.nan, "p99": math.nan, "max": math.nan, "count": 0}
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "max": float(a.max()),
            "count": int(a.size)}


@dataclass
class TimingRecord:
    """The controller's timing, one entry per cycle (all times s on :func:`clock`).

    ``step``: the plant step whose state the cycle used (-1: an empty slot, no new state
    came in time); ``scheduled``: when that state was due; ``start``: when it was taken
    up; ``sent``: when its command left (NaN: none); ``rtt``: the round trip the plant
    measured for its command (NaN: not reported, e.g. lost); ``missed``: the command did
    not leave before ``scheduled + period`` (or there was none).
    """

    period: float
    step: list[int] = field(default_factory=list)
    scheduled: list[float] = field(default_factory=list)
    start: list[float] = field(default_factory=list)
    sent: list[float] = field(default_factory=list)
    rtt: list[float] = field(default_factory=list)
    missed: list[bool] = field(default_factory=list)

    def add(self, step: int, scheduled: float, start: float, sent: float, missed: bool) -> int:
        """Append one cycle; returns its index (for :meth:`set_rtt`)."""
        self.step.append(step)
        self.scheduled.append(scheduled)
        self.start.append(start)
        self.sent.append(sent)
        self.rtt.append(math.nan)
        self.missed.append(missed)
        return len(self.step) - 1

    def set_rtt(self, index: int, rtt: float) -> None:
        self.rtt[index] = rtt

    def arrays(self) -> dict[str, NDArray]:
        """The record as arrays: ``period_error`` (for each cycle that took up a state: the
        interval since the previous such cycle minus the interval of plant steps between
        them, ``(step - previous step) T``; NaN for the first and for empty slots),
        ``compute`` (sent - start), and the fields."""
        step = np.array(self.step, dtype=np.int64)
        start = np.array(self.start, dtype=float)
        per = np.full(len(start), math.nan)
        used = np.flatnonzero(step >= 0)
        if len(used) > 1:
            per[used[1:]] = np.diff(start[used]) - np.diff(step[used]) * self.period
        sent = np.array(self.sent, dtype=float)
        return {"step": step, "scheduled": np.array(self.scheduled, dtype=float),
                "start": start, "sent": sent, "period_error": per, "compute": sent - start,
                "rtt": np.array(self.rtt, dtype=float), "missed": np.array(self.missed, dtype=bool)}

    def summary(self) -> dict[str, object]:
        """Median, p99 and max (us) of |period error|, compute time and round trip; deadline
        misses: the plant steps from the first to the last state taken up whose command did
        not leave in time (late, or never: the state was lost or came too late to answer)."""
        a = self.arrays()
        us = 1e6
        used = a["step"] >= 0
        steps = a["step"][used]
        span = int(steps.max() - steps.min() + 1) if steps.size else 0
        out: dict[str, object] = {"cycles": len(a["start"]), "steps": span, "period_s": self.period}
        for key, vals in (("period_error_us", np.abs(a["period_error"]) * us), ("compute_us", a["compute"] * us),
                          ("rtt_us", a["rtt"] * us)):
            out[key] = summarize(vals)
        answered = np.unique(steps)
        misses = int(np.sum(a["missed"][used])) + (span - len(answered))
        out["deadline_misses"] = misses
        out["deadline_miss_fraction"] = misses / max(1, span)
        out["empty_slots"] = int(np.sum(~used))
        return out

    def csv_text(self) -> str:
        """One row per cycle: step, scheduled, start, sent, period_error, compute, rtt, missed."""
        a = self.arrays()
        cols = ["step", "scheduled", "start", "sent", "period_error", "compute", "rtt", "missed"]
        lines = [",".join(cols)]
        for i in range(len(a["step"])):
            lines.append(",".join([str(int(a["step"][i]))] + [repr(float(a[c][i])) for c in cols[1:-1]]
                                  + [str(int(a["missed"][i]))]))
        return "\n".join(lines) + "\n"


def summary_lines(summary: dict, label: str = "timing") -> list[str]:
    """The timing summary of :meth:`TimingRecord.summary` as lines for a terminal."""
    def fmt(key: str) -> str:
        s = summary[key]
        if not s["count"]:
            return "none measured"
        return f"median {s['median']:.1f}, p99 {s['p99']:.1f}, max {s['max']:.1f} us"

    return [f"{label}: {summary['steps']} plant steps at {1.0 / summary['period_s']:g} Hz "
            f"({summary['empty_slots']} empty slots)",
            f"  period error     {fmt('period_error_us')}",
            f"  compute          {fmt('compute_us')}",
            f"  round trip       {fmt('rtt_us')}",
            f"  deadline misses  {summary['deadline_misses']} ({100 * summary['deadline_miss_fraction']:.3g} %)"
            " (steps whose command left late, or never)"]
