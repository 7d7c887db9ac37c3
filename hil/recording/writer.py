# SPDX-License-Identifier: GPL-3.0-or-later
"""Write bench recordings: the ``Recorder`` of CONTRACT.md.

``Recorder`` validates each bench call on the caller's thread and queues it as plain values; a
feeder thread hands the queue to the recorder's writer process (``writer_process.py``), which owns
the MCAP file (``mcapfile.py``), serializes the contract messages and writes them, beside the bench
and off its GIL, so callers never wait for protobuf, compression or the disk. The hand-over is a
group commit: records gather in a list that the feeder takes whole when it wakes (every
``WRITER_PERIOD_S``, or at once for a flush, a stop, or ``WAKE_BATCH`` waiting records).
The checks of the values are in ``checks.py``, the run's clock and the DUT clock mapping in
``clocks.py``.
"""

from __future__ import annotations

import contextlib
import json
import numbers
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType, TracebackType
from typing import IO, Any, cast

from hil.recording import schema as s
from hil.recording import writer_process as wp
from hil.recording.checks import (
    IDENT,
    check_agent,
    check_choice,
    check_device,
    check_frame,
    check_log_keys,
    check_provenance,
    check_real,
    check_text,
    check_uint,
    check_vector,
)
from hil.recording.clocks import DutClockMap, RunClock, utc_iso
from hil.recording.mcapfile import RecordInputError, claim_part, part_path

WRITER_PERIOD_S = 0.05
"""Host time between two hand-overs to the writer process when nobody asks for one."""
WAKE_BATCH = 512
"""Records waiting that make the caller wake the feeder thread before its period ends."""
START_TIMEOUT_S = 60.0
"""Host time the writer process has to write the file's start (it takes milliseconds)."""
RESERVED_METADATA = ("provenance", "clock", "dut_clock", s.RUN)
BROADCAST = "*"
"""``receiver`` of a frame the DUT transmitted: every agent in range may hear it."""

RecordTap = Callable[[Sequence[tuple[Any, ...]]], None]
"""Given every batch of records the recorder hands its writer process (the tuples of
``writer_process``), on the recorder's feeder thread: it must return at once (the live view)."""


class RecorderError(RuntimeError):
    """The writer process stopped on an error or died; the ``.part`` file holds what was flushed."""


@dataclass(frozen=True)
class RecorderStats:
    """Counts the writer process reports (after each flush, and when the file is finished)."""

    written: int
    """Messages handed to the writer process."""
    flushed: int
    """Messages that reached the OS (and survive a SIGKILL of both processes)."""
    flushes: int
    writer_cpu_s: float
    """CPU time of the writer process so far, its start included (protobuf, MCAP records,
    compression, file writes): spent beside the bench, not under its GIL."""


