# SPDX-License-Identifier: GPL-3.0-or-later
"""One MCAP file with the bench's writer options, and copying records between MCAP files.

``McapFile`` is written as ``<name>.mcap.part`` and renamed to ``<name>.mcap`` once finished and
fsynced; while a process writes it, that process holds an exclusive ``flock`` on it
(``claim_part``), so ``being_written`` tells a live recording from a crashed run's leftover.
``RecordCopier`` copies records of another MCAP into one (used by recover and trim). This module
imports only mcap, the contract's schemas and emulator.constants (no numpy): the recorder's writer process
starts with it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Mapping
from pathlib import Path
from typing import IO

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer

from emulator.constants import MASK32
from hil.recording import schema as s

LIBRARY = f"{LIBRARY_IDENTIFIER}; hil.recording/{s.CONTRACT_VERSION}"
CHUNK_SIZE = 1024 * 1024


class RecordInputError(ValueError):
    """A value handed to the recorder is invalid. ``field`` names it."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


def part_path(final: Path) -> Path:
    """Where ``final`` is written until it is finished."""
    return final.with_name(final.name + ".part")


class RecordingExistsError(FileExistsError):
    """The target of a new recording is taken: by a finished recording (replaced only when asked to
    overwrite), by a run writing it right now, or by a crashed run's ``.part`` (never replaced)."""

    def __init__(self, path: Path, why: str) -> None:
        super().__init__(f"{path}: {why}")
        self.path = path
        self.finished = path.suffix == ".mcap"
        """True when the obstacle is a finished recording (the one case overwriting may replace)."""


def check_free(final: Path, *, overwrite: bool = False) -> None:
    """Raise RecordingExistsError unless a new recording may be written to ``final``: no finished
    file of that name (unless ``overwrite``) and no ``.part`` (a live writer's, or a crash's evidence)."""
    part = part_path(final)
    if part.exists():
        raise RecordingExistsError(part, _part_obstacle(part))
    if not overwrite and final.exists():
        raise RecordingExistsError(final, "a finished recording of that name exists (it is not replaced "
                                          "unless asked to overwrite)")


def _part_obstacle(part: Path) -> str:
    try:
        live = being_written(part)
    except FileNotFoundError:  # it was finished or removed meanwhile
        return "an unfinished recording was in the way and has just gone: try again"
    if live:
        return ("another run is writing this recording right now (its writer holds the file's lock): "
                "wait for it to end, or record elsewhere")
    return ("an unfinished recording is in the way (a crashed run's evidence: nobody holds its lock): "
            "recover it with `hil recover` or delete it")


def claim_part(final: Path, *, overwrite: bool = False) -> int:
    """Create ``<final>.part`` exclusively and lock it (``flock``, exclusive); return its descriptor.

    Refused (RecordingExistsError) by ``check_free``'s rules. The lock belongs to the open file, so it
    passes with the descriptor to the process that writes the file and lasts until that process
    closes it or dies."""
    check_free(final, overwrite=overwrite)
    part = part_path(final)
    try:
        fd = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
    except FileExistsError:  # created since check_free looked
        raise RecordingExistsError(part, _part_obstacle(part)) from None
    fcntl.flock(fd, fcntl.LOCK_EX)
    return fd


