# SPDX-License-Identifier: GPL-3.0-or-later
"""lps_static (thesis Table 3.4): the DUT stationary at 4 positions among 3 broadcasting
neighbours; position RMSE <= 0.10 m at each. Live and recorded."""

from __future__ import annotations

import pytest

from hil.pytest_plugin import Bench

VARIANTS = ("p1", "p2", "p3", "p4")


@pytest.mark.parametrize("variant", VARIANTS)
def test_lps_static_live(hil_bench: Bench, variant: str) -> None:
    result = hil_bench.check_live("lps_static", variant)
    # stationary: formation control never engages, so the plant never leaves the start
    assert result.results[0].budget.name == "lps_static.position_rmse"


@pytest.mark.replay
@pytest.mark.parametrize("variant", VARIANTS)
def test_lps_static_recorded(hil_bench: Bench, variant: str) -> None:
    hil_bench.check_recording(f"lps_static_{variant}")
