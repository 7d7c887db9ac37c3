# SPDX-License-Identifier: GPL-3.0-or-later
"""hil.link.frames against firmware/LINK_FRAMES.md: golden vectors (the same as the C suite's),
round trips, fragmentation sizes, and the reassembler's loss/reorder/orphan/malformed handling."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emulator.codecs.mac import anchor_header_bytes
from emulator.errors import DecodeError
from hil.link import frames as lf

SPEC = Path(__file__).resolve().parents[2] / "firmware" / "LINK_FRAMES.md"

P2P_17 = bytes.fromhex("0000000000000000000000000017cf000000000000f1f10000803f0000004000004040")
P2P_26 = bytes(13) + b"\x26\xcf" + bytes(6) + b"\xf1\xf1" + bytes(12)


def tdoa3_vector() -> bytes:
    pl = bytes([0x30, 9]) + struct.pack("<I", 0x11223344) + bytes([3])
    pl += bytes([0, 5 | 0x80]) + struct.pack("<IH", 0xAABBCCDD, 0x8123)
    pl += bytes([1, 6]) + struct.pack("<I", 0x01020304)
    pl += bytes([2, 7 | 0x80]) + struct.pack("<IH", 0x05060708, 0x8100)
    pl += bytes([0xF0, 0x01]) + struct.pack("<3f", 1.5, -2.0, 0.25)
    return anchor_header_bytes(3) + pl


GOLDEN: list[tuple[lf.Message, int, list[str]]] = [
    (lf.Hello(caps=0x30, lockstep=True), 0, ["01 00 02 30 00 01"]),
    (lf.Advance(1_000_000), 5, ["02 05 40 42 0f 00 00 00 00 00"]),
    (lf.UwbRx(P2P_17, 0x0123456789, 1000), 7,
     ["12 07 0f 89 67 45 23 01 e8 03 00 17 f1 f1 00 00 80 3f 00 00 00 40 00 00 40 40"]),
    (lf.UwbRx(tdoa3_vector(), 0xFFFFFFFFFF, 0), 200,
     ["13 c8 29 ff ff ff ff ff 00 00 00 03 09 44 33 22 11 03 00 85 dd cc bb aa 23 81 01 06 04 03",
      "7f c9 02 01 02 87 08 07 06 05 00 81 00 00 c0 3f 00 00 00 c0 00 00 80 3e"]),
    (lf.UwbRx(tdoa3_vector()[:-14], 0xFFFFFFFFFF, 0), 200,
     ["11 c8 1e ff ff ff ff ff 00 00 00 03 30 09 44 33 22 11 03 00 85 dd cc bb aa 23 81 01 06 04",
      "7f c9 03 02 01 02 87 08 07 06 05 00 81"]),
    (lf.UwbTx(P2P_26, 0x10, 2500), 1,
     ["92 01 0f 10 00 00 00 00 c4 09 00 00 00 26 f1 f1 00 00 00 00 00 00 00 00 00 00 00 00"]),
    (lf.ErrorReport(lf.ErrorCode.SEQ_GAP, 0x7F, 3, 5, 1), 2, ["84 02 01 7f 03 05 01 00"]),
    (lf.HelloAck(2, 0x3F, True, 0x26, 123456), 0, ["81 00 02 3f 00 01 26 40 e2 01 00 00 00 00 00"]),
    (lf.Ack(1_000_000, 3, 0xDEADBEEF, 1, 0, 2, 7), 4,
     ["82 04 40 42 0f 00 00 00 00 00 03 00 00 00 ef be ad de 01 00 00 00 02 00 00 00 07 00 00 00"]),
    (lf.Setpoint(7, 999_500, lf.SetpointKind.VELOCITY, 1, True, (0.5, -0.25, 0.0), 1.5), 5,
     ["85 05 07 00 00 00 4c 40 0f 00 00 02 01 01 00 00 00 3f 00 00 80 be 00 00 00 00 00 00 c0 3f"]),
]


def direction_of(msg: lf.Message) -> lf.Direction:
    return lf.DOWN if isinstance(msg, lf.Hello | lf.Advance | lf.IdealPos | lf.UwbRx | lf.Table) else lf.UP


@pytest.mark.parametrize(("msg", "seq", "packets"), GOLDEN)
def test_golden_vectors_encode_and_decode(msg: lf.Message, seq: int, packets: list[str]) -> None:
    want = [bytes.fromhex(p) for p in packets]
    assert lf.encode(msg, seq) == want
    r = lf.Reassembler(direction_of(msg))
    out = [ev for p in want for ev in r.feed(p)]
    assert out == [msg]


def test_golden_vectors_are_the_specs() -> None:
    """Every vector of this suite is written, byte for byte, in LINK_FRAMES.md §8."""
    spec = SPEC.read_text(encoding="utf-8")
    section = spec[spec.index("## 8. Golden vectors"):]
    written = {m.group(1).replace(" ", "") for m in re.finditer(r"`([0-9a-f ]{4,})`", section)}
    for _msg, _seq, packets in GOLDEN:
        for p in packets:
            assert p.replace(" ", "") in written
    assert P2P_17.hex() in written


def test_spec_type_table_lengths_match_the_decoder() -> None:
    spec = SPEC.read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| 0x([0-9A-F]{2}) \| (?:up|down) \| \w+ \| (\d+) \|$", spec, re.M))
    lengths = {int(k, 16): int(v) for k, v in rows.items()}
    assert lengths == {0x01: 6, 0x02: 10, 0x03: 29, 0x81: 15, 0x82: 30, 0x83: 5, 0x84: 8, 0x85: 30}
    assert len(lf.encode(lf.IdealPos(1, (1, 2, 3), (4, 5, 6)), 0)[0]) == lengths[0x03]
    assert len(lf.encode(lf.TableResult(-3, 900), 0)[0]) == lengths[0x83]


def test_header_elision_forms() -> None:
    assert lf.frame_form(tdoa3_vector()) is lf.Form.TDOA3
    without_position = tdoa3_vector()[:-14]
    assert lf.frame_form(without_position) is lf.Form.ANCHOR
    tdoa2_like = tdoa3_vector()[:21] + b"\x22" + tdoa3_vector()[22:]  # another type byte: form 1
    assert lf.frame_form(tdoa2_like) is lf.Form.ANCHOR
    shortest = anchor_header_bytes(9) + b"\x30\xf0\x01" + bytes(12)  # the type and the position only
    assert lf.frame_form(shortest) is lf.Form.TDOA3
    assert lf.frame_form(shortest[:-1]) is lf.Form.ANCHOR
    assert lf.frame_form(P2P_17) is lf.Form.P2P
    hybrid = bytes(P2P_17[:5]) + b"\xff" + P2P_17[6:]   # a destination byte set: not the template
    assert lf.frame_form(hybrid) is lf.Form.RAW
    for frame in (tdoa3_vector(), without_position, tdoa2_like, shortest, shortest[:-1], P2P_17, hybrid):
        form, body = lf.elide(frame)
        assert lf.rebuild(form, body) == frame
    assert len(lf.elide(P2P_17)[1]) == 15
    assert len(lf.elide(tdoa3_vector())[1]) == len(lf.elide(without_position)[1]) + 14 - 3
    assert len(lf.elide(shortest)[1]) == 13
    with pytest.raises(DecodeError, match=r"uwb\.body_len"):
        lf.rebuild(lf.Form.TDOA3, bytes(12))
    with pytest.raises(DecodeError, match=r"uwb\.body_len"):
        lf.rebuild(lf.Form.ANCHOR, b"\x01")
    with pytest.raises(ValueError, match="frame"):
        lf.elide(bytes(21))


@pytest.mark.parametrize(("remotes", "packets", "form1_packets"),
                         [(3, 2, 2), (5, 3, 3), (7, 3, 4), (8, 4, 4)])
def test_anchor_frame_packet_counts(remotes: int, packets: int, form1_packets: int) -> None:
    """§7: a TDoA3 anchor frame with r remotes (all with distance) and its position (form 3); the
    same bytes with anything but the LPP position at the end take form 1."""
    payload = bytes([0x30, 1, 0, 0, 0, 0, remotes]) + bytes(8 * remotes) + b"\xf0\x01" + bytes(12)
    frame = anchor_header_bytes(4) + payload
    assert len(lf.encode(lf.UwbRx(frame, 1, 1), 0)) == packets
    other_tail = frame[:-14] + bytes(14)
    assert len(lf.encode(lf.UwbRx(other_tail, 1, 1), 0)) == form1_packets


def test_table_fragments_and_limits() -> None:
    blob = bytes(range(256)) * 16
    pk = lf.encode(lf.Table(blob), 250)
    assert len(pk) == 147 and [p[1] for p in pk[:8]] == [250, 251, 252, 253, 254, 255, 0, 1]
    assert all(len(p) == 30 for p in pk[:-1]) and len(pk[-1]) == 2 + 10
    r = lf.Reassembler(lf.DOWN)
    assert [e for p in pk for e in r.feed(p)] == [lf.Table(blob)]
    with pytest.raises(ValueError, match=r"table\.blob"):
        lf.encode(lf.Table(blob + b"x"), 0)
    with pytest.raises(ValueError, match=r"table\.blob"):
        lf.encode(lf.Table(b""), 0)


@pytest.mark.parametrize(("msg", "field"), [
    (lf.Advance(-1), "advance.t_us"),
    (lf.UwbRx(P2P_17, 1 << 40, 0), "uwb_rx.ticks"),
    (lf.UwbRx(P2P_17, 0, 1 << 24), "uwb_rx.dt_us"),
    (lf.UwbRx(bytes(126), 0, 0), "frame"),
    (lf.Hello(caps=1 << 16), "hello.caps"),
    (lf.IdealPos(0, (0.0, 0.0), (0.0, 0.0, 0.0)), "ideal.pos"),  # type: ignore[arg-type]
    (lf.IdealPos(0, (1e39, 0.0, 0.0), (0.0, 0.0, 0.0)), "ideal.pos"),
])
def test_encoder_errors_name_the_field(msg: lf.Message, field: str) -> None:
    with pytest.raises(ValueError, match=re.escape(field)):
        lf.encode(msg, 0)


def test_sender_numbers_consecutively() -> None:
    s = lf.Sender(254)
    a = s.packets(lf.UwbRx(tdoa3_vector(), 0, 0))
    b = s.packets(lf.Advance(1))
    assert [p[1] for p in a + b] == [254, 255, 0]


def frame_packets(seq: int = 10) -> list[bytes]:
    frame = anchor_header_bytes(9) + bytes([0x30]) + bytes(range(80))
    return lf.encode(lf.UwbRx(frame, 5, 6), seq)


def feed_all(r: lf.Reassembler, packets: list[bytes]) -> list[lf.Message | lf.RxError]:
    return [e for p in packets for e in r.feed(p)]


def codes(events: list[lf.Message | lf.RxError]) -> list[lf.ErrorCode]:
    return [e.code for e in events if isinstance(e, lf.RxError)]


def test_lost_fragment_is_reported_and_never_assembled() -> None:
    pk = frame_packets()
    assert len(pk) == 4
    r = lf.Reassembler(lf.DOWN)
    out = feed_all(r, [pk[0], pk[2], pk[3]])
    assert codes(out) == [lf.ErrorCode.SEQ_GAP, lf.ErrorCode.ORPHAN_CONT, lf.ErrorCode.ORPHAN_CONT]
    assert not [e for e in out if isinstance(e, lf.UwbRx)]
    gap = out[0]
    assert isinstance(gap, lf.RxError) and (gap.expected_seq, gap.rx_seq) == (11, 12)
    assert r.errors == 3 and r.messages == 0


def test_reordered_and_duplicated_fragments() -> None:
    pk = frame_packets()
    r = lf.Reassembler(lf.DOWN)
    out = feed_all(r, [pk[0], pk[2], pk[1], pk[3]])
    assert codes(out) == [lf.ErrorCode.SEQ_GAP, lf.ErrorCode.ORPHAN_CONT, lf.ErrorCode.SEQ_STALE,
                          lf.ErrorCode.ORPHAN_CONT]
    assert r.messages == 0
    r = lf.Reassembler(lf.DOWN)
    out = feed_all(r, [pk[0], pk[1], pk[1], pk[2], pk[3]])
    assert codes(out) == [lf.ErrorCode.SEQ_STALE]
    assert [e for e in out if isinstance(e, lf.UwbRx)] == [lf.UwbRx(anchor_header_bytes(9) + bytes([0x30])
                                                                      + bytes(range(80)), 5, 6)]


def test_interrupted_malformed_unknown_and_resync() -> None:
    pk = frame_packets()
    r = lf.Reassembler(lf.DOWN)
    adv = lf.encode(lf.Advance(7), 13)[0]
    out = feed_all(r, [*pk[:3], adv])
    assert codes(out) == [lf.ErrorCode.INTERRUPTED] and out[-1] == lf.Advance(7)
    r = lf.Reassembler(lf.DOWN)
    out = feed_all(r, [pk[0], pk[1][:-1], pk[2]])
    assert codes(out) == [lf.ErrorCode.MALFORMED, lf.ErrorCode.ORPHAN_CONT]
    assert codes(r.feed(b"\x02")) == [lf.ErrorCode.MALFORMED]
    assert r.expected == 13
    assert codes(r.feed(b"\x55\x0d\x00")) == [lf.ErrorCode.UNKNOWN_TYPE]
    assert codes(r.feed(b"\x82\x0e" + bytes(28))) == [lf.ErrorCode.UNKNOWN_TYPE]  # upstream type downstream
    assert codes(r.feed(b"\x13\x0f\x0c" + bytes(20))) == [lf.ErrorCode.MALFORMED]  # form 3 body 12 < 13
    assert codes(r.feed(b"\x11\x10\x01" + bytes(9))) == [lf.ErrorCode.MALFORMED]  # elided body 1 < 2
    assert codes(r.feed(b"\x7f\x11" + bytes(40))) == [lf.ErrorCode.MALFORMED]     # longer than the MTU
    assert r.expected == 17
    out = r.feed(bytes.fromhex("01 99 02 00 00 00"))
    assert out == [lf.Hello(caps=0, lockstep=False)] and r.expected == 0x9A
    up = lf.Reassembler(lf.UP)
    assert codes(up.feed(lf.encode(lf.Setpoint(1, 2, lf.SetpointKind.POSITION, 0, False, (1, 2, 3), 0), 0)[0]
                         [:11] + b"\x07" + bytes(18))) == [lf.ErrorCode.MALFORMED]  # unknown kind
    with pytest.raises(ValueError, match="direction"):
        lf.Reassembler("sideways")  # type: ignore[arg-type]


def test_every_truncation_of_a_start_packet_is_malformed() -> None:
    first = frame_packets()[0]
    for n in range(2, len(first)):
        r = lf.Reassembler(lf.DOWN)
        assert codes(r.feed(first[:n])) == [lf.ErrorCode.MALFORMED]


frames_st = st.one_of(
    st.binary(min_size=1, max_size=104).map(lambda p: anchor_header_bytes(7) + p),
    st.tuples(st.binary(max_size=89), st.binary(min_size=12, max_size=12)).map(  # form 3
        lambda p: anchor_header_bytes(5) + b"\x30" + p[0] + b"\xf0\x01" + p[1]),
    st.binary(min_size=13, max_size=13).map(lambda p: P2P_17[:21] + b"\xf1" + p),
    st.binary(min_size=22, max_size=125),
)


@settings(max_examples=200, deadline=None)
@given(frames=st.lists(frames_st, min_size=1, max_size=6), seq=st.integers(0, 255),
       drop=st.integers(0, 40), swap=st.integers(0, 40))
def test_faults_never_produce_a_wrong_frame(frames: list[bytes], seq: int, drop: int, swap: int) -> None:
    """Whatever single packet is lost and whatever pair is swapped, every frame that comes out is
    one that was sent, whole, and every fault is reported."""
    sender = lf.Sender(seq)
    hello = sender.packets(lf.Hello())  # sets the receiver's expectation
    packets = [p for f in frames for p in sender.packets(lf.UwbRx(f, len(f), 3))]
    end = sender.packets(lf.Advance(1))  # a loss at the very end shows only with a later packet
    faulty = list(packets)
    if len(faulty) > 1:
        i = swap % (len(faulty) - 1)
        faulty[i], faulty[i + 1] = faulty[i + 1], faulty[i]
    faulty.pop(drop % len(faulty))
    r = lf.Reassembler(lf.DOWN)
    out = feed_all(r, hello + faulty + end)
    got = [e.frame for e in out if isinstance(e, lf.UwbRx)]
    assert all(g in frames for g in got)
    assert len(got) < len(frames)
    assert codes(out)
    clean = lf.Reassembler(lf.DOWN)
    assert [e.frame for e in feed_all(clean, hello + packets) if isinstance(e, lf.UwbRx)] == frames


PLANT_VECTOR = lf.PlantState(2500, (1.25, -2.5, 0.75), (0.5, -0.25, 0.0), (0.2, -0.1, 0.05),
                             (0.9990482, 0.0, 0.0436194, 0.0), (0.01, -0.02, 0.5))
"""§8 vector 12: the body 1.25 m, -2.5 m, 0.75 m up, pitched 5 degrees, turning at 0.5 rad/s."""
PLANT_PACKETS = ["04 09 26 c4 09 00 e2 04 00 3c f6 ff ee 02 00 f4 01 06 ff 00 00 64 00 ce ff 19 00 e0 7f 00",
                 "7f 0a 00 95 05 00 00 0a 00 ec ff f4 01"]


def test_plant_state_golden_vector() -> None:
    """Encodes to §8 vector 12; decodes to the quantised values (within half a unit of what was sent),
    which encode to the same bytes; the vector is written in the specification."""
    want = [bytes.fromhex(p) for p in PLANT_PACKETS]
    assert lf.encode(PLANT_VECTOR, 9) == want
    r = lf.Reassembler(lf.DOWN)
    assert r.feed(want[0]) == []
    [got] = r.feed(want[1])
    assert isinstance(got, lf.PlantState) and got.dt_us == 2500
    units = ((got.pos, PLANT_VECTOR.pos, lf.PLANT_POS_UNIT), (got.vel, PLANT_VECTOR.vel, lf.PLANT_VEL_UNIT),
             (got.acc, PLANT_VECTOR.acc, lf.PLANT_ACC_UNIT), (got.q, PLANT_VECTOR.q, lf.PLANT_Q_UNIT),
             (got.omega, PLANT_VECTOR.omega, lf.PLANT_OMEGA_UNIT))
    for decoded, sent, unit in units:
        assert all(abs(a - b) <= unit / 2 + 1e-12 for a, b in zip(decoded, sent, strict=True))
    assert lf.encode(got, 9) == want
    spec = SPEC.read_text(encoding="utf-8")
    section = spec[spec.index("## 8. Golden vectors"):]
    assert all(f"`{p}`" in section for p in PLANT_PACKETS)


def test_plant_state_saturates_and_refuses() -> None:
    """Out-of-range values clamp to the field's range (never wrap); non-finite ones name the field;
    a body length other than 38 is MALFORMED."""
    big = lf.PlantState(0, (1e5, -1e5, 0.0), (100.0, 0.0, 0.0), (-200.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0),
                        (0.0, 0.0, 99.0))
    r = lf.Reassembler(lf.DOWN)
    [got] = [ev for p in lf.encode(big, 0) for ev in r.feed(p)]
    assert isinstance(got, lf.PlantState)
    assert got.pos[0] == pytest.approx(8388.607) and got.pos[1] == pytest.approx(-8388.608)
    assert got.vel[0] == pytest.approx(32.767) and got.acc[0] == pytest.approx(-65.536)
    assert got.omega[2] == pytest.approx(32.767)
    with pytest.raises(ValueError, match=r"plant\.acc"):
        lf.encode(lf.PlantState(0, (0, 0, 0), (0, 0, 0), (0, float("nan"), 0), (1, 0, 0, 0), (0, 0, 0)), 0)
    with pytest.raises(ValueError, match=r"plant\.dt_us"):
        lf.encode(lf.PlantState(1 << 24, (0, 0, 0), (0, 0, 0), (0, 0, 0), (1, 0, 0, 0), (0, 0, 0)), 0)
    bad = bytearray(bytes.fromhex(PLANT_PACKETS[0].replace(" ", "")))
    bad[2] = 37
    events = lf.Reassembler(lf.DOWN).feed(bytes(bad))
    assert [e.code for e in events if isinstance(e, lf.RxError)] == [lf.ErrorCode.MALFORMED]
