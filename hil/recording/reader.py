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
The file's framing, CRCs and chunks are read by the scanner, ``mcapscan.py``; this module checks
what the contract requires of them and decodes.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from mcap.records import Attachment, Channel, Statistics
from mcap.summary import Summary
from mcap_protobuf.decoder import DecoderFactory

from emulator.types import FloatArray
from hil.recording import schema as s
from hil.recording.mcapscan import RecordingError, Topic, read_flushed, read_messages, read_summary, readonly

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
class Completion:
    """Whether the recorded run completed (CONTRACT.md, ``run``): it covered the scenario duration,
    ended cleanly and logged no ERROR event. A recording that cannot prove it is incomplete."""

    completed: bool
    failed: bool
    """The run itself says it failed (an ERROR event, or its ``run`` record): budgets judged on it FAIL.
    An incomplete run that does not say why (crashed, recovered, older contract) is INCONCLUSIVE."""
    reason: str
    """Why the run is incomplete, the text of its ERROR events included; empty when it completed."""
    errors: tuple[Event, ...]
    """The ERROR and FATAL events of ``/events``."""
    trimmed: str
    """What the ``trim`` record says was cut (empty for an untrimmed file)."""

    def describe(self) -> str:
        """One line: "run completed" or "run INCOMPLETE: <reason>", and what a trim cut."""
        state = "FAILED" if self.failed else "INCOMPLETE"
        text = "run completed" if self.completed else f"run {state}: {self.reason}"
        return f"{text} ({self.trimmed})" if self.trimmed else text


def completion(metadata: dict[str, dict[str, str]], version: str, events: list[Event]) -> Completion:
    """The Completion of a recording from its metadata, contract version and events."""
    errors = tuple(e for e in events if e.level in s.FAILURE_LEVELS)
    said = "; ".join(f"{e.level} at t = {e.t_s:.3f} s: {e.message}" for e in errors)
    trim = metadata.get("trim")
    trimmed = ""
    if trim is not None:
        window = f"{trim.get('start_s', '0')} .. {trim.get('end_s') or 'end'} s"
        trimmed = f"trimmed from {trim.get('source', '?')} to {window}"
    run = metadata.get(s.RUN)
    reasons: list[str] = []
    failed = bool(errors)
    if run is None:
        recovery = metadata.get("recovery")
        if version == "1":
            reasons.append("a contract version 1 recording has no run record: whether its run completed "
                           "is unknown")
        elif recovery is not None:
            reasons.append(f"recovered from an unfinished file ({recovery.get('messages', '?')} messages, "
                           f"stopped by {recovery.get('stopped_by', '?')}): the run did not finish")
        else:
            reasons.append("no run record: the run did not end cleanly")
    elif run.get("completed") != "true":
        failed = True
        covered, duration = run.get("covered_s", ""), run.get("duration_s", "")
        got = f" after {float(covered):g} of {float(duration):g} s" if covered and duration else ""
        reasons.append(f"the run did not complete{got}: {run.get('end') or 'no reason given'}")
    if said:
        reasons.append(said)
    return Completion(not reasons, failed, "; ".join(reasons), errors, trimmed)


@dataclass(frozen=True)
class TopicTimes:
    """Per-message times of one topic, in log_time order (bench seconds) and MCAP sequence numbers."""

    t_s: FloatArray
    publish_t_s: FloatArray
    sequence: npt.NDArray[np.uint32]


class Recording:
    """A validated, fully indexed bench recording. Create it with ``Recording.open(path)``."""

    def __init__(
        self,
        path: Path,
        header_library: str,
        summary: Summary,
        metadata: dict[str, dict[str, str]],
        attachments: dict[str, Attachment],
        topics: dict[str, Topic],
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
        header, summary, stats, metadata, attachments = read_summary(path, data)
        _check_channels(path, summary)
        topics = read_messages(path, data, summary, stats)
        recording = cls(path, header.library, summary, metadata, attachments, topics)
        _check_start(path, stats, recording.clock)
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
        header, summary, stats, metadata, attachments, topics = read_flushed(path, data)
        _check_channels(path, summary)
        recording = cls(path, header.library, summary, metadata, attachments, topics)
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

    @property
    def completion(self) -> Completion:
        """Whether the run completed (its ``run`` record, its ERROR events; see ``Completion``)."""
        found: Completion = self._cached(
            "completion",
            lambda: completion(self._metadata, self.provenance["contract_version"], self.events()),
        )
        return found

    def metadata_names(self) -> list[str]:
        return sorted(self._metadata)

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
                targets[agent] = readonly(np.array(json.loads(text), dtype=np.float64))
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
            readonly((raw.log_time - wall0) / 1e9), readonly((raw.publish_time - wall0) / 1e9), raw.sequence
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
            return readonly(np.empty(0)), readonly(np.empty((0, 3)))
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
            return self._t_s(topic), readonly(dut_ms), {name: readonly(c) for name, c in columns.items()}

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
            return readonly(table)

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

    def _topic(self, topic: str, field: str) -> Topic:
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
            f"t_s {topic}", lambda: readonly((raw.log_time - self.clock.wall0_ns) / 1e9)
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
            return self._t_s(topic), readonly(xyz)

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


def _check_start(path: Path, stats: Statistics, clock: ClockInfo) -> None:
    if stats.message_count and stats.message_start_time < clock.wall0_ns:
        start = stats.message_start_time
        raise RecordingError(path, "log_time", f"first message at {start} ns is before clock.wall0_ns")


def _provenance(path: Path, metadata: dict[str, dict[str, str]]) -> dict[str, str]:
    provenance = metadata.get("provenance")
    if provenance is None:
        raise RecordingError(path, "metadata provenance", "missing")
    for key in (*s.PROVENANCE_KEYS, "created", "contract_version"):
        if not provenance.get(key):
            raise RecordingError(path, f"metadata provenance.{key}", "missing or empty")
    if provenance["contract_version"] not in s.READABLE_VERSIONS:
        raise RecordingError(
            path,
            "metadata provenance.contract_version",
            f"{provenance['contract_version']!r}, this reader reads {', '.join(s.READABLE_VERSIONS)}",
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


__all__ = ["SETPOINT_DTYPE", "Budget", "ClockInfo", "Completion", "Event", "Frame", "HealthSample",
           "Recording",
           "RecordingError", "TopicTimes"]
