# SPDX-License-Identifier: GPL-3.0-or-later
"""Load the PIL budgets (fixtures/budgets/pil/pil.toml): instruction counts per call and the core's
flash/RAM. The file lives in a sub-directory because hil/budgets/spec.py loads every
fixtures/budgets/*.toml as scenario budgets; these are not scenario metrics.

Format (every problem is an emulator.errors.FixtureError naming the file and the dotted field)::

    margin = 0.25                 # limit = first_measurement * (1 + margin), rounded up
    [[pil]]                       # one per harness case (firmware/pil/pil_cases.c)
    name = "afc5"
    limit = 1000                  # instructions per call, inclusive
    first_measurement = 793       # the count the limit was set from
    rationale = "..."
    source = "..."
    [[size]]                      # core_flash, core_ram (bytes, from arm-none-eabi-size)
    name = "core_flash"
    ...same keys...
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from emulator.errors import FixtureError
from emulator.fixture import check_keys, integer, number, read_toml, text

SIZE_NAMES = ("core_flash", "core_ram")
_KEYS = ("name", "limit", "first_measurement", "rationale", "source")
_MAX = 1 << 31


@dataclass(frozen=True)
class Limit:
    """An upper bound (inclusive) on one count, and why."""

    name: str
    limit: int
    first_measurement: int
    rationale: str
    source: str

    def holds(self, value: int) -> bool:
        return value <= self.limit


@dataclass(frozen=True)
class PilBudgets:
    margin: float
    counts: Mapping[str, Limit]
    """Instructions per call, by case name."""
    sizes: Mapping[str, Limit]
    """Bytes, by SIZE_NAMES."""


def _limits(path: str, doc: Mapping[str, object], key: str, margin: float) -> dict[str, Limit]:
    tables = doc.get(key)
    if not isinstance(tables, list) or not tables:
        raise FixtureError(path, key, f"needs at least one [[{key}]] table")
    limits: dict[str, Limit] = {}
    for i, table in enumerate(tables):
        at = f"{key}[{i}]"
        if not isinstance(table, dict):
            raise FixtureError(path, at, "must be a table")
        check_keys(table, path, at, required=_KEYS)
        name = text(table["name"], path, f"{at}.name")
        if name in limits:
            raise FixtureError(path, f"{at}.name", f"{name!r} is already defined")
        first = integer(table["first_measurement"], path, f"{at}.first_measurement", 1, _MAX)
        expected = math.ceil(first * (1.0 + margin))
        limit = integer(table["limit"], path, f"{at}.limit", expected, _MAX)
        limits[name] = Limit(name, limit, first, text(table["rationale"], path, f"{at}.rationale"),
                             text(table["source"], path, f"{at}.source"))
    return limits


def load_pil_budgets(path: str | Path) -> PilBudgets:
    """Load and validate the file; each limit must leave at least the stated margin."""
    where, doc = read_toml(path)
    check_keys(doc, where, "", required=("margin", "pil", "size"))
    margin = number(doc["margin"], where, "margin")
    if not 0.0 <= margin <= 1.0:
        raise FixtureError(where, "margin", f"must be in [0, 1], got {margin}")
    sizes = _limits(where, doc, "size", margin)
    unknown = sorted(set(sizes) - set(SIZE_NAMES))
    if unknown or len(sizes) != len(SIZE_NAMES):
        raise FixtureError(where, "size", f"needs exactly {', '.join(SIZE_NAMES)} (unknown: {unknown})")
    return PilBudgets(margin, _limits(where, doc, "pil", margin), sizes)
