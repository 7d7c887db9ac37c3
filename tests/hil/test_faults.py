# SPDX-License-Identifier: GPL-3.0-or-later
"""Faults: the SITL killed mid-run, the bench killed with SIGKILL (alone, and with its writer
process), invalid inputs refused before anything starts (naming file and field)."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from test_recording_crash import wait_for_exit

from emulator.errors import FixtureError
from hil import cli
from hil.dut.base import Dut
from hil.dut.sitl import SitlDut
from hil.recording import Recording
from hil.recording.writer_process import BENCH_DIED
from hil.runner import RunOptions, run_scenario

REPO = Path(__file__).resolve().parents[2]
BUDGETS = REPO / "fixtures" / "budgets"


@pytest.mark.sitl
def test_sitl_killed_mid_run_fails_with_the_time_and_leaves_a_valid_recording(tmp_path: Path) -> None:
    def kill_at_one_second(t_s: float, dut: Dut) -> None:
        if t_s >= 1.0:
            assert isinstance(dut, SitlDut)  # the runner's DUT for --dut sitl, which can be killed
            dut.kill()

    result = run_scenario("afc_converge", None, RunOptions(record_dir=tmp_path, report=False,
                                                           on_window=kill_at_one_second))
    assert result.failure is not None
    assert re.fullmatch(r"DUT link lost at t = 1\.0\d0 s: cf-sitl exited with code -9", result.failure), \
        result.failure
    assert result.results == []
    recording = Recording.open(result.path)
    injected = [f.t_s for f in recording.injected()]
    assert injected and 0.9 < max(injected) <= 1.02
    t, _ = recording.truth("0x33")
    assert t[-1] == pytest.approx(1.0, abs=0.02)
    assert any(e.level == "ERROR" and "DUT link lost at t = 1.0" in e.message for e in recording.events())


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (children of any of its threads, and theirs)."""
    found = []
    for children in Path(f"/proc/{pid}/task").glob("*/children"):
        with contextlib.suppress(OSError):  # a thread that ended meanwhile
            for child in map(int, children.read_text().split()):
                found += [child, *_descendants(child)]
    return found


def _bench_at_five_seconds(tmp_path: Path) -> subprocess.Popen[str]:
    """`hil run afc_converge` in a process group of its own, once its progress reached t = 5 s."""
    hil = shutil.which("hil", path=str(Path(sys.executable).parent))
    assert hil is not None
    # A shell that started the tests in the background may have left SIGINT ignored, and the bench
    # would inherit that: with a handler here, the bench gets SIGINT as a terminal's Ctrl-C gives it.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        bench = subprocess.Popen([hil, "run", "afc_converge", "--dut", "sitl", "--record-dir", str(tmp_path),
                                  "--no-report"], stderr=subprocess.PIPE, text=True, cwd=REPO,
                                 start_new_session=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert bench.stderr is not None
    for line in bench.stderr:
        if line.strip().startswith("t = 5 /"):
            return bench
    code = bench.wait()
    pytest.fail(f"the bench ended before t = 5 s (code {code})")


@pytest.mark.sitl
def test_bench_killed_with_sigkill_gets_its_recording_finished_by_the_writer_process(tmp_path: Path) -> None:
    bench = _bench_at_five_seconds(tmp_path)
    below = _descendants(bench.pid)  # cf-sitl and the writer process
    bench.send_signal(signal.SIGKILL)
    bench.wait()
    for pid in filter(_is_sitl, below):  # orphaned, it would wait for a link that never comes back
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    for pid in below:
        wait_for_exit(pid)
    assert (tmp_path / "afc_converge.mcap").exists() and not (tmp_path / "afc_converge.mcap.part").exists()
    recording = Recording.open(tmp_path / "afc_converge.mcap")
    t, _ = recording.truth("0x33")
    assert t[-1] > 4.5  # all the bench had handed over before the kill, not only what was flushed (4 s)
    last = recording.events()[-1]
    assert (last.level, last.message) == ("ERROR", BENCH_DIED)


