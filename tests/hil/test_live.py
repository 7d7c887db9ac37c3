# SPDX-License-Identifier: GPL-3.0-or-later
"""The live view (``hil run --live``, hil/live): a short SITL run watched by a WebSocket client
speaking Foxglove's protocol gets the recording's topics, schemas, times and bytes; the server
listens on loopback only by default; the bench never waits for it (drop and count)."""

from __future__ import annotations

import asyncio
import base64
import contextlib
import ipaddress
import itertools
import json
import struct
import threading
from collections import defaultdict
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
import websockets
from foxglove.websocket import ChannelView, Client, ServerListener
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from mcap.reader import make_reader
from websockets.typing import Subprotocol

from emulator.scenario import load_scenario
from hil import cli
from hil.dut.base import Dut
from hil.dut.world_only import run_world_only
from hil.live import DEFAULT_HOST, DEFAULT_PORT, LivePublisher, is_loopback
from hil.live.publisher import MIN_GAP_NS
from hil.recording import Recording
from hil.recording import schema as s
from hil.recording import writer_process as wp
from hil.runner import RunOptions, RunResult, run_scenario

SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")
"""What foxglove-sdk 0.30 accepts (the Foxglove WebSocket protocol, formerly foxglove.websocket.v1)."""
WAIT_S = 60.0
"""Bound of every wait for the server or the run."""
SCENARIO, DUT = "afc_converge", "0x33"
HOLD_S = 0.2
"""The run waits at this virtual time until the server has the viewer's subscriptions (the truth and
state channels exist by then)."""
TRUTH, STATE = s.TRUTH_PREFIX + DUT, s.LOG_PREFIX + "state"


