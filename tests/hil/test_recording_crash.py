# SPDX-License-Identifier: GPL-3.0-or-later
"""Crash safety of the recorder: SIGKILL of the bench and its writer process (then recover), of the
bench alone (its writer process finishes the file), of the writer process alone, SIGTERM, an
exception inside ``with``, a program that never closes its recorder, a file-size limit, the idle
flush of a stalled run, recovery of a file cut at arbitrary points, and reading an unfinished file
as it stands (what the runner judges)."""

from __future__ import annotations

import errno
import json
import os
import select
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader
from test_recording_roundtrip import PROVENANCE, virtual_clock, write_every_topic

from hil.recording.mcapfile import part_path
from hil.recording.reader import Recording, RecordingError
from hil.recording.recover import NothingRecoveredError, recover, recovered_path
from hil.recording.writer import Recorder, RecorderError
from hil.recording.writer_process import BENCH_DIED

REPO = Path(__file__).resolve().parents[2]

CHILD = """
import json, sys, time
from hil.recording import Recorder, RunClock, install_sigterm_handler

def main():
    mode, path, target, provenance = sys.argv[1], sys.argv[2], int(sys.argv[3]), json.loads(sys.argv[4])
    clock = RunClock.start("host")
    if mode == "term":
        install_sigterm_handler()
    rec = Recorder(path, provenance, clock)
    if mode == "forget":  # the program ends without closing the recorder
        for k in range(target):
            rec.truth(k * 1_000_000, "0x26", (k * 1e-3, 0.0, 1.0))
        print("written", target, flush=True)
        return 0
    with rec:
        reported = False
        k = 0
        next_tick = time.monotonic()
        deadline = next_tick + 60.0
        while time.monotonic() < deadline:  # about 1000 messages per second of host time
            rec.truth(clock.host_t_ns(), "0x26", (k * 1e-3, 0.0, 1.0))
            k += 1
            stats = rec.stats
            if not reported and mode == "kill" and stats.flushes >= 2 and stats.flushed >= target:
                print("flushed", stats.flushed, rec.writer_pid, flush=True)
                reported = True
            if not reported and mode == "term" and k >= target:
                print("written", k, flush=True)
                reported = True
            next_tick += 0.001
            time.sleep(max(0.0, next_tick - time.monotonic()))
    return 3  # nobody signalled us

sys.exit(main())
"""


