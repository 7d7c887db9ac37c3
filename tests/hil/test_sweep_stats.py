# SPDX-License-Identifier: GPL-3.0-or-later
"""hil sweep's maths and bookkeeping on synthetic metric sets: median, p95 (nearest rank on the bad
side) and worst with their seeds, runs that did not complete and inconclusive seeds counted and never
folded into a PASS, the verdict over seeds, which recordings are kept, and what the report prints."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from hil import cli
from hil.budgets.evaluate import Verdict
from hil.budgets.spec import AppliesTo, Budget, Comparator, OverSeeds
from hil.sweep.report import Replay, format_variant
from hil.sweep.run import SweepOptions, VariantSweep, plan_sweep, write_summary
from hil.sweep.stats import SeedRun, SeedValue, bad_order, distribution, judge, nearest_rank

FIRST = 1000


def _budget(name: str = "x.rmse", comparator: Comparator = "<=", limit: float = 0.5,
            over: OverSeeds | None = None) -> Budget:
    return Budget(name=name, metric="formation_rmse_m", limit=limit, comparator=comparator,
                  applies_to=AppliesTo(("x",)), rationale="r", source="s", path="b.toml", over_seeds=over)


def _runs(values: list[float], names: tuple[str, ...] = ("x.rmse",), limit: float = 0.5) -> list[SeedRun]:
    """One completed run per value, seeds FIRST, FIRST + 1, ... in the given order."""
    runs = []
    for i, value in enumerate(values):
        verdict = Verdict.PASS if value <= limit else Verdict.FAIL
        runs.append(SeedRun(None, FIRST + i, None, {n: SeedValue(value, verdict, 100) for n in names}))
    return runs


def test_nearest_rank_is_a_seed_s_value() -> None:
    assert nearest_rank(20, 0.95) == 18  # the 19th of 20
    assert nearest_rank(100, 0.95) == 94
    assert nearest_rank(1, 0.95) == 0
    assert nearest_rank(10, 0.5) == 4


def test_median_p95_and_worst_with_their_seeds_on_the_high_side_of_a_le_budget() -> None:
    values = [float(20 - i) for i in range(20)]  # seed FIRST + i has 20 - i: the worst is the first seed
    dist = distribution(_budget(limit=100.0), _runs(values, limit=100.0))
    assert len(dist.judged) == 20
    assert dist.median == 10.5
    assert dist.p95 == (FIRST + 1, 19.0)
    assert dist.worst == (FIRST, 20.0)
    assert dist.statistic("median") == (None, 10.5)
    assert dist.worst_seeds(3) == [FIRST, FIRST + 1, FIRST + 2]
    assert dist.failed == ()


def test_a_ge_budget_is_worst_on_its_low_side() -> None:
    values = [1.0 + i for i in range(20)]
    dist = distribution(_budget(comparator=">=", limit=1.5), _runs(values, limit=-1.0))
    assert dist.worst == (FIRST, 1.0)
    assert dist.p95 == (FIRST + 1, 2.0)
    assert dist.failed == (FIRST,)


def test_ties_are_ordered_by_seed_and_inf_is_the_worst() -> None:
    assert bad_order([(5, 1.0), (3, 1.0), (4, 0.5)], "<=") == [(4, 0.5), (5, 1.0), (3, 1.0)]
    assert bad_order([(5, 1.0), (3, 1.0), (4, 0.5)], ">=") == [(5, 1.0), (3, 1.0), (4, 0.5)]
    dist = distribution(_budget(), _runs([0.1, math.inf, 0.2]))  # a seed that never converged
    assert dist.worst == (FIRST + 1, math.inf)
    assert dist.failed == (FIRST + 1,)


def test_more_worst_seeds_asked_than_judged_gives_them_all() -> None:
    dist = distribution(_budget(), _runs([0.3, 0.1]))
    assert dist.worst_seeds(5) == [FIRST, FIRST + 1]
    assert dist.worst_seeds(0) == []


def test_incomplete_and_inconclusive_seeds_are_counted_not_folded_in() -> None:
    runs = _runs([0.1, 0.2, 0.3])
    runs.append(SeedRun(None, FIRST + 3, "DUT link lost at t = 2.000 s", {}))
    runs.append(SeedRun(None, FIRST + 4, None,
                        {"x.rmse": SeedValue(math.nan, Verdict.INCONCLUSIVE, 0, "no samples in the window")}))
    runs.append(SeedRun(None, FIRST + 5, None,
                        {"x.rmse": SeedValue(0.9, Verdict.INCONCLUSIVE, 3, "3 samples, fewer than the 50")}))
    dist = distribution(_budget(), runs)
    assert dist.seeds == 6
    assert [s for s, _ in dist.judged] == [FIRST, FIRST + 1, FIRST + 2]
    assert dist.incomplete == ((FIRST + 3, "DUT link lost at t = 2.000 s"),)
    assert [s for s, _ in dist.inconclusive] == [FIRST + 4, FIRST + 5]
    assert dist.worst == (FIRST + 2, 0.3)


def test_no_judged_seed_has_no_statistic() -> None:
    dist = distribution(_budget(), [SeedRun(None, FIRST, "cf-sitl exited with code 1", {})])
    assert math.isnan(dist.median) and dist.p95 is None and dist.worst is None
    assert dist.statistic("p95")[1] != dist.statistic("p95")[1]  # NaN


def _judge(values: list[float], extra: list[SeedRun] | None = None, seeds: int = 20,
           statistic: str = "p95") -> tuple[Verdict, str]:
    budget = _budget("x.rmse_p95", over=OverSeeds(seeds, statistic))
    verdict = judge(distribution(budget, _runs(values, ("x.rmse_p95",)) + (extra or [])))
    return verdict.verdict, verdict.reason


def test_a_statistical_budget_passes_or_fails_on_its_statistic() -> None:
    nineteen_good = [0.1] * 19 + [0.9]  # one seed in 20 breaks the limit: p95 holds, worst does not
    assert _judge(nineteen_good) == (Verdict.PASS, "")
    assert _judge(nineteen_good, statistic="worst")[0] is Verdict.FAIL
    assert _judge([0.1] * 18 + [0.9] * 2)[0] is Verdict.FAIL
    assert _judge([0.1] * 10 + [0.9] * 10, statistic="median")[0] is Verdict.PASS  # 0.5 <= 0.5
    assert _judge([0.1] * 9 + [0.9] * 11, statistic="median")[0] is Verdict.FAIL


def test_fewer_judged_seeds_than_needed_is_inconclusive_with_the_reason() -> None:
    lost = [SeedRun(None, FIRST + 30, "DUT link lost at t = 5.000 s", {})]
    verdict, reason = _judge([0.1] * 12, lost)
    assert verdict is Verdict.INCONCLUSIVE
    assert reason.startswith("12 judged seed(s) of the 20 needed")
    assert f"1 run(s) did not complete (seed {FIRST + 30}: DUT link lost" in reason


def test_a_run_that_did_not_complete_is_never_folded_into_a_pass() -> None:
    lost = [SeedRun(None, FIRST + 30, "cf-sitl exited with code 139", {})]
    verdict, reason = _judge([0.1] * 20, lost)
    assert verdict is Verdict.INCONCLUSIVE
    assert "the 20 judged seeds would PASS" in reason and "cf-sitl exited with code 139" in reason


def test_judge_refuses_a_per_run_budget() -> None:
    with pytest.raises(ValueError, match="judged on each run"):
        judge(distribution(_budget(), _runs([0.1])))


def _sweep(values: list[float], failure_at: int | None = None) -> VariantSweep:
    budgets = (_budget(), _budget("x.rmse_worst", over=OverSeeds(2, "worst")))
    runs = _runs(values, ("x.rmse", "x.rmse_worst"))
    if failure_at is not None:
        runs[failure_at] = SeedRun(None, FIRST + failure_at, "DUT link lost at t = 1.000 s", {})
    sweep = VariantSweep("x", None, [FIRST + i for i in range(len(values))], budgets)
    sweep.runs = runs
    return sweep


def test_the_kept_recordings_are_the_worst_of_each_budget_and_the_runs_that_did_not_complete() -> None:
    sweep = _sweep([0.1, 0.4, 0.2, 0.3], failure_at=0)
    assert sweep.wanted(1) == {FIRST, FIRST + 1}
    assert sweep.wanted(2) == {FIRST, FIRST + 1, FIRST + 3}
    assert sweep.wanted(0) == set()


def test_a_sweep_with_a_seed_failing_a_per_run_budget_or_not_completing_is_not_a_pass() -> None:
    assert _sweep([0.1, 0.2]).failures() == []
    assert _sweep([0.1, 0.7]).failures() == ["x.rmse: FAIL on 1, INCONCLUSIVE on 0 of 2 seeds",
                                             "x.rmse_worst: FAIL over seeds"]
    lines = _sweep([0.1, 0.2, 0.3], failure_at=1).failures()
    assert lines[0] == f"x seed {FIRST + 1} did not complete: DUT link lost at t = 1.000 s"
    assert "x.rmse_worst: INCONCLUSIVE over seeds" in lines


def test_the_report_names_the_worst_seed_and_the_command_that_replays_it(tmp_path: Path) -> None:
    sweep = _sweep([0.1, 0.4, 0.2], failure_at=2)
    sweep.variant = "with_ral"
    text = format_variant(sweep, Replay("x"))
    assert f"x/with_ral: 3 seeds {FIRST}..{FIRST + 2}, 2 completed, 1 did not complete" in text
    assert f"0.4 m ({FIRST + 1})" in text
    assert f"hil run x --variant with_ral --seed {FIRST + 1}   # worst of x.rmse, x.rmse_worst" in text
    assert f"did not complete: seed {FIRST + 2}: DUT link lost" in text
    assert "INCONCLUSIVE x.rmse_worst: 1 run(s) did not complete" in text
    replay = Replay("my scenario.toml", "udp://127.0.0.1:19850", tmp_path, Path("/opt/cf-sitl"))
    assert replay.command(None, 7) == (f"hil run 'my scenario.toml' --seed 7 --dut udp://127.0.0.1:19850 "
                                       f"--budget-dir {tmp_path} --sitl-binary /opt/cf-sitl")


def test_the_summary_holds_every_seed_and_spells_out_inf(tmp_path: Path) -> None:
    sweep = _sweep([0.1, math.inf])
    doc = json.loads(write_summary(sweep, tmp_path / "s.json").read_text(encoding="utf-8"))
    assert [s["seed"] for s in doc["seeds"]] == [FIRST, FIRST + 1]
    assert doc["budgets"]["x.rmse"]["worst"] == {"seed": FIRST + 1, "value": "inf"}
    assert doc["budgets"]["x.rmse_worst"]["over_seeds"]["verdict"] == "FAIL"


def test_the_seeds_default_to_what_the_statistical_budgets_need_from_the_scenario_s_seed() -> None:
    (with_ral,) = plan_sweep("ral_drift", "with_ral", SweepOptions())
    assert with_ral.seeds == list(range(20250537, 20250537 + 20))
    assert "ral_drift.with_ral.rmse_after_drift_p95" in {b.name for b in with_ral.budgets}
    plans = plan_sweep("lps_static", None, SweepOptions(seeds=3, first_seed=5))
    assert [(p.variant, p.seeds) for p in plans] == [(v, [5, 6, 7]) for v in ("p1", "p2", "p3", "p4", "hw")]


@pytest.mark.parametrize(("argv", "error"), [
    (["lps_static", "--variant", "p1"],
     "--seeds: no statistical budget applies to lps_static/p1: give --seeds"),
    (["lps_static", "--variant", "p1", "--seeds", "0"], "--seeds: must be at least 1, got 0"),
    (["lps_static", "--seeds", "2", "--first-seed", str(2**32 - 1)],
     f"--first-seed: seeds {2**32 - 1}..{2**32} are not all within 0..{2**32 - 1}"),
    (["lps_static", "--seeds", "2", "--jobs", "0"], "--jobs: must be at least 1, got 0"),
    (["lps_static", "--seeds", "2", "--keep-worst", "-1"], "--keep-worst: must be >= 0, got -1"),
    (["lps_static", "--seeds", "2", "--dut", "radio://0/80/2M", "--jobs", "2"],
     "--dut radio://0/80/2M is one device: its seeds run one after another"),
    (["lps_static", "--seeds", "2", "--dut", "none"], "'none' runs no firmware"),
])
def test_bad_sweep_arguments_are_refused_before_anything_runs(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], error: str) -> None:
    out = tmp_path / "sweep"
    assert cli.main(["sweep", *argv, "--record-dir", str(out)]) == 2
    assert error in capsys.readouterr().err
    assert not out.exists()
