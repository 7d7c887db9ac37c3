# SPDX-License-Identifier: GPL-3.0-or-later
"""The MCAP scanner under the recording reader: checks a file's framing and CRCs and reads its
summary, records and chunks into one ``Topic`` per channel, without decoding a message.

``read_summary`` checks a finished file (summary and data CRCs) and reads its header, summary,
metadata and attachments; ``read_messages`` then reads every chunk (CRC-checked) by the chunk index.
``read_flushed`` walks an unfinished ``.part`` file record by record up to its last complete record.
Damage raises ``RecordingError`` naming the part: defined here, it is the error of the whole reading
API (``hil.recording.reader`` and ``hil.recording`` export it).
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lz4.frame
import numpy as np
import numpy.typing as npt
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import FOOTER_SIZE, SeekingReader
from mcap.records import Attachment, Channel, Header, Metadata, Schema, Statistics
from mcap.summary import Summary
from mcap.writer import MCAP0_MAGIC

_DATA_END_SIZE = 1 + 8 + 4
"""DataEnd record: opcode, length, data section CRC."""
_FOOTER = struct.Struct("<BQQQI")
_CHUNK_HEAD = struct.Struct("<BQQQQI")
"""Chunk record up to its compression string: opcode, length, message start/end time, uncompressed
size, uncompressed CRC."""
_RECORD = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_DATA_END = struct.Struct("<BQI")


class RecordingError(ValueError):
    """A recording is missing something the contract requires, or is damaged. Names the part."""

    def __init__(self, path: Path, field: str, reason: str) -> None:
        super().__init__(f"{path}: {field}: {reason}")
        self.path = path
        self.field = field
        self.reason = reason


@dataclass(frozen=True)
class Topic:
    """One channel's messages in log_time order: times, sequence numbers and the undecoded data."""

    channel: Channel
    schema: Schema | None
    log_time: npt.NDArray[np.int64]
    publish_time: npt.NDArray[np.int64]
    sequence: npt.NDArray[np.uint32]
    data: list[bytes]


