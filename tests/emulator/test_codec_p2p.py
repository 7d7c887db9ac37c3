# SPDX-License-Identifier: GPL-3.0-or-later
"""Thesis P2P frame: golden bytes from docs/lps_tdoa3.md §6.1, round trips, leniency, errors."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator.codecs import decode_frame, p2p
from emulator.codecs.mac import MacHeader
from emulator.codecs.p2p import P2pFrame
from emulator.errors import DecodeError

DRONE_17 = bytes.fromhex(
    "0000"               # FCF: zero, MAC80215_PACKET_INIT never called
    "00"                 # seq
    "0000"               # PAN
    "0000000000 000000"  # destination: zero
    "17cf000000 000000"  # source: id 0x17, then CF, then zeros (base 0xCFBC)
    "f1"                 # payload[0] SHORT_P2P
    "f1"                 # payload[1] 0xF1 ("LPP_HEADER+1"), not read by the receiver
    "0000803f"           # x = 1.0
    "000020c0"           # y = -2.5
    "0000c03f"           # z = 1.5
)


def test_golden() -> None:
    frame = P2pFrame(0x17, (1.0, -2.5, 1.5))
    assert len(DRONE_17) == 35
    assert p2p.encode_frame(frame) == DRONE_17
    assert p2p.decode_frame(DRONE_17) == frame
    generic = decode_frame(DRONE_17)
    assert generic.header == MacHeader(0, 0, 0, 0, 0xCF17)
    assert generic.header.source_id == 0x17
    assert generic.body == frame


def test_receiver_ignored_bytes_are_ignored() -> None:
    """Header bytes 0..12, source bytes 14..20 and payload[1] are not read by the fork's receiver."""
    odd = bytes(range(1, 14)) + b"\x17" + bytes(range(40, 47)) + b"\xf1\x00" + DRONE_17[23:]
    assert p2p.decode_frame(odd) == p2p.decode_frame(DRONE_17)
    assert p2p.encode_frame(p2p.decode_frame(odd)) != odd


def test_nan_positions_pass_through() -> None:
    """A diverged estimator sends NaN; the receiver takes it as it is, and so does the decoder."""
    decoded = p2p.decode_frame(p2p.encode_frame(P2pFrame(0x26, (float("nan"), 0.0, float("inf")))))
    assert decoded.position[0] != decoded.position[0]
    assert decoded.position[1:] == (0.0, float("inf"))


@pytest.mark.parametrize(
    ("data", "field"),
    [
        (DRONE_17[:34], "p2p.length"),
        (DRONE_17 + b"\x00", "p2p.length"),
        (b"", "p2p.length"),
        (DRONE_17[:21] + b"\xf0" + DRONE_17[22:], "p2p.type"),
    ],
)
def test_decode_errors_name_the_field(data: bytes, field: str) -> None:
    with pytest.raises(DecodeError) as info:
        p2p.decode_frame(data)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("frame", "field"),
    [
        (P2pFrame(256, (0.0, 0.0, 0.0)), "p2p.sender_id"),
        (P2pFrame(-1, (0.0, 0.0, 0.0)), "p2p.sender_id"),
        (P2pFrame(1, (0.0, 0.0, 1e40)), r"p2p.position\[2\]"),
        (P2pFrame(1, (0.0, 0.0)), "p2p.position"),  # type: ignore[arg-type]
        (P2pFrame(1.5, (0.0, 0.0, 0.0)), "p2p.sender_id"),  # type: ignore[arg-type]
    ],
)
def test_encode_errors_name_the_field(frame: P2pFrame, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        p2p.encode_frame(frame)


FLOAT32 = st.floats(width=32, allow_nan=False)


@given(st.builds(P2pFrame, st.integers(0, 255), st.tuples(FLOAT32, FLOAT32, FLOAT32)))
def test_round_trip(frame: P2pFrame) -> None:
    data = p2p.encode_frame(frame)
    assert len(data) == 35
    assert data[:13] == bytes(13)
    assert data[13:21] == bytes([frame.sender_id, 0xCF]) + bytes(6)
    assert p2p.decode_frame(data) == frame
    assert p2p.encode_frame(p2p.decode_frame(data)) == data