def being_written(path: Path) -> bool:
    """True while a live process writes ``path`` (it holds the lock ``claim_part`` took)."""
    with path.open("rb") as stream:
        try:
            fcntl.flock(stream.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(stream.fileno(), fcntl.LOCK_UN)
    return False


class McapFile:
    """One MCAP file with the bench's options: zstd chunks, all indexes, chunk and data CRCs.

    Written to ``<final>.part``; ``finish()`` writes the summary, fsyncs and renames it to
    ``final``. Not thread-safe: one thread owns it. Channels are registered once per topic.
    """

    def __init__(self, final: Path, stream: IO[bytes]) -> None:
        """Write ``<final>.part`` through ``stream``, a file opened on it for writing (``create``)."""
        self.final = final
        self.part = part_path(final)
        self._stream = stream
        self._writer = Writer(
            self._stream,
            chunk_size=CHUNK_SIZE,
            compression=CompressionType.ZSTD,
            index_types=IndexType.ALL,
            enable_crcs=True,
            enable_data_crcs=True,
        )
        self._writer.start(profile="", library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}

    @classmethod
    def create(cls, final: Path, *, overwrite: bool = False) -> McapFile:
        """A new ``<final>.part`` (``claim_part``), written by this process."""
        return cls(final, os.fdopen(claim_part(final, overwrite=overwrite), "wb"))

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema as given (no deduplication) and return its id."""
        schema_id: int = self._writer.register_schema(name=name, encoding=encoding, data=data)
        return schema_id

    def add_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: Mapping[str, str]
    ) -> int:
        """Register a channel as given and return its id; it becomes the channel of ``topic``."""
        if topic in self._channels:
            raise RecordInputError("topic", f"{topic!r} is already a channel of {self.part.name}")
        channel_id: int = self._writer.register_channel(
            topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata=dict(metadata)
        )
        self._channels[topic] = channel_id
        return channel_id

    def channel(self, topic: str, schema_name: str) -> int:
        """The channel of ``topic``, registered (with the contract's schema) on first use."""
        channel_id = self._channels.get(topic)
        if channel_id is None:
            schema_id = self._schemas.get(schema_name)
            if schema_id is None:
                schema_id = self.add_schema(schema_name, s.ENCODING, s.schema_data(schema_name))
                self._schemas[schema_name] = schema_id
            channel_id = self.add_channel(topic, s.ENCODING, schema_id, {})
        return channel_id

    def has_channel(self, topic: str) -> bool:
        return topic in self._channels

    def message(
        self, channel_id: int, log_time: int, publish_time: int, data: bytes, sequence: int | None = None
    ) -> None:
        """Add a message; without ``sequence`` it gets the one after the channel's previous message."""
        if sequence is None:
            sequence = self._sequence.get(channel_id, 0)
        self._sequence[channel_id] = (sequence + 1) & MASK32
        self._writer.add_message(
            channel_id=channel_id, log_time=log_time, data=data, publish_time=publish_time, sequence=sequence
        )

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._writer.add_metadata(name=name, data=dict(data))

    def attachment(
        self, name: str, media_type: str, data: bytes, log_time: int, create_time: int | None = None
    ) -> None:
        """Add an attachment; ``create_time`` defaults to ``log_time``."""
        self._writer.add_attachment(
            create_time=log_time if create_time is None else create_time,
            log_time=log_time,
            name=name,
            media_type=media_type,
            data=data,
        )

    def flush(self, fsync: bool) -> None:
        """Close the chunk in progress and hand everything to the OS (and to the disk if fsync)."""
        self._writer.flush()  # type: ignore[no-untyped-call]
        if fsync:
            os.fsync(self._stream.fileno())

    def finish(self) -> Path:
        """Write the summary, fsync, rename ``.part`` to the final name; return the final path."""
        self._writer.finish()  # type: ignore[no-untyped-call]
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        os.replace(self.part, self.final)
        directory = os.open(self.final.parent, os.O_RDONLY)
        try:
            os.fsync(directory)
        finally:
            os.close(directory)
        return self.final

    def abandon(self) -> None:
        """Stop writing after an error: keep the ``.part`` file with what reached it."""
        with contextlib.suppress(OSError, ValueError):
            self._stream.flush()
        self._stream.close()


class RecordCopier:
    """Copies schemas, channels, messages, metadata and attachments of one MCAP into a McapFile,
    renumbering schema and channel ids; a record seen twice (data and summary section) is copied once."""

    def __init__(self, out: McapFile) -> None:
        self.out = out
        self._schema_ids: dict[int, int] = {}
        self._channel_ids: dict[int, int] = {}
        self.messages = 0
        self.metadata = 0
        self.seen_metadata: dict[str, dict[str, str]] = {}
        self.attachments = 0
        self.last_log_time = 0

    @property
    def channels(self) -> int:
        return len(self._channel_ids)

    @property
    def schemas(self) -> int:
        return len(self._schema_ids)

    def schema(self, record: Schema) -> None:
        if record.id not in self._schema_ids:
            self._schema_ids[record.id] = self.out.add_schema(record.name, record.encoding, record.data)

    def channel(self, record: Channel) -> None:
        if record.id in self._channel_ids:
            return
        if record.schema_id != 0 and record.schema_id not in self._schema_ids:
            raise RecordInputError(
                f"channel {record.topic}", f"schema id {record.schema_id} was never defined"
            )
        schema_id = self._schema_ids.get(record.schema_id, 0)
        self._channel_ids[record.id] = self.out.add_channel(
            record.topic, record.message_encoding, schema_id, record.metadata
        )

    def message(self, record: Message) -> None:
        channel_id = self._channel_ids.get(record.channel_id)
        if channel_id is None:
            raise RecordInputError("message", f"channel id {record.channel_id} was never defined")
        self.out.message(channel_id, record.log_time, record.publish_time, record.data, record.sequence)
        self.messages += 1
        self.last_log_time = max(self.last_log_time, record.log_time)

    def metadata_record(self, record: Metadata) -> None:
        self.out.metadata(record.name, record.metadata)
        self.seen_metadata[record.name] = dict(record.metadata)
        self.metadata += 1

    def attachment(self, record: Attachment) -> None:
        self.out.attachment(record.name, record.media_type, record.data, record.log_time, record.create_time)
        self.attachments += 1