def start_child(mode: str, path: Path, target: int) -> tuple[subprocess.Popen[str], list[int]]:
    """Start the writing child in a process group of its own; return it and the numbers of the
    first line it prints."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, mode, str(path), str(target), json.dumps(PROVENANCE)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env=env,
        start_new_session=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()  # the child gives up after 60 s, so this returns
    if not line:
        proc.wait()
        pytest.fail(
            f"child printed nothing (rc {proc.returncode}): {proc.stderr.read() if proc.stderr else ''}"
        )
    return proc, [int(word) for word in line.split()[1:]]


def wait_for_exit(pid: int, timeout_s: float = 60.0) -> None:
    """Wait until process ``pid`` (not necessarily our child) has ended."""
    try:
        fd = os.pidfd_open(pid)
    except ProcessLookupError:
        return
    try:
        if not select.select([fd], [], [], timeout_s)[0]:
            pytest.fail(f"process {pid} still runs after {timeout_s} s")
    finally:
        os.close(fd)


def assert_contiguous_truth(rec: Recording, count: int) -> None:
    _, xyz = rec.truth("0x26")
    assert len(xyz) == count
    np.testing.assert_allclose(xyz[:, 0], np.arange(count) * 1e-3)


def test_sigkill_of_bench_and_writer_leaves_a_part_file_that_recovers_everything_flushed(
    tmp_path: Path,
) -> None:
    path = tmp_path / "killed.mcap"
    proc, (flushed, writer) = start_child("kill", path, 1500)
    os.killpg(proc.pid, signal.SIGKILL)  # the whole process group, as a machine's OOM killer or a CI timeout
    proc.wait()
    wait_for_exit(writer)
    assert proc.returncode == -signal.SIGKILL
    assert not path.exists() and part_path(path).exists()
    with pytest.raises(RecordingError, match="footer"):
        Recording.open(part_path(path))
    report = recover(part_path(path))
    assert report.path == recovered_path(part_path(path)) == tmp_path / "killed.recovered.mcap"
    assert report.truncated
    assert report.messages >= flushed >= 1500
    rec = Recording.open(report.path)
    assert_contiguous_truth(rec, report.messages)
    assert rec.events()[-1].message == f"recovered from a truncated file: {report.messages} messages"
    assert rec.events()[-1].level == "WARNING"
    assert rec.provenance["scenario"] == PROVENANCE["scenario"] and rec.clock.domain == "host"
    assert rec.metadata("recovery")["truncated"] == "true"
    assert (report.metadata, report.attachments) == (2, 0)  # provenance and clock


def test_a_bench_killed_alone_gets_its_file_finished_by_the_writer_process(tmp_path: Path) -> None:
    path = tmp_path / "orphaned.mcap"
    proc, (flushed, writer) = start_child("kill", path, 1500)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    wait_for_exit(writer)
    assert path.exists() and not part_path(path).exists()
    rec = Recording.open(path)
    _, xyz = rec.truth("0x26")
    assert len(xyz) >= flushed >= 1500  # what was flushed, and what had reached the writer since
    assert_contiguous_truth(rec, len(xyz))
    last = rec.events()[-1]
    assert (last.level, last.name, last.message) == ("ERROR", "bench", BENCH_DIED)


def test_a_writer_process_killed_alone_fails_the_recorder_and_keeps_the_part_file(tmp_path: Path) -> None:
    path = tmp_path / "writer-killed.mcap"
    rec = Recorder(path, PROVENANCE, virtual_clock())
    rec.truth(0, "0x26", (0.0, 0.0, 1.0))
    os.kill(rec.writer_pid, signal.SIGKILL)
    wait_for_exit(rec.writer_pid)
    assert not rec.wait_flushed(10**9, timeout_s=30.0)  # returns as soon as the failure is known
    with pytest.raises(RecorderError, match="killed by SIGKILL"):
        rec.truth(1, "0x26", (0.0, 0.0, 1.0))
    with pytest.raises(RecorderError, match="killed by SIGKILL"):
        rec.close()
    assert part_path(path).exists() and not path.exists()
    with pytest.raises(NothingRecoveredError):  # its start is there, but no message reached the file
        recover(part_path(path))


def test_recover_refuses_a_file_a_live_recorder_is_writing(tmp_path: Path) -> None:
    path = tmp_path / "live.mcap"
    with Recorder(path, PROVENANCE, virtual_clock()) as rec:
        rec.truth(0, "0x26", (0.0, 0.0, 1.0))
        with pytest.raises(OSError, match="a live recorder is still writing it") as refused:
            recover(part_path(path))
        assert refused.value.errno == errno.EBUSY
    assert not (tmp_path / "live.recovered.mcap").exists()
    assert recover(path, tmp_path / "copy.mcap").messages == 1  # a finished file copies whole


def test_sigterm_finishes_the_file(tmp_path: Path) -> None:
    path = tmp_path / "terminated.mcap"
    proc, (written,) = start_child("term", path, 200)
    proc.send_signal(signal.SIGTERM)
    proc.wait()
    assert proc.returncode == 128 + signal.SIGTERM
    assert path.exists() and not part_path(path).exists()
    rec = Recording.open(path)
    _, xyz = rec.truth("0x26")
    assert len(xyz) >= written
    assert_contiguous_truth(rec, len(xyz))
    last = rec.events()[-1]
    assert (last.level, last.name, last.message) == ("ERROR", "bench", "run ended by SIGTERM")


def test_a_program_that_never_closes_its_recorder_still_gets_a_finished_file(tmp_path: Path) -> None:
    path = tmp_path / "forgotten.mcap"
    proc, (written,) = start_child("forget", path, 500)
    assert proc.wait(timeout=60) == 0
    rec = Recording.open(path)
    assert_contiguous_truth(rec, written)
    assert rec.events()[-1].message == "the program ended without closing the recorder"


def test_exception_inside_with_keeps_a_valid_file(tmp_path: Path) -> None:
    path = tmp_path / "failed.mcap"
    with pytest.raises(ZeroDivisionError), Recorder(path, PROVENANCE, virtual_clock()) as rec:
        for k in range(100):
            rec.truth(k * 10_000_000, "0x26", (k * 1e-3, 0.0, 1.0))
        rec.event(990_000_000, "bench", "DUT link lost", level="ERROR")
        _ = 1 / 0
    rec_read = Recording.open(path)
    assert_contiguous_truth(rec_read, 100)
    events = rec_read.events()
    assert [e.message for e in events] == [
        "DUT link lost",
        "run ended by ZeroDivisionError: division by zero",
    ]
    assert events[-1].t_s == pytest.approx(0.99)


def test_a_stalled_run_is_flushed_after_one_second_idle(tmp_path: Path) -> None:
    path = tmp_path / "stalled.mcap"
    with Recorder(path, PROVENANCE, virtual_clock()) as rec:
        for k in range(10):  # all inside the first second of bench time: no bench-time flush
            rec.truth(k * 1_000_000, "0x26", (k * 1e-3, 0.0, 1.0))
        assert rec.wait_flushed(10, timeout_s=30.0)
        with part_path(path).open("rb") as stream:
            seen = []
            with pytest.raises(EndOfFile):  # the unfinished file ends after the flushed records
                for _, channel, _ in NonSeekingReader(stream).iter_messages(log_time_order=False):
                    seen.append(channel.topic)
        assert seen == ["/truth/0x26"] * 10


def test_recover_any_cut_point_gives_a_prefix(tmp_path: Path) -> None:
    full = tmp_path / "full.mcap"
    with Recorder(full, PROVENANCE, virtual_clock()) as rec:
        rec.scenario("seed = 1\n")
        for k in range(3000):  # 3 s of bench time: three chunks
            rec.truth(k * 1_000_000, "0x26", (k * 1e-3, 0.0, 1.0))
    data = full.read_bytes()
    rng = np.random.default_rng(20260101)
    cuts = sorted(int(c) for c in rng.integers(200, len(data) - 1, size=6))
    counts = []
    for index, cut in enumerate(cuts):
        part = tmp_path / f"cut{index}.mcap.part"
        part.write_bytes(data[:cut])
        try:
            report = recover(part)
        except NothingRecoveredError:  # cut inside the first chunk: no file
            assert not recovered_path(part).exists()
            counts.append(0)
            continue
        rec_cut = Recording.open(report.path)
        count = len(rec_cut.truth("0x26")[0]) if rec_cut.agents() else 0
        assert count == report.messages
        if count:
            assert_contiguous_truth(rec_cut, count)
        assert rec_cut.attachment("scenario.toml") == b"seed = 1\n"
        counts.append(count)
    assert counts == sorted(counts) and counts[-1] <= 3000
    whole = recover(full, tmp_path / "copy.mcap")
    assert (whole.truncated, whole.stopped_by, whole.messages) == (False, "footer", 3000)
    assert [e.message for e in Recording.open(whole.path).events()] == []


def test_recover_before_the_first_chunk_recovers_nothing_and_writes_no_file(tmp_path: Path) -> None:
    full = tmp_path / "every.mcap"
    write_every_topic(full)
    data = full.read_bytes()
    part = tmp_path / "early.mcap.part"
    first_chunk = data.index(b"zstd") - 1 - 8 - 8 * 3 - 4 - 4  # start of the first chunk record
    part.write_bytes(data[:first_chunk])
    with pytest.raises(NothingRecoveredError, match="nothing to recover, no intact message"):
        recover(part)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["early.mcap.part", "every.mcap"]


def test_recover_refuses_to_overwrite(tmp_path: Path) -> None:
    full = tmp_path / "a.mcap"
    write_every_topic(full)
    recover(full, tmp_path / "b.mcap")
    with pytest.raises(FileExistsError):
        recover(full, tmp_path / "b.mcap")


FILE_SIZE_LIMIT = 256 * 1024
"""RLIMIT_FSIZE of the limited child: above the header, metadata and channels, below its frames."""

LIMITED_CHILD = """
import json, os, resource, sys
from hil.recording.clocks import RunClock
from hil.recording.writer import Recorder, RecorderError

