# SPDX-License-Identifier: GPL-3.0-or-later
"""Read a bench recording (CONTRACT.md): what budgets, reports and replay use.

``Recording.open`` checks the file first (finished, summary and data CRCs, chunk CRCs, the
contract's channels and schemas, ``provenance`` and ``clock`` metadata, statistics) and raises
``RecordingError`` naming what is wrong. It then reads every message once, grouped by topic, and
decodes a topic only when asked (with the descriptors stored in the file), caching the result.
``Recording.open_flushed`` reads what a run still being written has flushed to its ``.part`` file
(every record in file order, chunk CRCs checked; the statistics are counted while reading), so
the run can judge its budgets before it finishes the file.
Times are seconds of bench time since the run start: ``(log_time - wall0_ns) / 1e9``.
"""

from __future__ import annotations

import io
import json
import struct
import zlib
from collections.abc import Callable, Iterator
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
from mcap_protobuf.decoder import DecoderFactory

from emulator.types import FloatArray
from hil.recording import schema as s
from hil.recording.writer import PROVENANCE_KEYS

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

SETPOINT_DTYPE = np.dtype(
    [
        ("t_s", "f8"),
        ("seq", "u4"),
        ("dut_time_us", "u8"),
        ("mode", "u1"),
        ("x", "f8"),
        ("y", "f8"),
        ("z", "f8"),
        ("vx", "f8"),
        ("vy", "f8"),
        ("vz", "f8"),
    ]
)
"""One row of ``Recording.setpoints()``."""


class RecordingError(ValueError):
    """A recording is missing something the contract requires, or is damaged. Names the part."""

    def __init__(self, path: Path, field: str, reason: str) -> None:
        super().__init__(f"{path}: {field}: {reason}")
        self.path = path
        self.field = field
        self.reason = reason


@dataclass(frozen=True)
class Frame:
    """One UWB frame of ``/uwb/injected`` (rx_ticks set) or ``/dut/p2p_tx`` (tx_ticks set)."""

    t_ns: int
    receiver: str
    sender: str
    rx_ticks: int
    tx_ticks: int
    data: bytes

    @property
    def t_s(self) -> float:
        return self.t_ns / 1e9


@dataclass(frozen=True)
class Event:
    t_s: float
    level: str
    name: str
    message: str


@dataclass(frozen=True)
class HealthSample:
    t_s: float
    windows: int
    acks_late: int
    acks_lost: int
    send_jitter_us_max: float
    fell_behind: bool
    note: str


@dataclass(frozen=True)
class Budget:
    """One ``/budgets`` record as written by the run."""

    t_s: float
    name: str
    metric: str
    value: float
    limit: float
    comparator: str
    verdict: str
    rationale: str
    source: str
    samples: int
    clock_domain: str


@dataclass(frozen=True)
class ClockInfo:
    wall0_ns: int
    domain: str
    dut_offset_method: str


@dataclass(frozen=True)
class TopicTimes:
    """Per-message times of one topic, in log_time order (bench seconds) and MCAP sequence numbers."""

    t_s: FloatArray
    publish_t_s: FloatArray
    sequence: npt.NDArray[np.uint32]


@dataclass(frozen=True)
class _Topic:
    channel: Channel
    schema: Schema | None
    log_time: npt.NDArray[np.int64]
    publish_time: npt.NDArray[np.int64]
    sequence: npt.NDArray[np.uint32]
    data: list[bytes]


