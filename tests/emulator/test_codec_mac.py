# SPDX-License-Identifier: GPL-3.0-or-later
"""MAC header codec: golden bytes from docs/lps_tdoa3.md §1, round trips, errors."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulator.codecs.mac import (
    BROADCAST_ADDRESS,
    FCF_DATA,
    MAC_HEADER_LEN,
    MacHeader,
    anchor_address,
    anchor_header,
    anchor_header_bytes,
    cf_address,
)
from emulator.errors import DecodeError

ANCHOR_5_HEADER = bytes.fromhex(
    "41dc"               # FCF 0xDC41, little-endian
    "00"                 # seq: never written by TDoA anchors
    "0000"               # PAN: never set by TDoA anchors
    "ff00000000 00cfbc"  # destination 0xBCCF0000000000FF (broadcast)
    "0500000000 00cfbc"  # source 0xBCCF000000000005 = anchor 5
)

P2P_STYLE_HEADER = bytes.fromhex(
    "0000"               # FCF: never initialised by the fork's sendPosition
    "00"                 # seq
    "0000"               # PAN
    "0000000000 000000"  # destination: zero
    "17cf000000 000000"  # source 0xCF17: id 0x17, base 0xCFBC with the low byte replaced
)

HYBRID_CF_HEADER = bytes.fromhex(
    "41dc"               # FCF 0xDC41
    "00"                 # seq
    "0000"               # PAN
    "ffcf000000 000000"  # destination FF CF 00 ..: 0xCFFF
    "fecf000000 000000"  # source: hybrid-mode default id 254
)


def test_anchor_header_golden() -> None:
    assert len(ANCHOR_5_HEADER) == MAC_HEADER_LEN
    assert anchor_header(5).encode() == ANCHOR_5_HEADER
    assert anchor_header_bytes(5) == ANCHOR_5_HEADER
    header = MacHeader.decode(ANCHOR_5_HEADER)
    assert header == MacHeader(FCF_DATA, 0, 0, BROADCAST_ADDRESS, anchor_address(5))
    assert header.source_id == 5
    assert anchor_address(5) == 0xBCCF000000000005


def test_cf_form_headers_golden() -> None:
    assert cf_address(0x17) == 0xCF17
    assert MacHeader(0, 0, 0, 0, cf_address(0x17)).encode() == P2P_STYLE_HEADER
    assert MacHeader(FCF_DATA, 0, 0, cf_address(0xFF), cf_address(254)).encode() == HYBRID_CF_HEADER
    assert MacHeader.decode(P2P_STYLE_HEADER).source_id == 0x17


def test_decode_uses_only_the_first_21_bytes() -> None:
    assert MacHeader.decode(ANCHOR_5_HEADER + b"\x30\x01") == MacHeader.decode(ANCHOR_5_HEADER)


@pytest.mark.parametrize("length", [0, 1, 13, 20])
def test_truncated_header(length: int) -> None:
    with pytest.raises(DecodeError) as info:
        MacHeader.decode(ANCHOR_5_HEADER[:length])
    assert info.value.field == "mac.header"


@pytest.mark.parametrize(
    ("header", "field"),
    [
        (MacHeader(0x10000, 0, 0, 0, 0), "mac.fcf"),
        (MacHeader(0, 256, 0, 0, 0), "mac.seq"),
        (MacHeader(0, 0, -1, 0, 0), "mac.pan"),
        (MacHeader(0, 0, 0, 1 << 64, 0), "mac.dest"),
        (MacHeader(0, 0, 0, 0, -5), "mac.src"),
    ],
)
def test_encode_rejects_out_of_range(header: MacHeader, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        header.encode()


@pytest.mark.parametrize("bad", [-1, 256, 1000])
def test_address_helpers_reject_bad_ids(bad: int) -> None:
    with pytest.raises(ValueError, match=r"^mac\.anchor_id: "):
        anchor_address(bad)
    with pytest.raises(ValueError, match=r"^mac\.anchor_id: "):
        anchor_header_bytes(bad)
    with pytest.raises(ValueError, match=r"^mac\.cf_id: "):
        cf_address(bad)


_u = st.integers


@given(_u(0, 0xFFFF), _u(0, 0xFF), _u(0, 0xFFFF), _u(0, (1 << 64) - 1), _u(0, (1 << 64) - 1))
def test_header_round_trip(fcf: int, seq: int, pan: int, dest: int, src: int) -> None:
    header = MacHeader(fcf, seq, pan, dest, src)
    data = header.encode()
    assert len(data) == MAC_HEADER_LEN
    assert MacHeader.decode(data) == header
    assert header.source_id == data[13]


@given(st.binary(min_size=MAC_HEADER_LEN, max_size=MAC_HEADER_LEN))
def test_header_bytes_round_trip(data: bytes) -> None:
    assert MacHeader.decode(data).encode() == data