def readonly(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``array``, made read-only (the reader hands out cached arrays)."""
    array.flags.writeable = False
    return array


def check_file(path: Path, data: bytes) -> None:
    """Check that ``data`` is a finished MCAP with a summary and correct summary and data CRCs."""
    magic = len(MCAP0_MAGIC)
    if len(data) < 2 * magic + FOOTER_SIZE + _DATA_END_SIZE or not data.startswith(MCAP0_MAGIC):
        raise RecordingError(path, "file", "not an MCAP file (bad magic or too short)")
    if not data.endswith(MCAP0_MAGIC):
        raise RecordingError(
            path,
            "footer",
            "missing: the file was not finished (crashed or still being "
            "written); recover it with `hil recover`",
        )
    footer_at = len(data) - magic - FOOTER_SIZE
    opcode, _, summary_start, _, summary_crc = _FOOTER.unpack_from(data, footer_at)
    if opcode != Opcode.FOOTER:
        raise RecordingError(path, "footer", f"record at offset {footer_at} is not a footer")
    if summary_start == 0:
        raise RecordingError(path, "summary", "missing (the writer wrote no summary section)")
    if not magic + _DATA_END_SIZE <= summary_start <= footer_at:
        raise RecordingError(path, "footer", f"summary_start {summary_start} is outside the file")
    if summary_crc == 0:
        raise RecordingError(path, "summary CRC", "missing (written without CRCs)")
    if zlib.crc32(data[summary_start : footer_at + _FOOTER.size - 4]) != summary_crc:
        raise RecordingError(path, "summary CRC", "mismatch: the summary section is damaged")
    data_end_at = summary_start - _DATA_END_SIZE
    opcode, _, data_crc = _DATA_END.unpack_from(data, data_end_at)
    if opcode != Opcode.DATA_END:
        raise RecordingError(path, "data end", f"no DataEnd record before the summary (offset {data_end_at})")
    if data_crc == 0:
        raise RecordingError(path, "data CRC", "missing (written without enable_data_crcs)")
    if zlib.crc32(data[:data_end_at]) != data_crc:
        raise RecordingError(path, "data CRC", "mismatch: the data section is damaged")


def read_summary(
    path: Path, data: bytes
) -> tuple[Header, Summary, Statistics, dict[str, dict[str, str]], dict[str, Attachment]]:
    """Header, summary, statistics, metadata and attachments of a finished file (``check_file`` first)."""
    check_file(path, data)
    reader = SeekingReader(io.BytesIO(data), validate_crcs=True)
    try:
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
        attachments = {record.name: record for record in reader.iter_attachments()}
    except Exception as error:  # mcap raises many types on damaged input; name the cause
        raise RecordingError(path, "summary", f"unreadable: {type(error).__name__}: {error}") from None
    if summary is None or summary.statistics is None:
        raise RecordingError(path, "statistics", "missing from the summary")
    return header, summary, summary.statistics, metadata, attachments


def _split_chunk(chunk: bytes) -> tuple[str, int, int, bytes]:
    """(compression, uncompressed size, uncompressed CRC, compressed records) of a chunk record."""
    opcode, _, _, _, size, crc = _CHUNK_HEAD.unpack_from(chunk, 0)
    if opcode != Opcode.CHUNK:
        raise ValueError(f"opcode {opcode:#04x} is not a chunk")
    pos = _CHUNK_HEAD.size
    (name_length,) = _U32.unpack_from(chunk, pos)
    compression = chunk[pos + 4 : pos + 4 + name_length].decode("utf-8", "replace")
    pos += 4 + name_length
    (records_length,) = _U64.unpack_from(chunk, pos)
    if pos + 8 + records_length > len(chunk):
        raise ValueError(f"{records_length} bytes of records run past the chunk end")
    return compression, size, crc, chunk[pos + 8 : pos + 8 + records_length]


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    if compression == "zstd":
        return zstandard.decompress(payload, max_output_size=size)
    if compression == "lz4":
        return bytes(lz4.frame.decompress(payload))
    if compression == "":
        return payload
    raise ValueError(f"unknown compression {compression!r}")


def _chunk_records(path: Path, data: bytes, at: int, length: int) -> bytes:
    """The decompressed, CRC-checked records of the chunk record of ``length`` bytes at offset ``at``."""
    where = f"chunk at offset {at}"
    if at + length > len(data):
        raise RecordingError(path, where, "runs past the end of the file")
    try:
        compression, size, crc, payload = _split_chunk(data[at : at + length])
        records = _decompress(compression, payload, size)
    except (struct.error, ValueError, RuntimeError, zstandard.ZstdError) as error:  # lz4 raises RuntimeError
        raise RecordingError(path, where, f"unreadable: {error}") from None
    if len(records) != size:
        raise RecordingError(path, where, f"decompresses to {len(records)} bytes, the header says {size}")
    if crc != 0 and zlib.crc32(records) != crc:
        raise RecordingError(path, where, "CRC mismatch: the chunk is damaged")
    return records


_Columns = tuple[list[int], list[int], list[int], list[bytes]]


def _walk(records: bytes) -> Iterator[tuple[int, int, int]]:
    """(opcode, body start, body end) of each record in ``records``, a run of whole records;
    struct.error if one runs past the end."""
    pos = 0
    end = len(records)
    while pos < end:
        opcode, length = _RECORD.unpack_from(records, pos)
        body = pos + _RECORD.size
        pos = body + length
        if pos > end:
            raise struct.error(f"a record of {length} bytes runs past the end of its chunk")
        yield opcode, body, pos


def _scan_messages(records: bytes, columns: dict[int, _Columns]) -> None:
    """Append every Message record of a chunk's records to its channel's columns (spec layout:
    opcode u8, length u64, then channel_id u16, sequence u32, log_time u64, publish_time u64, data)."""
    for opcode, body, pos in _walk(records):
        if opcode == Opcode.MESSAGE:
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(records, body)
            log_times, publish_times, sequences, data = columns[channel_id]
            log_times.append(log_time)
            publish_times.append(publish_time)
            sequences.append(sequence)
            data.append(records[body + _MESSAGE.size : pos])


def read_messages(path: Path, data: bytes, summary: Summary, stats: Statistics) -> dict[str, Topic]:
    columns: dict[int, _Columns] = {channel_id: ([], [], [], []) for channel_id in summary.channels}
    for index in summary.chunk_indexes:
        records = _chunk_records(path, data, index.chunk_start_offset, index.chunk_length)
        try:
            _scan_messages(records, columns)
        except (struct.error, KeyError) as error:
            raise RecordingError(
                path, f"chunk at offset {index.chunk_start_offset}", f"bad record: {error}"
            ) from None
    counted = sum(len(column[0]) for column in columns.values())
    if counted != stats.message_count:
        raise RecordingError(
            path, "statistics", f"message_count {stats.message_count} but {counted} messages read"
        )
    for channel_id, column in columns.items():
        if len(column[0]) != stats.channel_message_counts.get(channel_id, 0):
            topic = summary.channels[channel_id].topic
            raise RecordingError(path, f"topic {topic}", "message count disagrees with the statistics")
    return _topics(columns, summary)


def _topics(columns: dict[int, _Columns], summary: Summary) -> dict[str, Topic]:
    """Each channel's messages in log_time order."""
    topics: dict[str, Topic] = {}
    for channel_id, (log_times, publish_times, sequences, payloads) in columns.items():
        channel = summary.channels[channel_id]
        log_time = np.array(log_times, dtype=np.int64)
        order = np.argsort(log_time, kind="stable")
        topics[channel.topic] = Topic(
            channel=channel,
            schema=summary.schemas.get(channel.schema_id),
            log_time=readonly(log_time[order]),
            publish_time=readonly(np.array(publish_times, dtype=np.int64)[order]),
            sequence=readonly(np.array(sequences, dtype=np.uint32)[order]),
            data=[payloads[i] for i in order],
        )
    return topics


def _scan_definitions(records: bytes, summary: Summary) -> None:
    """Add the Schema and Channel records among ``records`` (a chunk's, or the file's) to ``summary``."""
    for opcode, body, pos in _walk(records):
        if opcode == Opcode.SCHEMA:
            schema = Schema.read(ReadDataStream(io.BytesIO(records[body:pos])))
            summary.schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = Channel.read(ReadDataStream(io.BytesIO(records[body:pos])))
            summary.channels[channel.id] = channel


_Flushed = tuple[
    Header, Summary, Statistics, dict[str, dict[str, str]], dict[str, Attachment], dict[str, Topic]
]


def read_flushed(path: Path, data: bytes) -> _Flushed:
    """Header, definitions and statistics (counted), metadata, attachments and topics of what an
    unfinished file (``<run>.mcap.part``) holds: every complete record, chunk CRCs checked."""
    if not data.startswith(MCAP0_MAGIC):
        raise RecordingError(path, "file", "not an MCAP file (bad magic)")
    try:
        return _read_flushed(path, data)
    except (struct.error, KeyError, ValueError) as error:  # mcap's record readers raise these
        raise RecordingError(path, "records", f"unreadable: {type(error).__name__}: {error}") from None


def _read_flushed(path: Path, data: bytes) -> _Flushed:
    """Header, definitions and statistics, metadata, attachments and topics of every complete
    record of an unfinished file (a record torn by the crash or a write in progress ends it)."""
    summary = Summary()
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, Attachment] = {}
    columns: dict[int, _Columns] = {}
    header: Header | None = None
    pos = len(MCAP0_MAGIC)
    while pos + _RECORD.size <= len(data):
        start = pos
        opcode, length = _RECORD.unpack_from(data, start)
        body = start + _RECORD.size
        if body + length > len(data):
            break
        record = data[body : body + length]
        pos = body + length
        if opcode == Opcode.HEADER:
            header = Header.read(ReadDataStream(io.BytesIO(record)))
        elif opcode == Opcode.CHUNK:
            records = _chunk_records(path, data, start, pos - start)
            _scan_definitions(records, summary)
            for channel_id in summary.channels:
                columns.setdefault(channel_id, ([], [], [], []))
            _scan_messages(records, columns)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            _scan_definitions(data[start:pos], summary)
        elif opcode == Opcode.METADATA:
            entry = Metadata.read(ReadDataStream(io.BytesIO(record)))
            metadata[entry.name] = dict(entry.metadata)
        elif opcode == Opcode.ATTACHMENT:
            attachment = Attachment.read(ReadDataStream(io.BytesIO(record)))
            attachments[attachment.name] = attachment
        elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
            break
    if header is None:
        raise RecordingError(path, "header", "missing")
    for channel_id in summary.channels:
        columns.setdefault(channel_id, ([], [], [], []))
    counts = {channel_id: len(column[0]) for channel_id, column in columns.items()}
    stats = Statistics(
        attachment_count=len(attachments),
        channel_count=len(summary.channels),
        channel_message_counts=counts,
        chunk_count=0,
        message_count=sum(counts.values()),
        metadata_count=len(metadata),
        message_start_time=min((min(c[0]) for c in columns.values() if c[0]), default=0),
        message_end_time=max((max(c[0]) for c in columns.values() if c[0]), default=0),
        schema_count=len(summary.schemas),
    )
    summary.statistics = stats
    return header, summary, stats, metadata, attachments, _topics(columns, summary)


__all__ = ["RecordingError", "Topic", "check_file", "read_flushed", "read_messages", "read_summary",
           "readonly"]
