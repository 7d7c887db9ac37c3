# SPDX-License-Identifier: GPL-3.0-or-later
"""The recorder's writer process: it owns one MCAP file and turns the records a ``Recorder`` hands
it into contract messages (protobuf), chunks (zstd) and file writes.

It is a process of its own so that this work runs beside the bench, not under the bench's GIL:
as a thread it took about as much of the loop's time as it spent itself. The ``Recorder``
(``hil/recording/writer.py``) validates on the caller's thread and sends plain values. ``start``
runs it as a plain ``python -m hil.recording.writer_process`` child (about 0.2 s to import
protobuf and mcap; multiprocessing's spawn and fork server would re-import the caller's main
script in it, and forking the threaded bench is unsafe) and hands it the claimed ``.part`` file,
with its lock. It imports only this module, ``mcapfile`` and ``schema`` of the package, and no numpy
(tests/hil/test_recording_writer_imports.py).

Records come on its stdin as frames (``encode``) of lists of tuples whose first item is a tag
(``MESSAGE``, ``FLUSH``, ...); frames of status tuples (``STATUS``, ``FAILED``, ``FINISHED``) go
back on its stdout. The process ends after a ``STOP`` record (the file is finished), at the end
of its input without one (the bench process died: the file is finished with an ERROR event
saying so), or on a failure (reported, the ``.part`` file is kept with what was flushed, exit
status 1). It ignores SIGINT and SIGTERM, which a terminal or a CI runner sends to the whole
process group: the bench handles them and closes the recorder, and this process finishes what
it was handed.
"""

from __future__ import annotations

import contextlib
import marshal
import os
import select
import signal
import struct
import subprocess
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame

from hil.recording import schema as s
from hil.recording.mcapfile import McapFile

FLUSH_PERIOD_NS = 1_000_000_000
"""Bench time between two automatic flushes (the chunk in progress is closed and written)."""
IDLE_FLUSH_S = 1.0
"""Host time without any new record after which pending records are flushed (a stalled run)."""
BENCH_DIED = "the bench process ended without closing the recorder (killed?)"
"""The ERROR event of a file finished because the input ended without a ``STOP``."""

# Record tags (first item of each record tuple).
START = 0
"""``(START, [(name, metadata), ...])``: the first record; the metadata, the contract's channels, a flush."""
MESSAGE = 1
"""``(MESSAGE, topic, schema name, log_time, publish_time, values)``, ``values`` as ``Serializer``
takes them."""
FLUSH = 2
"""``(FLUSH, fsync)``."""
METADATA = 3
"""``(METADATA, name, {key: value})``."""
ATTACHMENT = 4
"""``(ATTACHMENT, name, media_type, data, log_time)``."""
STOP = 5
"""``(STOP, reason or None)``: finish the file, with an ERROR event if there is a reason."""

# Status tags.
STATUS = 0
"""``(STATUS, flushed, flushes, cpu_s)`` after every flush: messages written out so far, flushes so
far, the process's CPU time."""
FAILED = 1
"""``(FAILED, text)``: the writer stopped on an error."""
FINISHED = 2
"""``(FINISHED, written, flushes, cpu_s)``: the file is finished, fsynced and renamed."""

_LENGTH = struct.Struct("<I")
_READ_SIZE = 1 << 16


def encode(value: Any) -> bytes:
    """One frame: the length, then ``value`` in marshal's format (both ends run one interpreter)."""
    data = marshal.dumps(value)
    return _LENGTH.pack(len(data)) + data


