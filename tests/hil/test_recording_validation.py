# SPDX-License-Identifier: GPL-3.0-or-later
"""Recording.open rejects damaged or incomplete recordings with an error naming what is wrong."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Any

import pytest
from test_recording_roundtrip import PROVENANCE, virtual_clock, write_every_topic

from hil.recording import schema as s
from hil.recording.mcapfile import McapFile
from hil.recording.reader import Recording, RecordingError

FULL_PROVENANCE = {**PROVENANCE, "created": "2026-01-01T00:00:00Z", "contract_version": s.CONTRACT_VERSION}


CLOCK = virtual_clock().metadata()


def hand_made(
    path: Path,
    provenance: dict[str, str] | None = FULL_PROVENANCE,
    clock: dict[str, str] | None = CLOCK,
    skip_topic: str = "",
    extra_channel: tuple[str, str] | None = None,
) -> Path:
    """A recording written without the Recorder, to leave something out on purpose."""
    out = McapFile.create(path)
    if provenance is not None:
        out.metadata("provenance", provenance)
    if clock is not None:
        out.metadata("clock", clock)
    for topic, schema_name in s.REQUIRED_TOPICS.items():
        if topic != skip_topic:
            out.channel(topic, schema_name)
    if extra_channel is not None:
        out.channel(*extra_channel)
    return out.finish()


def open_error(path: Path) -> RecordingError:
    with pytest.raises(RecordingError) as caught:
        Recording.open(path)
    return caught.value


def test_a_hand_made_complete_recording_opens(tmp_path: Path) -> None:
    assert Recording.open(hand_made(tmp_path / "ok.mcap")).message_count == 0


@pytest.mark.parametrize(
    ("left_out", "field"),
    [
        ({"provenance": None}, "metadata provenance"),
        ({"clock": None}, "metadata clock"),
        (
            {"provenance": {k: v for k, v in FULL_PROVENANCE.items() if k != "firmware"}},
            "metadata provenance.firmware",
        ),
        (
            {"provenance": {**FULL_PROVENANCE, "contract_version": "0"}},
            "metadata provenance.contract_version",
        ),
        ({"clock": {**CLOCK, "domain": "dut"}}, "metadata clock.domain"),
        ({"clock": {**CLOCK, "wall0_ns": "soon"}}, "metadata clock.wall0_ns"),
        ({"skip_topic": "/budgets"}, "topic /budgets"),
        ({"extra_channel": ("/truth/0x26", s.UWB_FRAME)}, "topic /truth/0x26"),
    ],
)
def test_missing_parts_are_named(tmp_path: Path, left_out: dict[str, Any], field: str) -> None:
    assert open_error(hand_made(tmp_path / "bad.mcap", **left_out)).field == field


@pytest.fixture
def good(tmp_path: Path) -> Path:
    path = tmp_path / "good.mcap"
    write_every_topic(path)
    return path


def summary_start(data: bytes) -> int:
    return int(struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0])


def test_a_damaged_chunk_fails_the_data_crc(good: Path) -> None:
    data = bytearray(good.read_bytes())
    data[data.index(b"zstd") + 40] ^= 0x10
    good.write_bytes(bytes(data))
    assert open_error(good).field == "data CRC"


def test_a_damaged_chunk_is_caught_even_with_a_patched_data_crc(good: Path) -> None:
    data = bytearray(good.read_bytes())
    data[data.index(b"zstd") + 40] ^= 0x10
    data_end = summary_start(bytes(data)) - 13
    struct.pack_into("<I", data, data_end + 9, zlib.crc32(bytes(data[:data_end])))
    good.write_bytes(bytes(data))
    assert open_error(good).field.startswith("chunk at offset")


def test_a_damaged_summary_fails_the_summary_crc(good: Path) -> None:
    data = bytearray(good.read_bytes())
    data[summary_start(bytes(data)) + 20] ^= 0x01
    good.write_bytes(bytes(data))
    assert open_error(good).field == "summary CRC"


def test_a_truncated_file_is_not_finished(good: Path) -> None:
    data = good.read_bytes()
    good.write_bytes(data[: len(data) // 2])
    error = open_error(good)
    assert error.field == "footer" and "hil recover" in error.reason


def test_not_a_recording(tmp_path: Path) -> None:
    (tmp_path / "x.mcap").write_text("hello, this is not an MCAP file at all, nor anything close to one\n")
    assert open_error(tmp_path / "x.mcap").field == "file"
    assert open_error(tmp_path / "missing.mcap").field == "file"


def test_asking_for_what_is_not_there(good: Path) -> None:
    rec = Recording.open(good)
    with pytest.raises(RecordingError, match="agents: 0x26, 0x27") as caught:
        rec.truth("0x30")
    assert caught.value.field == "agent"
    with pytest.raises(RecordingError, match="blocks: ekf, fc"):
        rec.log("motion")
    with pytest.raises(RecordingError, match="metadata trim"):
        rec.metadata("trim")
    with pytest.raises(RecordingError, match=r"attachment bench\.toml"):
        rec.attachment("bench.toml")


def test_arrays_are_read_only(good: Path) -> None:
    rec = Recording.open(good)
    _, xyz = rec.truth("0x26")
    with pytest.raises(ValueError, match="read-only"):
        xyz[0, 0] = 5.0
    assert rec.truth("0x26")[1][0, 0] == 1.0
