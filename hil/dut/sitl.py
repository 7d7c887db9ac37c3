# SPDX-License-Identifier: GPL-3.0-or-later
"""The SITL DUT: builds cf-sitl if needed, starts it on a free port frozen at DUT time 0
(``--lockstep``: nothing runs before the lockstep hello, so runs repeat exactly), talks to it with
cflib (``udp://``, through :class:`~hil.dut.cflib_dut.CflibDut` like any Crazyflie), stops it after.

cf-sitl prints ``cf-sitl ready udp://127.0.0.1:<port> radio-id 0x<id>`` once its socket is bound;
the bench waits for that line (select on its stdout, bounded) instead of sleeping.

A user's own cf-sitl build (``--sitl-binary``, :attr:`~hil.dut.base.DutSetup.sitl_binary`) is run
instead of the bench's: it must be an executable file, and it must answer like cf-sitl (that
readiness line, with the radio id asked for), or the run stops with a DutError saying which.
"""

from __future__ import annotations

import hashlib
import os
import re
import selectors
import subprocess
import tempfile
from pathlib import Path
from typing import IO

from hil.dut.base import DutError, DutInfo, DutSetup, LiveKind
from hil.dut.cflib_dut import CflibDut

REPO = Path(__file__).resolve().parents[2]
BINARY = Path("build/fw/sitl/cf-sitl")
"""Repo-relative path of the binary (the make target of the same name builds it)."""
READY_FORM = "cf-sitl ready udp://127.0.0.1:<port> radio-id 0x<id>"
"""The readiness line (cf-hostapp, hil.dut.cfhost, prints it with its own name first)."""
READY_TIMEOUT_S = 20.0
STOP_TIMEOUT_S = 5.0


def build_sitl() -> Path:
    """``make -s build/fw/sitl/cf-sitl`` (a no-op when up to date); the binary's path."""
    return build(BINARY, "cf-sitl")


def build(binary: Path, program: str) -> Path:
    """``make -s <binary>`` (repo-relative; a no-op when up to date); the binary's path."""
    try:
        done = subprocess.run(["make", "-s", str(binary)], cwd=REPO, capture_output=True, text=True,
                              check=False)
    except FileNotFoundError as error:
        raise DutError(f"cannot build {program}: {error}") from error
    if done.returncode != 0:
        raise DutError(f"building {program} failed:\n{done.stdout}{done.stderr}")
    return REPO / binary


def check_binary(binary: Path, dut: str) -> Path:
    """A user's cf-sitl (``--sitl-binary``) for a run on ``--dut dut``: its absolute path if it is an
    executable file and the DUT is the cf-sitl the bench starts (``dut`` is ``sitl``), else DutError."""
    if dut != "sitl":
        raise DutError(f"--sitl-binary is the cf-sitl the bench starts: it needs --dut sitl, not {dut!r}")
    if not binary.is_file():
        raise DutError(f"--sitl-binary {binary}: no such file (a cf-sitl build, e.g. build/fw/sitl/cf-sitl)")
    if not os.access(binary, os.X_OK):
        raise DutError(f"--sitl-binary {binary}: not executable")
    return binary.resolve()


def build_id(binary: Path, program: str = "cf-sitl") -> str:
    """``<program> sha256:<first 16 hex digits of the binary's SHA-256>``."""
    return f"{program} sha256:{hashlib.sha256(binary.read_bytes()).hexdigest()[:16]}"


