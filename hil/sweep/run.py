# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil sweep``: N seeded runs of a scenario's variants, each budget's distribution over the seeds,
the statistical budgets judged, the recordings of the worst seeds kept.

Order: every input is checked first (the scenario, the budgets, the first and the last seed within
cf-sitl's range, the DUT kind), cf-sitl is built once, then the seeds run on a local process pool
(``jobs`` processes, default every core) or as Ray tasks (:mod:`hil.sweep.cluster`). As results come
in, the sweep holds the recordings of the ``keep_worst`` worst seeds of each budget (and of the first
``keep_worst`` runs that did not complete) and deletes the others; at the end the held ones are
``<record_dir>/<run>_seed<S>.mcap``, beside ``<run>_sweep.json`` (every seed's values and each
budget's distribution). Those files of an earlier sweep are replaced.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from emulator.errors import FixtureError
from emulator.fixture import fixture_path
from emulator.scenario import load_scenario
from hil.budgets.evaluate import Verdict
from hil.budgets.spec import DEFAULT_BUDGET_DIR, Budget
from hil.dut.base import DutError
from hil.dut.registry import SITL, live_kind
from hil.dut.sitl import build_sitl
from hil.runner import SEED_MAX, prepare, recording_name, run_label
from hil.sweep.seeds import LOCAL_RAY, SeedTask, run_local
from hil.sweep.stats import Distribution, SeedRun, SweepVerdict, distribution, judge


@dataclass(frozen=True)
class SweepOptions:
    seeds: int | None = None
    """How many seeds (None: the most any statistical budget of the runs needs)."""
    first_seed: int | None = None
    """The first seed; the others follow it one by one (None: the scenario's own seed)."""
    jobs: int | None = None
    """Runs at once (None: every local core; on a Ray cluster, as many as it has CPUs)."""
    ray: str | None = None
    """A Ray cluster's address, or "local" (None: a local process pool)."""
    keep_worst: int = 1
    record_dir: Path = Path("out/sweep")
    dut: str = "sitl"
    budget_dir: Path = DEFAULT_BUDGET_DIR
    sitl_binary: Path | None = None
    progress: Callable[[str], None] | None = None
    """Told one line per finished seed."""


@dataclass
class VariantSweep:
    """The sweep of one scenario variant."""

    scenario: str
    variant: str | None
    seeds: list[int]
    budgets: tuple[Budget, ...]
    runs: list[SeedRun] = field(default_factory=list)
    kept: list[Path] = field(default_factory=list)
    summary: Path | None = None

    @property
    def label(self) -> str:
        return run_label(self.scenario, self.variant)

    @property
    def name(self) -> str:
        return recording_name(self.scenario, self.variant)

    def distributions(self) -> list[Distribution]:
        return [distribution(b, self.runs) for b in self.budgets]

    def verdicts(self) -> dict[str, SweepVerdict]:
        """The statistical budgets' verdicts, by name."""
        return {d.budget.name: judge(d) for d in self.distributions() if d.budget.over_seeds is not None}

    def incomplete(self) -> list[SeedRun]:
        return sorted((r for r in self.runs if r.failure is not None), key=lambda r: r.seed)

    def wanted(self, keep: int) -> set[int]:
        """The seeds whose recordings are kept: the ``keep`` worst of each budget, the first ``keep``
        runs that did not complete."""
        wanted = {r.seed for r in self.incomplete()[:keep]}
        for dist in self.distributions():
            wanted.update(dist.worst_seeds(keep))
        return wanted

    def failures(self) -> list[str]:
        """Why this variant's sweep is not a pass (empty: every run completed and every budget held)."""
        lines = [f"{self.label} seed {r.seed} did not complete: {r.failure}" for r in self.incomplete()]
        verdicts = self.verdicts()
        for dist in self.distributions():
            name = dist.budget.name
            if name in verdicts:
                if verdicts[name].verdict is not Verdict.PASS:
                    lines.append(f"{name}: {verdicts[name].verdict.value} over seeds")
            elif dist.failed or dist.inconclusive:
                lines.append(f"{name}: FAIL on {len(dist.failed)}, INCONCLUSIVE on {len(dist.inconclusive)} "
                             f"of {dist.seeds} seeds")
        return lines


@dataclass
class SweepResult:
    variants: list[VariantSweep]
    where: str
    """What ran the seeds (a local pool of N processes, a Ray cluster of N CPUs)."""
    host_s: float

    def failures(self) -> list[str]:
        return [line for v in self.variants for line in v.failures()]


class _Keeper:
    """Holds the recordings of the seeds that may still be among the worst, deletes the others."""

    def __init__(self, sweeps: dict[str | None, VariantSweep], keep: int,
                 progress: Callable[[str], None] | None) -> None:
        self.sweeps = sweeps
        self.keep = keep
        self.progress = progress
        self.held: dict[tuple[str | None, int], SeedRun] = {}
        self.total = sum(len(s.seeds) for s in sweeps.values())
        self.done = 0

    def __call__(self, run: SeedRun) -> None:
        sweep = self.sweeps[run.variant]
        sweep.runs.append(run)
        self.done += 1
        if self.progress is not None:
            how = "completed" if run.failure is None else f"did not complete ({run.failure})"
            self.progress(f"  {sweep.label} seed {run.seed} ({self.done}/{self.total}): {how} "
                          f"in {run.host_s:.1f} s")
        if run.recording is None and run.data is None:
            return
        self.held[(run.variant, run.seed)] = run
        wanted = sweep.wanted(self.keep)
        for key in [k for k in self.held if k[0] == run.variant and k[1] not in wanted]:
            _discard(self.held.pop(key))

    def store(self, record_dir: Path) -> None:
        """Write the held recordings to ``<record_dir>/<run>_seed<S>.mcap``."""
        for (variant, seed), run in sorted(self.held.items(), key=lambda kv: (str(kv[0][0]), kv[0][1])):
            sweep = self.sweeps[variant]
            target = record_dir / f"{sweep.name}_seed{seed}.mcap"
            if run.data is not None:
                target.write_bytes(run.data)
            elif run.recording is not None:
                shutil.move(run.recording, target)
                _discard(run)
            sweep.kept.append(target)
        self.held.clear()


def _discard(run: SeedRun) -> None:
    if run.recording is not None:
        shutil.rmtree(run.recording.parent, ignore_errors=True)


def _scenario_arg(scenario: str) -> str:
    """A scenario name as it is; a path made absolute (a worker may run elsewhere)."""
    file, shown = fixture_path("scenarios", scenario)
    return scenario if shown.startswith("fixtures/") else str(file.resolve())


def plan_sweep(scenario: str, variant: str | None, options: SweepOptions) -> list[VariantSweep]:
    """Every variant's seeds and budgets, each input checked (FixtureError / DutError)."""
    base = load_scenario(scenario)
    variants: list[str | None] = [variant] if variant else [*base.variants] or [None]
    plans = []
    for name in variants:
        sc, budgets, _ = prepare(scenario, name, options.budget_dir)
        count = options.seeds
        if count is None:
            needed = [b.over_seeds.seeds for b in budgets if b.over_seeds is not None]
            if not needed:
                label = run_label(sc.name, name)
                raise FixtureError("command line", "--seeds",
                                   f"no statistical budget applies to {label}: give --seeds")
            count = max(needed)
        if count < 1:
            raise FixtureError("command line", "--seeds", f"must be at least 1, got {count}")
        first = sc.seed if options.first_seed is None else options.first_seed
        if not 0 <= first <= first + count - 1 <= SEED_MAX:
            raise FixtureError("command line", "--first-seed", f"seeds {first}..{first + count - 1} are not "
                               f"all within 0..{SEED_MAX} (cf-sitl's --seed range)")
        plans.append(VariantSweep(sc.name, name, list(range(first, first + count)), budgets))
    return plans


def run_sweep(scenario: str, variant: str | None, options: SweepOptions) -> SweepResult:
    """Run the sweep of ``scenario`` (every variant unless ``variant``)."""
    if options.jobs is not None and options.jobs < 1:
        raise FixtureError("command line", "--jobs", f"must be at least 1, got {options.jobs}")
    if options.keep_worst < 0:
        raise FixtureError("command line", "--keep-worst", f"must be >= 0, got {options.keep_worst}")
    kind = live_kind(options.dut)
    one_device = "sitl" not in kind.features
    if one_device and (options.ray is not None or (options.jobs or 1) > 1):
        raise DutError(f"--dut {options.dut} is one device: its seeds run one after another "
                       "(--jobs 1, no --ray); only the sitl DUT starts a cf-sitl of its own per run")
    plans = plan_sweep(scenario, variant, options)
    started = time.perf_counter()
    if kind is SITL and options.sitl_binary is None:
        build_sitl()  # once, before the workers would all try
    record_dir = options.record_dir.resolve()
    record_dir.mkdir(parents=True, exist_ok=True)
    work = record_dir / ".work"
    remote = options.ray is not None and options.ray != LOCAL_RAY
    arg = _scenario_arg(scenario)
    tasks = [SeedTask(arg, plan.variant, seed, options.dut, options.budget_dir.resolve(),
                      None if remote else work / plan.name / f"seed{seed}", options.sitl_binary,
                      "bytes" if remote else "path", options.keep_worst > 0)
             for plan in plans for seed in plan.seeds]
    keeper = _Keeper({plan.variant: plan for plan in plans}, options.keep_worst, options.progress)
    try:
        if options.ray is not None:
            from hil.sweep.cluster import run_ray  # noqa: PLC0415 (Ray takes 0.7 s to import: only --ray needs it)

            where = run_ray(tasks, options.ray, options.jobs, keeper)
        else:
            jobs = 1 if one_device else min(options.jobs or os.cpu_count() or 1, len(tasks))
            run_local(tasks, jobs, keeper)
            where = f"a local pool of {jobs} process{'es' if jobs > 1 else ''}"
        keeper.store(record_dir)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for plan in plans:
        plan.summary = write_summary(plan, record_dir / f"{plan.name}_sweep.json")
    return SweepResult(plans, where, time.perf_counter() - started)


def _number(value: float) -> float | str:
    """A JSON-safe number (inf and nan spelled out)."""
    return value if math.isfinite(value) else str(value)


def write_summary(sweep: VariantSweep, path: Path) -> Path:
    """Every seed's values and each budget's distribution, as JSON."""
    verdicts = sweep.verdicts()
    budgets = {}
    for dist in sweep.distributions():
        p95, worst = dist.p95, dist.worst
        entry: dict[str, object] = {
            "metric": dist.budget.metric, "unit": dist.budget.spec.unit, "comparator": dist.budget.comparator,
            "limit": dist.budget.limit, "judged": len(dist.judged), "median": _number(dist.median),
            "p95": None if p95 is None else {"seed": p95[0], "value": _number(p95[1])},
            "worst": None if worst is None else {"seed": worst[0], "value": _number(worst[1])},
            "failed_seeds": list(dist.failed), "incomplete_seeds": [s for s, _ in dist.incomplete],
            "inconclusive_seeds": [s for s, _ in dist.inconclusive]}
        over = dist.budget.over_seeds
        if over is not None:
            verdict = verdicts[dist.budget.name]
            entry["over_seeds"] = {"statistic": over.statistic, "seeds": over.seeds,
                                   "verdict": verdict.verdict.value, "value": _number(verdict.value),
                                   "seed": verdict.seed, "reason": verdict.reason}
        budgets[dist.budget.name] = entry
    seeds = [{"seed": r.seed, "failure": r.failure, "host_s": round(r.host_s, 3),
              "values": {name: _number(v.value) for name, v in r.values.items()}}
             for r in sorted(sweep.runs, key=lambda r: r.seed)]
    doc = {"scenario": sweep.scenario, "variant": sweep.variant or "base", "seeds": seeds, "budgets": budgets,
           "kept": [p.name for p in sweep.kept]}
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    return path


__all__ = ["SweepOptions", "SweepResult", "VariantSweep", "plan_sweep", "run_sweep", "write_summary"]
