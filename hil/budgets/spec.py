# SPDX-License-Identifier: GPL-3.0-or-later
"""Budgets as data: the metric catalogue and the loader/validator of ``fixtures/budgets/*.toml``.

A budget file is an array of ``[[budget]]`` tables::

    [[budget]]
    name = "afc_converge.convergence_time"      # unique over all files
    metric = "settling_time_s"                 # a key of METRICS
    limit = 12.0
    comparator = "<="                          # "<=" or ">="
    window = { from_s = 0.0, to_s = 50.0 }     # optional; or window = "after_convergence"
    params = { threshold_m = 0.10, axes = "xy" }   # optional, per metric (METRICS[metric].params)
    min_samples = 50                           # optional, overrides the metric's default
    over_seeds = { seeds = 20, statistic = "p95" }  # optional: judged by `hil sweep` on the statistic
                                               # of the seeds' values, never on one run
    applies_to = { scenario = "afc_converge" } # scenario: name, list of names or "*"; optional variant(s),
                                               # each naming a scenario of fixtures/scenarios (a variant);
                                               # optional dut_feature(s) of hil.dut.base.FEATURES: only
                                               # on a DUT kind with all of them (e.g. "hardware")
    rationale = "why this limit"
    source = "where the number comes from"

A budget with ``over_seeds`` is a statistical budget: its limit bounds a statistic (STATISTICS) of
its metric over at least ``seeds`` seeded runs, which ``hil sweep`` judges (:mod:`hil.sweep`); a
single run is one sample of it and does not judge it.

Every problem is a :class:`emulator.errors.FixtureError` naming the file and the dotted field.
"""

from __future__ import annotations

import difflib
import fnmatch
import math
import tomllib
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Literal

from emulator.errors import FixtureError
from emulator.fixture import check_keys, integer, number, read_toml, text
from emulator.scenario import Scenario, load_scenario
from hil.budgets.metrics import AXES
from hil.dut.base import FEATURES

DEFAULT_BUDGET_DIR = Path(__file__).resolve().parents[2] / "fixtures" / "budgets"
"""The repository's budget files (fixtures/budgets)."""
DEFAULT_SCENARIO_DIR = DEFAULT_BUDGET_DIR.parent / "scenarios"
"""The scenarios budget names resolve against (fixtures/scenarios)."""
BASE = "base"
"""The variant name of a scenario without variants (``provenance.variant``)."""

Comparator = Literal["<=", ">="]
ClockKind = Literal["dut", "bench"]
ParamKind = Literal["axes", "positive"]


@dataclass(frozen=True)
class MetricSpec:
    """What a metric measures, in which unit and clock, and what a budget may configure."""

    unit: str
    clock: ClockKind
    """"dut": computed from DUT time stamps or DUT-side statistics; "bench": from bench time."""
    min_samples: int
    """Default number of samples below which the result is INCONCLUSIVE."""
    description: str
    params: Mapping[str, ParamKind] = field(default_factory=dict)
    convergence_window: bool = False
    """Whether the window may be "after_convergence" (needs the RSE of the DUT)."""


_RSE_PARAMS: Mapping[str, ParamKind] = {"axes": "axes", "threshold_m": "positive", "hold_s": "positive"}

METRICS: Mapping[str, MetricSpec] = {
    "control_rate_min": MetricSpec(
        "1/s", "dut", 5, "smallest fc.controlRate reading (statsCnt rate over 500 ms) in the window"),
    "law_exec_excess": MetricSpec(
        "", "dut", 2, "largest excess of law executions over P2P packets received since the window start"),
    "control_p2p_rate_error": MetricSpec(
        "", "dut", 5, "|mean fc.controlRate / mean fc.P2PRate - 1| over the window"),
    "control_p2p_rate_ratio": MetricSpec(
        "", "dut", 5, "mean fc.controlRate / mean fc.P2PRate over the window"),
    "latency_p99_us": MetricSpec(
        "us", "dut", 100, "the DUT's P2P-to-setpoint latency p99 at its last reading in the window"),
    "setpoint_gap_max_ms": MetricSpec(
        "ms", "dut", 2, "longest DUT-time gap between setpoints (and from the window edges)"),
    "position_rmse_m": MetricSpec(
        "m", "bench", 50, "RMSE of stateEstimate against the DUT's true position",
        params={"axes": "axes"}),
    "formation_rmse_m": MetricSpec(
        "m", "bench", 50, "RMSE of the DUT's true position against its target A p + b",
        params=_RSE_PARAMS, convergence_window=True),
    "settling_time_s": MetricSpec(
        "s", "bench", 50, "first time from which the RMSE of the DUT's RSE over the rest of the window stays "
                          "within threshold_m", params={"axes": "axes", "threshold_m": "positive"}),
    "ral_detection_time_s": MetricSpec(
        "s", "bench", 2, "from the window start to the first fc.spStatus sample of a RAL-inferred setpoint"),
    "position_recovery_time_s": MetricSpec(
        "s", "bench", 50, "from the window start until the position estimate's error is below threshold_m "
                          "and stays below", params=_RSE_PARAMS),
    "stack_free_min_words": MetricSpec(
        "words", "dut", 2, "smallest hil.stackFree reading (the Crazyflie app task's stack high-water mark, "
                           "uxTaskGetStackHighWaterMark, in 4-byte words) in the window"),
}
"""Every metric the evaluator knows. Parameter defaults: axes "xyz", threshold_m 0.10, hold_s none."""

