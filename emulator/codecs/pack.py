# SPDX-License-Identifier: GPL-3.0-or-later
"""The encoders' packing from plain values: TDoA3 payloads and P2P frames (the hot path).

``tdoa3`` and ``p2p`` build their encoders on these, and the emulated anchors and agents call them
directly: this module, unlike the codecs' dataclass modules, may run compiled (emulator/build.mk).
The values are taken as ``object`` and checked here, so that a bad one raises the same
``ValueError`` naming the field, compiled or not, rather than a compiled function's ``TypeError``
at the call. Each TDoA3 payload shape (remote count, which remotes carry a distance) has one
precompiled ``struct.Struct``: one pack per packet.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Final, cast

from emulator.codecs._fields import check_position, check_uint
from emulator.codecs.lpp import pack_position

PACKET_TYPE_TDOA3: Final = 0x30
REMOTE_MAX_COUNT: Final = 8
"""``REMOTE_TX_MAX_COUNT`` of the anchor firmware; the hybrid-mode CF sends at most 8 as well."""
HAS_DISTANCE: Final = 0x80
SHORT_P2P: Final = 0xF1

Remote = tuple[int, int, int, int | None]
"""A remote entry as plain values, ``(anchor_id, seq, rx_time, tof or None)``: what the encoder packs."""


def _shape(key: int) -> struct.Struct:
    """The payload of shape ``key``: a 1 bit, then a bit per remote entry, set if it has a distance."""
    count = key.bit_length() - 1
    entries = "".join("BBIH" if key >> (count - 1 - i) & 1 else "BBI" for i in range(count))
    return struct.Struct("<BBIB" + entries)


_TDOA3_PACKS: Final = tuple(_shape(key).pack for key in range(1, 2 << REMOTE_MAX_COUNT))
"""The pack of payload shape ``key`` at index ``key - 1``."""
_P2P_PACK: Final = struct.Struct("<13xBB6xBBfff").pack


def pack_tdoa3_payload(seq: object, tx_time: object, remotes: Sequence[Remote],
                       position: Sequence[float] | None) -> bytes:
    """A TDoA3 MAC payload (``tdoa3.encode_payload``); ``ValueError`` naming the field for bad values."""
    try:
        entries: Sequence[tuple[object, ...]] = remotes
        count = len(entries)
        if cast(int, seq) & ~0x7F or count > REMOTE_MAX_COUNT:
            raise ValueError
        values: list[object] = [PACKET_TYPE_TDOA3, seq, tx_time, count]
        key = 1
        for entry in entries:
            entry_seq = cast(int, entry[1])
            if entry_seq & ~0x7F:
                raise ValueError
            tof = entry[3]
            values.append(entry[0])
            if tof is None:
                key <<= 1
                values.append(entry_seq)
                values.append(entry[2])
            else:
                key = key << 1 | 1
                values.append(entry_seq | HAS_DISTANCE)
                values.append(entry[2])
                values.append(tof)
        payload = _TDOA3_PACKS[key - 1](*values)
        if position is not None:
            payload += pack_position(position, "tdoa3.position")
    except (ValueError, struct.error, OverflowError, TypeError):
        _check_tdoa3(seq, tx_time, remotes, position)
        raise
    return payload


def _check_tdoa3(seq: object, tx_time: object, remotes: Sequence[Sequence[object]],
                 position: Sequence[object] | None) -> None:
    """Slow path of the TDoA3 encoder: find the offending field and raise ``ValueError`` naming it."""
    check_uint(seq, 7, "tdoa3.seq")
    check_uint(tx_time, 32, "tdoa3.tx_time")
    if len(remotes) > REMOTE_MAX_COUNT:
        raise ValueError(f"tdoa3.remotes: {len(remotes)} entries, anchors send at most {REMOTE_MAX_COUNT}")
    for i, (anchor_id, entry_seq, rx_time, tof) in enumerate(remotes):
        check_uint(anchor_id, 8, f"tdoa3.remotes[{i}].anchor_id")
        check_uint(entry_seq, 7, f"tdoa3.remotes[{i}].seq")
        check_uint(rx_time, 32, f"tdoa3.remotes[{i}].rx_time")
        if tof is not None:
            check_uint(tof, 16, f"tdoa3.remotes[{i}].tof")
    if position is not None:
        check_position(position, "tdoa3.position")


def pack_p2p_frame(sender_id: object, position: Sequence[float]) -> bytes:
    """The 35-byte P2P frame (``p2p.encode_frame``); ``ValueError`` naming the field for bad values."""
    try:
        return _P2P_PACK(sender_id, 0xCF, SHORT_P2P, SHORT_P2P, *position)
    except (struct.error, OverflowError, TypeError):
        check_uint(sender_id, 8, "p2p.sender_id")
        check_position(position, "p2p.position")
        raise