class Recorder:
    """Records one bench run as CONTRACT.md describes. Use it as a context manager.

    Every method validates its input on the caller's thread (a bad value raises RecordInputError
    naming the field) and queues it; the writer process owns the file. Methods are thread-safe.
    The file is ``<path>.part`` until ``close()`` finishes it; on an exception inside ``with`` the
    file is still finished (with an ERROR event saying why), and so it is when this process dies
    without closing it (the writer process finishes what it was handed, with an ERROR event).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        provenance: Mapping[str, str],
        clock: RunClock,
        *,
        overwrite: bool = False,
        idle_flush: bool = True,
        tap: RecordTap | None = None,
    ) -> None:
        final = Path(path)
        if final.suffix != ".mcap":
            raise RecordInputError("path", f"{final.name!r} must end with .mcap")
        self.provenance = check_provenance(provenance)
        if "created" not in self.provenance:
            self.provenance["created"] = utc_iso(time.time_ns())
        self.clock = clock
        self._final = final
        self._tap = tap
        self._process = _start_writer(final, overwrite, clock.wall0_ns, idle_flush)
        self._dut = DutClockMap()
        self._items: list[tuple[Any, ...]] = [
            (wp.START, [("provenance", self.provenance), ("clock", clock.metadata())])
        ]
        """Records callers handed over and the feeder has not taken yet (guarded by _lock)."""
        self._lock = threading.Lock()
        self._handover = threading.Condition(self._lock)
        self._failure: str | None = None
        self._closing = False
        self._run_written = False
        self._written = 0
        self._flushed = 0
        self._flushes = 0
        self._writer_cpu_s = 0.0
        self._flush_done = threading.Condition()
        self._status = threading.Thread(target=self._read_status, name=f"recorder status {final.name}",
                                        daemon=True)
        self._status.start()
        self._feeder = threading.Thread(target=self._feed, name=f"recorder {final.name}")
        self._feeder.start()
        with self._handover:
            self._handover.notify()
        with self._flush_done:  # the provenance, clock and channels are in the file before any run
            started = self._flush_done.wait_for(
                lambda: self._flushes > 0 or self._failure is not None, START_TIMEOUT_S
            )
        if not started:
            self._failure = f"it did not write the file's start within {START_TIMEOUT_S:g} s"
        if self._failure is not None:
            self._process.kill()
            self._feeder.join()
            self._raise_failure()

    # -- context manager ----------------------------------------------------------------------

    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._close(None if exc_type is None else end_reason(exc))

    @property
    def path(self) -> Path:
        """The final ``.mcap`` path (the file is ``<path>.part`` until closed)."""
        return self._final

    @property
    def writer_pid(self) -> int:
        """Process id of the writer process."""
        return self._process.pid

    @property
    def stats(self) -> RecorderStats:
        with self._flush_done:
            return RecorderStats(self._written, self._flushed, self._flushes, self._writer_cpu_s)

    def close(self) -> Path:
        """Finish, fsync and rename the file; return its final path. Idempotent."""
        return self._close(None)

    def flush(self, fsync: bool = False) -> None:
        """Ask the writer process to write out everything queued so far (does not wait)."""
        self._put((wp.FLUSH, fsync))

    def wait_flushed(self, messages: int, timeout_s: float) -> bool:
        """Wait until at least ``messages`` messages have been flushed; False on timeout or failure."""
        with self._flush_done:
            self._flush_done.wait_for(
                lambda: self._flushed >= messages or self._failure is not None, timeout_s
            )
            return self._flushed >= messages

    # -- topics -------------------------------------------------------------------------------

    def truth(self, t_ns: int, agent: str, xyz: Sequence[float]) -> None:
        """True position of ``agent`` ("0xNN") in the world frame -> ``/truth/<agent>``."""
        t_ns, log_time = self._stamp(t_ns)
        topic = s.TRUTH_PREFIX + check_agent("agent", agent)
        x, y, z = check_vector("xyz", xyz, finite=True)
        self._put((wp.MESSAGE, topic, s.POSE, log_time, log_time, (log_time, x, y, z)))

    def event(self, t_ns: int, name: str, message: str, level: str = "INFO") -> None:
        """A scenario or bench event -> ``/events`` (foxglove.Log; ``name`` is the source)."""
        t_ns, log_time = self._stamp(t_ns)
        values = (
            log_time,
            s.LOG_LEVELS[check_choice("level", level, tuple(s.LOG_LEVELS))],
            check_text("name", name, IDENT, "a source name such as 'scenario'"),
            check_text("message", message),
        )
        self._put((wp.MESSAGE, s.EVENTS, s.LOG, log_time, log_time, values))

    def phase(self, t_ns: int, phase: str) -> None:
        """A scenario phase change: an ``/events`` entry, then a flush with fsync."""
        self.event(t_ns, "scenario", f"phase {check_text('phase', phase)}")
        self._put((wp.FLUSH, True))

    def injected(self, t_ns: int, receiver: str, sender: str, rx_ticks: int, data: bytes) -> None:
        """A frame the bench injected into the DUT, with its DUT rx stamp -> ``/uwb/injected``."""
        t_ns, log_time = self._stamp(t_ns)
        values = {
            "t_ns": t_ns,
            "receiver": check_device("receiver", receiver),
            "sender": check_device("sender", sender),
            "rx_ticks": check_uint("rx_ticks", rx_ticks, 40),
            "data": check_frame("data", data),
        }
        self._put((wp.MESSAGE, s.INJECTED, s.UWB_FRAME, log_time, log_time, values))

    def dut_p2p(self, t_ns: int, sender: str, tx_ticks: int, data: bytes) -> None:
        """A P2P frame the DUT transmitted, with its DW1000 tx stamp -> ``/dut/p2p_tx``."""
        t_ns, log_time = self._stamp(t_ns)
        values = {
            "t_ns": t_ns,
            "receiver": BROADCAST,
            "sender": check_agent("sender", sender),
            "tx_ticks": check_uint("tx_ticks", tx_ticks, 40),
            "data": check_frame("data", data),
        }
        self._put((wp.MESSAGE, s.DUT_P2P, s.UWB_FRAME, log_time, log_time, values))

    def log_sample(self, t_ns: int, block: str, dut_time_ms: int, values: Mapping[str, float]) -> None:
        """One sample of a DUT log block -> ``/dut/log/<block>``; keys are "group.name"."""
        t_ns, log_time = self._stamp(t_ns)
        block = check_text("block", block, IDENT, "a log block name")
        stamp = check_uint("dut_time_ms", dut_time_ms, 32)
        if not isinstance(values, Mapping) or not values:
            raise RecordInputError("values", "must be a non-empty mapping of 'group.name' to number")
        check_log_keys(tuple(values))
        checked = {
            key: value if type(value) is float else check_real(f"values[{key}]", value, finite=False)
            for key, value in values.items()
        }
        publish_time = self.clock.wall0_ns + self._dut_time(t_ns, stamp * 1_000_000)
        fields = {"t_ns": t_ns, "dut_time_ms": stamp, "values": checked}
        self._put((wp.MESSAGE, s.LOG_PREFIX + block, s.LOG_SAMPLE, log_time, publish_time, fields))

    def setpoint(
        self,
        t_ns: int,
        *,
        seq: int,
        dut_time_us: int,
        mode: int,
        x: float,
        y: float,
        z: float,
        vx: float,
        vy: float,
        vz: float,
    ) -> None:
        """A setpoint the DUT commanded (mode 0 none, 1 position, 2 velocity) -> ``/dut/setpoint``."""
        t_ns, log_time = self._stamp(t_ns)
        integral = type(mode) is int or (not isinstance(mode, bool) and isinstance(mode, numbers.Integral))
        if not integral or mode not in s.SETPOINT_MODES:
            raise RecordInputError("mode", f"{mode!r} is not one of 0 (none), 1 (position), 2 (velocity)")
        stamp = check_uint("dut_time_us", dut_time_us, 64)
        values = {
            "t_ns": t_ns, "seq": check_uint("seq", seq, 32), "dut_time_us": stamp, "mode": int(mode),
            "x": check_real("x", x, finite=False), "y": check_real("y", y, finite=False),
            "z": check_real("z", z, finite=False), "vx": check_real("vx", vx, finite=False),
            "vy": check_real("vy", vy, finite=False), "vz": check_real("vz", vz, finite=False),
        }
        publish_time = self.clock.wall0_ns + self._dut_time(t_ns, stamp * 1_000)
        self._put((wp.MESSAGE, s.SETPOINT, s.SETPOINT_MSG, log_time, publish_time, values))

    def estimate(self, t_ns: int, xyz: Sequence[float], dut_time_ms: int | None = None) -> None:
        """The DUT's own position estimate (Foxglove convenience) -> ``/dut/estimate``."""
        t_ns, log_time = self._stamp(t_ns)
        x, y, z = check_vector("xyz", xyz, finite=False)
        publish_time = log_time
        if dut_time_ms is not None:
            dut_ns = check_uint("dut_time_ms", dut_time_ms, 32) * 1_000_000
            publish_time = self.clock.wall0_ns + self._dut_time(t_ns, dut_ns)
        self._put((wp.MESSAGE, s.ESTIMATE, s.POSE, log_time, publish_time, (publish_time, x, y, z)))

    def health(
        self,
        t_ns: int,
        *,
        windows: int,
        acks_late: int,
        acks_lost: int,
        send_jitter_us_max: float,
        fell_behind: bool,
        note: str = "",
    ) -> None:
        """The bench's own health (lockstep acks, real-time send jitter) -> ``/bench/health``."""
        t_ns, log_time = self._stamp(t_ns)
        if not isinstance(fell_behind, bool):
            raise RecordInputError("fell_behind", f"must be a bool, got {type(fell_behind).__name__}")
        jitter = check_real("send_jitter_us_max", send_jitter_us_max, finite=True)
        if jitter < 0:
            raise RecordInputError("send_jitter_us_max", f"{jitter} is negative")
        values = {
            "t_ns": t_ns,
            "windows": check_uint("windows", windows, 32),
            "acks_late": check_uint("acks_late", acks_late, 32),
            "acks_lost": check_uint("acks_lost", acks_lost, 32),
            "send_jitter_us_max": jitter,
            "fell_behind": fell_behind,
            "note": check_text("note", note),
        }
        self._put((wp.MESSAGE, s.HEALTH, s.HEALTH_MSG, log_time, log_time, values))

    def budget(
        self,
        t_ns: int,
        *,
        name: str,
        metric: str,
        value: float,
        limit: float,
        comparator: str,
        verdict: str,
        rationale: str,
        source: str,
        samples: int,
        clock_domain: str,
    ) -> None:
        """One evaluated budget -> ``/budgets``. ``value`` may be NaN (nothing to measure)."""
        t_ns, log_time = self._stamp(t_ns)
        if not isinstance(name, str) or not name:
            raise RecordInputError("name", "must be a non-empty string")
        values = {
            "t_ns": t_ns,
            "name": name,
            "metric": check_text("metric", metric),
            "value": check_real("value", value, finite=False),
            "limit": check_real("limit", limit, finite=False),
            "comparator": check_text("comparator", comparator),
            "verdict": check_choice("verdict", verdict, s.VERDICTS),
            "rationale": check_text("rationale", rationale),
            "source": check_text("source", source),
            "samples": check_uint("samples", samples, 64),
            "clock_domain": check_choice("clock_domain", clock_domain, s.CLOCK_DOMAINS),
        }
        self._put((wp.MESSAGE, s.BUDGETS, s.BUDGET_MSG, log_time, log_time, values))

    # -- metadata and attachments -------------------------------------------------------------

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A metadata record (string to string). ``provenance``/``clock``/``dut_clock`` are the recorder's."""
        if not isinstance(name, str) or not name or name in RESERVED_METADATA:
            raise RecordInputError(
                "metadata name", f"{name!r} is empty or reserved ({', '.join(RESERVED_METADATA)})"
            )
        if not isinstance(data, Mapping):
            raise RecordInputError(f"metadata {name}", f"must be a mapping, got {type(data).__name__}")
        for key, value in data.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise RecordInputError(f"metadata {name}.{key}", "keys and values must be strings")
        self._put((wp.METADATA, name, dict(data)))

    def run_end(self, *, covered_s: float, duration_s: float, end: str = s.RUN_COMPLETED) -> None:
        """The ``run`` metadata record: how far the run got (``covered_s`` of the scenario's
        ``duration_s``, bench seconds) and how it ended (``end``: ``"completed"``, or why it stopped).
        ``completed`` is true only for a clean end that covered the whole duration. Written once,
        before the budgets are judged; a file closed on an exception without it gets one saying why the
        run did not complete, one closed without it has none (its completion is unknown).
        An ``/events`` entry (one message, after the record) says the same: once it is flushed, so is
        the record."""
        if self._run_written:
            raise RecordInputError("run", "the run record is already written")
        covered = check_real("covered_s", covered_s, finite=True)
        duration = check_real("duration_s", duration_s, finite=True)
        if covered < 0 or duration <= 0:
            raise RecordInputError("run", f"covered_s {covered} must be >= 0 and duration_s {duration} > 0")
        end = check_text("end", end)
        completed = end == s.RUN_COMPLETED and covered >= duration - 1e-6
        self._put((wp.METADATA, s.RUN, _run_record(completed, repr(covered), repr(duration), end)))
        self._run_written = True
        said = "run completed" if completed else f"run did not complete: {end}"
        self.event(round(covered * 1e9), "bench", f"{said} ({covered:g} of {duration:g} s)",
                   "INFO" if completed else "WARNING")

    def formation(self, targets: Mapping[str, Sequence[float]]) -> None:
        """The ``formation`` metadata: each agent's target position as a JSON array."""
        if not targets:
            raise RecordInputError("targets", "no agent")
        self.metadata(
            "formation",
            {
                check_agent("targets key", agent): json.dumps(
                    check_vector(f"targets[{agent}]", target, finite=True, sizes=(2, 3))
                )
                for agent, target in targets.items()
            },
        )

    def attachment(self, name: str, data: bytes, media_type: str, t_ns: int = 0) -> None:
        """Attach a file (e.g. the scenario TOML as "scenario.toml")."""
        if not isinstance(name, str) or not name:
            raise RecordInputError("attachment name", "must be a non-empty string")
        if not isinstance(data, (bytes, bytearray)):
            raise RecordInputError("attachment data", f"must be bytes, got {type(data).__name__}")
        media_type = check_text("media_type", media_type)
        self._put((wp.ATTACHMENT, name, media_type, bytes(data), self._stamp(t_ns)[1]))

    def scenario(self, toml_text: str) -> None:
        """Attach the scenario file as ``scenario.toml``."""
        self.attachment("scenario.toml", check_text("toml_text", toml_text).encode(), "application/toml")

    # -- internals (caller side) --------------------------------------------------------------

    def _stamp(self, t_ns: int) -> tuple[int, int]:
        """The checked bench time and its log_time."""
        checked = check_uint("t_ns", t_ns, 63)
        return checked, self.clock.wall0_ns + checked

    def _dut_time(self, t_ns: int, dut_ns: int) -> int:
        return max(0, self._dut.map(t_ns, dut_ns))

    def _put(self, record: tuple[Any, ...]) -> None:
        self._raise_failure()
        if self._closing:
            raise RecorderError(f"{self._final}: the recorder is closed")
        with self._lock:  # the condition's own lock (taken without the condition's Python-level wrapper)
            items = self._items
            items.append(record)
            if len(items) >= WAKE_BATCH or record[0] != wp.MESSAGE:  # a batch, or a flush/metadata/...
                self._handover.notify()

    def _close(self, reason: str | None) -> Path:
        if not self._closing:
            self._closing = True
            with self._handover:
                self._items += self._last_records(reason)
                self._handover.notify()
        self._feeder.join()
        self._raise_failure()
        return self._final

    def _last_records(self, reason: str | None) -> list[tuple[Any, ...]]:
        """A ``run`` record saying the run ended on ``reason`` if there is one and the caller wrote no
        record, the ``dut_clock`` metadata and the STOP. (Closed without a reason or a record, the file
        has no ``run`` record: whether its run completed is unknown.)"""
        records: list[tuple[Any, ...]] = []
        if reason is not None and not self._run_written:
            self._run_written = True
            records.append((wp.METADATA, s.RUN, _run_record(False, "", "", reason)))
        return [*records, (wp.METADATA, "dut_clock", self._dut.metadata()), (wp.STOP, reason)]

    def _raise_failure(self) -> None:
        if self._failure is not None:
            raise RecorderError(f"{part_path(self._final)}: the writer process failed: {self._failure}")

    # -- the feeder and status threads --------------------------------------------------------

    def _feed(self) -> None:
        """Hand the queued records to the writer process until the STOP; then wait for it to end."""
        stdin = cast(IO[bytes], self._process.stdin)  # started with stdin=PIPE
        try:
            while self._failure is None:
                with self._handover:
                    if not self._items:
                        self._handover.wait(WRITER_PERIOD_S)
                    items, self._items = self._items, []
                if not items:
                    if threading.main_thread().is_alive():
                        continue
                    self._closing = True  # the program ended without closing us
                    items = self._last_records("the program ended without closing the recorder")
                stdin.write(wp.encode(items))
                stdin.flush()
                if self._tap is not None:
                    self._tap(items)
                messages = sum(1 for record in items if record[0] == wp.MESSAGE)
                with self._flush_done:
                    self._written += messages
                if any(record[0] == wp.STOP for record in items):
                    break
        except OSError:  # the writer process is gone; the status thread tells why
            pass
        finally:
            with contextlib.suppress(OSError):
                stdin.close()
            self._status.join()

    def _read_status(self) -> None:
        """Follow the writer process's reports until it ends; a failure is kept for the callers."""
        stdout = cast(IO[bytes], self._process.stdout)  # started with stdout=PIPE
        reader = wp.FrameReader(stdout.fileno())
        finished = False
        while (status := reader.read()) is not None:
            with self._flush_done:
                if status[0] in (wp.STATUS, wp.FINISHED):
                    _, self._flushed, self._flushes, self._writer_cpu_s = status
                    finished = status[0] == wp.FINISHED
                elif status[0] == wp.FAILED:
                    self._failure = str(status[1])
                self._flush_done.notify_all()
        code = self._process.wait()
        stdout.close()
        with self._flush_done:
            if not finished and self._failure is None:
                self._failure = f"it ended ({_exit_reason(code)}) before finishing the file"
            self._flush_done.notify_all()


