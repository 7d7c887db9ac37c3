# SPDX-License-Identifier: GPL-3.0-or-later
"""Reading and checking fixture fields: the small readers every TOML loader of the bench shares.

``read_fixture("anchors", "cage8")`` reads ``fixtures/anchors/cage8.toml`` (a path reads that file);
``check_keys``, ``number``, ``integer``, ``text`` and ``vector`` check one table or field each. The
anchor layouts, formations and scenarios here, the budget files (``hil.budgets.spec``) and the PIL's
limits use them, so that every bad field is reported the same way: a
:class:`~emulator.errors.FixtureError` naming the file, the dotted field and the reason.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from emulator.errors import FixtureError

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
"""The repository's fixtures directory: ``fixtures/<kind>/<name>.toml``."""


def fixture_path(kind: str, name_or_path: str | Path) -> tuple[Path, str]:
    """Resolve a fixture: a bare name means ``fixtures/<kind>/<name>.toml``, anything else is a path.

    Returns the file and the string used in error messages (repo-relative for named fixtures).
    """
    shown = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in shown or "\\" in shown or shown.endswith(".toml"):
        return Path(name_or_path), shown
    return FIXTURES / kind / f"{shown}.toml", f"fixtures/{kind}/{shown}.toml"


def read_toml(path: str | Path) -> tuple[str, dict[str, Any]]:
    """Read and parse a TOML data file named by path: (the path as shown in errors, the document).
    FixtureError naming the file (field ``file``: unreadable; ``toml``: not valid TOML)."""
    where = str(path)
    try:
        with open(path, "rb") as handle:
            return where, tomllib.load(handle)
    except OSError as error:
        raise FixtureError(where, "file", f"cannot be read ({error.strerror or error})") from None
    except tomllib.TOMLDecodeError as error:
        raise FixtureError(where, "toml", f"not valid TOML: {error}") from None


def read_fixture(kind: str, name_or_path: str | Path) -> tuple[str, dict[str, Any]]:
    """Read and parse a TOML fixture, raising FixtureError for a missing file or bad TOML."""
    file, shown = fixture_path(kind, name_or_path)
    if not file.is_file():
        known = sorted(p.stem for p in (FIXTURES / kind).glob("*.toml"))
        raise FixtureError(shown, "file", f"no such {kind} fixture (shipped: {', '.join(known) or 'none'})")
    try:
        with file.open("rb") as handle:
            return shown, tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise FixtureError(shown, "file", f"not valid TOML: {error}") from None


def check_keys(table: Mapping[str, Any], path: str, where: str, required: Collection[str],
               optional: Collection[str] = ()) -> None:
    """Reject unknown keys (typos must not be ignored) and missing required ones."""
    prefix = f"{where}." if where else ""
    for key in table:
        if key not in required and key not in optional:
            known = ", ".join(sorted([*required, *optional]))
            raise FixtureError(path, f"{prefix}{key}", f"unknown key (known: {known})")
    for key in required:
        if key not in table:
            raise FixtureError(path, f"{prefix}{key}", "missing")


def number(value: object, path: str, where: str) -> float:
    """A finite number, integer or float (booleans are not numbers here), as a float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FixtureError(path, where, f"must be a number, got {type(value).__name__}")
    result = float(value)
    if not math.isfinite(result):
        raise FixtureError(path, where, "must be finite")
    return result


def integer(value: object, path: str, where: str, low: int, high: int) -> int:
    """An integer in [low, high] (booleans are not integers here)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise FixtureError(path, where, f"must be an integer, got {type(value).__name__}")
    if not low <= value <= high:
        raise FixtureError(path, where, f"must be in [{low}, {high}], got {value}")
    return value


def text(value: object, path: str, where: str) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise FixtureError(path, where, "must be a non-empty string")
    return value


def vector(value: object, path: str, where: str, length: int) -> tuple[float, ...]:
    """A list of exactly ``length`` finite numbers."""
    if not isinstance(value, list) or len(value) != length:
        got = f"{len(value)} items" if isinstance(value, list) else type(value).__name__
        raise FixtureError(path, where, f"must be a list of {length} numbers, got {got}")
    return tuple(number(item, path, f"{where}[{k}]") for k, item in enumerate(value))


__all__ = ["FIXTURES", "check_keys", "fixture_path", "integer", "number", "read_fixture", "text", "vector"]
