# SPDX-License-Identifier: GPL-3.0-or-later
"""The checks of the values callers hand the ``Recorder``: each returns the value as it is written
or raises ``RecordInputError`` naming the field. They run on the caller's thread for every message,
so the common case (exact types, names and keys seen before) is tested first and cheaply.
"""

from __future__ import annotations

import datetime
import functools
import math
import numbers
import re
from collections.abc import Iterable, Mapping, Sequence

from emulator.device import DeviceId, DeviceKind, agent_name
from hil.recording import schema as s
from hil.recording.mcapfile import RecordInputError

MAX_FRAME_BYTES = 1023
"""Largest DW1000 frame (extended length mode)."""
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
"""A source name (``/events``) or a log block name."""

_LOG_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*")


def check_uint(field: str, value: object, bits: int) -> int:
    if type(value) is int and 0 <= value < 1 << bits:  # the common case, without the ABC checks
        return value
    if isinstance(value, bool):
        raise RecordInputError(field, "must be an integer, got a bool")
    if not isinstance(value, numbers.Integral):
        raise RecordInputError(field, f"must be an integer, got {type(value).__name__}")
    number = int(value)
    if not 0 <= number < 1 << bits:
        raise RecordInputError(field, f"{number} is outside 0..{(1 << bits) - 1}")
    return number


def check_real(field: str, value: object, finite: bool) -> float:
    if type(value) is float and (not finite or math.isfinite(value)):  # the common case
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise RecordInputError(field, f"must be a number, got {type(value).__name__}")
    number = float(value)
    if finite and not math.isfinite(number):
        raise RecordInputError(field, f"must be finite, got {number}")
    return number


def check_text(field: str, value: object, pattern: re.Pattern[str] | None = None, what: str = "") -> str:
    if not isinstance(value, str):
        raise RecordInputError(field, f"must be a string, got {type(value).__name__}")
    if pattern is not None and not _fullmatch(pattern, value):
        raise RecordInputError(field, f"{value!r} is not {what}")
    return value


@functools.lru_cache(maxsize=4096)
def _fullmatch(pattern: re.Pattern[str], text: str) -> bool:
    """``pattern.fullmatch(text)``, remembered: names, blocks and log keys repeat all run long."""
    return pattern.fullmatch(text) is not None


def check_vector(field: str, value: object, finite: bool, sizes: tuple[int, ...] = (3,)) -> list[float]:
    if type(value) is tuple and len(value) == 3 and 3 in sizes:  # the common case, checked cheaply
        x, y, z = value
        if type(x) is float and type(y) is float and type(z) is float and (
            not finite or (math.isfinite(x) and math.isfinite(y) and math.isfinite(z))
        ):
            return [x, y, z]
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise RecordInputError(field, f"must be {sizes[-1]} numbers, got {type(value).__name__}")
    items = list(value)
    if len(items) not in sizes:
        raise RecordInputError(field, f"has {len(items)} components, expected {' or '.join(map(str, sizes))}")
    if all(type(item) is float for item in items) and (not finite or all(map(math.isfinite, items))):
        return items  # without a field name per component
    return [check_real(f"{field}[{i}]", item, finite) for i, item in enumerate(items)]


@functools.lru_cache(maxsize=1024)
def _device_kind(text: str) -> DeviceKind | None:
    """The kind of the device named exactly as emulator.device writes it ("A3", "0x26", "0x2A"), else None."""
    try:
        device = DeviceId.parse(text)
    except ValueError:
        return None
    return device.kind if device.name == text else None


def check_agent(field: str, value: object) -> str:
    text = check_text(field, value)
    if _device_kind(text) != "agent":
        raise RecordInputError(field, f"{text!r} is not an agent id such as {agent_name(0x2A)!r}")
    return text


def check_device(field: str, value: object) -> str:
    """An anchor ("A3") or an agent id."""
    text = check_text(field, value)
    if _device_kind(text) is None:
        raise RecordInputError(
            field, f"{text!r} is neither an anchor such as 'A3' nor an agent such as '0x2A'"
        )
    return text


def check_frame(field: str, value: object) -> bytes:
    if not isinstance(value, (bytes, bytearray, memoryview)):
        raise RecordInputError(field, f"must be bytes, got {type(value).__name__}")
    data = bytes(value)
    if not 1 <= len(data) <= MAX_FRAME_BYTES:
        raise RecordInputError(field, f"{len(data)} bytes, a UWB frame has 1..{MAX_FRAME_BYTES}")
    return data


@functools.lru_cache(maxsize=256)
def check_log_keys(keys: tuple[object, ...]) -> None:
    """Check the keys of a log sample ("group.name"); a block's samples all have the same keys."""
    for key in keys:
        check_text("values key", key, _LOG_KEY, "'group.name'")


def check_choice(field: str, value: object, choices: Sequence[str]) -> str:
    if value not in choices:
        raise RecordInputError(field, f"{value!r} is not one of {', '.join(choices)}")
    return str(value)


def check_provenance(given: Mapping[str, str]) -> dict[str, str]:
    """The ``provenance`` metadata: ``given`` with every key of PROVENANCE_KEYS, and
    ``contract_version`` added; ``created``, when given, must be ISO-8601 UTC (the recorder adds it
    otherwise)."""
    for key, value in given.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise RecordInputError(f"provenance.{key}", "keys and values must be strings")
    for key in s.PROVENANCE_KEYS:
        if not given.get(key):
            raise RecordInputError(f"provenance.{key}", "missing or empty")
    check_agent("provenance.dut_agent", given["dut_agent"])
    out = dict(given)
    if out.setdefault("contract_version", s.CONTRACT_VERSION) != s.CONTRACT_VERSION:
        raise RecordInputError("provenance.contract_version", f"this writer writes {s.CONTRACT_VERSION}")
    if "created" in out:
        try:
            stamp = datetime.datetime.fromisoformat(out["created"])
        except ValueError:
            raise RecordInputError("provenance.created", f"{out['created']!r} is not ISO-8601") from None
        if stamp.utcoffset() != datetime.timedelta(0):
            raise RecordInputError("provenance.created", "must be UTC (end with Z or +00:00)")
    return out


__all__ = ["IDENT", "MAX_FRAME_BYTES", "check_agent", "check_choice", "check_device", "check_frame",
           "check_log_keys", "check_provenance", "check_real", "check_text", "check_uint", "check_vector"]
