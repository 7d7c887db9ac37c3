# SPDX-License-Identifier: GPL-3.0-or-later
"""The live view: a Foxglove WebSocket server that mirrors a run's recording as it is written.

The recorder hands ``LivePublisher.tap`` every batch of records it hands its writer process
(``Recorder(..., tap=...)``, on the recorder's feeder thread, every 50 ms): the values the
recorder checked, with the log_time and publish_time it computed. Nothing is computed twice and
the live view cannot differ from the file. ``tap`` only queues the batch; the publisher's own
thread serializes the messages with the writer process's ``Serializer`` and logs them on
channels with the recording's topic names, schema names and schemas (protobuf, the same
serialized ``FileDescriptorSet`` as the MCAP schema, ``schema_data``). Each message's WebSocket
timestamp is its MCAP log_time (CONTRACT.md, Time), and the server's time (the ``time``
capability) follows the newest log_time, so Foxglove's clock is the run's.

What a viewer gets besides the file, and what it does not get:

- Topics the recording fills faster than a viewer can use (``/truth/*`` 100 Hz per agent,
  ``/uwb/injected`` about 500 Hz, ``/dut/setpoint`` about 230 Hz, ``/dut/log/state`` 100 Hz,
  ``/dut/p2p_tx`` 100 Hz) are thinned to at most ``MAX_RATE_HZ`` per topic in bench time: a
  message is left out when less than ``MIN_GAP_NS`` of bench time passed since the last one kept
  on its topic. ``/events``, ``/bench/health`` and ``/budgets`` are never thinned. The recording
  keeps everything.
- ``/dut/estimate`` (the contract's optional ``foxglove.PoseInFrame``, timestamp = publish_time)
  is made from each kept ``/dut/log/*`` sample holding ``stateEstimate.x/y/z``, so Foxglove's 3D
  panel shows the DUT's estimate beside its truth. The recording does not have this topic.
- A message nobody subscribed to is not serialized (``LiveStats.unwatched``).
- When the publisher's thread falls behind by ``MAX_PENDING`` records, the messages of the next
  batches are dropped and counted (``LiveStats.dropped``) until it catches up: the bench never
  waits for the live view. A slow viewer is foxglove-sdk's business: it keeps up to 1024
  messages per client and drops the oldest (the SDK does not count them for us).
- Each run's first record (``START``) starts a new session for the viewers (Foxglove clears its
  buffers: a lockstep run's clock starts again at its own start); a run that ended on an
  exception gets the recording's ERROR ``run ended by …`` event.

The server listens on 127.0.0.1 unless told otherwise: it has no authentication and no TLS.
Foxglove-sdk 0.30 speaks the Foxglove WebSocket protocol under the subprotocol name
``foxglove.sdk.v1`` (the same protocol as ``foxglove.websocket.v1``; clients asking only for the
old name are refused).
"""

from __future__ import annotations

import ipaddress
import threading
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, replace
from types import TracebackType
from typing import Any

import foxglove
from foxglove.websocket import Capability, ServerListener

from hil.recording import schema as s
from hil.recording import writer_process as wp

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
"""Foxglove's default WebSocket port."""
MAX_RATE_HZ = 50.0
MIN_GAP_NS = 19_000_000
"""Bench time from a kept message to the next one kept on its topic: at most ``MAX_RATE_HZ``
(19 ms, not 20: samples due every 10 ms land a few ns either side of their slot)."""
UNTHINNED = frozenset((s.EVENTS, s.HEALTH, s.BUDGETS))
MAX_PENDING = 50_000
"""Records queued for the publisher's thread beyond which new messages are dropped (about 20 s
of a 4-drone run's records)."""
LINGER_S = 1.0
"""Host time the server stays up after the last message when a viewer is subscribed: foxglove-sdk
drops what it has not sent yet when the server stops, and the last messages are the budgets."""
ESTIMATE_KEYS = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z")


class LiveViewError(OSError):
    """The live view's server could not start (e.g. its port is taken)."""


@dataclass
class LiveStats:
    """What became of the messages the recorder handed the live view."""

    published: int = 0
    """Logged to a subscribed viewer."""
    thinned: int = 0
    """Left out by the rate limit (``MAX_RATE_HZ``)."""
    unwatched: int = 0
    """Nobody subscribed to the topic: not serialized."""
    dropped: int = 0
    """The publisher's thread had ``MAX_PENDING`` records waiting: dropped."""

    def describe(self) -> str:
        return (f"{self.published} messages published, {self.thinned} thinned to {MAX_RATE_HZ:g} Hz, "
                f"{self.unwatched} not subscribed, {self.dropped} dropped as the live view fell behind")


