# SPDX-License-Identifier: GPL-3.0-or-later
"""Recover a crashed run's ``.mcap.part`` into a valid recording.

mcap has no recover API. The records of the partial file are read in file order with mcap's
StreamReader (chunk CRCs checked) and copied into a new file until the first record that cannot
be read: a chunk is either intact or dropped whole. Metadata and attachments seen are kept, any
contract channel the crash left out is added, and an ``/events`` entry and a ``recovery``
metadata record say that the file was recovered and how many messages it holds. A file that a
live recorder is still writing (its writer process holds the file's lock) is refused, and so is one
with no intact message (``NothingRecoveredError``, no file written). A recovered file has no ``run``
record unless the source was finished: its run counts as incomplete.
"""

from __future__ import annotations

import errno
from dataclasses import dataclass
from pathlib import Path

from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from hil.recording import schema as s
from hil.recording.mcapfile import McapFile, RecordCopier, being_written


@dataclass(frozen=True)
class RecoveryReport:
    """What ``recover`` wrote."""

    path: Path
    messages: int
    channels: int
    schemas: int
    metadata: int
    attachments: int
    truncated: bool
    """False when the source turned out to be a finished file (copied whole)."""
    stopped_by: str
    """Why copying stopped: the first unreadable record, or "footer" for a finished file."""

    def summary(self) -> str:
        """What ``hil recover`` prints: where the file went, what it holds, why copying stopped."""
        how = (f"copied up to the first unreadable record ({self.stopped_by})" if self.truncated
               else "the source was a finished file, copied whole")
        return (f"recovered {self.messages} messages on {self.channels} channels, {self.metadata} metadata "
                f"records and {self.attachments} attachments into {self.path}\n  {how}; the recording "
                "has no run record, so budgets judged on it are INCONCLUSIVE at best")


class NothingRecoveredError(RuntimeError):
    """The source held no intact message: nothing was recovered and no file was written."""


def recovered_path(part: Path) -> Path:
    """``run.mcap.part`` -> ``run.recovered.mcap`` (and ``run.mcap`` -> ``run.recovered.mcap``)."""
    name = part.name.removesuffix(".part").removesuffix(".mcap")
    return part.with_name(name + ".recovered.mcap")


def _run_start(metadata: dict[str, dict[str, str]]) -> int:
    """wall0_ns of the ``clock`` metadata (the time of a recovered file without messages), else 0."""
    wall0 = metadata.get("clock", {}).get("wall0_ns", "")
    return int(wall0) if wall0.isdigit() else 0


def recover(part: str | Path, out: str | Path | None = None, *, overwrite: bool = False) -> RecoveryReport:
    """Copy every intact record of ``part`` into ``out`` (default ``recovered_path(part)``)."""
    source = Path(part)
    target = recovered_path(source) if out is None else Path(out)
    if being_written(source):
        raise OSError(
            errno.EBUSY, "a live recorder is still writing it: wait for its run to end", str(source)
        )
    with source.open("rb") as stream:  # an unreadable source raises before anything is created
        copier = RecordCopier(McapFile.create(target, overwrite=overwrite))
        stopped_by = "end of file"
        truncated = True
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    copier.schema(record)
                elif isinstance(record, Channel):
                    copier.channel(record)
                elif isinstance(record, Message):
                    copier.message(record)
                elif isinstance(record, Metadata):
                    copier.metadata_record(record)
                elif isinstance(record, Attachment):
                    copier.attachment(record)
                elif isinstance(record, Footer):
                    stopped_by, truncated = "footer", False
        except Exception as error:  # a torn record raises EndOfFile, struct.error, CRC or zstd errors
            stopped_by = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
    out_file = copier.out
    if copier.messages == 0:
        out_file.abandon()
        out_file.part.unlink()
        raise NothingRecoveredError(f"{source}: nothing to recover, no intact message in it (reading "
                                    f"stopped at {stopped_by}); no file was written")
    for topic, schema_name in s.REQUIRED_TOPICS.items():
        if not out_file.has_channel(topic):
            out_file.channel(topic, schema_name)
    messages = copier.messages
    if truncated:
        event = Log(
            level=s.LOG_LEVELS["WARNING"],
            name="bench",
            message=f"recovered from a truncated file: {messages} messages",
        )
        log_time = copier.last_log_time if messages else _run_start(copier.seen_metadata)
        event.timestamp.FromNanoseconds(log_time)
        out_file.message(
            out_file.channel(s.EVENTS, s.LOG), log_time, log_time, bytes(event.SerializeToString())
        )
    out_file.metadata(
        "recovery",
        {
            "source": source.name,
            "messages": str(messages),
            "truncated": str(truncated).lower(),
            "stopped_by": stopped_by,
        },
    )
    return RecoveryReport(
        path=out_file.finish(),
        messages=messages,
        channels=copier.channels,
        schemas=copier.schemas,
        metadata=copier.metadata,
        attachments=copier.attachments,
        truncated=truncated,
        stopped_by=stopped_by,
    )
