# SPDX-License-Identifier: GPL-3.0-or-later
"""The report's markdown tables: RMSE per drone and interval (thesis Tables 3.6 and 4.2) and the
budget table. Every number comes from hil.budgets.metrics, so the report and the budgets agree."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from emulator.types import FloatArray
from hil.budgets import metrics as m
from hil.budgets.evaluate import BudgetResult, Verdict
from hil.budgets.table import HEADER, row

RMSE_METRICS = ("formation_rmse_m",)
"""Budgets whose windows become columns of the RMSE table (besides the whole run)."""


@dataclass(frozen=True)
class Interval:
    """A column of the RMSE table: a part of the run in scenario seconds."""

    label: str
    from_s: float
    to_s: float


@dataclass(frozen=True)
class RmseRow:
    """One line of the RMSE table: an agent's RMSE against its target (or the DUT's estimate
    against its truth) in each interval; NaN where the interval holds no sample."""

    label: str
    group: str
    values: tuple[float, ...]


def intervals(duration_s: float, results: Sequence[BudgetResult]) -> list[Interval]:
    """The whole run, then each distinct window judged by an RMSE budget (as resolved by the
    evaluator, so "after convergence" starts where the DUT converged)."""
    found = [Interval(f"0 ≤ t ≤ {duration_s:.3g} s", 0.0, duration_s)]
    for result in results:
        if result.budget.metric not in RMSE_METRICS:
            continue
        lo, hi = result.window_s
        if any(math.isclose(lo, i.from_s) and math.isclose(hi, i.to_s) for i in found):
            continue
        label = f"t ≥ {lo:.3g} s" if math.isclose(hi, duration_s) else f"{lo:.3g} ≤ t ≤ {hi:.3g} s"
        if result.budget.window.after_convergence:
            label += " (after convergence)"
        found.append(Interval(label, lo, hi))
    return found


def _inside(t: FloatArray, interval: Interval) -> npt.NDArray[np.bool_]:
    return m.in_window(t, interval.from_s, interval.to_s)


def formation_row(label: str, group: str, t: FloatArray, xyz: FloatArray, target: FloatArray,
                  axes: str, columns: Sequence[Interval]) -> RmseRow:
    """RMSE of true positions against the target, per interval."""
    errors = m.rse(xyz, target, axes)
    return RmseRow(label, group, tuple(m.rmse(errors[_inside(t, c)]).value for c in columns))


def estimate_row(label: str, t_est: FloatArray, est: FloatArray, t_truth: FloatArray,
                 truth: FloatArray, axes: str, columns: Sequence[Interval]) -> RmseRow:
    """RMSE of the DUT's estimate against its truth, per interval."""
    return RmseRow(label, "Estimate", tuple(
        m.tracking_rmse(t_est[keep], est[keep], t_truth, truth, axes).value
        for keep in (_inside(t_est, c) for c in columns)))


def _cell(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.4f}"


def markdown_table(header: Sequence[str], body: Iterable[Sequence[str]]) -> list[str]:
    """The lines of a markdown table (a "|" inside a cell is escaped)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in body]


def rmse_markdown(rows: Sequence[RmseRow], columns: Sequence[Interval]) -> str:
    """Rows grouped as in the thesis (leaders, followers, ...) with an average per group of two or more."""
    lines = [
        "| Drone | " + " | ".join(f"{c.label} (m)" for c in columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    groups: dict[str, list[RmseRow]] = {}
    for r in rows:
        groups.setdefault(r.group, []).append(r)
    for group, members in groups.items():
        lines.append(f"| **{group}** |" + " |" * len(columns))
        lines.extend(f"| {r.label} | " + " | ".join(_cell(v) for v in r.values) + " |" for r in members)
        if len(members) > 1:
            averages = [float(np.nanmean(col)) if not np.isnan(col).all() else math.nan
                        for col in np.array([r.values for r in members]).T]
            lines.append(f"| Average ({group}) | " + " | ".join(_cell(v) for v in averages) + " |")
    return "\n".join(lines)


def budget_markdown(results: Sequence[BudgetResult]) -> str:
    """The budget table (the printed table's columns) in markdown, with INCONCLUSIVE reasons below."""
    lines = markdown_table(HEADER, (row(r) for r in results))
    reasons = [f"- {r.budget.name}: {r.reason}" for r in results if r.verdict is Verdict.INCONCLUSIVE]
    if reasons:
        lines.extend(["", "INCONCLUSIVE:", *reasons])
    return "\n".join(lines)


def provenance_markdown(provenance: Mapping[str, str]) -> str:
    return "\n".join(markdown_table(("key", "value"), sorted(provenance.items())))


__all__ = [
    "Interval",
    "RmseRow",
    "budget_markdown",
    "estimate_row",
    "formation_row",
    "intervals",
    "markdown_table",
    "provenance_markdown",
    "rmse_markdown",
]