PARAM_DEFAULTS: Mapping[str, str | float | None] = {"axes": "xyz", "threshold_m": 0.10, "hold_s": None}


@dataclass(frozen=True)
class Window:
    """The part of a run a budget judges, in scenario seconds. None = start / end of the run."""

    from_s: float | None = None
    to_s: float | None = None
    after_convergence: bool = False

    def describe(self) -> str:
        if self.after_convergence:
            return "after convergence"
        start = f"{self.from_s:g}" if self.from_s is not None else "start"
        end = f"{self.to_s:g} s" if self.to_s is not None else "end"
        return f"{start} .. {end}"


STATISTICS = ("median", "p95", "worst")
"""What a statistical budget bounds, each taken on the metric's bad side (the high values of a "<="
budget, the low ones of a ">="): the median, the 95th percentile by nearest rank (95 % of the seeds
are at least this good), the worst seed."""
P95_MIN_SEEDS = 20
"""Fewest seeds a p95 budget may ask for: below 20, the nearest-rank p95 is the worst seed."""
MAX_SEEDS = 10_000


@dataclass(frozen=True)
class OverSeeds:
    """A statistical budget's judgement: ``statistic`` over at least ``seeds`` completed, judged runs."""

    seeds: int
    statistic: str

    def describe(self) -> str:
        return f"{self.statistic} over {self.seeds} seeds"


@dataclass(frozen=True)
class AppliesTo:
    """Scenario and variant patterns (fnmatch; "*" = all) a budget is evaluated on, and the DUT
    features (hil.dut.base.FEATURES) a run's DUT kind must have for it (none: any DUT)."""

    scenarios: tuple[str, ...]
    variants: tuple[str, ...] | None = None
    dut_features: frozenset[str] = frozenset()

    def matches(self, scenario: str, variant: str | None, features: Collection[str] = ()) -> bool:
        if not any(fnmatch.fnmatchcase(scenario, p) for p in self.scenarios):
            return False
        if not self.dut_features <= set(features):
            return False
        if self.variants is None:
            return True
        return variant is not None and any(fnmatch.fnmatchcase(variant, p) for p in self.variants)


@dataclass(frozen=True)
class Budget:
    """One budget: a limit on a metric, where it applies, and why."""

    name: str
    metric: str
    limit: float
    comparator: Comparator
    applies_to: AppliesTo
    rationale: str
    source: str
    path: str
    window: Window = Window()
    params: Mapping[str, str | float | None] = field(default_factory=dict)
    min_samples: int | None = None
    over_seeds: OverSeeds | None = None
    """Judged over seeds by ``hil sweep`` (None: judged on each run)."""

    @property
    def spec(self) -> MetricSpec:
        return METRICS[self.metric]

    @property
    def required_samples(self) -> int:
        return self.min_samples if self.min_samples is not None else self.spec.min_samples

    def param(self, name: str) -> Any:
        """A parameter's configured value, or its default."""
        return self.params.get(name, PARAM_DEFAULTS[name])

    def holds(self, value: float) -> bool:
        """Whether ``value`` satisfies the limit (NaN never does; callers handle NaN first)."""
        return value <= self.limit if self.comparator == "<=" else value >= self.limit


Runs = Mapping[str, Mapping[str, float]]
"""Every scenario a budget may name: its variants (``BASE`` for none) and their duration_s."""


