# SPDX-License-Identifier: GPL-3.0-or-later
"""What ``hil sweep`` prints: per variant, one row per budget (the seeds it was judged on, median,
p95 and worst with their seeds, the per-run verdicts, the verdict over seeds), the runs that did not
complete, the reasons of everything that did not PASS, and the exact ``hil run`` command that
replays each worst seed."""

from __future__ import annotations

import shlex
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hil.budgets.evaluate import Verdict
from hil.budgets.spec import DEFAULT_BUDGET_DIR
from hil.budgets.table import format_value
from hil.sweep.run import SweepResult, VariantSweep
from hil.sweep.stats import Distribution, SweepVerdict

HEADER = ("budget", "judged", "median", "p95 (seed)", "worst (seed)", "per run", "over seeds")


@dataclass(frozen=True)
class Replay:
    """How the sweep was asked for, to print the ``hil run`` that replays one of its seeds."""

    scenario: str
    dut: str = "sitl"
    budget_dir: Path = DEFAULT_BUDGET_DIR
    sitl_binary: Path | None = None

    def command(self, variant: str | None, seed: int) -> str:
        words = ["hil", "run", self.scenario]
        if variant:
            words += ["--variant", variant]
        words += ["--seed", str(seed)]
        if self.dut != "sitl":
            words += ["--dut", self.dut]
        if self.budget_dir.resolve() != DEFAULT_BUDGET_DIR.resolve():
            words += ["--budget-dir", str(self.budget_dir)]
        if self.sitl_binary is not None:
            words += ["--sitl-binary", str(self.sitl_binary)]
        return shlex.join(words)


def _at(dist: Distribution, picked: tuple[int, float] | None) -> str:
    if picked is None:
        return "-"
    return f"{format_value(picked[1], dist.budget.spec.unit)} ({picked[0]})"


def _per_run(dist: Distribution) -> str:
    if dist.budget.over_seeds is not None:
        return "-"
    judged = len(dist.judged)
    if dist.failed:
        return f"FAIL {len(dist.failed)}/{judged}"
    return f"PASS {judged}/{judged}" if judged else "-"


def _over(dist: Distribution, verdict: SweepVerdict | None) -> str:
    over = dist.budget.over_seeds
    if over is None or verdict is None:
        return "-"
    unit = dist.budget.spec.unit
    return (f"{verdict.verdict.value}: {over.statistic} {format_value(verdict.value, unit)} (limit "
            f"{dist.budget.comparator} {format_value(dist.budget.limit, unit)}, {over.seeds} seeds needed)")


def _table(rows: Sequence[tuple[str, ...]]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(HEADER) - 1)]
    lines = ["  ".join([*(c.ljust(w) for c, w in zip(r, widths, strict=False)), r[-1]]).rstrip()
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths) + "  " + "-" * len(HEADER[-1]))
    return lines


def format_variant(sweep: VariantSweep, replay: Replay) -> str:
    """The report of one variant's sweep."""
    done = len(sweep.runs) - len(sweep.incomplete())
    count = len(sweep.seeds)
    lines = [f"{sweep.label}: {count} seed{'s' if count != 1 else ''} {sweep.seeds[0]}..{sweep.seeds[-1]}, "
             f"{done} completed, {len(sweep.incomplete())} did not complete"]
    verdicts = sweep.verdicts()
    dists = sweep.distributions()
    rows = [HEADER]
    for dist in dists:
        name = dist.budget.name
        rows.append((name, str(len(dist.judged)), format_value(dist.median, dist.budget.spec.unit),
                     _at(dist, dist.p95), _at(dist, dist.worst), _per_run(dist),
                     _over(dist, verdicts.get(name))))
    lines += _table(rows) if dists else ["  no budget applies: nothing was judged"]
    lines += [f"  did not complete: seed {run.seed}: {run.failure}" for run in sweep.incomplete()]
    for dist in dists:
        name = dist.budget.name
        if dist.failed and dist.budget.over_seeds is None:
            lines.append(f"  FAIL {name} on seeds {', '.join(map(str, dist.failed))}")
        if dist.inconclusive:
            seed, why = dist.inconclusive[0]
            lines.append(f"  INCONCLUSIVE {name} on {len(dist.inconclusive)} seed(s), first {seed}: {why}")
        verdict = verdicts.get(name)
        if verdict is not None and verdict.verdict is not Verdict.PASS and verdict.reason:
            lines.append(f"  {verdict.verdict.value} {name}: {verdict.reason}")
    worst: dict[int, list[str]] = {}
    for dist in dists:
        if dist.worst is not None:
            worst.setdefault(dist.worst[0], []).append(dist.budget.name)
    if worst:
        lines.append("  replay the worst seed:")
        lines += [f"    {replay.command(sweep.variant, seed)}   # worst of {', '.join(names)}"
                  for seed, names in sorted(worst.items())]
    if sweep.kept:
        lines.append(f"  recordings kept: {', '.join(str(p) for p in sweep.kept)}")
    if sweep.summary is not None:
        lines.append(f"  every seed's values: {sweep.summary}")
    return "\n".join(lines)


def format_sweep(result: SweepResult, replay: Replay) -> str:
    """The whole report, ending with the sweep's verdict."""
    seeds = sum(len(v.seeds) for v in result.variants)
    parts = [format_variant(v, replay) for v in result.variants]
    failures = result.failures()
    verdict = "sweep: PASS" if not failures else "sweep: NOT PASSED\n" + "\n".join(f"  {f}" for f in failures)
    runs = f"{seeds} run{'s' if seeds != 1 else ''}"
    parts.append(f"{runs} on {result.where} in {result.host_s:.1f} s\n{verdict}")
    return "\n\n".join(parts)


__all__ = ["HEADER", "Replay", "format_sweep", "format_variant"]
