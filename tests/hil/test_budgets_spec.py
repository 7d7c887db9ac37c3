# SPDX-License-Identifier: GPL-3.0-or-later
"""Budget files: the shipped ones load and fit the scenarios; every broken copy names its field."""

from __future__ import annotations

import fnmatch
import math
from pathlib import Path

import pytest

from emulator.errors import FixtureError
from emulator.scenario import load_scenario
from hil.budgets.evaluate import EXTRACTORS, evaluate
from hil.budgets.spec import DEFAULT_BUDGET_DIR, METRICS, applicable, load_budget_dir, load_budgets
from hil.recording import Recording
from hil.runner import RunResult, prepare, summary

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "budgets"

GOOD = """
[[budget]]
name = "x.gap"
metric = "setpoint_gap_max_ms"
limit = 500.0
comparator = "<="
window = { from_s = 3.0 }
applies_to = { scenario = "afc_converge" }
rationale = "the supervisor warns at 500 ms"
source = "supervisor.c"
"""


def _write(tmp_path: Path, text: str, name: str = "b.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_every_shipped_budget_loads_with_a_known_metric_rationale_and_source() -> None:
    budgets = load_budget_dir()
    assert {p.name for p in DEFAULT_BUDGET_DIR.glob("*.toml")} == {
        "common.toml", "afc_converge.toml", "ral_drift.toml", "lps_static.toml", "rates_p2p_vs_hybrid.toml",
        "anchor_outage.toml", "late_anchor.toml", "clock_extremes.toml", "neighbour_silent.toml",
        "p2p_burst_loss.toml", "nlos_obstacle.toml", "hardware.toml"}
    assert len(budgets) >= 10
    for budget in budgets:
        assert budget.metric in METRICS
        assert budget.rationale and budget.source
        assert Path(budget.path).read_text(encoding="utf-8").startswith("# SPDX-License-Identifier:")


def test_the_evaluator_knows_exactly_the_catalogued_metrics() -> None:
    assert set(EXTRACTORS) == set(METRICS)


def test_every_budget_applies_to_a_real_scenario_and_variant() -> None:
    for budget in load_budget_dir():
        matched = 0
        for scenario_file in sorted((DEFAULT_BUDGET_DIR.parent / "scenarios").glob("*.toml")):
            scenario = load_scenario(scenario_file.stem)
            if not any(fnmatch.fnmatchcase(scenario.name, p) for p in budget.applies_to.scenarios):
                continue
            variants = scenario.variants or ("base",)
            features = budget.applies_to.dut_features
            matched += sum(budget.applies_to.matches(scenario.name, v, features) for v in variants)
        assert matched, f"{budget.name} applies to no scenario/variant of fixtures/scenarios"


def test_applicable_selects_by_scenario_and_variant_pattern() -> None:
    budgets = load_budget_dir()
    hybrid = {b.name for b in applicable(budgets, "rates_p2p_vs_hybrid", "n4_hybrid")}
    assert hybrid == {"rates.hybrid.control_above_p2p"}
    p2p = {b.name for b in applicable(budgets, "rates_p2p_vs_hybrid", "n4_p2p")}
    assert p2p == {"rates.p2p.control_equals_p2p", "rates.p2p.law_runs_only_after_p2p"}
    assert not applicable(budgets, "rates_p2p_vs_hybrid", "n1_p2p")
    with_ral = {b.name for b in applicable(budgets, "ral_drift", "with_ral")}
    assert "ral_drift.with_ral.rmse_after_drift" in with_ral
    assert "ral_drift.without_ral.rmse_after_drift" not in with_ral
    assert "common.setpoint_gap" in with_ral


def test_a_hardware_budget_applies_only_to_a_dut_kind_with_the_feature() -> None:
    budgets = load_budget_dir()
    assert "hardware.app_stack_free" not in {b.name for b in applicable(budgets, "lps_static", "p1")}
    sitl = {b.name for b in applicable(budgets, "lps_static", "p1", {"live", "lockstep", "sitl"})}
    assert "hardware.app_stack_free" not in sitl
    radio = {b.name for b in applicable(budgets, "ral_drift", "hw_with_ral", {"live", "hardware"})}
    assert "hardware.app_stack_free" in radio and "common.setpoint_gap" in radio
    (budget,) = [b for b in budgets if b.name == "hardware.app_stack_free"]
    on_sitl = evaluate(Recording.open(FIXTURES / "pass_lps_static_p1.mcap"), [budget])
    on_crazyflie = evaluate(Recording.open(FIXTURES / "fail_hardware.app_stack_free.mcap"), [budget])
    assert on_sitl == [] and [r.value for r in on_crazyflie] == [200.0]


def test_lps_static_is_judged_by_its_position_budget_alone() -> None:
    """Stationary: formation control never engages, so no formation-flying budget applies."""
    budgets = load_budget_dir()
    for variant in load_scenario("lps_static").variants:
        names = [b.name for b in applicable(budgets, "lps_static", variant)]
        assert names == ["lps_static.position_rmse"], variant


def test_a_good_file_loads(tmp_path: Path) -> None:
    (budget,) = load_budgets(_write(tmp_path, GOOD))
    assert (budget.name, budget.limit, budget.comparator, budget.window.from_s) == ("x.gap", 500.0, "<=", 3.0)
    assert budget.holds(500.0) and not budget.holds(500.1)
    assert budget.required_samples == METRICS["setpoint_gap_max_ms"].min_samples


def _replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


BROKEN = [
    (_replace('metric = "setpoint_gap_max_ms"', 'metric = "setpoint_gap"'), "budget[0].metric"),
    (_replace('rationale = "the supervisor warns at 500 ms"\n', ""), "budget[0].rationale"),
    (_replace('source = "supervisor.c"', 'source = "  "'), "budget[0].source"),
    (_replace('comparator = "<="', 'comparator = "<"'), "budget[0].comparator"),
    (_replace("limit = 500.0", 'limit = "500"'), "budget[0].limit"),
    (_replace("limit = 500.0", "limit = nan"), "budget[0].limit"),
    (_replace("limit = 500.0", "limit = 500.0\nlimt = 3"), "budget[0].limt"),
    (_replace("window = { from_s = 3.0 }", "window = { from_s = 3.0, to_s = 2.0 }"), "budget[0].window.to_s"),
    (_replace("window = { from_s = 3.0 }", "window = { from_s = -1.0 }"), "budget[0].window.from_s"),
    (_replace("window = { from_s = 3.0 }", "window = { start = 3.0 }"), "budget[0].window.start"),
    (_replace("window = { from_s = 3.0 }", 'window = "after_convergence"'), "budget[0].window"),
    (_replace("window = { from_s = 3.0 }", 'window = "later"'), "budget[0].window"),
    (_replace("window = { from_s = 3.0 }", "params = { axes = \"xy\" }"), "budget[0].params.axes"),
    (_replace("window = { from_s = 3.0 }", "min_samples = 0"), "budget[0].min_samples"),
    (_replace('applies_to = { scenario = "afc_converge" }', 'applies_to = { variant = "p1" }'),
     "budget[0].applies_to.scenario"),
    (_replace('applies_to = { scenario = "afc_converge" }', 'applies_to = { scenario = [] }'),
     "budget[0].applies_to.scenario"),
    (_replace('applies_to = { scenario = "afc_converge" }', 'applies_to = "afc_converge"'),
     "budget[0].applies_to"),
    (_replace('applies_to = { scenario = "afc_converge" }', 'applies_to = { scenario = "a", mode = "p2p" }'),
     "budget[0].applies_to.mode"),
    (_replace('applies_to = { scenario = "afc_converge" }',
              'applies_to = { scenario = "afc_converge", dut_feature = "flying" }'),
     "budget[0].applies_to.dut_feature"),
    (GOOD + GOOD, "name"),
    (GOOD + "\n[extra]\nx = 1\n", "extra"),
    ("# nothing\n", "budget"),
    (GOOD.replace("[[budget]]", "[[budget"), "toml"),
]


@pytest.mark.parametrize(("text", "field"), BROKEN)
def test_a_broken_file_names_its_field(tmp_path: Path, text: str, field: str) -> None:
    with pytest.raises(FixtureError) as caught:
        load_budgets(_write(tmp_path, text))
    assert caught.value.field == field
    assert str(tmp_path / "b.toml") in str(caught.value)


@pytest.mark.parametrize(("params", "field"), [
    ('{ axes = "xz" }', "budget[0].params.axes"),
    ("{ threshold_m = -0.1 }", "budget[0].params.threshold_m"),
    ('{ hold_s = "2" }', "budget[0].params.hold_s"),
    ("{ gain = 1.0 }", "budget[0].params.gain"),
])
def test_bad_metric_parameters_are_named(tmp_path: Path, params: str, field: str) -> None:
    text = _replace('metric = "setpoint_gap_max_ms"', 'metric = "formation_rmse_m"').replace(
        "window = { from_s = 3.0 }", f"params = {params}")
    with pytest.raises(FixtureError) as caught:
        load_budgets(_write(tmp_path, text))
    assert caught.value.field == field


def test_after_convergence_is_accepted_for_the_formation_rmse(tmp_path: Path) -> None:
    text = _replace('metric = "setpoint_gap_max_ms"', 'metric = "formation_rmse_m"').replace(
        "window = { from_s = 3.0 }", 'window = "after_convergence"\nparams = { hold_s = 2.0 }')
    (budget,) = load_budgets(_write(tmp_path, text))
    assert budget.window.after_convergence and budget.param("hold_s") == 2.0
    assert budget.param("threshold_m") == 0.10 and budget.param("axes") == "xyz"


def test_a_missing_file_and_duplicates_across_files(tmp_path: Path) -> None:
    with pytest.raises(FixtureError) as caught:
        load_budgets(tmp_path / "absent.toml")
    assert caught.value.field == "file"
    _write(tmp_path, GOOD, "a.toml")
    _write(tmp_path, GOOD, "b.toml")
    with pytest.raises(FixtureError) as caught:
        load_budget_dir(tmp_path)
    assert caught.value.field == "name" and "a.toml" in caught.value.reason
    with pytest.raises(FixtureError) as caught:
        load_budget_dir(tmp_path / "empty")
    assert caught.value.field == "directory"



@pytest.mark.parametrize(("over_seeds", "field", "reason"), [
    ('{ seeds = 1, statistic = "worst" }', "budget[0].over_seeds.seeds", "must be in [2, 10000], got 1"),
    ('{ seeds = "20", statistic = "p95" }', "budget[0].over_seeds.seeds", "must be an integer"),
    ('{ seeds = 20, statistic = "p96" }', "budget[0].over_seeds.statistic", "did you mean 'p95'?"),
    ('{ seeds = 10, statistic = "p95" }', "budget[0].over_seeds.seeds",
     "p95 needs at least 20 seeds, got 10"),
    ('{ seeds = 20 }', "budget[0].over_seeds.statistic", "missing"),
    ('{ seeds = 20, statistic = "p95", runs = 3 }', "budget[0].over_seeds.runs", "unknown key"),
    ('"p95"', "budget[0].over_seeds", "must be a table { seeds = <count>, statistic = <one of median, p95"),
])
def test_a_bad_statistical_budget_names_its_field(tmp_path: Path, over_seeds: str, field: str,
                                                  reason: str) -> None:
    text = _replace('comparator = "<="', f'comparator = "<="\nover_seeds = {over_seeds}')
    with pytest.raises(FixtureError) as caught:
        load_budgets(_write(tmp_path, text))
    assert caught.value.field == field and reason in caught.value.reason


def test_a_statistical_budget_loads_and_is_left_out_of_a_single_run_s_judgement() -> None:
    (budget,) = [b for b in load_budget_dir() if b.name == "ral_drift.with_ral.rmse_after_drift_p95"]
    assert budget.over_seeds is not None
    assert (budget.over_seeds.seeds, budget.over_seeds.statistic) == (20, "p95")
    assert budget.over_seeds.describe() == "p95 over 20 seeds"
    recording = Recording.open(FIXTURES / "pass_ral_drift_with_ral.mcap")
    judged = {r.budget.name for r in evaluate(recording, load_budget_dir())}
    assert "ral_drift.with_ral.rmse_after_drift" in judged and budget.name not in judged
    (measured,) = evaluate(recording, [budget], over_seeds=True)
    assert math.isfinite(measured.value) and measured.samples > 0


def test_hil_run_lists_the_statistical_budgets_as_not_judged() -> None:
    _, budgets, _ = prepare("ral_drift", "with_ral", DEFAULT_BUDGET_DIR)
    statistical = [b for b in budgets if b.over_seeds is not None]
    result = RunResult("ral_drift", "with_ral", Path("x.mcap"), [], None, 60.0, 10.0, 0.0,
                       over_seeds=statistical)
    assert ("  not judged on a single run: ral_drift.with_ral.rmse_after_drift_p95 (p95 over 20 seeds; "
            "hil sweep ral_drift --variant with_ral --seeds 20)") in summary(result).splitlines()
