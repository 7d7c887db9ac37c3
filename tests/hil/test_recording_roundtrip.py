# SPDX-License-Identifier: GPL-3.0-or-later
"""Round trip of every topic of the recording contract, read back by hil.recording.reader and by
the plain mcap / mcap_protobuf readers that outside tools use; determinism; input validation."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, SeekingReader
from mcap_protobuf.decoder import DecoderFactory

from hil.recording import schema as s
from hil.recording.clocks import DutClockMap, RunClock
from hil.recording.mcapfile import RecordInputError
from hil.recording.reader import Recording
from hil.recording.writer import Recorder

WALL0_NS = 1_767_225_600_000_000_000  # 2026-01-01T00:00:00Z
PROVENANCE = {
    "scenario": "afc_converge",
    "variant": "base",
    "seed": "7",
    "dut": "sitl",
    "dut_uri": "udp://127.0.0.1:19850",
    "dut_agent": "0x26",
    "firmware": "cf-uwb-hil-core 0.1.0+g1234abc",
    "bench_version": "0.1.0",
}
DUT_AHEAD_NS = 5_000_000_000
"""The DUT clock of the samples below reads bench time + 5 s (it booted 5 s before the run)."""
LATENCIES_MS = (7, 3, 9, 4)
"""Radio + host latency of the four DUT log samples; the running minimum is 7, 3, 3, 3 ms."""

BUDGET: dict[str, Any] = {
    "name": "follower_converges",
    "metric": "settling_time_s",
    "value": 7.5,
    "limit": 8.0,
    "comparator": "<=",
    "verdict": "PASS",
    "rationale": "thesis fig. 3.10 (sim)",
    "source": "thesis §3.4",
    "samples": 300,
    "clock_domain": "virtual",
}


def virtual_clock() -> RunClock:
    return RunClock(WALL0_NS, "virtual")


def write_every_topic(path: Path, created: str | None = None, idle_flush: bool = True) -> None:
    """One message (or a few) on every topic of the contract, with known values."""
    provenance = dict(PROVENANCE) if created is None else {**PROVENANCE, "created": created}
    with Recorder(path, provenance, virtual_clock(), idle_flush=idle_flush) as rec:
        rec.formation({"0x26": (1.0, 2.0, 1.5), "0x27": (0.0, -1.0)})
        rec.scenario('name = "afc_converge"\nseed = 7\n')
        rec.event(0, "bench", "start")
        rec.phase(1_000_000, "takeoff")
        for k in range(300):
            t = k * 10_000_000
            rec.truth(t, "0x26", (1.0 + k * 1e-3, 2.0, 1.5))
            rec.truth(t, "0x27", (0.0, -1.0, 0.5 + k * 1e-3))
            rec.injected(
                t + 1_000, "0x26", f"A{k % 8}", (k * 977) % (1 << 40), bytes([0x41, 0xDC, k % 256]) * 8
            )
        rec.injected(5_000, "0x26", "0x27", (1 << 40) - 1, b"\xf1" * 35)
        rec.dut_p2p(20_000_000, "0x26", 123_456_789_012, b"\x00" * 21 + b"\xf1\xf1" + bytes(12))
        for k, latency in enumerate(LATENCIES_MS):
            dut_ms = 5_000 + 100 * k
            t = (dut_ms - 5_000 + latency) * 1_000_000
            values = {"stateEstimate.x": 0.1 * k, "fc.controlRate": 425.0 + k}
            if k == 2:
                values["fc.p2pRate"] = 50.0
            rec.log_sample(t, "fc", dut_ms, values)
        rec.setpoint(
            450_000_000, seq=17, dut_time_us=5_446_000, mode=2, x=0.0, y=0.0, z=0.0, vx=0.1, vy=-0.2, vz=0.0
        )
        rec.estimate(450_000_000, (1.01, 2.02, 1.49), dut_time_ms=5_446)
        rec.log_sample(2_000_000_000, "ekf", 7_000, {"stateEstimate.z": float("nan")})  # latency 0
        rec.health(
            2_990_000_000, windows=299, acks_late=2, acks_lost=0, send_jitter_us_max=0.0, fell_behind=False
        )
        rec.budget(2_990_000_000, **BUDGET)
        rec.event(2_995_000_000, "budget", "1 PASS", level="WARNING")


@pytest.fixture(scope="module")
def every_topic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "every.mcap"
    write_every_topic(path)
    return path


def test_finished_file_replaces_the_part_file(every_topic: Path) -> None:
    assert every_topic.exists()
    assert not every_topic.with_name(every_topic.name + ".part").exists()


def test_truth_and_agents(every_topic: Path) -> None:
    rec = Recording.open(every_topic)
    assert rec.agents() == ["0x26", "0x27"]
    t_s, xyz = rec.truth("0x26")
    np.testing.assert_allclose(t_s, np.arange(300) * 0.01)
    np.testing.assert_allclose(xyz[:, 0], 1.0 + np.arange(300) * 1e-3)
    np.testing.assert_allclose(xyz[:, 1:], [[2.0, 1.5]] * 300)
    _, xyz27 = rec.truth("0x27")
    np.testing.assert_allclose(xyz27[-1], [0.0, -1.0, 0.5 + 0.299])
    assert rec.duration_s == pytest.approx(2.995)


def test_uwb_frames(every_topic: Path) -> None:
    rec = Recording.open(every_topic)
    frames = list(rec.injected())
    assert len(frames) == 301
    assert frames[0].t_ns == 1_000 and frames[0].sender == "A0" and frames[0].receiver == "0x26"
    assert frames[1].rx_ticks == (1 << 40) - 1 and frames[1].data == b"\xf1" * 35  # sorted by log_time
    assert frames[-1].rx_ticks == (299 * 977) % (1 << 40)
    assert frames[-1].data == bytes([0x41, 0xDC, 299 % 256]) * 8
    (tx,) = rec.dut_p2p()
    assert (tx.sender, tx.receiver, tx.tx_ticks, tx.rx_ticks) == ("0x26", "*", 123_456_789_012, 0)
    assert len(tx.data) == 35


def test_log_blocks_and_dut_time_mapping(every_topic: Path) -> None:
    rec = Recording.open(every_topic)
    assert rec.log_blocks() == ["ekf", "fc"]
    t_s, dut_ms, values = rec.log("fc")
    np.testing.assert_array_equal(dut_ms, [5_000, 5_100, 5_200, 5_300])
    np.testing.assert_allclose(values["stateEstimate.x"], [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_allclose(values["fc.controlRate"], [425.0, 426.0, 427.0, 428.0])
    assert np.isnan(values["fc.p2pRate"][[0, 1, 3]]).all() and values["fc.p2pRate"][2] == 50.0
    times = rec.times("/dut/log/fc")
    running_min_ms = np.minimum.accumulate(LATENCIES_MS)
    expected_publish = (dut_ms.astype(float) - DUT_AHEAD_NS / 1e6 + running_min_ms) / 1e3
    np.testing.assert_allclose(times.publish_t_s, expected_publish)
    np.testing.assert_allclose(t_s, (dut_ms - DUT_AHEAD_NS / 1e6 + np.array(LATENCIES_MS)) / 1e3)
    assert (times.publish_t_s <= times.t_s).all()
    np.testing.assert_array_equal(times.sequence, [0, 1, 2, 3])
    _, _, ekf = rec.log("ekf")
    assert np.isnan(ekf["stateEstimate.z"]).all()  # a DUT's NaN is evidence, recorded as is
    dut_clock = rec.metadata("dut_clock")
    assert (dut_clock["offset_ns"], dut_clock["samples"], dut_clock["restarts"]) == (
        str(-DUT_AHEAD_NS),
        "7",
        "0",
    )


def test_setpoint_estimate_health_budget_events(every_topic: Path) -> None:
    rec = Recording.open(every_topic)
    (sp,) = rec.setpoints()
    assert (sp["seq"], sp["dut_time_us"], sp["mode"]) == (17, 5_446_000, 2)
    assert (sp["vx"], sp["vy"], sp["vz"]) == (0.1, -0.2, 0.0)
    assert sp["t_s"] == pytest.approx(0.45)
    # dut 5.446 s with offset -5 s + 3 ms (running minimum so far) -> bench 0.449 s
    assert rec.times(s.SETPOINT).publish_t_s[0] == pytest.approx(0.449)
    t_est, xyz_est = rec.estimate()
    np.testing.assert_allclose(xyz_est, [[1.01, 2.02, 1.49]])
    np.testing.assert_allclose(t_est, [0.45])
    assert rec.times(s.ESTIMATE).publish_t_s[0] == pytest.approx(0.449)
    (health,) = rec.health()
    assert (health.windows, health.acks_late, health.acks_lost, health.fell_behind) == (299, 2, 0, False)
    (budget,) = rec.budgets()
    assert (budget.name, budget.verdict, budget.value, budget.limit, budget.samples) == (
        "follower_converges",
        "PASS",
        7.5,
        8.0,
        300,
    )
    assert budget.clock_domain == "virtual" and budget.t_s == pytest.approx(2.99)
    events = rec.events()
    assert [(e.name, e.message, e.level) for e in events] == [
        ("bench", "start", "INFO"),
        ("scenario", "phase takeoff", "INFO"),
        ("budget", "1 PASS", "WARNING"),
    ]


def test_metadata_provenance_attachment(every_topic: Path) -> None:
    rec = Recording.open(every_topic)
    for key, value in PROVENANCE.items():
        assert rec.provenance[key] == value
    assert rec.provenance["contract_version"] == s.CONTRACT_VERSION
    assert rec.provenance["created"].endswith("Z")
    assert rec.clock.wall0_ns == WALL0_NS and rec.clock.domain == "virtual"
    assert rec.metadata("clock")["wall0_utc"] == "2026-01-01T00:00:00Z"
    targets = rec.formation_targets()
    np.testing.assert_allclose(targets["0x26"], [1.0, 2.0, 1.5])
    np.testing.assert_allclose(targets["0x27"], [0.0, -1.0])
    assert rec.attachment("scenario.toml").decode().startswith('name = "afc_converge"')


def test_outside_tools_read_it(every_topic: Path) -> None:
    """What Foxglove-side tooling does: mcap's SeekingReader with CRCs, mcap_protobuf's decoders."""
    with every_topic.open("rb") as stream:
        reader = SeekingReader(stream, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        by_topic = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        for topic, name in s.REQUIRED_TOPICS.items():
            assert by_topic[topic] == name
        assert by_topic["/truth/0x26"] == "foxglove.PoseInFrame"
        decoded = list(reader.iter_decoded_messages())
        assert len(decoded) == summary.statistics.message_count
        truth = [d for d in decoded if d.channel.topic == "/truth/0x26"]
        assert len(truth) == 300
        for item in truth[:5]:
            pose = item.decoded_message
            assert type(pose).DESCRIPTOR.full_name == "foxglove.PoseInFrame"
            assert pose.frame_id == "world"
            assert pose.timestamp.ToNanoseconds() == item.message.log_time
            assert item.message.publish_time == item.message.log_time
            assert (pose.pose.orientation.w, pose.pose.orientation.x) == (1.0, 0.0)
        estimate = next(d for d in decoded if d.channel.topic == s.ESTIMATE)
        assert estimate.decoded_message.timestamp.ToNanoseconds() == estimate.message.publish_time
        assert estimate.message.publish_time == WALL0_NS + 449_000_000  # DUT time mapped to the epoch
        log = next(d for d in decoded if d.channel.topic == "/dut/log/fc").decoded_message
        assert dict(log.values) == {"stateEstimate.x": 0.0, "fc.controlRate": 425.0}
        names = {m.name for m in reader.iter_metadata()}
        assert {"provenance", "clock", "formation", "dut_clock"} <= names
        assert [a.name for a in reader.iter_attachments()] == ["scenario.toml"]
    with every_topic.open("rb") as stream:  # a linear pass checks the data-section CRC too
        linear = list(NonSeekingReader(stream, validate_crcs=True).iter_messages(log_time_order=False))
    assert len(linear) == len(decoded)


def test_identical_inputs_give_identical_bytes(tmp_path: Path) -> None:
    a, b, c = tmp_path / "a.mcap", tmp_path / "b.mcap", tmp_path / "c.mcap"
    # The idle flush is the one host-timed element (a producer pausing > 1 s); off for this check.
    write_every_topic(a, created="2026-01-01T00:00:00Z", idle_flush=False)
    write_every_topic(b, created="2026-01-01T00:00:00Z", idle_flush=False)
    write_every_topic(c, created="2026-07-15T12:34:56Z", idle_flush=False)
    assert hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest()
    # Apart from `created`, c differs only in the data-section CRC (the 4 bytes before the summary).
    bytes_a = a.read_bytes()
    bytes_c = c.read_bytes().replace(b"2026-07-15T12:34:56Z", b"2026-01-01T00:00:00Z")
    assert len(bytes_a) == len(bytes_c)
    differing = np.flatnonzero(np.frombuffer(bytes_a, np.uint8) != np.frombuffer(bytes_c, np.uint8))
    assert 0 < len(differing) <= 4
    summary_start = int.from_bytes(bytes_a[-8 - 29 + 9 : -8 - 29 + 17], "little")
    assert set(differing) <= set(range(summary_start - 4, summary_start))


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda r: r.truth(0, "0x2G", (0, 0, 0)), "agent"),
        (lambda r: r.truth(0, "26", (0, 0, 0)), "agent"),
        (lambda r: r.truth(0, "0x2a", (0, 0, 0)), "agent"),  # the emulator writes 0x2A
        (lambda r: r.injected(0, "0x26", "A03", 0, b"x"), "sender"),
        (lambda r: r.truth(0, "0x26", (0, math.nan, 0)), "xyz[1]"),
        (lambda r: r.truth(0, "0x26", (0, 0)), "xyz"),
        (lambda r: r.truth(-1, "0x26", (0, 0, 0)), "t_ns"),
        (lambda r: r.truth(1.5, "0x26", (0, 0, 0)), "t_ns"),
        (lambda r: r.injected(0, "0x26", "A1", 1 << 40, b"x"), "rx_ticks"),
        (lambda r: r.injected(0, "0x26", "A1", 0, b""), "data"),
        (lambda r: r.injected(0, "0x26", "anchor1", 0, b"x"), "sender"),
        (lambda r: r.dut_p2p(0, "0x26", True, b"x"), "tx_ticks"),
        (lambda r: r.event(0, "bench", "x", level="LOUD"), "level"),
        (lambda r: r.log_sample(0, "fc", 1, {"controlRate": 1.0}), "values key"),
        (lambda r: r.log_sample(0, "fc", 1 << 32, {"fc.controlRate": 1.0}), "dut_time_ms"),
        (lambda r: r.log_sample(0, "fc", 1, {"fc.controlRate": "1"}), "values[fc.controlRate]"),
        (
            lambda r: r.setpoint(0, seq=1, dut_time_us=0, mode=3, x=0, y=0, z=0, vx=0, vy=0, vz=0),
            "mode",
        ),
        (
            lambda r: r.health(0, windows=1, acks_late=0, acks_lost=0, send_jitter_us_max=1.0, fell_behind=1),
            "fell_behind",
        ),
        (
            lambda r: r.budget(0, **{**BUDGET, "verdict": "MAYBE"}),
            "verdict",
        ),
        (lambda r: r.metadata("provenance", {"a": "b"}), "metadata name"),
        (lambda r: r.formation({"0x26": (1.0, 2.0, 3.0, 4.0)}), "targets[0x26]"),
    ],
)
def test_bad_input_names_the_field(tmp_path: Path, call: Callable[[Recorder], object], field: str) -> None:
    with Recorder(tmp_path / "bad.mcap", PROVENANCE, virtual_clock()) as rec:
        with pytest.raises(RecordInputError) as caught:
            call(rec)
        assert caught.value.field == field
    assert Recording.open(tmp_path / "bad.mcap").message_count == 0


@pytest.mark.parametrize(
    "missing", ["scenario", "seed", "dut", "dut_uri", "dut_agent", "firmware", "bench_version"]
)
def test_provenance_is_required(tmp_path: Path, missing: str) -> None:
    provenance = {k: v for k, v in PROVENANCE.items() if k != missing}
    with pytest.raises(RecordInputError, match=f"provenance.{missing}"):
        Recorder(tmp_path / "p.mcap", provenance, virtual_clock())
    assert list(tmp_path.iterdir()) == []


def test_path_and_clock_are_checked(tmp_path: Path) -> None:
    with pytest.raises(RecordInputError) as caught:
        Recorder(tmp_path / "run.bag", PROVENANCE, virtual_clock())
    assert caught.value.field == "path"
    with pytest.raises(RecordInputError) as caught:
        RunClock(WALL0_NS, "dut")
    assert caught.value.field == "clock.domain"
    with pytest.raises(RecordInputError, match="created"):
        Recorder(tmp_path / "c.mcap", {**PROVENANCE, "created": "2026-01-01T00:00:00+02:00"}, virtual_clock())


def test_existing_recording_is_not_overwritten(tmp_path: Path, every_topic: Path) -> None:
    target = tmp_path / "every.mcap"
    target.write_bytes(every_topic.read_bytes())
    with pytest.raises(FileExistsError, match="a finished recording of that name exists"):
        Recorder(target, PROVENANCE, virtual_clock())
    with Recorder(target, PROVENANCE, virtual_clock(), overwrite=True) as rec:
        rec.event(0, "bench", "second run")
    assert [e.message for e in Recording.open(target).events()] == ["second run"]


def test_formation_metadata_is_json(every_topic: Path) -> None:
    formation = Recording.open(every_topic).metadata("formation")
    assert json.loads(formation["0x26"]) == [1.0, 2.0, 1.5]


def test_dut_clock_map_keeps_the_lowest_latency_and_notices_a_reboot() -> None:
    clock = DutClockMap()
    assert clock.map(10_000_000, 4_000_000_000) == 10_000_000  # first sample: offset = its latency
    assert clock.map(30_000_000, 4_025_000_000) == 30_000_000  # lower latency: the new offset
    assert clock.offset_ns == 30_000_000 - 4_025_000_000
    assert clock.map(40_000_000, 4_034_000_000) == 39_000_000  # higher latency: offset kept
    assert clock.map(2_000_000_000, 3_000_000) == 2_000_000_000  # DUT clock went back 4 s: rebooted
    assert (clock.restarts, clock.samples, clock.offset_ns) == (1, 4, 2_000_000_000 - 3_000_000)


def test_messages_of_one_kind_carry_nothing_over_from_the_previous_one(tmp_path: Path) -> None:
    """Every field of each message is its own: an injected frame has no tx stamp, a DUT frame no rx
    stamp, a pose at the origin keeps none of the previous one (poses go through one reused message)."""
    path = tmp_path / "reuse.mcap"
    frame = bytes(range(30))
    with Recorder(path, PROVENANCE, virtual_clock(), idle_flush=False) as rec:
        rec.injected(1_000, "0x26", "A3", 5, frame)
        rec.dut_p2p(2_000, "0x26", 7, frame[:20])
        rec.injected(3_000, "0x26", "0x2A", 9, frame[:25])
        rec.truth(4_000, "0x26", (1.0, -2.0, 0.5))
        rec.truth(5_000, "0x2A", (0.0, 0.0, 0.0))
        rec.setpoint(6_000, seq=1, dut_time_us=10, mode=2, x=0.0, y=0.0, z=1.0, vx=0.5, vy=-0.5, vz=0.0)
        rec.setpoint(7_000, seq=2, dut_time_us=20, mode=1, x=1.0, y=2.0, z=1.5, vx=0.0, vy=0.0, vz=0.0)
    recording = Recording.open(path)
    injected = [(f.t_ns, f.sender, f.rx_ticks, f.tx_ticks, f.data) for f in recording.injected()]
    assert injected == [(1_000, "A3", 5, 0, frame), (3_000, "0x2A", 9, 0, frame[:25])]
    p2p = [(f.t_ns, f.receiver, f.rx_ticks, f.tx_ticks, f.data) for f in recording.dut_p2p()]
    assert p2p == [(2_000, "*", 0, 7, frame[:20])]
    _, xyz = recording.truth("0x2A")
    assert xyz.tolist() == [[0.0, 0.0, 0.0]]
    setpoints = recording.setpoints()
    assert setpoints["seq"].tolist() == [1, 2] and setpoints["mode"].tolist() == [2, 1]
    assert setpoints["vx"].tolist() == [0.5, 0.0] and setpoints["x"].tolist() == [0.0, 1.0]
