# SPDX-License-Identifier: GPL-3.0-or-later
"""IEEE 802.15.4 MAC header as the Loco Positioning firmwares lay it out (docs/lps_tdoa3.md §1).

The header is a packed little-endian struct of 21 bytes: FCF (uint16), seq (uint8), PAN id (uint16),
destination and source addresses (uint64 each, byte 0 least significant). The FCS the DW1000
appends is not part of the frames handled here. Receivers never check FCF, seq, PAN or
destination (frame filtering is off), so decoding accepts any values and returns them as they are.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from emulator.codecs._fields import check_uint, need

MAC_HEADER_LEN = 21
FCF_DATA = 0xDC41
"""``MAC80215_PACKET_INIT(DATA)``: data frame, PAN-id compression, 64-bit addresses, version 1."""
PAN_LPS = 0xBCCF
"""PAN id of TWR frames and of the tag's stand-alone LPP frames (TDoA anchors leave it 0)."""
BROADCAST_ADDRESS = 0xBCCF0000000000FF
"""Destination of TDoA anchor frames: bytes ``FF 00 00 00 00 00 CF BC``."""
ANCHOR_ADDRESS_BASE = 0xBCCF000000000000
"""Anchor n is ``ANCHOR_ADDRESS_BASE | n``: bytes ``nn 00 00 00 00 00 CF BC``."""
CF_ADDRESS_BASE = 0xCF00
"""The hybrid-mode CF and thesis P2P base (0xCFBC with the low byte replaced): bytes ``id CF 00 ..``."""

_HEADER = struct.Struct("<HBHQQ")


def anchor_address(anchor_id: int) -> int:
    """64-bit address of LPS anchor ``anchor_id`` (0..255)."""
    check_uint(anchor_id, 8, "mac.anchor_id")
    return ANCHOR_ADDRESS_BASE | anchor_id


def cf_address(cf_id: int) -> int:
    """64-bit address of a hybrid-mode / thesis-fork Crazyflie with radio id ``cf_id`` (0..255)."""
    check_uint(cf_id, 8, "mac.cf_id")
    return CF_ADDRESS_BASE | cf_id


@dataclass(frozen=True, slots=True)
class MacHeader:
    """The 21-byte MAC header. ``dest`` and ``src`` are the uint64 values (little-endian on air)."""

    fcf: int
    seq: int
    pan: int
    dest: int
    src: int

    def encode(self) -> bytes:
        """Exactly 21 bytes."""
        try:
            return _HEADER.pack(self.fcf, self.seq, self.pan, self.dest, self.src)
        except struct.error:
            for name, bits in (("fcf", 16), ("seq", 8), ("pan", 16), ("dest", 64), ("src", 64)):
                check_uint(getattr(self, name), bits, f"mac.{name}")
            raise

    @classmethod
    def decode(cls, data: bytes) -> MacHeader:
        """Decode the first 21 bytes of a frame (the rest is the MAC payload, not looked at)."""
        need(data, 0, MAC_HEADER_LEN, "mac.header")
        fcf, seq, pan, dest, src = _HEADER.unpack_from(data)
        return cls(fcf, seq, pan, dest, src)

    @property
    def source_id(self) -> int:
        """The sender's id as every receiver takes it: ``src & 0xFF`` (frame byte 13)."""
        return self.src & 0xFF


def anchor_header(anchor_id: int) -> MacHeader:
    """What TDoA2/TDoA3 anchors send: FCF 0xDC41, seq 0, PAN 0, broadcast destination."""
    return MacHeader(FCF_DATA, 0, 0, BROADCAST_ADDRESS, anchor_address(anchor_id))


_ANCHOR_HEADER_BYTES = tuple(anchor_header(i).encode() for i in range(256))


def anchor_header_bytes(anchor_id: int) -> bytes:
    """``anchor_header(anchor_id).encode()``, precomputed for the encoders' hot path."""
    if type(anchor_id) is not int or not 0 <= anchor_id <= 0xFF:
        check_uint(anchor_id, 8, "mac.anchor_id")
    return _ANCHOR_HEADER_BYTES[anchor_id]