@cache
def _runs_of(scenario_dir: Path) -> dict[str, dict[str, float]]:
    runs: dict[str, dict[str, float]] = {}
    for path in sorted(scenario_dir.glob("*.toml")):
        base = load_scenario(path)
        variants = {v: load_scenario(path, v).duration_s for v in base.variants}
        runs[base.name] = variants or {BASE: base.duration_s}
    return runs


def scenario_runs(scenario_dir: str | Path = DEFAULT_SCENARIO_DIR) -> Runs:
    """The scenarios of ``scenario_dir`` with the duration of each variant (loaded once per directory)."""
    return _runs_of(Path(scenario_dir).resolve())


def runs_of(source: str | Path, scenario: Scenario) -> Runs:
    """One scenario with its variants, loaded from ``source`` (its name or path, e.g. a file outside
    fixtures/scenarios that a run loaded)."""
    variants = {v: load_scenario(source, v).duration_s for v in scenario.variants}
    return {scenario.name: variants or {BASE: scenario.duration_s}}


@cache
def _beside(directory: Path) -> dict[str, Mapping[str, float]]:
    """The scenario files of ``directory`` (files that do not load as a scenario are not scenarios)."""
    runs: dict[str, Mapping[str, float]] = {}
    if directory == DEFAULT_SCENARIO_DIR.parent.resolve():
        return runs
    for path in sorted(directory.glob("*.toml")):
        try:
            runs.update(runs_of(path, load_scenario(path)))
        except FixtureError:
            continue
    return runs


def recorded_runs(name: str, variant: str, scenario_toml: str, duration_s: float) -> Runs:
    """The scenario of a recording: its ``variant`` lasted ``duration_s``; the other variants of its
    attached ``scenario.toml`` are known by name (their windows are not checked)."""
    try:
        others = tomllib.loads(scenario_toml).get("variant", {})
    except tomllib.TOMLDecodeError:
        others = {}
    names = [*others] if isinstance(others, dict) else []
    return {name: {**dict.fromkeys(names, math.inf), variant: duration_s}}


_REQUIRED_KEYS = ("name", "metric", "limit", "comparator", "applies_to", "rationale", "source")
_OPTIONAL_KEYS = ("window", "params", "min_samples", "over_seeds")


def load_budgets(path: str | Path, scenario_dir: str | Path = DEFAULT_SCENARIO_DIR,
                 also: Runs | None = None) -> tuple[Budget, ...]:
    """Load and validate one budget file; the scenario and variant names of ``applies_to`` must name
    scenarios of ``scenario_dir`` or of ``also`` (the scenario a run or a recording brings along),
    and a window must start within each run it applies to."""
    runs = {**scenario_runs(scenario_dir), **(also or {})}
    where, doc = read_toml(path)
    unknown = set(doc) - {"budget"}
    if unknown:
        raise FixtureError(where, sorted(unknown)[0], "unknown top-level key (only [[budget]] tables)")
    tables = doc.get("budget")
    if not isinstance(tables, list) or not tables:
        raise FixtureError(where, "budget", "needs at least one [[budget]] table")
    budgets = tuple(_budget(where, f"budget[{i}]", t, runs) for i, t in enumerate(tables))
    _check_unique(budgets)
    return budgets


def load_budget_dir(
    directory: str | Path = DEFAULT_BUDGET_DIR,
    scenario_dir: str | Path = DEFAULT_SCENARIO_DIR,
    also: Runs | None = None,
) -> tuple[Budget, ...]:
    """Load every ``*.toml`` of a directory (sorted by file name); names must be unique over all.
    Names resolve as for ``load_budgets``, and also against the scenario files beside the directory
    (``<directory>/../*.toml``, as in examples/: a scenario and its ``budgets/``)."""
    files = sorted(Path(directory).glob("*.toml"))
    if not files:
        raise FixtureError(str(directory), "directory", "has no *.toml budget files")
    known = {**_beside(Path(directory).resolve().parent), **(also or {})}
    budgets = tuple(b for f in files for b in load_budgets(f, scenario_dir, known))
    _check_unique(budgets)
    return budgets


def applicable(budgets: Iterable[Budget], scenario: str, variant: str | None,
               features: Collection[str] = ()) -> tuple[Budget, ...]:
    """The budgets that apply to a run of ``scenario`` (and ``variant``) on a DUT kind with
    ``features`` (none given: only the budgets that ask for no DUT feature)."""
    return tuple(b for b in budgets if b.applies_to.matches(scenario, variant, features))