@pytest.mark.sitl
def test_bench_and_writer_killed_with_sigkill_leave_a_file_that_hil_recover_restores(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bench = _bench_at_five_seconds(tmp_path)
    below = _descendants(bench.pid)
    os.killpg(bench.pid, signal.SIGKILL)  # the whole process group: bench, cf-sitl, writer process
    bench.wait()
    for pid in below:
        wait_for_exit(pid)
    part = tmp_path / "afc_converge.mcap.part"
    assert part.exists() and not (tmp_path / "afc_converge.mcap").exists()
    assert cli.main(["recover", str(part)]) == 0
    assert "afc_converge.recovered.mcap" in capsys.readouterr().out
    recording = Recording.open(tmp_path / "afc_converge.recovered.mcap")
    t, _ = recording.truth("0x33")
    assert t[-1] > 3.9  # flushed at each whole second of bench time: everything before 4 s survived
    assert any("recovered from a truncated file" in e.message for e in recording.events())


@pytest.mark.sitl
def test_ctrl_c_prints_one_line_and_finishes_the_recording_with_why(tmp_path: Path) -> None:
    bench = _bench_at_five_seconds(tmp_path)
    bench.send_signal(signal.SIGINT)
    _, err = bench.communicate(timeout=60)
    assert bench.returncode == 130
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    said = [line for line in err.splitlines() if line.startswith("hil run:")]
    assert said == [f"hil run: interrupted by Ctrl-C during afc_converge/base; its recording "
                    f"{tmp_path / 'afc_converge.mcap'} is finished with an ERROR event saying so"]
    recording = Recording.open(tmp_path / "afc_converge.mcap")
    errors = [e.message for e in recording.events() if e.level == "ERROR"]
    assert errors == ["run ended by KeyboardInterrupt (Ctrl-C / SIGINT)"]
    run = recording.metadata("run")
    assert run["completed"] == "false" and run["end"] == errors[0] and float(run["covered_s"]) >= 5.0
    assert recording.completion.failed


KILL_SITL_AT_ONE_SECOND = """
import sys
from pathlib import Path
from hil.runner import RunOptions, run_scenario, summary

def kill(t_s, dut):
    if t_s >= 1.0:
        dut.kill()

print(summary(run_scenario("afc_converge", None, RunOptions(record_dir=Path(sys.argv[1]), report=False,
                                                             on_window=kill))))
"""


@pytest.mark.sitl
def test_a_dying_dut_leaks_no_cflib_traceback(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-c", KILL_SITL_AT_ONE_SECOND, str(tmp_path)], capture_output=True,
                          text=True, cwd=REPO, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "Traceback" not in done.stdout, done.stderr
    assert "FAILED: DUT link lost at t = 1.0" in done.stdout
    notes = [line for line in done.stdout.splitlines() if line.startswith("  note: cflib")]
    assert len(notes) == 1 and "\n" not in notes[0]


def _is_sitl(pid: int) -> bool:
    with contextlib.suppress(OSError):
        return "cf-sitl" in Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    return False


def test_invalid_budget_file_is_refused_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    budgets = tmp_path / "budgets"
    shutil.copytree(BUDGETS, budgets)
    path = budgets / "ral_drift.toml"
    path.write_text(path.read_text().replace('comparator = "<="', 'comparator = "<"', 1))
    records = tmp_path / "records"
    with pytest.raises(FixtureError, match=r"ral_drift\.toml.*comparator"):
        run_scenario("ral_drift", "with_ral", RunOptions(record_dir=records, budget_dir=budgets))
    assert not records.exists()
    assert cli.main(["run", "ral_drift", "--budget-dir", str(budgets), "--record-dir", str(records)]) == 2
    assert "comparator" in capsys.readouterr().err
    assert not records.exists()


def test_invalid_scenario_and_formation_are_refused_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = (REPO / "fixtures" / "scenarios" / "afc_converge.toml").read_text()
    records = tmp_path / "records"
    bad_field = tmp_path / "bad_mode.toml"
    bad_field.write_text(source.replace('mode = "p2p"', 'mode = "fast"'))
    bad_formation = tmp_path / "bad_formation.toml"
    bad_formation.write_text(source.replace('formation = "square4"', 'formation = "hexagon"'))
    for path, field in ((bad_field, "dut.mode"), (bad_formation, "formation")):
        assert cli.main(["run", str(path), "--record-dir", str(records)]) == 2
        err = capsys.readouterr().err
        assert path.name in err and field in err, err
    assert not records.exists()