def _run_record(completed: bool, covered_s: str, duration_s: str, end: str) -> dict[str, str]:
    return {"completed": str(completed).lower(), "covered_s": covered_s, "duration_s": duration_s, "end": end}


def end_reason(exc: BaseException | None) -> str:
    """Why a run ended on ``exc``, as the ERROR event and the ``run`` record say it."""
    if isinstance(exc, KeyboardInterrupt):
        return "run ended by KeyboardInterrupt (Ctrl-C / SIGINT)"
    if isinstance(exc, SystemExit) and exc.code == 128 + signal.SIGTERM:
        return "run ended by SIGTERM"
    name = "None" if exc is None else type(exc).__name__
    return f"run ended by {name}: {exc}" if str(exc) else f"run ended by {name}"


def _exit_reason(code: int) -> str:
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit status {code}"


def _start_writer(final: Path, overwrite: bool, wall0_ns: int, idle_flush: bool) -> subprocess.Popen[bytes]:
    """Claim ``<final>.part`` and start the writer process on it (it inherits the file and its lock)."""
    fd = claim_part(final, overwrite=overwrite)
    try:
        return wp.start(fd, final, wall0_ns, idle_flush)
    except BaseException:
        part_path(final).unlink()
        raise
    finally:
        os.close(fd)


def install_sigterm_handler() -> None:
    """Make SIGTERM raise ``SystemExit(143)`` in the main thread, so ``with Recorder(...)`` finishes
    the file (CI runners send SIGTERM before SIGKILL). Call it from the CLI's main thread. Further
    SIGTERMs are ignored while the first one unwinds, so finishing the file is not interrupted."""
    signal.signal(signal.SIGTERM, _exit_on_sigterm)


def _exit_on_sigterm(signum: int, frame: FrameType | None) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise SystemExit(128 + signum)
