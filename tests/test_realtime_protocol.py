"""The datagram protocol (docs/protocol.md): hand-written byte strings, the documented
tables against the dtypes, malformed datagrams, sequence numbers, timing summaries."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import cdpr
from cdpr._kinematics_kernels import cable_lengths_at
from cdpr._model import robot_model
from cdpr.messages import Command
from cdpr.realtime import protocol as P
from cdpr.realtime.link import SequenceTracker, parse_udp_url
from cdpr.realtime.plant_server import safe_command
from cdpr.realtime.timing import TimingRecord, summarize
from cdpr.sim import OwnPlant

DOC = Path(__file__).resolve().parents[1] / "docs" / "protocol.md"


def h(text: str) -> bytes:
    """Bytes from hex written with spaces and line breaks."""
    return bytes.fromhex("".join(text.split()))


# float64 little-endian, written out by hand
F = {0.0: "00 00 00 00 00 00 00 00", 0.25: "00 00 00 00 00 00 d0 3f", 0.5: "00 00 00 00 00 00 e0 3f",
     1.0: "00 00 00 00 00 00 f0 3f", 1.5: "00 00 00 00 00 00 f8 3f", 2.0: "00 00 00 00 00 00 00 40",
     3.0: "00 00 00 00 00 00 08 40", 4.0: "00 00 00 00 00 00 10 40", -1.0: "00 00 00 00 00 00 f0 bf",
     0.001: "fc a9 f1 d2 4d 62 50 3f", 1e-4: "2d 43 1c eb e2 36 1a 3f"}
NAN = "00 00 00 00 00 00 f8 7f"

HELLO = h("43 44 50 52  02 00  01  03  04  00  28 00  01 00 00 00" + F[0.25]
          + F[0.001] + "01 00 00 00  00 00 00 00")
# STATE, m = 2, n = 3: 96 + 32 + 48 = 176 bytes (0xb0)
STATE = h("43 44 50 52  02 00  02  02  03  00  b0 00  05 00 00 00" + F[1.0]
          + "03 00 00 00  02 00 00 00" + F[0.5] + "04 00 00 00  04 00 00 00" + F[0.25]
          + "0a 00 00 00  01 00 00 00  02 00 00 00  03 00 00 00  04 00 00 00  05 00 00 00  06 00 00 00  07 00 00 00"
          + "08 00 00 00  00 00 00 00"
          + F[1.0] + F[-1.0] + F[0.5] + F[0.25] + F[1.0] + F[2.0] + F[3.0] + F[4.0] + F[0.5] + F[1.5])
# COMMAND, n = 2, length mode: 48 + 32 = 80 bytes (0x50); the example of docs/protocol.md with n = 2
COMMAND = h("43 44 50 52  02 00  03  00  02  00  50 00  07 00 00 00" + F[0.5]
            + "03 00 00 00  06 00 00 00" + F[1e-4] + "01 00 00 00  00 00 00 00"
            + F[1.0] + F[2.0] + F[0.5] + F[1.5])
COMMAND_FORCE = h("43 44 50 52  02 00  03  00  02  00  50 00  08 00 00 00" + F[0.5]
                  + "04 00 00 00  07 00 00 00" + F[0.0] + "00 00 00 00  01 00 00 00"
                  + F[3.0] + F[4.0] + NAN + NAN)
BYE = h("43 44 50 52  02 00  04  03  04  00  20 00  09 00 00 00" + F[2.0] + "01 00 00 00  00 00 00 00")
REFUSE = h("43 44 50 52  02 00  05  03  04  00  60 00  02 00 00 00" + F[0.0] + "03 00 00 00  00 00 00 00"
           + "6e 6f" + "00" * 62)


def test_hello_bytes():
    msg = P.decode(HELLO)
    assert msg == P.Hello(seq=1, stamp=0.25, m=3, n=4, control_period=0.001, winch_mode="length")
    assert P.encode(msg) == HELLO and len(HELLO) == P.message_size(P.Kind.HELLO) == 40


def test_state_bytes():
    msg = P.decode(STATE, m=2, n=3)
    assert isinstance(msg, P.State)
    assert (msg.seq, msg.stamp, msg.step, msg.status, msg.time) == (5, 1.0, 3, P.StateFlag.RUNNING, 0.5)
    assert (msg.applied_seq, msg.echo_seq, msg.echo_rtt) == (4, 4, 0.25)
    assert msg.counters == P.LinkCounters(10, 1, 2, 3, 4, 5, 6, 7, 8)
    assert msg.pose.tolist() == [1.0, -1.0] and msg.twist.tolist() == [0.5, 0.25]
    assert msg.lengths.tolist() == [1.0, 2.0, 3.0] and msg.tensions.tolist() == [4.0, 0.5, 1.5]
    assert msg.has(P.StateFlag.RUNNING) and not msg.has(P.StateFlag.SAFE)
    assert P.encode(msg) == STATE and len(STATE) == P.message_size(P.Kind.STATE, 2, 3) == 176


def test_command_bytes():
    msg = P.decode(COMMAND, n=2)
    assert isinstance(msg, P.CommandMessage)
    assert (msg.seq, msg.stamp, msg.for_step, msg.state_seq, msg.hold) == (7, 0.5, 3, 6, 1e-4)
    assert (msg.winch_mode, msg.status) == ("length", 0)
    assert msg.tensions.tolist() == [1.0, 2.0] and msg.rest_lengths.tolist() == [0.5, 1.5]
    assert P.encode(msg) == COMMAND
    force = P.decode(COMMAND_FORCE, n=2)
    assert isinstance(force, P.CommandMessage)
    assert (force.winch_mode, force.status, force.tensions.tolist()) == ("force", 1, [3.0, 4.0])
    assert np.all(np.isnan(force.rest_lengths))
    assert P.encode(force) == COMMAND_FORCE


def test_bye_and_refuse_bytes():
    bye = P.decode(BYE)
    assert bye == P.Bye(seq=9, stamp=2.0, reason=P.ByeReason.STOPPED, m=3, n=4)
    assert P.encode(bye) == BYE
    ref = P.decode(REFUSE)
    assert ref == P.Refuse(seq=2, stamp=0.0, reason=P.RefuseReason.WINCH_MODE, text="no", m=3, n=4)
    assert P.encode(ref) == REFUSE


def test_refuse_text_is_cut_on_a_character_boundary():
    msg = P.Refuse(1, 0.0, 1, "é" * 40, 3, 4)  # 80 bytes of UTF-8: cut to 64, never mid-character
    back = P.decode(P.encode(msg))
    assert isinstance(back, P.Refuse) and back.text == "é" * 32


def _doc_tables() -> dict[str, list[tuple[str, str, str]]]:
    """(offset, bytes, field) rows of each kind's table in docs/protocol.md."""
    tables: dict[str, list[tuple[str, str, str]]] = {}
    current = None
    for line in DOC.read_text(encoding="utf-8").splitlines():
        head = re.match(r"## (Header|HELLO|STATE|ENCODER STATE|COMMAND|TORQUE COMMAND|BYE|REFUSE)\b", line)
        if head:
            current = head.group(1)
            tables[current] = []
            continue
        if line.startswith("## "):
            current = None
        if current and line.startswith("|") and not line.startswith("|---") and not line.startswith("| offset"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            tables[current].append((cells[0], cells[1], cells[3]))
    return tables


def _value(expr: str, m: int, n: int) -> int:
    terms = expr.replace(" ", "").split("+")
    total = 0
    for t in terms:
        k = re.fullmatch(r"(\d+)([mn]?)", t)
        assert k, expr
        total += int(k.group(1)) * ({"m": m, "n": n}[k.group(2)] if k.group(2) else 1)
    return total


@pytest.mark.parametrize("m,n", [(2, 3), (3, 4), (6, 8)])
def test_documented_tables_are_the_dtypes(m, n):
    tables = _doc_tables()
    dtypes = {"Header": P.header_dtype(), "HELLO": P.hello_dtype(), "STATE": P.state_dtype(m, n),
              "ENCODER STATE": P.encoder_state_dtype(m, n),
              "COMMAND": P.command_dtype(n), "TORQUE COMMAND": P.torque_command_dtype(n), "BYE": P.bye_dtype(),
              "REFUSE": P.refuse_dtype()}
    for kind, dt in dtypes.items():
        rows = tables[kind]
        documented = {}
        for off, size, name in rows:
            if name:
                documented[name] = (_value(off, m, n), _value(size, m, n))
        payload = {k: v for k, v in dt.fields.items() if kind == "Header" or v[1] >= P.HEADER_SIZE}
        assert set(documented) == set(payload), kind
        for name, (sub, off) in payload.items():
            assert documented[name] == (off, sub.itemsize), (kind, name)
        assert rows[-1] and _value(rows[-1][0], m, n) + _value(rows[-1][1], m, n) == dt.itemsize


def test_worked_example_in_the_document():
    text = DOC.read_text(encoding="utf-8")
    assert "**208 bytes**" in text and "**112 bytes**" in text
    assert P.message_size(P.Kind.STATE, 3, 4) == 208 and P.message_size(P.Kind.COMMAND, 0, 4) == 112
    msg = P.CommandMessage(7, 0.5, 3, 6, 1e-4, "length", 0, np.array([1.0, 2.0, 3.0, 4.0]), np.full(4, 0.5))
    data = P.encode(msg)
    assert data[:16] == h("43 44 50 52 02 00 03 00 04 00 70 00 07 00 00 00")
    assert data[16:48] == h(F[0.5] + "03 00 00 00 06 00 00 00" + F[1e-4] + "01 00 00 00 00 00 00 00")
    # the same for torque winches, 0.25 N m on every motor (version 4)
    torque = P.encode(P.CommandMessage(7, 0.5, 3, 6, 1e-4, "torque", 0, np.array([1.0, 2.0, 3.0, 4.0]),
                                       np.full(4, math.nan), np.full(4, 0.25)))
    assert torque[:16] == h("43 44 50 52 04 00 03 00 04 00 70 00 07 00 00 00")
    assert torque[16:48] == h(F[0.5] + "03 00 00 00 06 00 00 00" + F[1e-4] + "02 00 00 00 00 00 00 00")
    assert torque[48:80] == data[48:80] and torque[80:] == h(F[0.25] * 4)
    assert "`43 44 50 52 04 00 03 00 04 00 70 00 07 00 00 00`" in text and "`02 00 00 00 00 00 00 00`" in text


@pytest.mark.parametrize("data,reason", [
    (HELLO[:10], "size"),
    (b"CDPX" + HELLO[4:], "magic"),
    (HELLO[:4] + b"\x01\x00" + HELLO[6:], "version"),
    (HELLO[:6] + b"\x09" + HELLO[7:], "kind"),
    (HELLO + b"\x00", "length"),
    (STATE[:-8], "length"),
    (HELLO[:10] + b"\x29\x00" + HELLO[12:], "length"),
    (HELLO[:32] + b"\x07\x00\x00\x00" + HELLO[36:], "value"),
    (HELLO[:24] + h(F[0.0]) + HELLO[32:], "value"),
    (HELLO[:24] + h(NAN) + HELLO[32:], "value"),
])
def test_malformed(data, reason):
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(data)
    assert exc.value.reason == reason and exc.value.reason in P.MALFORMED_REASONS


def test_dimensions_of_the_session():
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(STATE, m=3, n=3)
    assert exc.value.reason == "dimensions"
    with pytest.raises(P.ProtocolError) as exc:
        P.decode(COMMAND, n=4)
    assert exc.value.reason == "dimensions"


def test_garbage_never_raises_anything_else():
    rng = np.random.default_rng(12)
    valid = [HELLO, STATE, COMMAND, BYE, REFUSE]
    refused = 0
    for i in range(3000):
        if i % 2:
            data = bytearray(valid[i % len(valid)])
            for _ in range(int(rng.integers(1, 4))):
                data[int(rng.integers(len(data)))] = int(rng.integers(256))
            data = bytes(data[: int(rng.integers(len(data) + 1))]) if i % 3 == 0 else bytes(data)
        else:
            data = rng.bytes(int(rng.integers(0, 300)))
        try:
            P.decode(data, m=2, n=3)
        except P.ProtocolError as exc:
            assert exc.reason in P.MALFORMED_REASONS
            refused += 1
    assert refused > 1500


def test_encode_refuses_what_does_not_fit():
    with pytest.raises(ValueError, match="seq"):
        P.encode(P.Bye(2 ** 32, 0.0))
    with pytest.raises(ValueError, match="rest_lengths"):
        P.encode(P.CommandMessage(1, 0.0, 0, 0, 0.0, "force", 0, np.zeros(3), np.zeros(2)))
    with pytest.raises(TypeError):
        P.encode("hello")  # type: ignore[arg-type]


def test_sequence_tracker():
    t = SequenceTracker()
    verdicts = [t.observe(s) for s in [1, 2, 2, 4, 3, 7, 3]]
    assert verdicts == ["new", "new", "duplicate", "new", "out_of_order", "new", "duplicate"]
    assert (t.duplicated, t.out_of_order, t.lost, t.highest) == (2, 1, 2, 7)  # 5 and 6 never came


def test_sequence_tracker_is_bounded():
    t = SequenceTracker()
    for s in range(1, 20000, 2):  # every other number lost
        t.observe(s)
    assert t.lost == 9999 and len(t._seen) <= 2 * SequenceTracker.WINDOW + 1
    assert t.observe(3) == "out_of_order"  # far too old to tell: never counted as new


def test_timing_summary():
    rec = TimingRecord(0.001)
    nan = math.nan
    rows = [(0, 0.0, 0.0, 0.00002, False), (1, 0.001, 0.00101, 0.00103, False),
            (-1, 0.002, nan, nan, True),                # an empty slot: state 2 not there in time
            (2, 0.002, 0.00265, 0.00310, True),         # it came late and its command left late
            (3, 0.003, 0.00301, 0.00303, False),
            (5, 0.005, 0.005, 0.00502, False)]          # state 4 never came
    for r in rows:
        rec.add(*r)
    rec.set_rtt(0, 5e-5)
    rec.set_rtt(4, 7e-5)
    a = rec.arrays()
    np.testing.assert_allclose(a["period_error"], [nan, 1e-5, nan, 6.4e-4, -6.4e-4, -1e-5], atol=1e-12)
    s = rec.summary()
    assert (s["steps"], s["cycles"], s["empty_slots"], s["deadline_misses"]) == (6, 6, 1, 2)
    assert s["deadline_miss_fraction"] == pytest.approx(2 / 6)
    assert s["period_error_us"]["max"] == pytest.approx(640.0) and s["period_error_us"]["count"] == 4
    assert s["compute_us"]["median"] == pytest.approx(20.0) and s["compute_us"]["count"] == 5
    assert s["rtt_us"]["count"] == 2 and s["rtt_us"]["max"] == pytest.approx(70.0)
    assert rec.csv_text().splitlines()[0] == "step,scheduled,start,sent,period_error,compute,rtt,missed"
    assert len(rec.csv_text().splitlines()) == 7
    empty = summarize([math.nan])
    assert empty["count"] == 0 and math.isnan(empty["median"])


def test_parse_udp_url():
    assert parse_udp_url("udp://127.0.0.1:5005") == ("127.0.0.1", 5005)
    assert parse_udp_url("udp://localhost:80") == ("127.0.0.1", 80)
    for bad in ["tcp://127.0.0.1:5", "udp://127.0.0.1", "udp://127.0.0.1:0", "udp://127.0.0.1:70000",
                "udp://:5005", "udp://no-such-host.invalid:5005"]:
        with pytest.raises(ValueError, match="--plant"):
            parse_udp_url(bad)


def test_safe_command():
    robot = cdpr.models.load("paper_planar")
    x = np.array([0.55, 0.52, 0.01])
    held = Command(np.full(4, 3.0), np.full(4, 0.4), "length")
    plant = OwnPlant(robot, "length")
    plant.reset(x)
    assert safe_command(plant, held, None) is held
    safe = safe_command(plant, held, 5.0)
    model = robot_model(robot)
    np.testing.assert_allclose(safe.rest_lengths, cable_lengths_at(model, x) - 5.0 / model.stiffness)
    assert safe.mode == "length" and safe.tensions.tolist() == [5.0] * 4
    force = safe_command(OwnPlant(robot, "force"), Command(np.ones(4), None, "force"), 7.0)
    assert force.rest_lengths is None and force.tensions.tolist() == [7.0] * 4
