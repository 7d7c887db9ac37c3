# SPDX-License-Identifier: GPL-3.0-or-later
"""LPP short packets: ``0xF0``, a type byte, then the type's data (docs/lps_tdoa3.md §2.3).

Data layouts, read in ``bitcraze/lps-node-firmware`` ``inc/lpp.h`` and ``src/lpp.c`` (commit
f6cb9163), the anchor side that acts on them. All structs are packed, little-endian (STM32):

- ``0x01`` LPP_SHORT_ANCHOR_POSITION, ``struct lppShortAnchorPosition_s { float position[3]; }``:
  x, y, z float32, 12 bytes. The anchor applies it only if type + data is exactly 13 bytes.
- ``0x02`` LPP_SHORT_REBOOT, ``struct lppShortReboot_s { uint8_t bootMode; }``: 0x00 reboot to the
  bootloader, 0x01 to the firmware. Any other value: the anchor resets without touching the flag.
- ``0x03`` LPP_SHORT_MODE, ``struct lppShortMode_s { uint8_t mode; }``: 1 TWR, 2 TDoA2, 3 TDoA3.
  Any other value: the anchor resets without changing its mode.
- ``0x04`` LPP_SHORT_UWB, ``struct lppShortUWB_s { uint8_t enableSmartPower:1; uint8_t
  forceTxPower:1; uint32_t txPower; }``: 5 bytes. GCC on little-endian ARM allocates bit-fields
  from bit 0, so byte 0 bit 0 is enableSmartPower and bit 1 forceTxPower; bits 2..7 are padding
  the anchor never reads. txPower is a uint32 at data offset 1 (the DW1000 TX_POWER register).
- ``0x05`` LPP_SHORT_UWB_MODE, ``struct lppShortUWBMode_s { uint8_t enableLowBitrate:1; uint8_t
  enableLongPreamble:1; }``: 1 byte, bit 0 low bitrate, bit 1 long preamble, bits 2..7 padding.

The anchor does not check the length of types 0x02..0x05 (it reads the struct from its buffer
whatever arrived). The decoder is stricter: a packet shorter than its struct cannot be decoded
and one longer has trailing garbage, so both are rejected. Padding bits the anchor never reads
are ignored here too, so such packets decode like their canonical form.

A stand-alone LPP frame goes from the tag to one anchor (``lpsTdoa3Tag.c`` sendLppShort): FCF
0xDC41, seq 0, PAN 0xBCCF, source 0xBCCF0000000000FF, destination 0xBCCF00000000000<dest>. An anchor
acts on it only if destination byte 0 equals its id; no other header field is checked, so the
decoder returns the header as it is and takes ``dest_id`` from byte 0.

TDoA2/TDoA3 anchors append an anchor-position LPP (14 bytes) to their packets; see
:func:`pack_position` and :func:`decode_appended_position`.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

from emulator.codecs._fields import check_end, check_frame_length, check_position, check_uint, need
from emulator.codecs.mac import (
    ANCHOR_ADDRESS_BASE,
    FCF_DATA,
    MAC_HEADER_LEN,
    PAN_LPS,
    MacHeader,
)
from emulator.errors import DecodeError
from emulator.types import Vec3

LPP_HEADER_SHORT = 0xF0
LPP_TYPE_ANCHOR_POSITION = 0x01
LPP_TYPE_REBOOT = 0x02
LPP_TYPE_MODE = 0x03
LPP_TYPE_UWB_POWER = 0x04
LPP_TYPE_UWB_MODE = 0x05

REBOOT_TO_BOOTLOADER = 0x00
REBOOT_TO_FIRMWARE = 0x01
MODE_TWR = 1
MODE_TDOA2 = 2
MODE_TDOA3 = 3

TAG_ADDRESS = ANCHOR_ADDRESS_BASE | 0xFF
"""Source address of the tag's stand-alone LPP frames."""

_POSITION = struct.Struct("<BBfff")
_XYZ = struct.Struct("<fff")
_UWB_POWER = struct.Struct("<BI")


@dataclass(frozen=True, slots=True)
class LppAnchorPosition:
    """Type 0x01: set (or, appended to TDoA packets, announce) the anchor position, metres."""

    position: Vec3


@dataclass(frozen=True, slots=True)
class LppReboot:
    """Type 0x02: reboot; ``boot_mode`` 0 = bootloader, 1 = firmware (others: plain reset)."""

    boot_mode: int


@dataclass(frozen=True, slots=True)
class LppMode:
    """Type 0x03: switch mode; 1 TWR, 2 TDoA2, 3 TDoA3 (others: plain reset)."""

    mode: int


@dataclass(frozen=True, slots=True)
class LppUwbPower:
    """Type 0x04: TX power settings; ``tx_power`` is the raw uint32 DW1000 TX_POWER value."""

    enable_smart_power: bool
    force_tx_power: bool
    tx_power: int


@dataclass(frozen=True, slots=True)
class LppUwbMode:
    """Type 0x05: radio mode flags."""

    enable_low_bitrate: bool
    enable_long_preamble: bool


LppPacket = LppAnchorPosition | LppReboot | LppMode | LppUwbPower | LppUwbMode


@dataclass(frozen=True, slots=True)
class LppFrame:
    """A stand-alone LPP frame from the tag to anchor ``dest_id``."""

    dest_id: int
    packet: LppPacket


def pack_position(position: Sequence[float], field: str) -> bytes:
    """The 14-byte appended position LPP ``F0 01 x y z``."""
    try:
        return _POSITION.pack(LPP_HEADER_SHORT, LPP_TYPE_ANCHOR_POSITION, *position)
    except (struct.error, OverflowError, TypeError):
        check_position(position, field)
        raise


