# SPDX-License-Identifier: GPL-3.0-or-later
"""The evaluator on the recorded fixtures of tests/fixtures/budgets: every budget FAILS its own
fixture, every metric PASSES somewhere, and runs that cannot be judged are INCONCLUSIVE."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

from hil.budgets import metrics as m
from hil.budgets.evaluate import BudgetResult, Run, Verdict, evaluate, evaluate_one, record_results
from hil.budgets.spec import METRICS, Budget, Window, load_budget_dir
from hil.recording import Recorder, RunClock
from hil.recording.reader import Recording

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "budgets"
BUDGETS = load_budget_dir()
PROVENANCE = {"scenario": "afc_converge", "variant": "base", "seed": "1", "dut": "synthetic",
              "dut_uri": "synthetic:test", "firmware": "test", "bench_version": "test",
              "created": "2026-01-01T00:00:00Z", "dut_agent": "0x33"}


def _results(name: str) -> list[BudgetResult]:
    return evaluate(Recording.open(FIXTURES / f"{name}.mcap"), BUDGETS)


def _by_name(results: list[BudgetResult]) -> dict[str, BudgetResult]:
    return {r.budget.name: r for r in results}


@pytest.mark.parametrize("budget", [b for b in BUDGETS if b.over_seeds is None], ids=lambda b: b.name)
def test_every_budget_fails_its_own_fixture(budget: Budget) -> None:
    path = FIXTURES / f"fail_{budget.name}.mcap"
    assert path.exists(), f"{budget.name} has no fixture that must fail it ({path.name})"
    assert path.stat().st_size <= 64_000
    result = _by_name(evaluate(Recording.open(path), BUDGETS))[budget.name]
    assert result.verdict is Verdict.FAIL, result
    assert result.samples >= budget.required_samples
    assert not budget.holds(result.value)


PASSING = sorted(p.stem for p in FIXTURES.glob("pass_*.mcap"))


@pytest.mark.parametrize("name", PASSING)
def test_healthy_runs_pass_every_budget_that_applies(name: str) -> None:
    results = _results(name)
    assert results
    assert [r.budget.name for r in results if r.verdict is not Verdict.PASS] == []


def test_every_metric_can_pass() -> None:
    passed = {r.budget.metric for name in PASSING for r in _results(name) if r.verdict is Verdict.PASS}
    assert passed == set(METRICS)


def test_a_bench_that_fell_behind_makes_every_result_inconclusive_but_keeps_the_values() -> None:
    results = _results("inconclusive_fell_behind")
    healthy = _by_name(_results("pass_afc_converge"))
    assert results
    for r in results:
        assert r.verdict is Verdict.INCONCLUSIVE
        assert "fell behind at t = 15.000 s" in r.reason and "acks lost 1" in r.reason
        assert r.value == pytest.approx(healthy[r.budget.name].value, rel=0.5)


def test_falling_behind_after_a_window_ends_does_not_touch_it() -> None:
    convergence = next(b for b in BUDGETS if b.name == "afc_converge.convergence_time")
    early = dataclasses.replace(convergence, window=Window(to_s=14.0), min_samples=20)
    (result,) = evaluate(Recording.open(FIXTURES / "inconclusive_fell_behind.mcap"), [early])
    assert result.verdict is Verdict.PASS and result.window_s == (0.0, 14.0)


def test_too_few_samples_is_inconclusive_never_pass_or_fail() -> None:
    results = _results("inconclusive_sparse")
    assert results
    for r in results:
        assert r.verdict is Verdict.INCONCLUSIVE, r
        assert r.reason
    reasons = _by_name(results)
    assert "31 samples, fewer than the 50 needed" in reasons["afc_converge.convergence_time"].reason
    assert reasons["afc_converge.convergence_time"].value == pytest.approx(5.0)  # still measured


def test_results_carry_clock_domain_window_and_samples() -> None:
    results = _by_name(_results("pass_ral_drift_with_ral"))
    ral = results["ral_drift.with_ral.rmse_after_drift"]
    assert ral.clock_domain == "virtual" and ral.window_s == pytest.approx((37.0, 60.0))
    assert ral.samples > 50
    gap = results["common.setpoint_gap"]
    assert gap.clock_domain == "dut" and gap.value == pytest.approx(1000.0 / 3.0, abs=1.0)
    assert "ral_drift.without_ral.rmse_after_drift" not in results


def test_after_convergence_windows_start_where_the_dut_held_its_rse_below_the_threshold() -> None:
    """rmse_after_convergence's window starts once the RSE stayed below 10 cm for its 2 s hold, not at
    the settling time (the RMS criterion of convergence_time): from there the RMSE is within the limit
    by construction, so the budget could never fail."""
    run = Run(Recording.open(FIXTURES / "pass_afc_converge.mcap"))
    t, errors = run.rse("xy")
    held = m.convergence_time(t, errors, 0.10, hold_s=2.0).value
    results = _by_name(_results("pass_afc_converge"))
    assert results["afc_converge.rmse_after_convergence"].window_s[0] == pytest.approx(held)
    assert held > results["afc_converge.convergence_time"].value


def test_a_dut_that_never_converges_has_no_after_convergence_window() -> None:
    result = _by_name(_results("fail_afc_converge.convergence_time"))["afc_converge.rmse_after_convergence"]
    assert result.verdict is Verdict.INCONCLUSIVE


def _record(path: Path, truth_agent: str, target: list[float]) -> Path:
    with Recorder(path, PROVENANCE, RunClock(1_767_225_600_000_000_000, "virtual"), idle_flush=False) as rec:
        rec.formation({"0x33": target})
        for k in range(200):
            rec.truth(k * 100_000_000, truth_agent, [-0.70, 0.75, 1.5])
        rec.run_end(covered_s=19.9, duration_s=19.9)
    return path


def test_missing_dut_data_is_inconclusive_with_the_reason(tmp_path: Path) -> None:
    budgets = [b for b in BUDGETS if b.name in ("afc_converge.convergence_time", "common.setpoint_gap")]
    good = evaluate(Recording.open(_record(tmp_path / "good.mcap", "0x33", [-0.75, 0.75, 1.5])), budgets)
    assert (good[0].verdict, good[0].value) == (Verdict.PASS, 0.0)
    assert good[1].verdict is Verdict.INCONCLUSIVE and math.isnan(good[1].value)
    assert "fewer than two DUT time stamps" in good[1].reason
    other = evaluate(Recording.open(_record(tmp_path / "other.mcap", "0x26", [-0.75, 0.75, 1.5])), budgets)
    assert other[0].verdict is Verdict.INCONCLUSIVE and "no truth for the DUT 0x33" in other[0].reason
    planar = _record(tmp_path / "planar.mcap", "0x33", [-0.75, 0.75])
    xyz = evaluate_one(Run(Recording.open(planar)), dataclasses.replace(budgets[0], params={"axes": "xyz"}))
    assert xyz.verdict is Verdict.INCONCLUSIVE and 'use axes = "xy"' in xyz.reason


def test_results_round_trip_through_the_recording(tmp_path: Path) -> None:
    results = _results("fail_common.setpoint_gap")
    path = tmp_path / "with_results.mcap"
    with Recorder(path, PROVENANCE, RunClock(1_767_225_600_000_000_000, "virtual"), idle_flush=False) as rec:
        record_results(rec, 30_000_000_000, results)
    recorded = Recording.open(path).budgets()
    assert [(b.name, b.verdict, b.samples, b.clock_domain) for b in recorded] == [
        (r.budget.name, r.verdict.value, r.samples, r.clock_domain) for r in results]
    assert [b.value for b in recorded] == pytest.approx([r.value for r in results], nan_ok=True)


def test_the_generator_reproduces_the_committed_verdicts(tmp_path: Path) -> None:
    names = ["fail_common.setpoint_gap", "pass_rates_n4_hybrid"]
    script = FIXTURES / "make_fixtures.py"
    done = subprocess.run([sys.executable, str(script), "--out", str(tmp_path), *names],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    for name in names:
        fresh = evaluate(Recording.open(tmp_path / f"{name}.mcap"), BUDGETS)
        committed = _results(name)
        assert [(r.budget.name, r.verdict, r.value) for r in fresh] == [
            (r.budget.name, r.verdict, r.value) for r in committed]
