# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures of the bench tests: a connected cf-sitl DUT (tests using it carry the ``sitl`` marker)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from hil.dut.base import Dut, DutSetup
from hil.dut.registry import SITL


@pytest.fixture
def sitl_dut(tmp_path: Path) -> Iterator[Dut]:
    """cf-sitl with radio id 0x26 (the DUT of lps_static p1 is 0x26), connected through cflib."""
    with SITL.open("sitl", DutSetup(0x26, 1, tmp_path / "cache")) as dut:
        yield dut
