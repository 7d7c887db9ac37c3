# SPDX-License-Identifier: GPL-3.0-or-later
"""TDoA3 codec: golden bytes written from docs/lps_tdoa3.md §2.1, round trips, errors."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator.codecs import tdoa3
from emulator.codecs.mac import anchor_header
from emulator.codecs.tdoa3 import RemoteEntry, Tdoa3Packet
from emulator.errors import DecodeError

# Anchor 2, seq 0x45, 8 remote entries (4 with distance, 4 without), appended LPP position.
EIGHT_REMOTES_PAYLOAD = bytes.fromhex(
    "30"           # type 0x30
    "45"           # seq 0x45
    "efcdab89"     # txTimeStamp 0x89ABCDEF
    "08"           # remoteCount 8
    "00" "c4" "04030201" "e880"  # [0] id 0, hasDistance | seq 0x44, rx 0x01020304, tof 33000
    "01" "7f" "ffffffff"         # [1] id 1, seq 0x7F, rx 0xFFFFFFFF, no distance
    "03" "80" "01000000" "ffff"  # [2] id 3, hasDistance | seq 0, rx 1, tof 0xFFFF
    "04" "10" "40302010"         # [3] id 4, seq 0x10, rx 0x10203040
    "05" "81" "efbeadde" "b880"  # [4] id 5, hasDistance | seq 1, rx 0xDEADBEEF, tof 32952
    "06" "02" "00000000"         # [5] id 6, seq 2, rx 0 (the tag ignores it, still well-formed)
    "07" "83" "ffffff7f" "0000"  # [6] id 7, hasDistance | seq 3, rx 0x7FFFFFFF, tof 0
    "fe" "7e" "00000080"         # [7] id 254, seq 0x7E, rx 0x80000000
    "f0" "01"      # LPP short header, type anchor position
    "0000803f"     # x = 1.0
    "000020c0"     # y = -2.5
    "0000003f"     # z = 0.5
)
EIGHT_REMOTES = Tdoa3Packet(
    seq=0x45,
    tx_time=0x89ABCDEF,
    remotes=(
        RemoteEntry(0, 0x44, 0x01020304, 33000),
        RemoteEntry(1, 0x7F, 0xFFFFFFFF),
        RemoteEntry(3, 0x00, 0x00000001, 0xFFFF),
        RemoteEntry(4, 0x10, 0x10203040),
        RemoteEntry(5, 0x01, 0xDEADBEEF, 32952),
        RemoteEntry(6, 0x02, 0x00000000),
        RemoteEntry(7, 0x03, 0x7FFFFFFF, 0),
        RemoteEntry(254, 0x7E, 0x80000000),
    ),
    position=(1.0, -2.5, 0.5),
)

NO_REMOTES_PAYLOAD = bytes.fromhex(
    "30"        # type 0x30
    "7f"        # seq 127
    "00000000"  # txTimeStamp 0
    "00"        # remoteCount 0, no LPP
)


def test_eight_remotes_golden() -> None:
    assert len(EIGHT_REMOTES_PAYLOAD) == 7 + 4 * 8 + 4 * 6 + 14
    assert tdoa3.encode_payload(EIGHT_REMOTES) == EIGHT_REMOTES_PAYLOAD
    assert tdoa3.decode_payload(EIGHT_REMOTES_PAYLOAD) == EIGHT_REMOTES
    frame = tdoa3.encode_frame(2, EIGHT_REMOTES)
    assert frame == anchor_header(2).encode() + EIGHT_REMOTES_PAYLOAD
    assert frame[13] == 2
    assert len(frame) == 21 + 77


def test_full_entries_give_the_facts_frame_length() -> None:
    """docs/lps_tdoa3.md §2.1: 8 full entries + LPP = 85-byte payload, 106-byte frame (without FCS)."""
    packet = Tdoa3Packet(1, 2, tuple(RemoteEntry(i, i, i, 40000) for i in range(8)), (0.0, 0.0, 0.0))
    assert len(tdoa3.encode_frame(0, packet)) == 106


def test_no_remotes_golden() -> None:
    packet = Tdoa3Packet(seq=127, tx_time=0)
    assert tdoa3.encode_payload(packet) == NO_REMOTES_PAYLOAD
    assert tdoa3.decode_payload(NO_REMOTES_PAYLOAD) == packet
    with_position = NO_REMOTES_PAYLOAD + bytes.fromhex("f001" "00000000" "0000803f" "000080bf")
    assert tdoa3.decode_payload(with_position) == Tdoa3Packet(127, 0, (), (0.0, 1.0, -1.0))


def test_header_seq_bit7_is_masked_like_the_tag() -> None:
    assert tdoa3.decode_payload(bytes.fromhex("30ff0000000000")).seq == 0x7F


def test_positions_decode_as_float32_values() -> None:
    packet = Tdoa3Packet(0, 0, (), (0.1, 2.2, 3.3))
    decoded = tdoa3.decode_payload(tdoa3.encode_payload(packet)).position
    assert decoded == tuple(struct.unpack("<3f", struct.pack("<3f", 0.1, 2.2, 3.3)))
    assert decoded != (0.1, 2.2, 3.3)


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b"", "tdoa3.header"),
        (NO_REMOTES_PAYLOAD[:6], "tdoa3.header"),
        (bytes.fromhex("31 01 00000000 00"), "tdoa3.type"),
        (bytes.fromhex("30 01 00000000 09") + bytes(54), "tdoa3.remote_count"),
        (EIGHT_REMOTES_PAYLOAD[:7], "tdoa3.remotes[0]"),
        (EIGHT_REMOTES_PAYLOAD[:8], "tdoa3.remotes[0]"),
        (EIGHT_REMOTES_PAYLOAD[:12], "tdoa3.remotes[0].rx_time"),
        (EIGHT_REMOTES_PAYLOAD[:14], "tdoa3.remotes[0].tof"),
        (EIGHT_REMOTES_PAYLOAD[:7 + 8 + 6 + 8 + 6 + 8 + 6 + 8 + 1], "tdoa3.remotes[7]"),
        (bytes.fromhex("30 01 00000000 03") + bytes.fromhex("01 02 03040506") * 2, "tdoa3.remotes[2]"),
        (EIGHT_REMOTES_PAYLOAD[:-14] + b"\xf1", "tdoa3.lpp.header"),
        (EIGHT_REMOTES_PAYLOAD[:-13], "tdoa3.lpp.type"),
        (EIGHT_REMOTES_PAYLOAD[:-14] + bytes.fromhex("f002") + bytes(12), "tdoa3.lpp.type"),
        (EIGHT_REMOTES_PAYLOAD[:-1], "tdoa3.lpp.position"),
        (EIGHT_REMOTES_PAYLOAD + b"\x00", "tdoa3.lpp.position"),
        (NO_REMOTES_PAYLOAD + b"\x00", "tdoa3.lpp.header"),
    ],
)
def test_decode_errors_name_the_field(payload: bytes, field: str) -> None:
    with pytest.raises(DecodeError) as info:
        tdoa3.decode_payload(payload)
    assert info.value.field == field


def _remote(**changes: object) -> Tdoa3Packet:
    fields: dict[str, object] = {"anchor_id": 1, "seq": 2, "rx_time": 3, "tof": 4}
    fields.update(changes)
    return Tdoa3Packet(0, 0, (RemoteEntry(9, 1, 1), RemoteEntry(**fields)))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("packet", "field"),
    [
        (Tdoa3Packet(128, 0), "tdoa3.seq"),
        (Tdoa3Packet(-1, 0), "tdoa3.seq"),
        (Tdoa3Packet(0, 1 << 32), "tdoa3.tx_time"),
        (Tdoa3Packet(0, 0, tuple(RemoteEntry(i, 0, 0) for i in range(9))), "tdoa3.remotes"),
        (_remote(anchor_id=256), r"tdoa3.remotes\[1\].anchor_id"),
        (_remote(seq=128), r"tdoa3.remotes\[1\].seq"),
        (_remote(rx_time=-1), r"tdoa3.remotes\[1\].rx_time"),
        (_remote(tof=0x10000), r"tdoa3.remotes\[1\].tof"),
        (Tdoa3Packet(0, 0, (), (0.0, 1e39, 0.0)), r"tdoa3.position\[1\]"),
        (Tdoa3Packet(0, 0, (), (0.0, 1.0)), "tdoa3.position"),  # type: ignore[arg-type]
        # Ill-typed values name their field too, the packing compiled or not (emulator/codecs/pack.py).
        (Tdoa3Packet(1.5, 0), "tdoa3.seq"),  # type: ignore[arg-type]
        (Tdoa3Packet(0, "0"), "tdoa3.tx_time"),  # type: ignore[arg-type]
        (_remote(rx_time=3.0), r"tdoa3.remotes\[1\].rx_time"),
        (Tdoa3Packet(0, 0, (), (0.0, "1", 0.0)), r"tdoa3.position\[1\]"),  # type: ignore[arg-type]
    ],
)
def test_encode_errors_name_the_field(packet: Tdoa3Packet, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        tdoa3.encode_payload(packet)


def test_encode_frame_rejects_bad_anchor_id() -> None:
    with pytest.raises(ValueError, match=r"^mac\.anchor_id: "):
        tdoa3.encode_frame(256, Tdoa3Packet(0, 0))


FLOAT32 = st.floats(width=32, allow_nan=False)
remote_entries = st.builds(
    RemoteEntry,
    anchor_id=st.integers(0, 255),
    seq=st.integers(0, 127),
    rx_time=st.integers(0, 0xFFFFFFFF),
    tof=st.none() | st.integers(0, 0xFFFF),
)
tdoa3_packets = st.builds(
    Tdoa3Packet,
    seq=st.integers(0, 127),
    tx_time=st.integers(0, 0xFFFFFFFF),
    remotes=st.lists(remote_entries, max_size=8).map(tuple),
    position=st.none() | st.tuples(FLOAT32, FLOAT32, FLOAT32),
)


@given(tdoa3_packets)
def test_packet_round_trip(packet: Tdoa3Packet) -> None:
    payload = tdoa3.encode_payload(packet)
    assert tdoa3.decode_payload(payload) == packet
    assert len(payload) == 7 + sum(6 if r.tof is None else 8 for r in packet.remotes) + (
        0 if packet.position is None else 14
    )


def _is_not_nan(four: bytes) -> bool:
    (value,) = struct.unpack("<f", four)
    return bool(value == value)


def _bytes(n: int) -> st.SearchStrategy[bytes]:
    return st.binary(min_size=n, max_size=n)


@st.composite
def tdoa3_payload_bytes(draw: st.DrawFn) -> bytes:
    """Valid payloads assembled byte by byte, independently of the encoder."""
    count = draw(st.integers(0, 8))
    out = bytes([0x30, draw(st.integers(0, 127))]) + draw(_bytes(4)) + bytes([count])
    for _ in range(count):
        seq_byte = draw(st.integers(0, 255))
        out += draw(_bytes(1)) + bytes([seq_byte]) + draw(_bytes(4))
        if seq_byte & 0x80:
            out += draw(_bytes(2))
    if draw(st.booleans()):
        out += b"\xf0\x01" + b"".join(draw(_bytes(4).filter(_is_not_nan)) for _ in range(3))
    return out


@given(tdoa3_payload_bytes())
def test_bytes_round_trip(payload: bytes) -> None:
    assert tdoa3.encode_payload(tdoa3.decode_payload(payload)) == payload