def _check_unique(budgets: Sequence[Budget]) -> None:
    seen: dict[str, str] = {}
    for budget in budgets:
        if budget.name in seen:
            where = seen[budget.name]
            raise FixtureError(budget.path, "name", f"{budget.name!r} is already defined in {where}")
        seen[budget.name] = budget.path


def _budget(path: str, at: str, table: object, runs: Runs) -> Budget:
    if not isinstance(table, dict):
        raise FixtureError(path, at, "must be a table")
    check_keys(table, path, at, required=_REQUIRED_KEYS, optional=_OPTIONAL_KEYS)
    name = _text(path, f"{at}.name", table["name"])
    metric = _text(path, f"{at}.metric", table["metric"])
    if metric not in METRICS:
        known = ", ".join(sorted(METRICS))
        raise FixtureError(path, f"{at}.metric", f"unknown metric {metric!r} (known: {known})")
    comparator = table["comparator"]
    if comparator not in ("<=", ">="):
        raise FixtureError(path, f"{at}.comparator", f'must be "<=" or ">=", got {comparator!r}')
    spec = METRICS[metric]
    applies_to = _applies_to(path, f"{at}.applies_to", table["applies_to"], runs)
    window = _window(path, f"{at}.window", table.get("window"), spec)
    if window.from_s is not None:
        for scenario, variants in runs.items():
            for variant, duration_s in variants.items():
                if applies_to.matches(scenario, variant) and window.from_s >= duration_s:  # inf: unknown
                    raise FixtureError(path, f"{at}.window.from_s", f"{window.from_s:g} s is not within the "
                                       f"{duration_s:g} s of {scenario}/{variant}: nothing would be judged")
    return Budget(
        name=name,
        metric=metric,
        limit=number(table["limit"], path, f"{at}.limit"),
        comparator=comparator,
        applies_to=applies_to,
        rationale=_text(path, f"{at}.rationale", table["rationale"]),
        source=_text(path, f"{at}.source", table["source"]),
        path=path,
        window=window,
        params=_params(path, f"{at}.params", table.get("params", {}), spec),
        min_samples=_min_samples(path, f"{at}.min_samples", table.get("min_samples")),
        over_seeds=_over_seeds(path, f"{at}.over_seeds", table.get("over_seeds")),
    )


def _text(path: str, at: str, value: object) -> str:
    return text(value, path, at).strip()


def _patterns(path: str, at: str, value: object) -> tuple[str, ...]:
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items:
        raise FixtureError(path, at, "must be a name or a non-empty list of names")
    return tuple(_text(path, f"{at}[{i}]", item) for i, item in enumerate(items))


def _applies_to(path: str, at: str, value: object, runs: Runs) -> AppliesTo:
    """The scenario and variant patterns; each must name at least one scenario (and variant of one)."""
    if not isinstance(value, dict):
        raise FixtureError(path, at, "must be a table with scenario and optional variant")
    check_keys(value, path, at, required=("scenario",), optional=("variant", "dut_feature"))
    scenarios = _patterns(path, f"{at}.scenario", value["scenario"])
    matched: list[str] = []
    for i, pattern in enumerate(scenarios):
        found = fnmatch.filter(runs, pattern)
        if not found:
            where = f"{at}.scenario" if isinstance(value["scenario"], str) else f"{at}.scenario[{i}]"
            raise FixtureError(path, where, f"{pattern!r} names no scenario{_did_you_mean(pattern, runs)}")
        matched += found
    variants = _patterns(path, f"{at}.variant", value["variant"]) if "variant" in value else None
    known = sorted({v for name in matched for v in runs[name]})
    for i, pattern in enumerate(variants or ()):
        if not fnmatch.filter(known, pattern):
            where = f"{at}.variant" if isinstance(value["variant"], str) else f"{at}.variant[{i}]"
            raise FixtureError(path, where, f"{pattern!r} names no variant of {', '.join(matched)}"
                               f"{_did_you_mean(pattern, known)}")
    features = _patterns(path, f"{at}.dut_feature", value["dut_feature"]) if "dut_feature" in value else ()
    for i, feature in enumerate(features):
        if feature not in FEATURES:
            where = f"{at}.dut_feature" if isinstance(value["dut_feature"], str) else f"{at}.dut_feature[{i}]"
            raise FixtureError(path, where, f"{feature!r} is not a DUT feature ({', '.join(FEATURES)})")
    return AppliesTo(scenarios, variants, frozenset(features))