def decode_appended_position(payload: bytes, offset: int, prefix: str) -> Vec3 | None:
    """The position LPP after a TDoA packet's range data at ``offset``, or None if nothing follows.

    The tag parses LPP only if bytes remain, checks header 0xF0 and type 0x01 and ignores the
    packet otherwise; it does not check the length. Anchors send exactly these 14 bytes or
    nothing, so anything else is rejected here: a wrong header or type, too few bytes for the
    three floats, or bytes after them. Errors name ``<prefix>.header``, ``.type``, ``.position``.
    """
    left = len(payload) - offset
    if left == 0:
        return None
    if payload[offset] != LPP_HEADER_SHORT:
        raise DecodeError(f"{prefix}.header", f"0x{payload[offset]:02X} after the range data, expected 0xF0")
    need(payload, offset + 1, 1, f"{prefix}.type")
    lpp_type = payload[offset + 1]
    if lpp_type != LPP_TYPE_ANCHOR_POSITION:
        raise DecodeError(f"{prefix}.type", f"0x{lpp_type:02X}, only 0x01 (anchor position) is appended")
    return _unpack_xyz(payload, offset + 2, f"{prefix}.position")


def encode_short(packet: LppPacket) -> bytes:
    """MAC payload of a stand-alone LPP frame: ``F0``, type, data."""
    if isinstance(packet, LppAnchorPosition):
        return pack_position(packet.position, "lpp.anchor_position.position")
    if isinstance(packet, LppReboot):
        check_uint(packet.boot_mode, 8, "lpp.reboot.boot_mode")
        return bytes((LPP_HEADER_SHORT, LPP_TYPE_REBOOT, packet.boot_mode))
    if isinstance(packet, LppMode):
        check_uint(packet.mode, 8, "lpp.mode.mode")
        return bytes((LPP_HEADER_SHORT, LPP_TYPE_MODE, packet.mode))
    if isinstance(packet, LppUwbPower):
        check_uint(packet.tx_power, 32, "lpp.uwb_power.tx_power")
        flags = _flags(packet.enable_smart_power, packet.force_tx_power)
        return bytes((LPP_HEADER_SHORT, LPP_TYPE_UWB_POWER)) + _UWB_POWER.pack(flags, packet.tx_power)
    if isinstance(packet, LppUwbMode):
        flags = _flags(packet.enable_low_bitrate, packet.enable_long_preamble)
        return bytes((LPP_HEADER_SHORT, LPP_TYPE_UWB_MODE, flags))
    raise ValueError(f"lpp.packet: {type(packet).__name__} is not an LPP short packet type")


def decode_short(payload: bytes) -> LppPacket:
    """Decode a stand-alone LPP MAC payload (starting with ``F0``), see the module docstring."""
    need(payload, 0, 1, "lpp.header")
    if payload[0] != LPP_HEADER_SHORT:
        raise DecodeError("lpp.header", f"0x{payload[0]:02X}, expected 0xF0")
    need(payload, 1, 1, "lpp.type")
    lpp_type = payload[1]
    if lpp_type == LPP_TYPE_ANCHOR_POSITION:
        return LppAnchorPosition(_unpack_xyz(payload, 2, "lpp.anchor_position.position"))
    if lpp_type == LPP_TYPE_REBOOT:
        return LppReboot(_single_byte(payload, "lpp.reboot.boot_mode"))
    if lpp_type == LPP_TYPE_MODE:
        return LppMode(_single_byte(payload, "lpp.mode.mode"))
    if lpp_type == LPP_TYPE_UWB_POWER:
        need(payload, 2, _UWB_POWER.size, "lpp.uwb_power")
        check_end(payload, 2 + _UWB_POWER.size, "lpp.uwb_power")
        flags, tx_power = _UWB_POWER.unpack_from(payload, 2)
        return LppUwbPower(bool(flags & 1), bool(flags & 2), tx_power)
    if lpp_type == LPP_TYPE_UWB_MODE:
        flags = _single_byte(payload, "lpp.uwb_mode.flags")
        return LppUwbMode(bool(flags & 1), bool(flags & 2))
    raise DecodeError("lpp.type", f"unknown LPP short type 0x{lpp_type:02X} (known: 0x01..0x05)")


def encode_frame(frame: LppFrame) -> bytes:
    """A complete stand-alone LPP frame as the tag sends it (no FCS)."""
    check_uint(frame.dest_id, 8, "lpp.dest_id")
    header = MacHeader(FCF_DATA, 0, PAN_LPS, ANCHOR_ADDRESS_BASE | frame.dest_id, TAG_ADDRESS)
    return header.encode() + encode_short(frame.packet)


def decode_frame(data: bytes) -> LppFrame:
    """Decode a stand-alone LPP frame; ``dest_id`` is destination byte 0, as the anchor reads it."""
    check_frame_length(data, "lpp.frame")
    header = MacHeader.decode(data)
    return LppFrame(header.dest & 0xFF, decode_short(data[MAC_HEADER_LEN:]))


def _single_byte(payload: bytes, field: str) -> int:
    need(payload, 2, 1, field)
    check_end(payload, 3, field)
    return payload[2]


def _unpack_xyz(payload: bytes, offset: int, field: str) -> Vec3:
    need(payload, offset, _XYZ.size, field)
    check_end(payload, offset + _XYZ.size, field)
    x, y, z = _XYZ.unpack_from(payload, offset)
    return (x, y, z)


def _flags(bit0: bool, bit1: bool) -> int:
    return (1 if bit0 else 0) | (2 if bit1 else 0)
