# SPDX-License-Identifier: GPL-3.0-or-later
"""TDoA2 codec: golden bytes written from docs/lps_tdoa3.md §2.2, round trips, errors."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator.codecs import tdoa2
from emulator.codecs.mac import anchor_header
from emulator.codecs.tdoa2 import Tdoa2Packet
from emulator.errors import DecodeError

# Anchor 1's packet: its own slot is index 1 (seq 200 from its 8-bit counter, TX time 0x22222222).
ANCHOR_1_PAYLOAD = bytes.fromhex(
    "22"                                  # type 0x22
    "0a c8 00 03 04 05 06 ff"             # seq[0..7]; seq[1] = 200 is this packet's own seq
    "11111111" "22222222" "00000000" "44444444"   # timestamps[0..3] (uint32 LE); [1] = own TX time
    "05000000" "06000000" "07000000" "ffffffff"   # timestamps[4..7]; [2] = 0: nothing heard from 2
    "e880" "0000" "0000" "e980"           # distances[0..3]: 33000, reserved (own), none, 33001
    "0100" "0200" "0300" "ffff"           # distances[4..7]: 1, 2, 3, 65535
    "f0" "01"                             # LPP short header, anchor position
    "00000000"                            # x = 0.0
    "00008840"                            # y = 4.25
    "000080bf"                            # z = -1.0
)
ANCHOR_1 = Tdoa2Packet(
    seqs=(10, 200, 0, 3, 4, 5, 6, 255),
    timestamps=(0x11111111, 0x22222222, 0, 0x44444444, 5, 6, 7, 0xFFFFFFFF),
    distances=(33000, 0, 0, 33001, 1, 2, 3, 0xFFFF),
    position=(0.0, 4.25, -1.0),
)


def test_golden_with_lpp() -> None:
    assert len(ANCHOR_1_PAYLOAD) == 57 + 14
    assert tdoa2.encode_payload(ANCHOR_1) == ANCHOR_1_PAYLOAD
    assert tdoa2.decode_payload(ANCHOR_1_PAYLOAD) == ANCHOR_1
    assert tdoa2.encode_frame(1, ANCHOR_1) == anchor_header(1).encode() + ANCHOR_1_PAYLOAD


def test_without_lpp() -> None:
    packet = Tdoa2Packet(ANCHOR_1.seqs, ANCHOR_1.timestamps, ANCHOR_1.distances)
    assert tdoa2.encode_payload(packet) == ANCHOR_1_PAYLOAD[:57]
    assert tdoa2.decode_payload(ANCHOR_1_PAYLOAD[:57]) == packet


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b"", "tdoa2.type"),
        (b"\x30" + ANCHOR_1_PAYLOAD[1:], "tdoa2.type"),
        (ANCHOR_1_PAYLOAD[:56], "tdoa2.body"),
        (ANCHOR_1_PAYLOAD[:57] + b"\x00", "tdoa2.lpp.header"),
        (ANCHOR_1_PAYLOAD[:58], "tdoa2.lpp.type"),
        (ANCHOR_1_PAYLOAD[:57] + bytes.fromhex("f003") + bytes(12), "tdoa2.lpp.type"),
        (ANCHOR_1_PAYLOAD[:-4], "tdoa2.lpp.position"),
        (ANCHOR_1_PAYLOAD + b"\xf0", "tdoa2.lpp.position"),
    ],
)
def test_decode_errors_name_the_field(payload: bytes, field: str) -> None:
    with pytest.raises(DecodeError) as info:
        tdoa2.decode_payload(payload)
    assert info.value.field == field


EIGHT = (0,) * 8


@pytest.mark.parametrize(
    ("packet", "field"),
    [
        (Tdoa2Packet((0,) * 7, EIGHT, EIGHT), "tdoa2.seqs"),
        (Tdoa2Packet(EIGHT, (0,) * 9, EIGHT), "tdoa2.timestamps"),
        (Tdoa2Packet((0,) * 9, (0,) * 7, EIGHT), "tdoa2.seqs"),
        (Tdoa2Packet((0, 0, 0, 256, 0, 0, 0, 0), EIGHT, EIGHT), r"tdoa2.seqs\[3\]"),
        (Tdoa2Packet(EIGHT, (0, 0, 0, 0, 0, 0, 0, 1 << 32), EIGHT), r"tdoa2.timestamps\[7\]"),
        (Tdoa2Packet(EIGHT, EIGHT, (-1, 0, 0, 0, 0, 0, 0, 0)), r"tdoa2.distances\[0\]"),
        (Tdoa2Packet(EIGHT, EIGHT, EIGHT, (float("inf"), -3e39, 0.0)), r"tdoa2.position\[1\]"),
    ],
)
def test_encode_errors_name_the_field(packet: Tdoa2Packet, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        tdoa2.encode_payload(packet)


FLOAT32 = st.floats(width=32, allow_nan=False)


def _array(bits: int) -> st.SearchStrategy[tuple[int, ...]]:
    return st.tuples(*[st.integers(0, (1 << bits) - 1)] * 8)


@given(
    st.builds(
        Tdoa2Packet,
        seqs=_array(8),
        timestamps=_array(32),
        distances=_array(16),
        position=st.none() | st.tuples(FLOAT32, FLOAT32, FLOAT32),
    )
)
def test_packet_round_trip(packet: Tdoa2Packet) -> None:
    assert tdoa2.decode_payload(tdoa2.encode_payload(packet)) == packet


@given(
    st.binary(min_size=56, max_size=56),
    st.none() | st.tuples(FLOAT32, FLOAT32, FLOAT32),
)
def test_bytes_round_trip(body: bytes, position: tuple[float, float, float] | None) -> None:
    payload = b"\x22" + body + (b"" if position is None else b"\xf0\x01" + struct.pack("<3f", *position))
    assert tdoa2.encode_payload(tdoa2.decode_payload(payload)) == payload