def _did_you_mean(name: str, known: Iterable[str]) -> str:
    names = sorted(known)
    close = difflib.get_close_matches(name, names, n=1)
    hint = f": did you mean {close[0]!r}?" if close else ""
    return f"{hint} (known: {', '.join(names)})"


def _window(path: str, at: str, value: object, spec: MetricSpec) -> Window:
    if value is None:
        return Window()
    if value == "after_convergence":
        if not spec.convergence_window:
            raise FixtureError(path, at, '"after_convergence" is only defined for formation_rmse_m')
        return Window(after_convergence=True)
    if not isinstance(value, dict):
        raise FixtureError(path, at, 'must be {from_s, to_s} or "after_convergence"')
    check_keys(value, path, at, required=(), optional=("from_s", "to_s"))
    from_s = number(value["from_s"], path, f"{at}.from_s") if "from_s" in value else None
    to_s = number(value["to_s"], path, f"{at}.to_s") if "to_s" in value else None
    if from_s is not None and from_s < 0.0:
        raise FixtureError(path, f"{at}.from_s", "must not be negative")
    if to_s is not None and to_s <= (from_s or 0.0):
        raise FixtureError(path, f"{at}.to_s", "must be after from_s (and after 0)")
    return Window(from_s, to_s)


def _params(path: str, at: str, value: object, spec: MetricSpec) -> dict[str, str | float | None]:
    if not isinstance(value, dict):
        raise FixtureError(path, at, "must be a table")
    params: dict[str, str | float | None] = {}
    for key, item in value.items():
        kind = spec.params.get(key)
        if kind is None:
            known = ", ".join(sorted(spec.params)) or "none"
            raise FixtureError(path, f"{at}.{key}", f"unknown parameter for this metric (known: {known})")
        if kind == "axes":
            if item not in AXES:
                raise FixtureError(path, f"{at}.{key}", f"must be one of {', '.join(sorted(AXES))}")
            params[key] = item
        else:
            positive = number(item, path, f"{at}.{key}")
            if positive <= 0.0:
                raise FixtureError(path, f"{at}.{key}", "must be positive")
            params[key] = positive
    return params


def _min_samples(path: str, at: str, value: object) -> int | None:
    return None if value is None else integer(value, path, at, 1, 2**63 - 1)


def _over_seeds(path: str, at: str, value: object) -> OverSeeds | None:
    """``{ seeds = N, statistic = "p95" }``: N in 2..MAX_SEEDS (one seed is a run: a plain budget),
    a statistic of STATISTICS, p95 over at least P95_MIN_SEEDS seeds."""
    if value is None:
        return None
    if not isinstance(value, dict):
        shape = f"{{ seeds = <count>, statistic = <one of {', '.join(STATISTICS)}> }}"
        raise FixtureError(path, at, f"must be a table {shape}")
    check_keys(value, path, at, required=("seeds", "statistic"))
    seeds = integer(value["seeds"], path, f"{at}.seeds", 2, MAX_SEEDS)
    statistic = _text(path, f"{at}.statistic", value["statistic"])
    if statistic not in STATISTICS:
        raise FixtureError(path, f"{at}.statistic",
                           f"unknown statistic {statistic!r}{_did_you_mean(statistic, STATISTICS)}")
    if statistic == "p95" and seeds < P95_MIN_SEEDS:
        raise FixtureError(path, f"{at}.seeds", f"p95 needs at least {P95_MIN_SEEDS} seeds, got {seeds}: "
                           "below that its nearest rank is the worst seed (use statistic = \"worst\")")
    return OverSeeds(seeds, statistic)


__all__ = [
    "BASE",
    "DEFAULT_BUDGET_DIR",
    "DEFAULT_SCENARIO_DIR",
    "MAX_SEEDS",
    "METRICS",
    "P95_MIN_SEEDS",
    "PARAM_DEFAULTS",
    "STATISTICS",
    "AppliesTo",
    "Budget",
    "MetricSpec",
    "OverSeeds",
    "Window",
    "applicable",
    "load_budget_dir",
    "load_budgets",
    "recorded_runs",
    "runs_of",
    "scenario_runs",
]
