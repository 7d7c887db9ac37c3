# SPDX-License-Identifier: GPL-3.0-or-later
"""TDoA2 anchor packets (docs/lps_tdoa3.md §2.2;
bitcraze/lps-node-firmware:docs/protocols/tdoa2_protocol.md).

MAC payload, 57 bytes, little-endian: type 0x22, ``seq[8]`` (uint8), ``timestamps[8]`` (uint32),
``distances[8]`` (uint16), then optionally the 14-byte LPP position ``F0 01 x y z`` at offset 57.
For the sender's own index i, seqs[i] / timestamps[i] are this packet's seq and TX time and
distances[i] is reserved; the other slots hold the seq and RX time of the last packet heard from
anchor i and the ToF to it in sender ticks (0 = none).

The anchor's own counter is 8-bit and the tag masks it with 0x7F, so ``seqs`` keeps the raw
bytes. The tag accepts the appended position only if the full 64-bit source address is
0xBCCF00000000000N with N in 0..7; that check needs the MAC header and belongs to the receiver
(:mod:`emulator.tdoa_engine`), so the payload decoder accepts the position from any sender. As in
TDoA3, the tag ignores a tail that is not ``F0 01`` and does not check its length; anchors send
the 14 bytes or nothing, so the decoder rejects every other tail. The layout matches the tag only
with ``CONFIG_DECK_LOCO_NR_OF_ANCHORS`` = 8 (the default), which is what this codec assumes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from emulator.codecs._fields import check_uint, need
from emulator.codecs.lpp import decode_appended_position, pack_position
from emulator.codecs.mac import anchor_header_bytes
from emulator.errors import DecodeError
from emulator.types import Vec3

PACKET_TYPE_TDOA2 = 0x22
ANCHOR_COUNT = 8
PAYLOAD_LEN = 57

_BODY = struct.Struct("<B8B8I8H")


@dataclass(frozen=True, slots=True)
class Tdoa2Packet:
    """A TDoA2 packet; ``seqs`` (uint8), ``timestamps`` (uint32), ``distances`` (uint16), 8 each."""

    seqs: tuple[int, ...]
    timestamps: tuple[int, ...]
    distances: tuple[int, ...]
    position: Vec3 | None = None


def encode_payload(packet: Tdoa2Packet) -> bytes:
    """The 57-byte MAC payload, plus 14 bytes of LPP position if ``position`` is set."""
    try:
        if not len(packet.seqs) == len(packet.timestamps) == len(packet.distances) == ANCHOR_COUNT:
            raise ValueError
        body = _BODY.pack(PACKET_TYPE_TDOA2, *packet.seqs, *packet.timestamps, *packet.distances)
    except (ValueError, struct.error, TypeError):
        _check_arrays(packet)
        raise
    if packet.position is None:
        return body
    return body + pack_position(packet.position, "tdoa2.position")


def encode_frame(anchor_id: int, packet: Tdoa2Packet) -> bytes:
    """Anchor MAC header + payload: the frame anchor ``anchor_id`` sends (no FCS)."""
    return anchor_header_bytes(anchor_id) + encode_payload(packet)


def decode_payload(payload: bytes) -> Tdoa2Packet:
    """Decode a TDoA2 MAC payload; ``DecodeError`` naming the field on bad input."""
    need(payload, 0, 1, "tdoa2.type")
    if payload[0] != PACKET_TYPE_TDOA2:
        raise DecodeError("tdoa2.type", f"0x{payload[0]:02X}, expected 0x22")
    need(payload, 0, PAYLOAD_LEN, "tdoa2.body")
    values = _BODY.unpack_from(payload)
    position = decode_appended_position(payload, PAYLOAD_LEN, "tdoa2.lpp")
    return Tdoa2Packet(tuple(values[1:9]), tuple(values[9:17]), tuple(values[17:25]), position)


def _check_arrays(packet: Tdoa2Packet) -> None:
    """Slow path of the encoder: find the offending field and raise ``ValueError`` naming it."""
    for name, values, bits in (("seqs", packet.seqs, 8), ("timestamps", packet.timestamps, 32),
                               ("distances", packet.distances, 16)):
        if len(values) != ANCHOR_COUNT:
            raise ValueError(f"tdoa2.{name}: must have exactly {ANCHOR_COUNT} values, got {len(values)}")
        for i, value in enumerate(values):
            check_uint(value, bits, f"tdoa2.{name}[{i}]")
