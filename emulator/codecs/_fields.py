# SPDX-License-Identifier: GPL-3.0-or-later
"""Range and length checks shared by the codecs, each naming the offending field.

Decoders raise :class:`emulator.errors.DecodeError`; encoders raise ``ValueError`` whose message
starts with the field name (``"tdoa3.remotes[2].seq: ..."``), the same form as ``str(DecodeError)``.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

from emulator.errors import DecodeError

MAX_FRAME_LEN = 127 - 2
"""Longest MAC frame without the 2-byte FCS: the 802.15.4 limit is 127 bytes including the FCS."""

_F32 = struct.Struct("<f")


def check_frame_length(data: bytes, field: str) -> None:
    """Reject a frame longer than the 127-byte limit (FCS included)."""
    if len(data) > MAX_FRAME_LEN:
        raise DecodeError(
            field, f"{len(data)} bytes plus the 2-byte FCS exceed the 127-byte 802.15.4 frame limit"
        )


def need(data: bytes, offset: int, size: int, field: str) -> None:
    """Reject ``data`` if it has fewer than ``size`` bytes from ``offset`` on."""
    left = len(data) - offset
    if left < size:
        raise DecodeError(field, f"truncated: needs {size} bytes at offset {offset}, {max(left, 0)} left")


def check_end(data: bytes, offset: int, field: str) -> None:
    """Reject bytes after the end of a format that has no trailing part."""
    extra = len(data) - offset
    if extra > 0:
        raise DecodeError(field, f"{extra} unexpected trailing byte(s) after offset {offset}")


def check_uint(value: object, bits: int, field: str) -> None:
    """Encoder check: ``value`` is an int in [0, 2**bits)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{field}: must be an int, got {type(value).__name__}")
    if not 0 <= value < (1 << bits):
        raise ValueError(f"{field}: {value} does not fit in {bits} unsigned bits (0..{(1 << bits) - 1})")


def check_position(position: Sequence[object], field: str) -> None:
    """Encoder check: three numbers that a float32 can hold (NaN and infinities are allowed)."""
    if len(position) != 3:
        raise ValueError(f"{field}: must have 3 components (x, y, z), got {len(position)}")
    for i, value in enumerate(position):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{field}[{i}]: must be a number, got {type(value).__name__}")
        try:
            if math.isfinite(value):
                _F32.pack(value)
        except OverflowError:
            raise ValueError(f"{field}[{i}]: out of float32 range (|x| > 3.4e38)") from None
