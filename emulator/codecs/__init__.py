# SPDX-License-Identifier: GPL-3.0-or-later
"""Byte-exact codecs for the UWB frames of the bench: MAC header, TDoA3, TDoA2, LPP, thesis P2P.

:func:`decode_frame` classifies a frame the way every receiver does, purely by MAC payload
byte 0 (docs/lps_tdoa3.md §1): 0x30 TDoA3, 0x22 TDoA2, 0xF0 stand-alone LPP, 0xF1 thesis P2P.
The MAC header is returned as it is; receivers never check FCF, seq, PAN or destination. TWR
frames (0x01..0x04) and unknown types are not decoded (no part of the bench sends them) and
raise :class:`emulator.errors.DecodeError`, as does every malformed frame: ``decode_frame``
returns a :class:`Frame` or raises ``DecodeError``, nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass

from emulator.codecs import lpp, p2p, tdoa2, tdoa3
from emulator.codecs._fields import check_frame_length, need
from emulator.codecs.lpp import LppPacket
from emulator.codecs.mac import MAC_HEADER_LEN, MacHeader
from emulator.codecs.p2p import P2pFrame
from emulator.codecs.tdoa2 import Tdoa2Packet
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.errors import DecodeError

_TWR_TYPES = {0x01: "POLL", 0x02: "ANSWER", 0x03: "FINAL", 0x04: "REPORT"}


@dataclass(frozen=True, slots=True)
class Frame:
    """A decoded frame: its MAC header and the packet its payload carries."""

    header: MacHeader
    body: Tdoa3Packet | Tdoa2Packet | P2pFrame | LppPacket


def decode_frame(data: bytes) -> Frame:
    """Decode any frame of the bench (no FCS) or raise ``DecodeError`` naming the field."""
    check_frame_length(data, "frame.length")
    header = MacHeader.decode(data)
    need(data, MAC_HEADER_LEN, 1, "frame.type")
    packet_type = data[MAC_HEADER_LEN]
    payload = data[MAC_HEADER_LEN:]
    body: Tdoa3Packet | Tdoa2Packet | P2pFrame | LppPacket
    if packet_type == tdoa3.PACKET_TYPE_TDOA3:
        body = tdoa3.decode_payload(payload)
    elif packet_type == tdoa2.PACKET_TYPE_TDOA2:
        body = tdoa2.decode_payload(payload)
    elif packet_type == lpp.LPP_HEADER_SHORT:
        body = lpp.decode_short(payload)
    elif packet_type == p2p.SHORT_P2P:
        body = p2p.decode_frame(data)
    elif packet_type in _TWR_TYPES:
        raise DecodeError("frame.type", f"TWR {_TWR_TYPES[packet_type]} (0x{packet_type:02X}) is not decoded")
    else:
        raise DecodeError("frame.type", f"unknown packet type 0x{packet_type:02X}")
    return Frame(header, body)


__all__ = ["Frame", "decode_frame"]