def launch(binary: Path, radio_id: int, seed: int, stderr: IO[str], *, lockstep: bool,
           who: str = "cf-sitl:", program: str = "cf-sitl") -> tuple[subprocess.Popen[str], str]:
    """Start ``binary`` on a free port (``--lockstep`` or real time), with ``--exit-on-stdin-eof``:
    it dies with the bench, which holds its stdin. Returns the process and its URI once its
    readiness line (READY_FORM, ``program`` first) came (DutError, the process killed, if it did
    not or named another radio id; ``who`` starts the message)."""
    process = subprocess.Popen(
        [str(binary), "--port", "0", "--radio-id", f"0x{radio_id:02x}", "--seed", str(seed),
         *(["--lockstep"] if lockstep else []), "--exit-on-stdin-eof"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stderr, text=True)
    try:
        return process, _ready(process, radio_id, stderr, who, program)
    except DutError:
        if process.poll() is None:
            process.kill()
        process.wait()
        raise


def _ready(process: subprocess.Popen[str], radio_id: int, stderr: IO[str], who: str, program: str) -> str:
    form = READY_FORM.replace("cf-sitl", program, 1)
    ready = re.compile(rf"^{re.escape(program)} ready (udp://127\.0\.0\.1:\d+) radio-id 0x([0-9a-f]{{2}})$")
    stdout = process.stdout
    if stdout is None:
        raise DutError("cf-sitl: no stdout pipe")
    with selectors.DefaultSelector() as selector:
        selector.register(stdout, selectors.EVENT_READ)
        if not selector.select(READY_TIMEOUT_S):
            raise DutError(f"{who} printed no readiness line ({form}) within {READY_TIMEOUT_S:g} s")
    line = stdout.readline().strip()
    match = ready.match(line)
    if match is None:
        code = process.poll()
        ended = f", then exited with code {code}" if code is not None else ""
        raise DutError(f"{who} printed {line!r} instead of {form!r}{ended}{stderr_text(stderr)}")
    if int(match.group(2), 16) != radio_id:
        raise DutError(f"{who} asked for radio id 0x{radio_id:02x}, got 0x{match.group(2)}")
    return match.group(1)


def stderr_text(stderr: IO[str] | None) -> str:
    """`` (stderr: <its last 500 characters>)``, or nothing if it is empty."""
    if stderr is None:
        return ""
    stderr.seek(0)
    text = stderr.read().strip()
    return f" (stderr: {text[-500:]})" if text else ""


class SitlDut(CflibDut):
    """cf-sitl as the DUT, with the radio id of the scenario's DUT agent."""

    PROGRAM = "cf-sitl"
    """The program's name (its readiness line, its build id, messages)."""

    def __init__(self, kind: LiveKind, radio_id: int, seed: int, cache_dir: Path,
                 binary: Path | None = None) -> None:
        super().__init__(kind, "udp://127.0.0.1:0", cache_dir)
        self.radio_id = radio_id
        self.seed = seed
        self.binary = binary
        """A user's cf-sitl (``--sitl-binary``); None runs the bench's own build."""
        self.process: subprocess.Popen[str] | None = None
        self._stderr: IO[str] | None = None
        self._firmware = ""

    @classmethod
    def open(cls, kind: LiveKind, spec: str, setup: DutSetup) -> SitlDut:
        """The factory of the ``sitl`` kind."""
        return cls(kind, setup.radio_id, setup.seed, setup.cache_dir, setup.sitl_binary)

    def launchable(self) -> tuple[Path, str]:
        """The binary to start (built if it is the bench's) and how a message about it begins."""
        if self.binary is None:
            return build_sitl(), "cf-sitl:"
        return (check_binary(self.binary, self.kind.name),
                f"--sitl-binary {self.binary} does not answer like cf-sitl:")

    def start(self) -> None:
        binary, who = self.launchable()
        self._firmware = build_id(binary, self.PROGRAM)
        self._stderr = tempfile.TemporaryFile("w+")  # noqa: SIM115 (lives as long as the process)
        self.process, self.uri = launch(binary, self.radio_id, self.seed, self._stderr,
                                        lockstep="lockstep" in self.kind.features, who=who,
                                        program=self.PROGRAM)

    def alive(self) -> str | None:
        if self.process is not None and (code := self.process.poll()) is not None:
            return f"{self.PROGRAM} exited with code {code}{self._stderr_text()}"
        return super().alive()

    def kill(self) -> None:
        """SIGKILL the process (fault tests)."""
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def close(self) -> None:
        super().close()
        if self.process is not None:
            if self.process.poll() is None:
                self.process.terminate()
                try:
                    self.process.wait(timeout=STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait()
            for pipe in (self.process.stdin, self.process.stdout):
                if pipe is not None:
                    pipe.close()
            self.process = None
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    @property
    def info(self) -> DutInfo:
        return DutInfo(self.kind.provenance, self.uri, self._firmware, self.kind.features)

    def _stderr_text(self) -> str:
        return stderr_text(self._stderr)


__all__ = ["BINARY", "READY_FORM", "REPO", "SitlDut", "build", "build_id", "build_sitl", "check_binary",
           "launch", "stderr_text"]
