# SPDX-License-Identifier: GPL-3.0-or-later
"""ral_drift (thesis chapter 4): DUT = drone 5 of the 5-drone formation, drone 4 drifts away at
0.1 m/s from 37 s. With RAL drone 5's RMSE over t >= 37 s stays <= 0.20 m (thesis 0.1769 m);
without RAL it is dragged along, >= 0.8 m (thesis 1.1996 m). The assertions are the budgets
(fixtures/budgets), judged live through --dut and on the committed recordings."""

from __future__ import annotations

import pytest

from hil.pytest_plugin import Bench

VARIANTS = ("with_ral", "without_ral")


@pytest.mark.parametrize("variant", VARIANTS)
def test_ral_drift_live(hil_bench: Bench, variant: str) -> None:
    hil_bench.check_live("ral_drift", variant)


@pytest.mark.replay
@pytest.mark.parametrize("variant", VARIANTS)
def test_ral_drift_recorded(hil_bench: Bench, variant: str) -> None:
    hil_bench.check_recording(f"ral_drift_{variant}")
