# SPDX-License-Identifier: GPL-3.0-or-later
"""cf-sitl ends with the bench that started it: the bench starts it with ``--exit-on-stdin-eof``
on a pipe it holds (hil/dut/sitl.py), and the end of that pipe, however the bench died (SIGKILL
included), ends cf-sitl. Without the flag, stdin at end of file changes nothing."""

from __future__ import annotations

import os
import selectors
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .conftest import READY, TIMEOUT_S

EXIT_WAIT_S = 5.0
"""How long cf-sitl may take to notice the end of its stdin (it polls it with its socket)."""
NULL_PACKET = b"\xff"

# A bench in miniature: the sitl kind's DUT (hil.dut.registry) started from a thread that has
# ended by the time the bench is killed (a parent-death signal tied to that thread would have
# killed cf-sitl already), then the uri and cf-sitl's pid on stdout, then nothing until killed.
BENCH = """
import sys, threading
from pathlib import Path
from hil.dut.base import DutSetup
from hil.dut.registry import SITL
from hil.dut.sitl import SitlDut
dut = SITL.open("sitl", DutSetup(0x26, 1, Path(sys.argv[1])))
assert isinstance(dut, SitlDut)
starter = threading.Thread(target=dut.start)
starter.start()
starter.join()
assert dut.process is not None
print(dut.uri, dut.process.pid, flush=True)
sys.stdin.read()
"""


def _gone(pid: int) -> bool:
    """The process has exited (no longer listed, or a zombie nobody reaped yet)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] in ("Z", "X")


def _wait_gone(pid: int, what: str) -> None:
    deadline = time.monotonic() + EXIT_WAIT_S
    while not _gone(pid):
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            pytest.fail(f"cf-sitl (pid {pid}) still running {EXIT_WAIT_S:g} s after {what}")
        time.sleep(0.02)  # polling the process table against the deadline above


def _port(uri: str) -> int:
    return int(uri.rsplit(":", 1)[1])


def _answers_probe(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(TIMEOUT_S)
        s.connect(("127.0.0.1", port))
        s.send(NULL_PACKET)
        return s.recv(64)[:1] == b"\xf3"


def _start(binary: Path, *args: str, stdin: int) -> tuple[subprocess.Popen[str], int]:
    proc = subprocess.Popen([str(binary), "--port", "0", *args], stdin=stdin, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        if not sel.select(TIMEOUT_S):
            proc.kill()
            pytest.fail(f"cf-sitl printed no readiness line within {TIMEOUT_S} s")
    line = proc.stdout.readline().strip()
    match = READY.match(line)
    if match is None:
        proc.kill()
        pytest.fail(f"unexpected cf-sitl output {line!r}")
    return proc, int(match.group(2))


def test_cf_sitl_ends_when_its_bench_is_killed(sitl_binary: Path, tmp_path: Path) -> None:
    bench = subprocess.Popen([sys.executable, "-c", BENCH, str(tmp_path / "cache")], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert bench.stdout is not None
        with selectors.DefaultSelector() as sel:
            sel.register(bench.stdout, selectors.EVENT_READ)
            if not sel.select(2 * TIMEOUT_S):
                pytest.fail("the bench did not start cf-sitl")
        uri, pid_text = bench.stdout.readline().split()
        pid = int(pid_text)
        assert _answers_probe(_port(uri)), "cf-sitl is not serving after its starter thread ended"
        bench.send_signal(signal.SIGKILL)
        bench.wait()
        _wait_gone(pid, "its bench was SIGKILLed")
    finally:
        if bench.poll() is None:
            bench.kill()
            bench.wait()


def test_cf_sitl_ends_when_its_stdin_pipe_closes(sitl_binary: Path) -> None:
    proc, port = _start(sitl_binary, "--exit-on-stdin-eof", stdin=subprocess.PIPE)
    assert proc.stdin is not None and proc.stderr is not None
    proc.stdin.write("bytes on stdin are ignored\n")
    proc.stdin.flush()
    assert _answers_probe(port)
    proc.stdin.close()
    try:
        code = proc.wait(timeout=EXIT_WAIT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail(f"cf-sitl still running {EXIT_WAIT_S:g} s after its stdin closed")
    assert code == 0
    assert "stdin closed" in proc.stderr.read()


def test_without_the_flag_stdin_at_eof_changes_nothing(sitl_binary: Path) -> None:
    proc, port = _start(sitl_binary, stdin=subprocess.DEVNULL)
    try:
        assert _answers_probe(port)
        assert proc.poll() is None
    finally:
        proc.terminate()
        proc.wait(timeout=EXIT_WAIT_S)
