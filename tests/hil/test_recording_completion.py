# SPDX-License-Identifier: GPL-3.0-or-later
"""A recording says whether its run completed, and re-judging a run that did not never PASSes:
a failed run (its ERROR event, its ``run`` record), a crashed one (no ``run`` record), a half file
restored by ``hil recover``, a recording of contract version 1; in ``hil budgets``, ``hil replay``,
``hil report`` and the pytest plugin's replay checks. A trimmed recording of a completed run stays
judgeable."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pytest
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.reader import make_reader

from hil import cli
from hil.budgets.evaluate import Verdict, evaluate
from hil.budgets.spec import load_budget_dir
from hil.recording import schema as s
from hil.recording.mcapfile import McapFile, RecordCopier
from hil.recording.reader import Recording
from hil.recording.recover import recover
from hil.recording.trim import trim

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "budgets"
SOURCE = FIXTURES / "pass_afc_converge.mcap"
BUDGETS = load_budget_dir()
COMPLETED = {"completed": "true", "covered_s": "60.0", "duration_s": "60.0", "end": "completed"}
LOST = "DUT link lost at t = 46.300 s: cf-sitl exited with code -9"


def derive(out: Path, *, run: Mapping[str, str] | None, error_at_s: float | None = None,
           provenance: Mapping[str, str] | None = None, chunk_messages: int = 0) -> Path:
    """A copy of SOURCE with its ``run`` record replaced by ``run`` (None: none), an ERROR event
    ``LOST`` at ``error_at_s``, provenance keys changed, and a chunk every ``chunk_messages``."""
    with SOURCE.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        copier = RecordCopier(McapFile.create(out))
        for channel in summary.channels.values():
            copier.schema(summary.schemas[channel.schema_id])
            copier.channel(channel)
        for metadata in reader.iter_metadata():
            if metadata.name == "provenance" and provenance is not None:
                metadata.metadata.update(provenance)
            if metadata.name != "run":
                copier.metadata_record(metadata)
        for attachment in reader.iter_attachments():
            copier.attachment(attachment)
        wall0 = int(Recording.open(SOURCE).clock.wall0_ns)
        for count, (_, _, message) in enumerate(reader.iter_messages(), start=1):
            copier.message(message)
            if chunk_messages and count % chunk_messages == 0:
                copier.out.flush(fsync=False)
    if error_at_s is not None:
        stamp = wall0 + round(error_at_s * 1e9)
        event = Log(level=s.LOG_LEVELS["ERROR"], name="bench", message=LOST)
        event.timestamp.FromNanoseconds(stamp)
        copier.out.message(copier.out.channel(s.EVENTS, s.LOG), stamp, stamp, event.SerializeToString())
    if run is not None:
        copier.out.metadata("run", dict(run))
    return copier.out.finish()


def failed_run(out: Path) -> Path:
    """The recording of a run that ended on a lost DUT link at 46.3 s (as the runner writes it)."""
    return derive(out, run={"completed": "false", "covered_s": "46.3", "duration_s": "60.0", "end": LOST},
                  error_at_s=46.3)


def test_a_completed_run_passes() -> None:
    recording = Recording.open(SOURCE)
    assert recording.completion.completed and recording.completion.describe().startswith("run completed")
    assert {r.verdict for r in evaluate(recording, BUDGETS)} == {Verdict.PASS}


@pytest.mark.parametrize("command", ["budgets", "replay"])
def test_a_failed_run_fails_every_budget_and_shows_its_error(
        tmp_path: Path, command: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = failed_run(tmp_path / "lost.mcap")
    assert cli.main([command, str(path)]) == 1
    out = capsys.readouterr().out
    assert f"ERROR at t = 46.300 s (bench): {LOST}" in out
    assert "run FAILED: the run did not complete after 46.3 of 60 s" in out
    results = evaluate(Recording.open(path), BUDGETS)
    assert results and {r.verdict for r in results} == {Verdict.FAIL}
    assert all(LOST in r.reason for r in results)


def test_an_error_event_alone_fails_the_run(tmp_path: Path) -> None:
    path = derive(tmp_path / "error.mcap", run=COMPLETED, error_at_s=46.3)
    completion = Recording.open(path).completion
    assert not completion.completed and completion.failed and LOST in completion.reason
    assert Verdict.PASS not in {r.verdict for r in evaluate(Recording.open(path), BUDGETS)}


def test_a_crashed_run_without_run_record_is_inconclusive(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = derive(tmp_path / "crashed.mcap", run=None)
    assert cli.main(["budgets", str(path)]) == 1
    assert "run INCOMPLETE: no run record: the run did not end cleanly" in capsys.readouterr().out
    assert {r.verdict for r in evaluate(Recording.open(path), BUDGETS)} == {Verdict.INCONCLUSIVE}


def test_a_half_file_restored_by_recover_is_inconclusive(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    full = derive(tmp_path / "full.mcap", run=COMPLETED, chunk_messages=50)
    part = tmp_path / "half.mcap.part"
    part.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    assert cli.main(["recover", str(part)]) == 0
    assert "recovered" in capsys.readouterr().out
    recovered = recover(part, tmp_path / "again.mcap")
    recording = Recording.open(recovered.path)
    assert not recording.completion.completed
    assert "recovered from an unfinished file" in recording.completion.reason
    assert cli.main(["budgets", str(recovered.path)]) == 1
    assert {r.verdict for r in evaluate(recording, BUDGETS)} <= {Verdict.INCONCLUSIVE, Verdict.FAIL}


def test_a_contract_1_recording_is_read_as_incomplete(tmp_path: Path) -> None:
    path = derive(tmp_path / "v1.mcap", run=None, provenance={"contract_version": "1"})
    recording = Recording.open(path)
    assert "contract version 1 recording has no run record" in recording.completion.reason
    assert {r.verdict for r in evaluate(recording, BUDGETS)} == {Verdict.INCONCLUSIVE}


def test_the_report_of_a_failed_run_says_so_and_exits_1(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = failed_run(tmp_path / "lost.mcap")
    assert cli.main(["report", str(path), "--out", str(tmp_path / "report")]) == 1
    assert f"ERROR at t = 46.300 s (bench): {LOST}" in capsys.readouterr().out
    report = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert "run FAILED" in report and LOST in report
    assert "| PASS |" not in report


def test_a_trimmed_completed_run_stays_judgeable(tmp_path: Path) -> None:
    trimmed = trim(SOURCE, tmp_path / "trimmed.mcap", start_s=10.0).path
    recording = Recording.open(trimmed)
    assert recording.completion.completed
    assert recording.completion.trimmed == "trimmed from pass_afc_converge.mcap to 10.0 .. end s"
    assert recording.metadata("trim")["source_completion"].startswith("run completed")
    failed = Recording.open(trim(failed_run(tmp_path / "lost.mcap"), tmp_path / "lost_trimmed.mcap",
                                 end_s=20.0).path)
    assert failed.completion.failed and LOST in failed.completion.reason  # the run record is carried


def test_the_pytest_plugin_fails_a_failed_recording(pytester: pytest.Pytester, tmp_path: Path) -> None:
    path = failed_run(tmp_path / "afc_converge.mcap")
    pytester.makeconftest('pytest_plugins = ["hil.pytest_plugin"]')
    pytester.makepyfile("""
import pytest

@pytest.mark.replay
def test_recorded(hil_bench):
    hil_bench.check_recording("afc_converge")
""")
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--dut", f"replay:{path}")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines([f"*{LOST}*"])
