# SPDX-License-Identifier: GPL-3.0-or-later
"""TDoA3 anchor packets (docs/lps_tdoa3.md §2.1;
bitcraze/lps-node-firmware:docs/protocols/tdoa3_protocol.md).

MAC payload layout, little-endian, packed:

- header, 7 bytes: type 0x30, seq (7-bit), txTimeStamp (uint32, low 32 bits of the sender's DW1000
  TX time), remoteCount;
- remoteCount entries walked in order, each 6 or 8 bytes: id, seq byte (bit 7 = hasDistance,
  bits 0..6 = seq of the latest packet heard from that anchor), rxTimeStamp (uint32), and only
  if hasDistance the distance (uint16): time of flight in sender ticks, antenna delay included;
- optionally the 14-byte LPP anchor position ``F0 01 x y z`` (float32).

What the decoder accepts compared with the tag (``lpsTdoa3Tag.c``):

- seq: the tag masks the header and entry seq with 0x7F and never looks at bit 7 of the header
  seq; the decoder does the same (bit 7 of an entry's seq byte is hasDistance).
- remoteCount: anchors and the hybrid-mode CF send at most 8 (``REMOTE_TX_MAX_COUNT``). The tag
  walks any count; the encoder and decoder both limit it to 8, so a larger count is an error
  (``tdoa3.remote_count``).
- An entry with rxTimeStamp 0 or distance 0 is ignored by the tag but is well-formed, so it
  decodes (distance 0 as ``tof=0``, distinct from no distance, ``tof=None``).
- Trailing bytes: the tag ignores anything after the range data that is not ``F0 01`` and does
  not check the LPP length. Anchors send the 14-byte position or nothing, so the decoder rejects
  every other tail (``tdoa3.lpp.header``, ``.type``, ``.position``).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

from emulator.codecs._fields import need
from emulator.codecs.lpp import decode_appended_position
from emulator.codecs.mac import anchor_header_bytes
from emulator.codecs.pack import HAS_DISTANCE, PACKET_TYPE_TDOA3, REMOTE_MAX_COUNT, Remote, pack_tdoa3_payload
from emulator.errors import DecodeError
from emulator.types import Vec3

_HEADER = struct.Struct("<BBIB")
_SHORT = struct.Struct("<BBI")
_TOF = struct.Struct("<H")


@dataclass(frozen=True, slots=True)
class RemoteEntry:
    """What the sender last heard from anchor ``anchor_id``.

    ``seq`` (7-bit) and ``rx_time`` (uint32, sender clock) of that packet; ``tof`` the time of
    flight sender<->anchor in sender ticks (uint16, antenna delay included), None when the entry
    carries no distance (6-byte entry, hasDistance clear).
    """

    anchor_id: int
    seq: int
    rx_time: int
    tof: int | None = None


@dataclass(frozen=True, slots=True)
class Tdoa3Packet:
    """A TDoA3 anchor packet: 7-bit ``seq``, uint32 ``tx_time``, remote entries, optional position."""

    seq: int
    tx_time: int
    remotes: tuple[RemoteEntry, ...] = ()
    position: Vec3 | None = None


def encode_payload(packet: Tdoa3Packet) -> bytes:
    """The MAC payload; ``ValueError`` naming the field for out-of-range values."""
    remotes = [(e.anchor_id, e.seq, e.rx_time, e.tof) for e in packet.remotes]
    return pack_tdoa3_payload(packet.seq, packet.tx_time, remotes, packet.position)


def encode_frame(anchor_id: int, packet: Tdoa3Packet) -> bytes:
    """Anchor MAC header + payload: the frame anchor ``anchor_id`` sends (no FCS)."""
    return anchor_header_bytes(anchor_id) + encode_payload(packet)


def pack_frame(anchor_id: int, seq: int, tx_time: int, remotes: Sequence[Remote],
               position: Vec3 | None) -> bytes:
    """:func:`encode_frame` from plain values."""
    return anchor_header_bytes(anchor_id) + pack_tdoa3_payload(seq, tx_time, remotes, position)


def decode_payload(payload: bytes) -> Tdoa3Packet:
    """Decode a TDoA3 MAC payload; ``DecodeError`` naming the field on bad input."""
    need(payload, 0, _HEADER.size, "tdoa3.header")
    packet_type, seq, tx_time, count = _HEADER.unpack_from(payload)
    if packet_type != PACKET_TYPE_TDOA3:
        raise DecodeError("tdoa3.type", f"0x{packet_type:02X}, expected 0x30")
    if count > REMOTE_MAX_COUNT:
        raise DecodeError("tdoa3.remote_count", f"{count} entries, anchors send at most {REMOTE_MAX_COUNT}")
    offset = _HEADER.size
    remotes: list[RemoteEntry] = []
    for i in range(count):
        need(payload, offset, 2, f"tdoa3.remotes[{i}]")
        need(payload, offset, _SHORT.size, f"tdoa3.remotes[{i}].rx_time")
        anchor_id, seq_byte, rx_time = _SHORT.unpack_from(payload, offset)
        offset += _SHORT.size
        tof: int | None = None
        if seq_byte & HAS_DISTANCE:
            need(payload, offset, _TOF.size, f"tdoa3.remotes[{i}].tof")
            (tof,) = _TOF.unpack_from(payload, offset)
            offset += _TOF.size
        remotes.append(RemoteEntry(anchor_id, seq_byte & 0x7F, rx_time, tof))
    position = decode_appended_position(payload, offset, "tdoa3.lpp")
    return Tdoa3Packet(seq & 0x7F, tx_time, tuple(remotes), position)


__all__ = ["HAS_DISTANCE", "PACKET_TYPE_TDOA3", "REMOTE_MAX_COUNT", "Remote", "RemoteEntry", "Tdoa3Packet",
           "decode_payload", "encode_frame", "encode_payload", "pack_frame"]
