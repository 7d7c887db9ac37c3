# SPDX-License-Identifier: GPL-3.0-or-later
"""The thesis fork's drone-to-drone position broadcast (docs/lps_tdoa3.md §6.1).

``sendPosition`` in ``shossains/dollaFlie-firmware:src/deck/drivers/src/lpsTdoa3Tag.c`` never
initialises its MAC header, so the 35-byte frame is:

======  =========================  ==================================================
offset  bytes                      content
======  =========================  ==================================================
0..12   13 x ``00``                FCF, seq, PAN, destination: all zero
13..20  ``id CF 00 00 00 00 00 00`` source ``0xCF00 | id`` (base 0xCFBC, low byte = id)
21      ``F1``                     payload[0], ``SHORT_P2P``
22      ``F1``                     payload[1], written by the sender, never read
23..34  3 x float32 LE             x, y, z: the sender's ``stateEstimate`` (m, world)
======  =========================  ==================================================

What :func:`decode_frame` checks, and why. The fork's receiver checks only payload[0] == 0xF1,
takes the sender id as ``source & 0xFF`` and reads the floats at payload[2..13]; it looks at
nothing else. The decoder therefore checks payload[0] (``p2p.type``) and ignores, like the
receiver, the header bytes 0..12, source bytes 14..20 and payload[1]: a frame that differs only
there decodes to the same :class:`P2pFrame`. It also checks the length (``p2p.length``), which
the receiver does not: a shorter frame would make it read stale buffer bytes as coordinates,
which cannot be decoded honestly, and the sender never sends more than 35 bytes, so a longer
frame has trailing garbage. To check that a frame is byte for byte what the fork's sender
produces, compare ``encode_frame(decode_frame(data)) == data``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from emulator.codecs.mac import MAC_HEADER_LEN
from emulator.codecs.pack import SHORT_P2P
from emulator.codecs.pack import pack_p2p_frame as pack_frame
from emulator.errors import DecodeError
from emulator.types import Vec3

FRAME_LEN = 35

_XYZ = struct.Struct("<fff")
_SOURCE_OFFSET = 13
_XYZ_OFFSET = MAC_HEADER_LEN + 2


@dataclass(frozen=True, slots=True)
class P2pFrame:
    """One P2P broadcast: radio id of the sender (low byte of its address) and its position (m)."""

    sender_id: int
    position: Vec3


def encode_frame(frame: P2pFrame) -> bytes:
    """The 35-byte frame exactly as the fork's ``sendPosition`` builds it (no FCS)."""
    return pack_frame(frame.sender_id, frame.position)


def decode_frame(data: bytes) -> P2pFrame:
    """Decode a P2P frame as the fork's receiver reads it (see the module docstring)."""
    if len(data) != FRAME_LEN:
        raise DecodeError("p2p.length", f"{len(data)} bytes, a P2P frame has exactly {FRAME_LEN}")
    if data[MAC_HEADER_LEN] != SHORT_P2P:
        raise DecodeError("p2p.type", f"payload[0] is 0x{data[MAC_HEADER_LEN]:02X}, expected 0xF1")
    x, y, z = _XYZ.unpack_from(data, _XYZ_OFFSET)
    return P2pFrame(data[_SOURCE_OFFSET], (x, y, z))


__all__ = ["FRAME_LEN", "SHORT_P2P", "P2pFrame", "decode_frame", "encode_frame", "pack_frame"]
