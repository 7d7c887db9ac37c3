# SPDX-License-Identifier: GPL-3.0-or-later
"""The printed budget table: one aligned row per result, the reasons of rows that did not PASS below it."""

from __future__ import annotations

import math
from collections.abc import Sequence

from hil.budgets.evaluate import BudgetResult, Verdict

HEADER = ("budget", "value", "limit", "verdict", "samples", "clock", "source")


def format_number(value: float) -> str:
    """Four significant digits, no exponent for ordinary magnitudes; inf and nan spelled out."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value != 0.0 and (abs(value) >= 1e4 or abs(value) < 1e-3):
        return f"{value:.3e}"
    if abs(value) >= 1000.0:
        return f"{value:.0f}"
    return f"{value:.4g}"


def format_value(value: float, unit: str) -> str:
    """A number with its unit, e.g. "0.0683 m"."""
    text = format_number(value)
    return f"{text} {unit}" if unit else text


def row(result: BudgetResult) -> tuple[str, ...]:
    """The cells of one result, in HEADER order."""
    unit = result.budget.spec.unit
    return (
        result.budget.name,
        format_value(result.value, unit),
        f"{result.budget.comparator} {format_value(result.budget.limit, unit)}",
        result.verdict.value,
        str(result.samples),
        result.clock_domain,
        result.budget.source,
    )


def failure_lines(results: Sequence[BudgetResult]) -> list[str]:
    """One line per budget that did not PASS (FAIL, or INCONCLUSIVE with its reason)."""
    return [f"{r.budget.name}: {r.verdict.value} (value {r.value:.4g}, limit {r.budget.comparator} "
            f"{r.budget.limit:g}){': ' + r.reason if r.reason else ''}"
            for r in results if r.verdict != Verdict.PASS]


def format_table(results: Sequence[BudgetResult]) -> str:
    """The budget table as aligned plain text (the last column, source, is not padded)."""
    rows = [HEADER, *(row(r) for r in results)]
    widths = [max(len(r[i]) for r in rows) for i in range(len(HEADER) - 1)]
    lines = []
    for cells in rows:
        padded = [cell.ljust(width) for cell, width in zip(cells, widths, strict=False)]
        lines.append("  ".join([*padded, cells[-1]]).rstrip())
    lines.insert(1, "  ".join("-" * w for w in widths) + "  " + "-" * len(HEADER[-1]))
    notes = [f"{r.verdict.value} {r.budget.name}: {r.reason}" for r in results
             if r.verdict is not Verdict.PASS and r.reason]
    if notes:
        lines.append("")
        lines.extend(notes)
    return "\n".join(lines)


__all__ = ["HEADER", "format_number", "format_table", "format_value", "row"]
