"""Cable failures during a run: a cable breaks, or its winch locks.

A :class:`CableEvent` happens at the first control step at or after its ``time``.  The
plant applies it from then on (:meth:`~cdpr.sim.plant.Plant.fail_cable`): a broken cable
carries no tension; a locked winch keeps the command it held (its rest length in
``length`` mode, so the cable stays an elastic, pull-only spring of that rest length; its
tension in ``force`` mode).  The runner tells the controller ``detected_after`` s later
(the time a real system takes to notice; 0: at the same step), with
:meth:`~cdpr.control.FeedbackLinearizationController.lose_cable`, and from then on the
controller redistributes the wrench over the cables it still commands.  Cables are numbered from 0, in the order of
the robot file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

__all__ = ["CableEvent", "EVENT_KINDS", "check_events", "event_steps", "detection_steps", "describe_event"]

#: the kinds of cable event
EVENT_KINDS = ("cable_break", "winch_lock")


@dataclass(frozen=True)
class CableEvent:
    """``kind`` (``cable_break`` | ``winch_lock``) of cable ``cable`` (index from 0) at ``time``
    s, noticed by the controller ``detected_after`` s later."""

    time: float
    cable: int
    kind: str
    detected_after: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {"time": self.time, "cable": self.cable, "kind": self.kind, "detected_after": self.detected_after}


def check_events(events: Iterable[Any], n_cables: int) -> list[CableEvent]:
    """The events sorted by time; ``ValueError`` naming the event and what is wrong (a time
    that is not a finite number >= 0, a cable index out of range, an unknown kind, two
    events on one cable)."""
    out: list[CableEvent] = []
    for k, e in enumerate(events):
        if not isinstance(e, CableEvent):
            raise ValueError(f"event {k}: expected a CableEvent; got {type(e).__name__}")
        if isinstance(e.time, bool) or not isinstance(e.time, (int, float)) or not (math.isfinite(e.time)
                                                                                  and e.time >= 0):
            raise ValueError(f"event {k}: time must be a finite number of s >= 0; got {e.time!r}")
        if isinstance(e.cable, bool) or not isinstance(e.cable, int) or not 0 <= e.cable < n_cables:
            raise ValueError(f"event {k}: cable must be an index from 0 to {n_cables - 1}; got {e.cable!r}")
        if e.kind not in EVENT_KINDS:
            raise ValueError(f"event {k}: kind must be one of {', '.join(EVENT_KINDS)}; got {e.kind!r}")
        d = e.detected_after
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not (math.isfinite(d) and d >= 0):
            raise ValueError(f"event {k}: detected_after must be a finite number of s >= 0; got {d!r}")
        out.append(CableEvent(float(e.time), int(e.cable), e.kind, float(d)))
    cables = [e.cable for e in out]
    if len(set(cables)) != len(cables):
        dup = next(c for c in cables if cables.count(c) > 1)
        raise ValueError(f"cable {dup} has more than one event: a cable fails once")
    return sorted(out, key=lambda e: e.time)


def event_steps(events: Sequence[CableEvent], period: float) -> list[int]:
    """The control step at which each event happens: the first at or after its time."""
    return [int(math.ceil(e.time / period - 1e-9)) for e in events]


def detection_steps(events: Sequence[CableEvent], period: float) -> list[int]:
    """The control step at which the controller is told of each event."""
    return [int(math.ceil((e.time + e.detected_after) / period - 1e-9)) for e in events]


def describe_event(e: CableEvent, names: Sequence[str] | None = None) -> str:
    """``"cable 5 (index 4) breaks at t = 1 s"``: the cable's name (else its index)."""
    who = f"{names[e.cable]} (index {e.cable})" if names and e.cable < len(names) else f"cable index {e.cable}"
    what = "breaks" if e.kind == "cable_break" else "locks (its winch holds its last command)"
    told = f", noticed {e.detected_after:g} s later" if e.detected_after else ""
    return f"{who} {what} at t = {e.time:g} s{told}"
