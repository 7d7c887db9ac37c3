# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil list``: every shipped scenario with its description, its variants and the budgets that
judge each, then every kind of DUT with its summary (issue 13, "What users reach for")."""

from __future__ import annotations

import pytest

from emulator.scenario import load_scenario
from hil import cli
from hil.budgets.spec import DEFAULT_BUDGET_DIR, applicable, load_budget_dir
from hil.dut.registry import KINDS
from hil.runner import SCENARIO_DIR


def test_hil_list_shows_scenarios_variants_budgets_and_dut_kinds(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    flat = " ".join(out.split())  # long lists wrap
    budgets = load_budget_dir(DEFAULT_BUDGET_DIR)
    names = sorted(path.stem for path in SCENARIO_DIR.glob("*.toml"))
    assert names
    for name in names:
        scenario = load_scenario(name)
        assert f"\n  {name}: {scenario.description}\n" in out
        for variant in scenario.variants:
            assert f" {variant}," in flat or f" {variant} " in flat
        for variant in scenario.variants or ("base",):
            for budget in applicable(budgets, name, variant):
                assert budget.name in flat
    assert "ral_drift.with_ral.rmse_after_drift" in flat
    assert "budgets: none (no budget judges these runs)" in out  # the profile's sweep
    kinds = out[out.index("DUT kinds"):]
    for kind in KINDS:
        assert f"\n  {kind.summary}" in kinds


def test_hil_list_groups_variants_by_the_budgets_that_judge_them(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    block = out[out.index("  rates_p2p_vs_hybrid:"):out.index("DUT kinds")]
    assert "    variants n1_p2p\n      budgets: none" in block
    hybrid = "    variants n1_hybrid, n2_hybrid, n4_hybrid\n      budgets: rates.hybrid.control_above_p2p\n"
    assert hybrid in block
