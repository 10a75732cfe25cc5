"""Fault injection: a UDP relay between a controller and a plant server that drops,
duplicates and reorders datagrams and injects arbitrary bytes, for tests on one machine."""

from __future__ import annotations

import select
import socket
import threading
import time

import numpy as np

__all__ = ["FaultyLink"]

_DIRECTIONS = ("to_plant", "to_controller")


class FaultyLink:
    """A relay on ``host`` (loopback by default) that a controller uses as its plant.

    The controller sends to :attr:`address`; the relay forwards to ``plant`` (host, port)
    from a socket of its own (so the plant's session peer is the relay) and relays the
    plant's datagrams back to the controller (the first address that wrote to it; no other
    is served).  Each datagram, in each direction, is dropped with probability ``drop``,
    else sent twice with probability ``duplicate``, else held back with probability
    ``reorder`` and sent after the next one (a seeded generator decides).  :meth:`inject`
    sends raw bytes to either side as if from the other.  The relay runs in a daemon
    thread from :meth:`start` until :meth:`stop` or ``lifetime`` s, whichever is first;
    ``counts[direction]`` says what it did.
    """

    def __init__(self, plant: tuple[str, int], *, drop: float = 0.0, duplicate: float = 0.0, reorder: float = 0.0,
                 seed: int = 0, host: str = "127.0.0.1", lifetime: float = 120.0) -> None:
        for name, p in (("drop", drop), ("duplicate", duplicate), ("reorder", reorder)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1]; got {p}")
        self.plant = plant
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.lifetime = lifetime
        self._rng = np.random.default_rng(seed)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind((host, 0))
        self.back.bind((host, 0))
        self.address: tuple[str, int] = self.front.getsockname()
        self.client: tuple[str, int] | None = None
        self.counts = {d: {"forwarded": 0, "dropped": 0, "duplicated": 0, "reordered": 0, "injected": 0}
                       for d in _DIRECTIONS}
        self._held: dict[str, bytes | None] = {d: None for d in _DIRECTIONS}
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._serve, name="cdpr-faulty-link", daemon=True)

    def __enter__(self) -> "FaultyLink":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> "FaultyLink":
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop relaying (joins the thread, at most 1 s) and close the sockets."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)
        self.front.close()
        self.back.close()

    def inject(self, direction: str, data: bytes) -> None:
        """Send ``data`` as-is ``to_plant`` (from the relay's plant-side socket, i.e. from the
        plant's peer) or ``to_controller`` (from the address the controller talks to)."""
        if direction not in _DIRECTIONS:
            raise ValueError(f"direction must be one of {_DIRECTIONS}; got {direction!r}")
        with self._lock:
            if direction == "to_plant":
                self.back.sendto(data, self.plant)
            else:
                if self.client is None:
                    raise RuntimeError("no controller has written to the relay yet")
                self.front.sendto(data, self.client)
            self.counts[direction]["injected"] += 1

    def _forward(self, direction: str, data: bytes) -> None:
        sock, dest = (self.back, self.plant) if direction == "to_plant" else (self.front, self.client)
        if dest is None:
            return
        c = self.counts[direction]
        with self._lock:
            u = self._rng.random()
            if u < self.drop:
                c["dropped"] += 1
                return
            out = [data]
            if u < self.drop + self.duplicate:
                out = [data, data]
                c["duplicated"] += 1
            elif u < self.drop + self.duplicate + self.reorder and self._held[direction] is None:
                self._held[direction] = data
                c["reordered"] += 1
                return
            held = self._held[direction]
            if held is not None:
                out.append(held)  # the held one goes after the newer one
                self._held[direction] = None
            for d in out:
                try:
                    sock.sendto(d, dest)
                    c["forwarded"] += 1
                except OSError:
                    pass

    def _serve(self) -> None:
        end = time.monotonic() + self.lifetime
        socks = [self.front, self.back]
        while not self._stop.is_set() and time.monotonic() < end:
            try:
                ready, _, _ = select.select(socks, [], [], 0.02)
            except (OSError, ValueError):  # closed under us
                return
            for s in ready:
                try:
                    data, addr = s.recvfrom(65536)
                except OSError:
                    continue
                if s is self.front:
                    if self.client is None:
                        self.client = addr
                    if addr == self.client:
                        self._forward("to_plant", data)
                elif addr == self.plant:
                    self._forward("to_controller", data)