class FrameReader:
    """Reads ``encode``'d frames from a file descriptor, with an optional timeout per frame."""

    TIMEOUT = object()
    """What ``read`` returns when no whole frame arrived in time."""

    def __init__(self, fd: int) -> None:
        self._fd = fd
        self._buffer = bytearray()

    def read(self, timeout_s: float | None = None) -> Any:
        """The next frame's value; None at the end of the input (a torn last frame is dropped);
        ``TIMEOUT`` when ``timeout_s`` passed first."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        buffer = self._buffer
        while True:
            if len(buffer) >= _LENGTH.size:
                end = _LENGTH.size + _LENGTH.unpack_from(buffer)[0]
                if len(buffer) >= end:
                    value = marshal.loads(memoryview(buffer)[_LENGTH.size:end])
                    del buffer[:end]
                    return value
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([self._fd], [], [], left)[0]:
                    return self.TIMEOUT
            chunk = os.read(self._fd, _READ_SIZE)
            if not chunk:
                return None
            buffer += chunk


class Serializer:
    """Contract messages from plain values. ``foxglove.PoseInFrame`` takes ``(stamp_ns, x, y, z)``
    (frame "world", identity orientation; one message reused: building the nested message anew cost
    about twice as much), ``foxglove.Log`` ``(stamp_ns, level, name, message)``, and the bench's own
    messages a dict of their fields."""

    def __init__(self) -> None:
        self._pose = PoseInFrame(frame_id="world")
        self._pose.pose.orientation.w = 1.0
        self._special: dict[str, Callable[[Any], bytes]] = {
            s.POSE: self._serialize_pose,
            s.LOG: _serialize_log,
        }

    def __call__(self, schema_name: str, values: Any) -> bytes:
        special = self._special.get(schema_name)
        if special is not None:
            return special(values)
        return bytes(s.MESSAGE_CLASSES[schema_name](**values).SerializeToString(deterministic=True))

    def _serialize_pose(self, values: tuple[int, float, float, float]) -> bytes:
        message = self._pose
        stamp_ns, x, y, z = values
        stamp = message.timestamp
        stamp.seconds, stamp.nanos = divmod(stamp_ns, 1_000_000_000)  # FromNanoseconds, without its call
        position = message.pose.position
        position.x, position.y, position.z = x, y, z
        return bytes(message.SerializeToString())


def _serialize_log(values: tuple[int, Any, str, str]) -> bytes:
    stamp_ns, level, name, text = values
    record = Log(level=level, name=name, message=text)
    record.timestamp.FromNanoseconds(stamp_ns)
    return bytes(record.SerializeToString())


class _Writer:
    """Applies records to the file: the flush policy (every ``FLUSH_PERIOD_NS`` of bench time, on
    request, when idle) and the counts it reports after each flush."""

    def __init__(self, file: McapFile, wall0_ns: int, report: Callable[[tuple[object, ...]], None]) -> None:
        self.file = file
        self.wall0_ns = wall0_ns
        self._report = report
        self._serialize = Serializer()
        self.written = 0
        self.flushes = 0
        self.pending = False
        self._next_flush_ns = FLUSH_PERIOD_NS
        self._last_log_time = wall0_ns

    def apply(self, record: tuple[Any, ...]) -> bool:
        """Apply one record; True when it was the ``STOP`` (the file is finished)."""
        tag = record[0]
        if tag == MESSAGE:
            _, topic, schema_name, log_time, publish_time, values = record
            self.message(topic, schema_name, log_time, publish_time, self._serialize(schema_name, values))
        elif tag == FLUSH:
            self.flush(record[1])
        elif tag == METADATA:
            self.file.metadata(record[1], record[2])
            self.pending = True
        elif tag == ATTACHMENT:
            _, name, media_type, data, log_time = record
            self.file.attachment(name, media_type, data, log_time)
            self.pending = True
        elif tag == START:
            for name, data in record[1]:
                self.file.metadata(name, data)
            for topic, schema_name in s.REQUIRED_TOPICS.items():
                self.file.channel(topic, schema_name)
            self.flush(fsync=False)
        elif tag == STOP:
            self.finish(record[1])
            return True
        else:
            raise ValueError(f"record tag {tag!r} is unknown")
        return False

    def message(self, topic: str, schema_name: str, log_time: int, publish_time: int, data: bytes) -> None:
        t_ns = log_time - self.wall0_ns
        if t_ns >= self._next_flush_ns:
            if self.pending:
                self.flush(fsync=False)
            self._next_flush_ns = (t_ns // FLUSH_PERIOD_NS + 1) * FLUSH_PERIOD_NS
        self.file.message(self.file.channel(topic, schema_name), log_time, publish_time, data)
        self.written += 1
        self.pending = True
        self._last_log_time = max(self._last_log_time, log_time)

    def flush(self, fsync: bool) -> None:
        self.file.flush(fsync)
        self.flushes += 1
        self.pending = False
        self._report((STATUS, self.written, self.flushes, time.process_time()))

    def finish(self, reason: str | None) -> None:
        if reason is not None:
            stamp = self._last_log_time
            data = _serialize_log((stamp, s.LOG_LEVELS["ERROR"], "bench", reason))
            self.message(s.EVENTS, s.LOG, stamp, stamp, data)
        self.file.finish()
        self._report((FINISHED, self.written, self.flushes, time.process_time()))


def serve(records: FrameReader, status: IO[bytes], file: McapFile, wall0_ns: int, idle_flush: bool) -> int:
    """Write the file from ``records`` until it is finished; the process's exit status."""

    def report(value: tuple[Any, ...]) -> None:
        with contextlib.suppress(OSError):  # the bench is gone: the file still gets finished
            status.write(encode(value))
            status.flush()

    writer = _Writer(file, wall0_ns, report)
    try:
        while True:
            batch = records.read(IDLE_FLUSH_S if idle_flush else None)
            if batch is FrameReader.TIMEOUT:
                if writer.pending:
                    writer.flush(fsync=False)
                continue
            if batch is None:
                writer.finish(BENCH_DIED)
                return 0
            if not isinstance(batch, list):
                raise TypeError(f"a frame of records must be a list, got {type(batch).__name__}")
            for record in batch:
                if writer.apply(record):
                    return 0
    except BaseException as failure:
        report((FAILED, "".join(traceback.format_exception_only(failure)).strip()))
        file.abandon()
        traceback.print_exc(file=sys.stderr)
        return 1


def start(part_fd: int, final: Path, wall0_ns: int, idle_flush: bool) -> subprocess.Popen[bytes]:
    """Start the writer process on the claimed ``<final>.part`` (``part_fd``, which the caller may
    close once this returns); its stdin takes record frames, its stdout gives status frames."""
    root = str(Path(__file__).resolve().parents[2])  # where the hil package is, for the child's imports
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, (root, env.get("PYTHONPATH"))))
    argv = [sys.executable, "-m", __name__, str(part_fd), str(final), str(wall0_ns), str(int(idle_flush))]
    return subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, pass_fds=(part_fd,), env=env)


def main(argv: list[str]) -> int:
    """The writer process: ``<fd of the .part file> <final path> <wall0_ns> <idle flush 0|1>``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a file-size limit becomes an error that is reported
    fd, final, wall0_ns, idle_flush = int(argv[0]), Path(argv[1]), int(argv[2]), argv[3] == "1"
    status = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # a stray print cannot corrupt the status frames
    file = McapFile(final, os.fdopen(fd, "wb"))
    return serve(FrameReader(sys.stdin.fileno()), status, file, wall0_ns, idle_flush)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
