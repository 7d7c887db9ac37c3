# SPDX-License-Identifier: GPL-3.0-or-later
"""The maths of a sweep: what each seed's run gave (:class:`SeedRun`), each budget's distribution over
the seeds (:func:`distribution`: median, p95, worst and the seed of the worst) and the verdict of a
statistical budget (:func:`judge`).

Statistics are taken on the metric's bad side (hil.budgets.spec.STATISTICS): for a ``<=`` budget
high values are bad, for a ``>=`` budget low ones. The median is the usual one (the mean of the middle
two for an even count); p95 is the nearest rank ceil(0.95 n) in good-to-bad order, a value some seed
really had, so that its seed can be replayed like the worst one's.

A seed counts in a budget's distribution only when its run completed and the budget was measured on
it (per-run verdict PASS or FAIL). Runs that did not complete and seeds on which the budget was
INCONCLUSIVE are counted and named, never folded in: a statistical budget is PASS only when every
seed of the sweep was judged and there were at least as many as it needs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hil.budgets.evaluate import Verdict
from hil.budgets.spec import Budget, Comparator

P95 = 0.95


@dataclass(frozen=True)
class SeedValue:
    """One budget's result on one seed's run."""

    value: float
    verdict: Verdict
    """The per-run verdict (for a statistical budget only INCONCLUSIVE means something)."""
    samples: int
    reason: str = ""


@dataclass(frozen=True)
class SeedRun:
    """What one seeded run of a sweep returned."""

    variant: str | None
    seed: int
    failure: str | None
    """Why the run did not complete (None: it did)."""
    values: Mapping[str, SeedValue]
    """By budget name: every budget that applies, statistical ones included."""
    host_s: float = 0.0
    recording: Path | None = None
    """The recording, when it was left on a file system the sweep reads (a local pool, ``--ray local``)."""
    data: bytes | None = None
    """The recording's bytes, when it came from a node of a Ray cluster (its file is gone)."""


def bad_order(values: Sequence[tuple[int, float]], comparator: Comparator) -> list[tuple[int, float]]:
    """(seed, value) from the best to the worst for a budget with ``comparator``; of equal values the
    lowest seed counts as the worse (the worst is the first seed that showed it)."""
    sign = 1.0 if comparator == "<=" else -1.0
    return sorted(values, key=lambda sv: (sign * sv[1], -sv[0]))


def nearest_rank(n: int, fraction: float) -> int:
    """The 0-based index of the nearest-rank ``fraction`` quantile of ``n`` ordered values."""
    return max(0, math.ceil(fraction * n - 1e-9) - 1)


@dataclass(frozen=True)
class Distribution:
    """One budget over the seeds of one scenario variant."""

    budget: Budget
    seeds: int
    """Seeds the sweep ran."""
    judged: tuple[tuple[int, float], ...]
    """(seed, value) of the seeds the budget was measured on, best first."""
    incomplete: tuple[tuple[int, str], ...]
    """(seed, why) of the runs that did not complete."""
    inconclusive: tuple[tuple[int, str], ...]
    """(seed, why) of the completed runs the budget could not be judged on."""
    failed: tuple[int, ...]
    """Seeds whose value breaks the limit (what each run's own judgement of a per-run budget says)."""

    @property
    def median(self) -> float:
        return float(np.median([v for _, v in self.judged])) if self.judged else math.nan

    def _at(self, fraction: float) -> tuple[int, float] | None:
        return self.judged[nearest_rank(len(self.judged), fraction)] if self.judged else None

    @property
    def p95(self) -> tuple[int, float] | None:
        """(seed, value) of the nearest-rank p95 on the bad side; None when no seed was judged."""
        return self._at(P95)

    @property
    def worst(self) -> tuple[int, float] | None:
        """(seed, value) of the worst seed; None when no seed was judged."""
        return self.judged[-1] if self.judged else None

    def statistic(self, name: str) -> tuple[int | None, float]:
        """(seed or None for the median, value) of a statistic of hil.budgets.spec.STATISTICS."""
        if name == "median":
            return None, self.median
        picked = self.p95 if name == "p95" else self.worst
        return (None, math.nan) if picked is None else picked

    def worst_seeds(self, k: int) -> list[int]:
        """The ``k`` worst judged seeds, worst first."""
        return [seed for seed, _ in reversed(self.judged[max(0, len(self.judged) - k):])] if k > 0 else []


def distribution(budget: Budget, runs: Sequence[SeedRun]) -> Distribution:
    """The distribution of ``budget`` over ``runs`` (the seeds of one variant)."""
    judged: list[tuple[int, float]] = []
    incomplete: list[tuple[int, str]] = []
    inconclusive: list[tuple[int, str]] = []
    for run in sorted(runs, key=lambda r: r.seed):
        got = run.values.get(budget.name)
        if run.failure is not None:
            incomplete.append((run.seed, run.failure))
        elif got is None:
            inconclusive.append((run.seed, "the run did not measure it"))
        elif got.verdict is Verdict.INCONCLUSIVE or math.isnan(got.value):
            inconclusive.append((run.seed, got.reason or "no value"))
        else:
            judged.append((run.seed, got.value))
    ordered = bad_order(judged, budget.comparator)
    failed = tuple(sorted(seed for seed, value in ordered if not budget.holds(value)))
    return Distribution(budget, len(runs), tuple(ordered), tuple(incomplete), tuple(inconclusive), failed)


@dataclass(frozen=True)
class SweepVerdict:
    """A statistical budget judged over the seeds."""

    verdict: Verdict
    value: float
    """The statistic over the judged seeds (NaN when none was)."""
    seed: int | None
    """The seed the statistic's value is from (None for the median)."""
    reason: str = ""


def _missing(dist: Distribution) -> str:
    parts = []
    if dist.incomplete:
        seed, why = dist.incomplete[0]
        parts.append(f"{len(dist.incomplete)} run(s) did not complete (seed {seed}: {why})")
    if dist.inconclusive:
        seed, why = dist.inconclusive[0]
        parts.append(f"{len(dist.inconclusive)} seed(s) INCONCLUSIVE (seed {seed}: {why})")
    return "; ".join(parts)


def judge(dist: Distribution) -> SweepVerdict:
    """The verdict of a statistical budget: INCONCLUSIVE when fewer seeds than it needs were judged
    or any seed of the sweep was not (saying what the judged ones give), else PASS or FAIL."""
    over = dist.budget.over_seeds
    if over is None:
        raise ValueError(f"{dist.budget.name} is judged on each run, not over seeds")
    seed, value = dist.statistic(over.statistic)
    needed = over.seeds
    if len(dist.judged) < needed:
        missing = _missing(dist)
        return SweepVerdict(Verdict.INCONCLUSIVE, value, seed,
                            f"{len(dist.judged)} judged seed(s) of the {needed} needed"
                            f"{' (' + missing + ')' if missing else ''}")
    holds = dist.budget.holds(value)
    if dist.incomplete or dist.inconclusive:
        would = "PASS" if holds else "FAIL"
        return SweepVerdict(Verdict.INCONCLUSIVE, value, seed,
                            f"{_missing(dist)}; the {len(dist.judged)} judged seeds would {would}")
    return SweepVerdict(Verdict.PASS if holds else Verdict.FAIL, value, seed)


__all__ = ["Distribution", "SeedRun", "SeedValue", "SweepVerdict", "bad_order", "distribution", "judge",
           "nearest_rank"]
