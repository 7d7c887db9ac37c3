# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil recover`` as a user meets it: a human summary, exit 1 and no file when nothing was
recovered, and refusals that name the command's own flags."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_recording_roundtrip import write_every_topic

from hil import cli


def _half(tmp_path: Path) -> Path:
    full = tmp_path / "every.mcap"
    write_every_topic(full)
    part = tmp_path / "run.mcap.part"
    part.write_bytes(full.read_bytes()[: full.stat().st_size * 3 // 4])
    return part


def test_a_recovery_prints_a_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["recover", str(_half(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "RecoveryReport(" not in out
    assert out.startswith("recovered ") and f"into {tmp_path / 'run.recovered.mcap'}" in out
    assert "no run record" in out


def test_nothing_recovered_exits_1_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    part = tmp_path / "empty.mcap.part"
    part.write_bytes(b"\x89MCAP0\r\n")
    assert cli.main(["recover", str(part)]) == 1
    assert "nothing to recover" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.mcap.part"]


def test_a_refusal_names_the_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    part = _half(tmp_path)
    assert cli.main(["recover", str(part)]) == 0
    capsys.readouterr()
    assert cli.main(["recover", str(part)]) == 2
    err = capsys.readouterr().err
    assert "pass --overwrite to replace it" in err and "overwrite=True" not in err
    assert cli.main(["recover", str(part), "--overwrite"]) == 0