class Viewer:
    """A Foxglove WebSocket client: channels as advertised, binary message data by topic."""

    def __init__(self, ws: websockets.ClientConnection) -> None:
        self.ws = ws
        self.server_info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}
        self.subscriptions: dict[int, str] = {}
        self.messages: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
        self.changed = asyncio.Condition()

    async def read(self) -> None:
        async for frame in self.ws:
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    self.server_info = op
                elif op["op"] == "advertise":
                    self.channels.update({channel["topic"]: channel for channel in op["channels"]})
            elif frame[0] == 1:  # message data: subscription id, timestamp, payload
                subscription, stamp = struct.unpack_from("<IQ", frame, 1)
                self.messages[self.subscriptions[subscription]].append((stamp, frame[13:]))
            async with self.changed:
                self.changed.notify_all()

    async def until(self, predicate: Callable[[], bool]) -> None:
        async with self.changed:
            await asyncio.wait_for(self.changed.wait_for(predicate), WAIT_S)

    async def subscribe(self, *topics: str) -> None:
        await self.until(lambda: all(topic in self.channels for topic in topics))
        subscriptions = []
        for topic in topics:
            self.subscriptions[len(self.subscriptions) + 1] = topic
            subscriptions.append({"id": len(self.subscriptions), "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))


class Subscriptions(ServerListener):
    """The topics the server has subscriptions to (foxglove-sdk tells its listener)."""

    def __init__(self) -> None:
        self.topics: set[str] = set()
        self.changed = threading.Condition()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self.changed:
            self.topics.add(channel.topic)
            self.changed.notify_all()

    def wait(self, *topics: str) -> None:
        with self.changed:
            assert self.changed.wait_for(lambda: self.topics.issuperset(topics), WAIT_S), topics


async def _watch(live: LivePublisher, subscriptions: Subscriptions, out: Path) -> tuple[Viewer, RunResult]:
    def hold(t_s: float, dut: Dut) -> None:
        if t_s >= HOLD_S:
            subscriptions.wait(TRUTH, STATE, s.ESTIMATE)

    options = RunOptions(record_dir=out, report=False, duration_s=2.0, on_window=hold, live=live.tap)
    async with websockets.connect(live.url, subprotocols=[SUBPROTOCOL], open_timeout=WAIT_S) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        viewer = Viewer(ws)
        reader = asyncio.create_task(viewer.read())
        await viewer.subscribe(s.EVENTS, s.BUDGETS)  # advertised before any run
        await asyncio.to_thread(subscriptions.wait, s.EVENTS, s.BUDGETS)
        with ThreadPoolExecutor(1) as pool:
            run = asyncio.wrap_future(pool.submit(run_scenario, SCENARIO, None, options))
            await viewer.subscribe(TRUTH, STATE, s.ESTIMATE)
            result = await asyncio.wait_for(run, WAIT_S)
        await viewer.until(lambda: len(viewer.messages[s.BUDGETS]) >= len(result.results))
        reader.cancel()
    return viewer, result


def _recorded(path: Path) -> dict[str, list[tuple[int, int, bytes]]]:
    """The recording's messages by topic, in order: (log_time, publish_time, data)."""
    with path.open("rb") as f:
        found: dict[str, list[tuple[int, int, bytes]]] = defaultdict(list)
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            found[channel.topic].append((message.log_time, message.publish_time, message.data))
        return found


@pytest.mark.sitl
def test_a_live_run_streams_the_recordings_topics_schemas_times_and_bytes(tmp_path: Path) -> None:
    subscriptions = Subscriptions()
    with LivePublisher(port=0, listener=subscriptions) as live:
        viewer, result = asyncio.run(_watch(live, subscriptions, tmp_path))
    assert result.failure is None
    recorded = _recorded(result.path)
    truth_at = {log_time: data for log_time, _, data in recorded[TRUTH]}
    state_at = {log_time: (publish_time, data) for log_time, publish_time, data in recorded[STATE]}
    assert viewer.server_info["name"] == "hil" and "time" in viewer.server_info["capabilities"]
    for topic, schema_name in ((TRUTH, s.POSE), (s.EVENTS, s.LOG), (STATE, s.LOG_SAMPLE),
                               (s.BUDGETS, s.BUDGET_MSG), (s.ESTIMATE, s.POSE)):
        channel = viewer.channels[topic]
        assert (channel["encoding"], channel["schemaName"], channel["schemaEncoding"]) == \
            ("protobuf", schema_name, "protobuf")
        assert base64.b64decode(channel["schema"]) == s.schema_data(schema_name)  # the recording's schema

    scenario = load_scenario(SCENARIO)
    (x0, y0, _), altitude = scenario.dut.start, scenario.formation.altitude
    assert scenario.dut.name == DUT
    truth = viewer.messages[TRUTH]
    assert len(truth) > 20  # at most 50 Hz over the 1.8 s after the subscription
    assert all(b - a >= MIN_GAP_NS for (a, _), (b, _) in itertools.pairwise(truth))
    for stamp, data in truth:
        assert truth_at[stamp] == data  # the recording's message, at its log_time
        pose = PoseInFrame.FromString(data)
        assert pose.frame_id == "world" and pose.timestamp.ToNanoseconds() == stamp
        x, y, z = pose.pose.position.x, pose.pose.position.y, pose.pose.position.z
        # taking off: the flying plant's position step from the floor overshoots (Bitcraze's z loop
        # winds up its integrators on the climb: about 0.2 m on 1.5 m)
        assert abs(x - x0) < 0.3 and abs(y - y0) < 0.3 and 0.0 <= z <= 1.25 * altitude, (x, y, z)

    events = [Log.FromString(data) for _, data in viewer.messages[s.EVENTS]]
    assert any(e.name == "bench" and e.message.startswith("DUT sitl ") for e in events), events
    assert viewer.messages[s.EVENTS] == [(log_time, data) for log_time, _, data in recorded[s.EVENTS]]

    estimates = viewer.messages[s.ESTIMATE]
    assert estimates
    for stamp, data in estimates:  # made from the /dut/log/state sample of the same log_time
        publish_time, sample = state_at[stamp]
        values = s.LogSample.FromString(sample).values
        pose = PoseInFrame.FromString(data)
        assert pose.timestamp.ToNanoseconds() == publish_time
        position = (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z)
        assert position == tuple(values[f"stateEstimate.{axis}"] for axis in "xyz")

    budgets = [s.BudgetResult.FromString(data) for _, data in viewer.messages[s.BUDGETS]]
    assert [(b.name, b.verdict) for b in budgets] == [(r.budget.name, r.verdict.value)
                                                       for r in result.results]
    assert viewer.messages[s.BUDGETS] == [(log_time, data) for log_time, _, data in recorded[s.BUDGETS]]


def _listening(port: int) -> set[str]:
    """The local addresses of the TCP sockets listening on ``port`` (/proc/net/tcp and tcp6)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with contextlib.suppress(FileNotFoundError), open(table, encoding="ascii") as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                address, local_port = local.split(":")
                if state == "0A" and int(local_port, 16) == port:  # 0A: LISTEN
                    raw = bytes.fromhex(address)  # 32-bit words in host (little-endian) order
                    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
                    found.add(str(ipaddress.ip_address(words)))
    return found


@contextlib.contextmanager
def _server(**kwargs: Any) -> Iterator[LivePublisher]:
    with LivePublisher(port=0, **kwargs) as live:
        yield live


def test_the_live_view_listens_on_loopback_only_by_default() -> None:
    args = cli.build_parser().parse_args(["run", SCENARIO, "--live"])
    assert (args.live_host, args.live_port) == (DEFAULT_HOST, DEFAULT_PORT) == ("127.0.0.1", 8765)
    with _server() as live:
        assert _listening(live.port) == {"127.0.0.1"}
        assert live.url == f"ws://127.0.0.1:{live.port}"


def test_another_live_host_is_warned_about_and_a_failed_bind_names_host_and_port(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["run", SCENARIO, "--live", "--live-host", "192.0.2.1", "--live-port", "1",
                     "--record-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err  # 192.0.2.1 (TEST-NET-1) is no address of this machine: nothing listens
    assert "warning: --live-host 192.0.2.1: the live view is open to every machine" in err
    assert "hil run: live view: cannot listen on 192.0.2.1:1: " in err


def test_only_loopback_hosts_count_as_this_machine() -> None:
    assert all(map(is_loopback, ("localhost", "127.0.0.1", "127.1.2.3", "::1")))
    assert not any(map(is_loopback, ("0.0.0.0", "::", "192.168.1.20", "bench.example.org")))


def _truth_records(n: int, start_ns: int = 0) -> list[tuple[Any, ...]]:
    """``n`` truth records of one agent, 10 ms apart, as the recorder hands them over."""
    return [(wp.MESSAGE, TRUTH, s.POSE, start_ns + k * 10_000_000, start_ns + k * 10_000_000,
             (start_ns + k * 10_000_000, 0.0, 0.0, 0.0)) for k in range(n)]


def test_the_tap_never_waits_it_drops_and_counts_when_the_live_view_is_behind() -> None:
    with _server(max_pending=10) as live:
        live.tap([(wp.START, []), *_truth_records(10)])  # 11 records waiting > 10: the messages dropped
        assert live.stats.dropped == 10
    stats = live.stats
    assert (stats.dropped, stats.published, stats.thinned, stats.unwatched) == (10, 0, 0, 0)


def test_fast_topics_are_thinned_to_50_hz_of_bench_time_and_each_run_starts_afresh() -> None:
    with _server() as live:
        live.tap([(wp.START, []), *_truth_records(100, start_ns=5_000_000_000)])
        live.tap([(wp.START, []), *_truth_records(100)])  # a second run, its clock again at 0
    stats = live.stats
    assert stats.unwatched == 2 * 50  # every other one kept (nobody subscribed: not serialized)
    assert stats.thinned == 2 * 50 and stats.dropped == stats.published == 0


def test_a_world_only_run_feeds_the_live_view_the_records_it_writes(tmp_path: Path) -> None:
    """``hil run --dut none --live``: the world alone is recorded, and the same records reach the tap."""
    batches: list[tuple[Any, ...]] = []
    scenario = load_scenario("rates_p2p_vs_hybrid", "n1_hybrid")
    run_world_only("rates_p2p_vs_hybrid", scenario, None, tmp_path / "rates_p2p_vs_hybrid_n1_hybrid.mcap",
                   lambda t, total: None, batches.extend)
    topics = [record[1] for record in batches if record[0] == wp.MESSAGE]
    truth_topic = f"{s.TRUTH_PREFIX}0x33"
    recording = Recording.open(tmp_path / "rates_p2p_vs_hybrid_n1_hybrid.mcap")
    assert topics.count(truth_topic) == len(recording.truth("0x33")[0]) > 0
    assert topics.count(s.INJECTED) == len(list(recording.injected())) > 0
