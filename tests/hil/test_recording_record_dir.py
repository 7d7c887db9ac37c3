# SPDX-License-Identifier: GPL-3.0-or-later
"""Two runs into one record directory: a live writer is told from a crash by its lock, and a
finished recording is never replaced without --overwrite (hil run), or is kept beside a numbered
new one (the pytest plugin)."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_recording_roundtrip import PROVENANCE, virtual_clock

from hil import cli
from hil.recording.mcapfile import RecordingExistsError, part_path
from hil.recording.writer import Recorder
from hil.runner import RunOptions, recording_path


def test_a_live_writer_is_not_called_a_crash(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with Recorder(path, PROVENANCE, virtual_clock()) as first:
        first.truth(0, "0x26", (0.0, 0.0, 1.0))
        with pytest.raises(RecordingExistsError) as refused:
            Recorder(path, PROVENANCE, virtual_clock())
        assert "another run is writing this recording right now" in str(refused.value)
        assert "crash" not in str(refused.value)
    assert path.exists()


def test_a_crashed_runs_part_is_called_evidence(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    part_path(path).write_bytes(b"\x89MCAP0\r\n")  # nobody holds its lock
    with pytest.raises(RecordingExistsError, match="a crashed run's evidence: nobody holds its lock"):
        Recorder(path, PROVENANCE, virtual_clock(), overwrite=True)  # overwriting never replaces a .part


def test_hil_run_never_replaces_a_finished_recording_without_overwrite(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    finished = tmp_path / "afc_converge.mcap"
    finished.write_bytes(b"evidence")
    assert cli.main(["run", "afc_converge", "--record-dir", str(tmp_path), "--no-report"]) == 2
    err = capsys.readouterr().err
    assert "a finished recording of that name exists" in err and "pass --overwrite to replace it" in err
    assert finished.read_bytes() == b"evidence"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afc_converge.mcap"]


def test_numbered_names_keep_every_finished_recording(tmp_path: Path) -> None:
    options = RunOptions(record_dir=tmp_path, numbered=True)
    assert recording_path("lps_static", "p1", options) == tmp_path / "lps_static_p1.mcap"
    (tmp_path / "lps_static_p1.mcap").write_bytes(b"first")
    assert recording_path("lps_static", "p1", options) == tmp_path / "lps_static_p1-2.mcap"
    part_path(tmp_path / "lps_static_p1-2.mcap").write_bytes(b"")  # a live run's or a crash's
    assert recording_path("lps_static", "p1", options) == tmp_path / "lps_static_p1-3.mcap"
    overwrite = RunOptions(record_dir=tmp_path, overwrite=True)
    assert recording_path("lps_static", "p1", overwrite) == tmp_path / "lps_static_p1.mcap"
    with pytest.raises(RecordingExistsError):
        recording_path("lps_static", "p1", RunOptions(record_dir=tmp_path))
