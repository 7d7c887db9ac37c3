# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures of the bench tests: a connected cf-sitl DUT (tests using it carry the ``sitl`` marker)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from hil.dut import CflibDut, SitlDut


@pytest.fixture
def sitl_dut(tmp_path: Path) -> Iterator[CflibDut]:
    """cf-sitl with radio id 0x26 (the DUT of lps_static p1 is 0x26), connected through cflib."""
    with SitlDut(0x26, 1, tmp_path / "cache") as dut:
        yield dut
