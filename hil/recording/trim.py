# SPDX-License-Identifier: GPL-3.0-or-later
"""Copy a time window and a subset of topics of a recording into a new, smaller recording.

Used to make the <= 1 MB fixtures under ``recordings/`` for CI. The copy keeps every metadata
record and attachment (provenance, clock, formation, scenario.toml), every contract channel
(so the result opens with ``Recording.open``), the source's bench time (no re-basing) and the
messages' sequence numbers, and adds a ``trim`` metadata record saying what was cut. The source's
``run`` record is copied with the rest, so a trimmed recording of a completed run stays judgeable and
one of an incomplete run stays incomplete; the ``trim`` record also says how the source's run ended.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mcap.reader import SeekingReader

from hil.recording import schema as s
from hil.recording.mcapfile import McapFile, RecordCopier
from hil.recording.reader import Recording, RecordingError

FIXTURE_MAX_BYTES = 1_000_000
"""Largest recording committed to git as a CI fixture."""


@dataclass(frozen=True)
class TrimReport:
    path: Path
    messages: int
    size_bytes: int
    topics: tuple[str, ...]
    """Topics whose messages were copied."""


def _selected_topics(recording: Recording, patterns: Sequence[str] | None) -> list[str]:
    if patterns is None:
        return recording.topics()
    selected: list[str] = []
    for pattern in patterns:
        matches = [topic for topic in recording.topics() if fnmatch.fnmatchcase(topic, pattern)]
        if not matches:
            raise RecordingError(recording.path, "topics", f"{pattern!r} matches no topic of the recording")
        selected.extend(topic for topic in matches if topic not in selected)
    return selected


def trim(
    source: str | Path,
    out: str | Path,
    *,
    start_s: float = 0.0,
    end_s: float | None = None,
    topics: Sequence[str] | None = None,
    max_bytes: int | None = FIXTURE_MAX_BYTES,
    overwrite: bool = False,
) -> TrimReport:
    """Copy the messages with bench time in [start_s, end_s) of ``topics`` (exact names or
    fnmatch patterns such as "/truth/*"; default all) from ``source`` into ``out``.

    Raises RecordingError (and leaves no file) when the result is larger than ``max_bytes``.
    """
    recording = Recording.open(source)
    target = Path(out)
    if not (math.isfinite(start_s) and start_s >= 0):
        raise RecordingError(target, "start_s", f"{start_s} must be a finite time >= 0 s")
    if end_s is not None and not (math.isfinite(end_s) and end_s > start_s):
        raise RecordingError(target, "end_s", f"{end_s} must be a finite time after start_s={start_s}")
    selected = _selected_topics(recording, topics)
    wall0 = recording.clock.wall0_ns
    keep = set(selected) | set(s.REQUIRED_TOPICS)
    with recording.path.open("rb") as stream:
        reader = SeekingReader(stream, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None:  # Recording.open checked it; the file changed under us
            raise RecordingError(recording.path, "summary", "disappeared while trimming")
        copier = RecordCopier(McapFile.create(target, overwrite=overwrite))
        for channel in summary.channels.values():
            if channel.topic in keep:
                if channel.schema_id in summary.schemas:
                    copier.schema(summary.schemas[channel.schema_id])
                copier.channel(channel)
        for metadata in reader.iter_metadata():
            copier.metadata_record(metadata)
        for attachment in reader.iter_attachments():
            copier.attachment(attachment)
        messages = reader.iter_messages(
            topics=selected,
            starting_at=wall0 + round(start_s * 1e9),
            ending_before=None if end_s is None else wall0 + round(end_s * 1e9),
        )
        for _, _, message in messages:
            copier.message(message)
    copier.out.metadata(
        "trim",
        {
            "source": recording.path.name,
            "start_s": repr(start_s),
            "end_s": "" if end_s is None else repr(end_s),
            "topics": ",".join(selected),
            "source_duration_s": repr(recording.duration_s),
            "source_completion": recording.completion.describe(),
        },
    )
    path = copier.out.finish()
    size = path.stat().st_size
    if max_bytes is not None and size > max_bytes:
        path.unlink()
        raise RecordingError(
            target,
            "size",
            f"{size} bytes is over max_bytes={max_bytes}: choose a shorter window or fewer topics",
        )
    return TrimReport(path=path, messages=copier.messages, size_bytes=size, topics=tuple(selected))
