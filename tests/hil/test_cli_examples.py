# SPDX-License-Identifier: GPL-3.0-or-later
"""examples/: a scenario and its budgets written as TOML, without a test, run with ``hil run`` as
examples/README.md says (here from another directory), its report written and its budgets judged;
and the same scenario on ``--dut none`` records its events."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil import cli
from hil.budgets.spec import load_budget_dir
from hil.recording import Recording

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hover_square"


@pytest.mark.sitl
def test_the_hover_square_example_runs_reports_and_is_judged(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    code = cli.main(["run", str(EXAMPLE / "scenario.toml"), "--budget-dir", str(EXAMPLE / "budgets"),
                     "--record-dir", "rec"])
    out = capsys.readouterr().out
    assert code == 0, out
    budgets = {b.name for b in load_budget_dir(EXAMPLE / "budgets")}
    recording = Recording.open(tmp_path / "rec" / "hover_square.mcap")
    assert {b.name for b in recording.budgets()} == budgets
    assert all(b.verdict == "PASS" for b in recording.budgets())
    for name in budgets:
        assert f"\n{name} " in out
    report = tmp_path / "rec" / "hover_square"
    for name in ("report.md", "trajectories.png", "rse.png", "rates.png"):
        assert (report / name).stat().st_size > 0
    assert "# HIL report: hover_square / base" in (report / "report.md").read_text(encoding="utf-8")
    events = [e.message for e in recording.events() if e.name == "scenario"]
    assert events == ["silent 0x27", "resume 0x27"]


def test_the_hover_square_example_runs_on_the_world_alone(tmp_path: Path) -> None:
    scenario = str(EXAMPLE / "scenario.toml")
    assert cli.main(["run", scenario, "--dut", "none", "--record-dir", str(tmp_path)]) == 0
    recording = Recording.open(tmp_path / "hover_square.mcap")
    assert recording.provenance["dut"] == "none" and recording.budgets() == []
    assert [(e.t_s, e.message) for e in recording.events() if e.name == "scenario"] == [
        (8.0, "silent 0x27"), (10.0, "resume 0x27")]
    assert recording.attachment("scenario.toml") == (EXAMPLE / "scenario.toml").read_bytes()
