# SPDX-License-Identifier: GPL-3.0-or-later
"""rates_p2p_vs_hybrid (thesis §3.6.2): in p2p mode the control rate equals the P2P rx rate
within 2 %; in hybrid mode it is higher. n1_p2p has no budget (no P2P traffic, the comparison is
undefined) and is not a test; it is still recorded by `make record`."""

from __future__ import annotations

import pytest

from hil.pytest_plugin import Bench

VARIANTS = ("n1_hybrid", "n2_p2p", "n2_hybrid", "n4_p2p", "n4_hybrid")


@pytest.mark.parametrize("variant", VARIANTS)
def test_rates_live(hil_bench: Bench, variant: str) -> None:
    hil_bench.check_live("rates_p2p_vs_hybrid", variant)


@pytest.mark.replay
@pytest.mark.parametrize("variant", VARIANTS)
def test_rates_recorded(hil_bench: Bench, variant: str) -> None:
    hil_bench.check_recording(f"rates_p2p_vs_hybrid_{variant}")
