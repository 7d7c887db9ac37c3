# SPDX-License-Identifier: GPL-3.0-or-later
"""Budget names resolve and every field is range-checked before anything starts: a scenario or
variant typo in ``applies_to`` is refused with the name it meant, a window beyond the run, a seed
outside cf-sitl's range; a run or a recording that no budget judges says so."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_budgets_spec import GOOD, _write

from emulator.errors import FixtureError
from hil import cli
from hil.budgets.spec import DEFAULT_BUDGET_DIR, load_budgets
from hil.runner import SCENARIO_DIR, RunResult, prepare, summary

SEED_MAX = 2**32 - 1
"""cf-sitl's --seed range (firmware/sitl/main.c), hil.runner.SEED_MAX."""
RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"


@pytest.mark.parametrize(("applies_to", "field", "reason"), [
    ('{ scenario = "ral_drfit" }', "budget[0].applies_to.scenario", "did you mean 'ral_drift'?"),
    ('{ scenario = ["afc_converge", "lps_statc"] }', "budget[0].applies_to.scenario[1]",
     "did you mean 'lps_static'?"),
    ('{ scenario = "ral_drift", variant = "with_rall" }', "budget[0].applies_to.variant",
     "did you mean 'with_ral'?"),
    ('{ scenario = "afc_converge", variant = "p1" }', "budget[0].applies_to.variant", "names no variant"),
    ('{ scenario = "nothing_*" }', "budget[0].applies_to.scenario", "names no scenario"),
])
def test_a_name_that_resolves_to_no_scenario_is_refused(
        tmp_path: Path, applies_to: str, field: str, reason: str) -> None:
    text = GOOD.replace('{ scenario = "afc_converge" }', applies_to)
    with pytest.raises(FixtureError) as caught:
        load_budgets(_write(tmp_path, text))
    assert caught.value.field == field and reason in caught.value.reason


def test_patterns_that_resolve_are_accepted(tmp_path: Path) -> None:
    text = GOOD.replace('{ scenario = "afc_converge" }', '{ scenario = "rates_*", variant = "n*_hybrid" }')
    (budget,) = load_budgets(_write(tmp_path, text))
    assert budget.applies_to.matches("rates_p2p_vs_hybrid", "n4_hybrid")


def test_a_window_that_starts_after_the_run_is_refused(tmp_path: Path) -> None:
    text = GOOD.replace("window = { from_s = 3.0 }", "window = { from_s = 45.0 }")
    with pytest.raises(FixtureError) as caught:
        load_budgets(_write(tmp_path, text))
    assert caught.value.field == "budget[0].window.from_s" and "afc_converge/base" in caught.value.reason


def test_a_seed_outside_cf_sitl_range_is_refused_before_anything_starts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "big_seed.toml"
    text = (SCENARIO_DIR / "afc_converge.toml").read_text(encoding="utf-8")
    scenario.write_text(text.replace("seed = 4242", "seed = 5000000000"), encoding="utf-8")
    with pytest.raises(FixtureError) as caught:
        prepare(str(scenario), None, DEFAULT_BUDGET_DIR)  # the scenario's seed
    assert caught.value.field == "seed" and f"outside 0..{SEED_MAX}" in caught.value.reason
    prepare("afc_converge", None, DEFAULT_BUDGET_DIR, SEED_MAX)
    assert cli.main(["run", "afc_converge", "--seed", str(SEED_MAX + 1), "--record-dir", str(tmp_path)]) == 2
    assert "--seed: 4294967296 is outside 0..4294967295" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.mcap*"))


def test_a_run_no_budget_judges_says_so(tmp_path: Path) -> None:
    result = RunResult("rates_p2p_vs_hybrid", "n1_p2p", tmp_path / "r.mcap", [], None, 10.0, 1.0, 0.0)
    assert "no budget applies to rates_p2p_vs_hybrid/n1_p2p: nothing was judged" in summary(result)


def test_a_recording_no_budget_judges_is_not_a_pass(capsys: pytest.CaptureFixture[str]) -> None:
    path = RECORDINGS / "rates_p2p_vs_hybrid_n1_p2p.mcap"
    assert cli.main(["budgets", str(path)]) == 1
    assert "applies to rates_p2p_vs_hybrid/n1_p2p: nothing was judged" in capsys.readouterr().out