def is_loopback(host: str) -> bool:
    """True when ``host`` is this machine only (``localhost``, 127.0.0.0/8, ``::1``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may resolve to anything
        return False


class LivePublisher:
    """A Foxglove WebSocket server on ``host``:``port`` (port 0: any free port) fed by ``tap``;
    ``listener`` (foxglove-sdk's) hears of the viewers' subscriptions.

    Give ``tap`` to the recorders of the runs (``RunOptions(live=publisher.tap)``); ``close`` when
    the runs are over (it publishes what is queued, then stops the server). Use it as a context
    manager.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *, name: str = "hil",
                 max_pending: int = MAX_PENDING, listener: ServerListener | None = None) -> None:
        self.host = host
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port, context=self._context,
                                                 capabilities=[Capability.Time], server_listener=listener)
        except RuntimeError as error:  # foxglove-sdk's FoxgloveError
            raise LiveViewError(f"live view: cannot listen on {host}:{port}: {error}") from error
        self._channels: dict[str, foxglove.Channel] = {}
        for topic, schema_name in s.REQUIRED_TOPICS.items():  # advertised before any run, like the file's
            self._channel(topic, schema_name)
        self._serialize = wp.Serializer()
        self._stats = LiveStats()
        self._max_pending = max_pending
        self._inbox: deque[Sequence[tuple[Any, ...]]] = deque()
        self._pending = 0
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._closing = False
        self._runs = 0
        self._last_kept: dict[str, int] = {}
        self._last_log_time = 0
        self._thread = threading.Thread(target=self._drain, name="live view", daemon=True)
        self._thread.start()

    # -- the bench's side ----------------------------------------------------------------------

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self._server.port

    @property
    def url(self) -> str:
        """``ws://host:port``, what Foxglove's "Open connection" takes."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    @property
    def stats(self) -> LiveStats:
        with self._lock:
            return replace(self._stats)

    def tap(self, records: Sequence[tuple[Any, ...]]) -> None:
        """Queue one batch of recorder records (``Recorder(..., tap=...)`` calls it on its feeder
        thread). Returns at once: with ``max_pending`` records waiting, the batch's messages are
        dropped and counted (its other records, such as a run's start, are kept)."""
        with self._lock:
            if self._pending + len(records) > self._max_pending:
                kept = [record for record in records if record[0] != wp.MESSAGE]
                self._stats.dropped += len(records) - len(kept)
                records = kept
            self._pending += len(records)
            self._inbox.append(records)
        self._wake.set()

    def close(self) -> None:
        """Publish what is queued, linger ``LINGER_S`` if a viewer is subscribed, stop the server.
        Idempotent. Records tapped after ``close`` are not published."""
        if self._closing:
            return
        self._closing = True
        self._wake.set()
        self._thread.join()
        if any(channel.has_sinks() for channel in self._channels.values()):
            time.sleep(LINGER_S)
        self._server.stop()

    def __enter__(self) -> LivePublisher:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # -- the publisher's thread ----------------------------------------------------------------

    def _drain(self) -> None:
        stop = False
        while not stop:
            self._wake.wait()
            self._wake.clear()
            stop = self._closing
            while True:
                with self._lock:
                    if not self._inbox:
                        break
                    batch = self._inbox.popleft()
                    self._pending -= len(batch)
                self._publish(batch)
            if self._last_log_time:
                self._server.broadcast_time(self._last_log_time)

    def _publish(self, batch: Sequence[tuple[Any, ...]]) -> None:
        for record in batch:
            tag = record[0]
            if tag == wp.MESSAGE:
                _, topic, schema_name, log_time, publish_time, values = record
                self._message(topic, schema_name, log_time, values)
                if schema_name == s.LOG_SAMPLE and all(key in values["values"] for key in ESTIMATE_KEYS):
                    xyz = tuple(values["values"][key] for key in ESTIMATE_KEYS)
                    self._message(s.ESTIMATE, s.POSE, log_time, (publish_time, *xyz))
            elif tag == wp.START:
                self._start_run()
            elif tag == wp.STOP and record[1] is not None:  # as the writer process ends such a file
                stamp = self._last_log_time
                self._message(s.EVENTS, s.LOG, stamp, (stamp, s.LOG_LEVELS["ERROR"], "bench", record[1]))

    def _start_run(self) -> None:
        if self._runs:
            self._server.clear_session()
        self._runs += 1
        self._last_kept.clear()
        self._last_log_time = 0

    def _message(self, topic: str, schema_name: str, log_time: int, values: Any) -> None:
        self._last_log_time = max(self._last_log_time, log_time)
        stats = self._stats
        if topic not in UNTHINNED:
            last = self._last_kept.get(topic)
            if last is not None and log_time - last < MIN_GAP_NS:
                with self._lock:
                    stats.thinned += 1
                return
            self._last_kept[topic] = log_time
        channel = self._channels.get(topic) or self._channel(topic, schema_name)
        if not channel.has_sinks():
            with self._lock:
                stats.unwatched += 1
            return
        channel.log(self._serialize(schema_name, values), log_time=log_time)
        with self._lock:
            stats.published += 1

    def _channel(self, topic: str, schema_name: str) -> foxglove.Channel:
        schema = foxglove.Schema(name=schema_name, encoding=s.ENCODING, data=s.schema_data(schema_name))
        channel = foxglove.Channel(topic, schema=schema, message_encoding=s.ENCODING, context=self._context)
        self._channels[topic] = channel
        return channel

