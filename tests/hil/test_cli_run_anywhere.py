# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil run`` from any directory: a named scenario resolves against the project's fixtures, not
the current directory (it failed outside the repository root on ``fixtures/scenarios/…``), and
cf-sitl is built and found in the project; the recording goes to --record-dir, relative to the
current directory."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hil.recording import Recording


@pytest.mark.sitl
def test_hil_run_of_a_named_scenario_works_outside_the_repository(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "hil.cli", "run", "rates_p2p_vs_hybrid", "--variant", "n1_hybrid",
               "--no-report", "--record-dir", "rec"]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, check=False, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "rates.hybrid.control_above_p2p" in done.stdout
    recording = Recording.open(tmp_path / "rec" / "rates_p2p_vs_hybrid_n1_hybrid.mcap")
    assert recording.provenance["dut"] == "sitl"
    assert recording.budgets()