def _readonly(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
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


class Recording:
    """A validated, fully indexed bench recording. Create it with ``Recording.open(path)``."""

    def __init__(
        self,
        path: Path,
        header_library: str,
        summary: Summary,
        metadata: dict[str, dict[str, str]],
        attachments: dict[str, Attachment],
        topics: dict[str, _Topic],
    ) -> None:
        self.path = path
        self.library = header_library
        self._summary = summary
        self._metadata = metadata
        self._attachments = attachments
        self._topics = topics
        self.provenance: dict[str, str] = _provenance(path, metadata)
        self.clock: ClockInfo = _clock(path, metadata)
        self._decoders = DecoderFactory()
        self._cache: dict[str, Any] = {}

    @classmethod
    def open(cls, path: str | Path) -> Recording:
        """Read and check ``path``; raise RecordingError naming anything missing or damaged."""
        path = Path(path)
        try:
            data = path.read_bytes()
        except OSError as error:
            raise RecordingError(path, "file", error.strerror or str(error)) from None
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
        _check_channels(path, summary)
        topics = _read_messages(path, data, summary, summary.statistics)
        recording = cls(path, header.library, summary, metadata, attachments, topics)
        _check_start(path, summary.statistics, recording.clock)
        return recording

    @classmethod
    def open_flushed(cls, part: str | Path) -> Recording:
        """The records an unfinished recording (``<run>.mcap.part``) holds up to its last flush, checked
        like ``open`` except for what only finishing writes (summary, data CRC, ``dut_clock``)."""
        path = Path(part)
        try:
            data = path.read_bytes()
        except OSError as error:
            raise RecordingError(path, "file", error.strerror or str(error)) from None
        if not data.startswith(MCAP0_MAGIC):
            raise RecordingError(path, "file", "not an MCAP file (bad magic)")
        try:
            header, summary, stats, metadata, attachments, columns = _read_flushed(path, data)
        except (struct.error, KeyError, ValueError) as error:  # mcap's record readers raise these
            raise RecordingError(path, "records", f"unreadable: {type(error).__name__}: {error}") from None
        _check_channels(path, summary)
        recording = cls(path, header.library, summary, metadata, attachments, _topics(columns, summary))
        _check_start(path, stats, recording.clock)
        return recording

    # -- file-level facts ---------------------------------------------------------------------

    @property
    def duration_s(self) -> float:
        """Bench time of the last message (the run starts at 0)."""
        stats = self._summary.statistics
        if stats is None or stats.message_count == 0:
            return 0.0
        return (stats.message_end_time - self.clock.wall0_ns) / 1e9

    @property
    def message_count(self) -> int:
        return sum(len(topic.data) for topic in self._topics.values())

    def topics(self) -> list[str]:
        return sorted(self._topics)

    def metadata(self, name: str) -> dict[str, str]:
        """A metadata record by name (e.g. "provenance", "clock", "formation", "dut_clock")."""
        if name not in self._metadata:
            raise RecordingError(
                self.path,
                f"metadata {name}",
                f"not in this recording (present: {', '.join(sorted(self._metadata))})",
            )
        return dict(self._metadata[name])

    def formation_targets(self) -> dict[str, FloatArray]:
        """Target position of every agent from the ``formation`` metadata."""
        targets: dict[str, FloatArray] = {}
        for agent, text in self.metadata("formation").items():
            try:
                targets[agent] = _readonly(np.array(json.loads(text), dtype=np.float64))
            except (ValueError, TypeError) as error:
                raise RecordingError(
                    self.path, f"metadata formation.{agent}", f"not a JSON array: {error}"
                ) from None
        return targets

    def attachment_names(self) -> list[str]:
        return sorted(self._attachments)

    def attachment(self, name: str) -> bytes:
        """An attachment's bytes (e.g. "scenario.toml")."""
        if name not in self._attachments:
            raise RecordingError(
                self.path,
                f"attachment {name}",
                f"not in this recording (present: {', '.join(sorted(self._attachments))})",
            )
        return bytes(self._attachments[name].data)

    def times(self, topic: str) -> TopicTimes:
        """log_time and publish_time (bench seconds) and sequence of every message of ``topic``."""
        raw = self._topic(topic, "topic")
        wall0 = self.clock.wall0_ns
        return TopicTimes(
            _readonly((raw.log_time - wall0) / 1e9), _readonly((raw.publish_time - wall0) / 1e9), raw.sequence
        )

    # -- topics -------------------------------------------------------------------------------

    def agents(self) -> list[str]:
        """Every agent with a truth topic, as "0xNN"."""
        return sorted(
            topic[len(s.TRUTH_PREFIX) :] for topic in self._topics if topic.startswith(s.TRUTH_PREFIX)
        )

    def truth(self, agent: str) -> tuple[FloatArray, FloatArray]:
        """(t_s, xyz N x 3) of ``agent``'s true position."""
        if s.TRUTH_PREFIX + agent not in self._topics:
            raise RecordingError(
                self.path, "agent", f"{agent!r} has no truth topic (agents: {', '.join(self.agents())})"
            )
        return self._poses(s.TRUTH_PREFIX + agent)

    def estimate(self) -> tuple[FloatArray, FloatArray]:
        """(t_s, xyz N x 3) of ``/dut/estimate`` (empty when the run did not publish it)."""
        if s.ESTIMATE not in self._topics:
            return _readonly(np.empty(0)), _readonly(np.empty((0, 3)))
        return self._poses(s.ESTIMATE)

    def log_blocks(self) -> list[str]:
        return sorted(topic[len(s.LOG_PREFIX) :] for topic in self._topics if topic.startswith(s.LOG_PREFIX))

    def log(self, block: str) -> tuple[FloatArray, npt.NDArray[np.uint32], dict[str, FloatArray]]:
        """(t_s, dut_time_ms, {"group.name": values}) of one block; a name absent from a sample is NaN."""
        topic = s.LOG_PREFIX + block
        if topic not in self._topics:
            raise RecordingError(
                self.path,
                "log block",
                f"{block!r} is not in this recording (blocks: {', '.join(self.log_blocks())})",
            )

        def build() -> tuple[FloatArray, npt.NDArray[np.uint32], dict[str, FloatArray]]:
            messages = list(self._decoded(topic))
            names = sorted({name for message in messages for name in message.values})
            columns = {name: np.full(len(messages), np.nan) for name in names}
            for row, message in enumerate(messages):
                for name, value in message.values.items():
                    columns[name][row] = value
            dut_ms = np.array([message.dut_time_ms for message in messages], dtype=np.uint32)
            return self._t_s(topic), _readonly(dut_ms), {name: _readonly(c) for name, c in columns.items()}

        result: tuple[FloatArray, npt.NDArray[np.uint32], dict[str, FloatArray]] = self._cached(topic, build)
        return result[0], result[1], dict(result[2])

    def setpoints(self) -> npt.NDArray[np.void]:
        """Every ``/dut/setpoint`` as a structured array (fields of SETPOINT_DTYPE)."""

        def build() -> npt.NDArray[np.void]:
            rows = [
                (0.0, m.seq, m.dut_time_us, m.mode, m.x, m.y, m.z, m.vx, m.vy, m.vz)
                for m in self._decoded(s.SETPOINT)
            ]
            table = np.array(rows, dtype=SETPOINT_DTYPE)
            table["t_s"] = self._t_s(s.SETPOINT)
            return _readonly(table)

        table: npt.NDArray[np.void] = self._cached(s.SETPOINT, build)
        return table

    def injected(self) -> Iterator[Frame]:
        """Every frame the bench injected into the DUT, in log_time order."""
        return self._frames(s.INJECTED)

    def dut_p2p(self) -> Iterator[Frame]:
        """Every P2P frame the DUT transmitted, in log_time order."""
        return self._frames(s.DUT_P2P)

    def events(self) -> list[Event]:
        levels = {value: name for name, value in s.LOG_LEVELS.items()}
        return [
            Event(float(t), levels.get(m.level, "UNKNOWN"), m.name, m.message)
            for t, m in zip(self._t_s(s.EVENTS), self._decoded(s.EVENTS), strict=True)
        ]

    def health(self) -> list[HealthSample]:
        return [
            HealthSample(
                float(t), m.windows, m.acks_late, m.acks_lost, m.send_jitter_us_max, m.fell_behind, m.note
            )
            for t, m in zip(self._t_s(s.HEALTH), self._decoded(s.HEALTH), strict=True)
        ]

    def budgets(self) -> list[Budget]:
        return [
            Budget(
                float(t),
                m.name,
                m.metric,
                m.value,
                m.limit,
                m.comparator,
                m.verdict,
                m.rationale,
                m.source,
                m.samples,
                m.clock_domain,
            )
            for t, m in zip(self._t_s(s.BUDGETS), self._decoded(s.BUDGETS), strict=True)
        ]

    # -- internals ----------------------------------------------------------------------------

    def _topic(self, topic: str, field: str) -> _Topic:
        raw = self._topics.get(topic)
        if raw is None:
            raise RecordingError(self.path, field, f"{topic!r} is not in this recording")
        return raw

    def _cached(self, key: str, build: Callable[[], Any]) -> Any:
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    def _t_s(self, topic: str) -> FloatArray:
        raw = self._topic(topic, "topic")
        times: FloatArray = self._cached(
            f"t_s {topic}", lambda: _readonly((raw.log_time - self.clock.wall0_ns) / 1e9)
        )
        return times

    def _decoded(self, topic: str) -> Iterator[Any]:
        raw = self._topic(topic, "topic")
        decode = self._decoders.decoder_for(raw.channel.message_encoding, raw.schema)
        if decode is None:
            raise RecordingError(self.path, f"topic {topic}", f"no protobuf decoder for {raw.schema}")
        for index, data in enumerate(raw.data):
            try:
                yield decode(data)
            except Exception as error:  # protobuf's DecodeError and friends
                raise RecordingError(
                    self.path, f"topic {topic} message {index}", f"does not decode: {error}"
                ) from None

    def _poses(self, topic: str) -> tuple[FloatArray, FloatArray]:
        def build() -> tuple[FloatArray, FloatArray]:
            xyz = np.array(
                [(m.pose.position.x, m.pose.position.y, m.pose.position.z) for m in self._decoded(topic)],
                dtype=np.float64,
            ).reshape(-1, 3)
            return self._t_s(topic), _readonly(xyz)

        poses: tuple[FloatArray, FloatArray] = self._cached(topic, build)
        return poses

    def _frames(self, topic: str) -> Iterator[Frame]:
        for m in self._decoded(topic):
            yield Frame(m.t_ns, m.receiver, m.sender, m.rx_ticks, m.tx_ticks, bytes(m.data))


def _check_channels(path: Path, summary: Summary) -> None:
    present: dict[str, Channel] = {}
    for channel in summary.channels.values():
        if channel.topic in present:
            raise RecordingError(path, f"topic {channel.topic}", "has two channels")
        present[channel.topic] = channel
    for topic in s.REQUIRED_TOPICS:
        if topic not in present:
            raise RecordingError(path, f"topic {topic}", "missing (every recording has this channel)")
    for topic, channel in present.items():
        expected = s.expected_schema(topic)
        if expected is None:
            continue
        schema = summary.schemas.get(channel.schema_id)
        if schema is None or schema.name != expected or schema.encoding != s.ENCODING:
            found = "no schema" if schema is None else f"{schema.encoding} schema {schema.name!r}"
            raise RecordingError(
                path, f"topic {topic}", f"has {found}, the contract says protobuf {expected!r}"
            )
        if channel.message_encoding != s.ENCODING:
            raise RecordingError(
                path,
                f"topic {topic}",
                f"message encoding {channel.message_encoding!r}, expected {s.ENCODING!r}",
            )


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


def _read_messages(path: Path, data: bytes, summary: Summary, stats: Statistics) -> dict[str, _Topic]:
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


def _topics(columns: dict[int, _Columns], summary: Summary) -> dict[str, _Topic]:
    """Each channel's messages in log_time order."""
    topics: dict[str, _Topic] = {}
    for channel_id, (log_times, publish_times, sequences, payloads) in columns.items():
        channel = summary.channels[channel_id]
        log_time = np.array(log_times, dtype=np.int64)
        order = np.argsort(log_time, kind="stable")
        topics[channel.topic] = _Topic(
            channel=channel,
            schema=summary.schemas.get(channel.schema_id),
            log_time=_readonly(log_time[order]),
            publish_time=_readonly(np.array(publish_times, dtype=np.int64)[order]),
            sequence=_readonly(np.array(sequences, dtype=np.uint32)[order]),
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
    Header, Summary, Statistics, dict[str, dict[str, str]], dict[str, Attachment], dict[int, _Columns]
]


def _read_flushed(path: Path, data: bytes) -> _Flushed:
    """Header, definitions and statistics, metadata, attachments and message columns of every
    complete record of an unfinished file (a record torn by the crash or a write in progress ends it)."""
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
    return header, summary, stats, metadata, attachments, columns


def _check_start(path: Path, stats: Statistics, clock: ClockInfo) -> None:
    if stats.message_count and stats.message_start_time < clock.wall0_ns:
        start = stats.message_start_time
        raise RecordingError(path, "log_time", f"first message at {start} ns is before clock.wall0_ns")


def _provenance(path: Path, metadata: dict[str, dict[str, str]]) -> dict[str, str]:
    provenance = metadata.get("provenance")
    if provenance is None:
        raise RecordingError(path, "metadata provenance", "missing")
    for key in (*PROVENANCE_KEYS, "created", "contract_version"):
        if not provenance.get(key):
            raise RecordingError(path, f"metadata provenance.{key}", "missing or empty")
    if provenance["contract_version"] != s.CONTRACT_VERSION:
        raise RecordingError(
            path,
            "metadata provenance.contract_version",
            f"{provenance['contract_version']!r}, this reader reads {s.CONTRACT_VERSION!r}",
        )
    return dict(provenance)


def _clock(path: Path, metadata: dict[str, dict[str, str]]) -> ClockInfo:
    clock = metadata.get("clock")
    if clock is None:
        raise RecordingError(path, "metadata clock", "missing")
    try:
        wall0_ns = int(clock.get("wall0_ns", ""))
    except ValueError:
        raise RecordingError(
            path, "metadata clock.wall0_ns", f"{clock.get('wall0_ns')!r} is not an integer"
        ) from None
    if clock.get("domain") not in ("virtual", "host"):
        raise RecordingError(
            path, "metadata clock.domain", f"{clock.get('domain')!r} is neither virtual nor host"
        )
    return ClockInfo(wall0_ns, clock["domain"], clock.get("dut_offset_method", ""))