limit, path, provenance = int(sys.argv[1]), sys.argv[2], json.loads(sys.argv[3])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # the writer process inherits it
rec = Recorder(path, provenance, RunClock(1_700_000_000_000_000_000, "virtual"))
outcome = {}
try:
    for k in range(1000):  # about 1 MB of frames that do not compress
        rec.injected(k * 1_000_000, "0x2A", "A1", k, os.urandom(1000))
    rec.flush()
    outcome["flushed"] = rec.wait_flushed(1000, timeout_s=60.0)
    rec.close()
    outcome["closed"] = True
except RecorderError as error:
    outcome["error"] = str(error)
print(json.dumps(outcome), flush=True)
"""


def test_a_writer_failure_reaches_the_caller_and_keeps_the_part_file(tmp_path: Path) -> None:
    """A real write error (the file-size limit's EFBIG, as a full disk's ENOSPC) in the writer
    process reaches the caller by name; the ``.part`` file keeps what was flushed."""
    path = tmp_path / "limited.mcap"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    run = subprocess.run(
        [sys.executable, "-c", LIMITED_CHILD, str(FILE_SIZE_LIMIT), str(path), json.dumps(PROVENANCE)],
        capture_output=True, text=True, cwd=REPO, env=env, timeout=120, check=False,
    )
    assert run.returncode == 0, run.stderr
    outcome = json.loads(run.stdout)
    assert outcome.get("flushed") is False and "closed" not in outcome
    assert "the writer process failed" in outcome["error"] and "File too large" in outcome["error"]
    assert "OSError: [Errno 27] File too large" in run.stderr  # its traceback, for the person debugging
    assert part_path(path).exists() and not path.exists()
    assert part_path(path).stat().st_size <= FILE_SIZE_LIMIT
    with pytest.raises(NothingRecoveredError):  # the limit fell inside the first chunk: no message
        recover(part_path(path))
    assert part_path(path).exists() and not recovered_path(part_path(path)).exists()


def test_an_unfinished_file_reads_like_its_recovered_copy(tmp_path: Path) -> None:
    """``Recording.open_flushed`` (how the runner judges the budgets before the file is finished) sees
    exactly what ``recover`` would restore, at any cut point, without copying; cut before the first
    chunk (the contract's channels) it is refused by name, and ``recover`` recovers nothing."""
    full = tmp_path / "full.mcap"
    with Recorder(full, PROVENANCE, virtual_clock()) as rec:
        rec.scenario("seed = 1\n")
        for k in range(3000):
            rec.truth(k * 1_000_000, "0x26", (k * 1e-3, 0.0, 1.0))
    data = full.read_bytes()
    rng = np.random.default_rng(20261217)
    seen = []
    for index, cut in enumerate(sorted(int(c) for c in rng.integers(200, len(data) - 1, size=6))):
        part = tmp_path / f"cut{index}.mcap.part"
        part.write_bytes(data[:cut])
        try:
            flushed = Recording.open_flushed(part)
        except RecordingError as error:
            assert "missing (every recording has this channel)" in str(error)
            with pytest.raises(NothingRecoveredError):
                recover(part)
            seen.append(0)
            continue
        if flushed.message_count == 0:
            with pytest.raises(NothingRecoveredError):
                recover(part)
            seen.append(0)
            continue
        copy = Recording.open(recover(part).path)
        count = len(flushed.truth("0x26")[0]) if flushed.agents() else 0
        assert count == (len(copy.truth("0x26")[0]) if copy.agents() else 0)
        if count:
            assert_contiguous_truth(flushed, count)
            assert flushed.duration_s == copy.duration_s
        assert flushed.provenance == copy.provenance
        seen.append(count)
    assert seen == sorted(seen) and seen[-1] <= 3000


def test_a_live_part_file_holds_everything_flushed(tmp_path: Path) -> None:
    path = tmp_path / "live.mcap"
    with Recorder(path, PROVENANCE, virtual_clock()) as rec:
        for k in range(1500):
            rec.truth(k * 1_000_000, "0x26", (k * 1e-3, 0.0, 1.0))
        rec.flush()
        assert rec.wait_flushed(1500, timeout_s=30.0)
        flushed = Recording.open_flushed(part_path(path))
        assert_contiguous_truth(flushed, 1500)
        with pytest.raises(RecordingError, match="not finished"):
            Recording.open(part_path(path))


def test_a_file_that_is_no_mcap_is_refused_by_open_flushed(tmp_path: Path) -> None:
    part = tmp_path / "junk.mcap.part"
    part.write_bytes(b"not an mcap at all")
    with pytest.raises(RecordingError, match="bad magic"):
        Recording.open_flushed(part)
