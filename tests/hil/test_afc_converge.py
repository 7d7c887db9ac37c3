# SPDX-License-Identifier: GPL-3.0-or-later
"""afc_converge (thesis §3.6.3): the DUT is the follower of the 4-drone square; RSE < 0.10 m
within 12 s and RMSE after convergence <= 0.10 m, plus the common budgets. Live and recorded."""

from __future__ import annotations

import pytest

from hil.pytest_plugin import Bench


def test_afc_converge_live(hil_bench: Bench) -> None:
    hil_bench.check_live("afc_converge", None)


@pytest.mark.replay
def test_afc_converge_recorded(hil_bench: Bench) -> None:
    hil_bench.check_recording("afc_converge")
