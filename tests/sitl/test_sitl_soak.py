# SPDX-License-Identifier: GPL-3.0-or-later
"""Soak: real-time cf-sitl with a logging cflib client while other local sockets send hostile
traffic (random datagrams, log RESETs, lockstep HELLOs, connect requests, scan probes) at a
bounded rate. The client's sample rate must not change and cf-sitl's memory must stay flat.

``SOAK_SECONDS`` sets the length: 20 s by default (the version ``make test`` runs), 3600 for
``make soak`` (hil/soak.mk). The first part (5 % of the length, 3 to 60 s) has no hostile traffic
and is the baseline.

What is asserted, counted rather than timed:
- the client's 10 ms log block delivers its samples: over the hostile part, the samples counted
  are at least (1 - RATE_TOLERANCE) of the periods their DUT-time span (log timestamps) holds,
  and the rate so counted is within RATE_TOLERANCE of the baseline's and of 100 Hz;
- every hostile datagram that is a CRTP packet (1 to 31 bytes, not a null packet) is counted in
  ``sitl.foreignDropped``: cf-sitl saw them all and handled none;
- VmRSS (/proc/<pid>/status) grows by at most RSS_GROWTH_KB between the start and the end of
  the hostile part (cf-sitl allocates statically; a leak of a few bytes per datagram would show).
"""

from __future__ import annotations

import itertools
import os
import random
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cflib.crazyflie.log import LogConfig

from hil.link import frames as lf
from hil.link.cflib_transport import APP_HEADER_BYTE

from .conftest import TIMEOUT_S, connected, running_sitl

SOAK_SECONDS = float(os.environ.get("SOAK_SECONDS", "20"))
HOSTILE_RATE_HZ = 200.0
"""Hostile datagrams per second, all sockets together."""
HOSTILE_SOCKETS = 4
PERIOD_MS = 10
RATE_TOLERANCE = 0.01
RSS_GROWTH_KB = 128
SEED = 13


LOG_RESET = bytes((0x51, 0x05))
CONNECT = bytes((0xF1, 0x00))  # link source request: what cflib's connect sends first
NULL_PROBE = b"\xff"
HELLOS = [APP_HEADER_BYTE + lf.encode(lf.Hello(lockstep=lockstep), seq)[0]
          for lockstep in (True, False) for seq in (0, 1, 255)]


def vm_rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmRSS in /proc/{pid}/status")


def hostile_datagram(rng: random.Random) -> bytes:
    kind = rng.random()
    if kind < 0.4:
        return rng.randbytes(rng.randint(0, 40))
    if kind < 0.6:
        return LOG_RESET
    if kind < 0.8:
        return rng.choice(HELLOS)
    if kind < 0.9:
        return CONNECT
    return NULL_PROBE


def is_counted(datagram: bytes) -> bool:
    """A CRTP packet that is not a null packet: cf-sitl counts it as foreign."""
    return 1 <= len(datagram) <= 31 and (datagram[0] & 0xF3) != 0xF3


@dataclass
class Phase:
    """Samples counted in one part of the run and the DUT time they span (each sample after the
    first adds its step from the previous one, in ms, 24-bit timestamps unwrapped)."""

    samples: int = 0
    span_ms: int = 0

    @property
    def rate_hz(self) -> float:
        return 1000.0 * self.samples / self.span_ms

    @property
    def missing(self) -> int:
        return self.span_ms // PERIOD_MS - self.samples


class SampleCounter:
    """A cflib log block whose samples are counted, not kept (an hour of them would be 360 000)."""

    def __init__(self, cf: Any) -> None:
        self.phases = [Phase()]
        self.foreign_dropped = 0
        self._last_ts: int | None = None
        self._lock = threading.Lock()
        config = LogConfig(name="soak", period_in_ms=PERIOD_MS)
        for name in ("sitl.foreignDropped", "stateEstimate.x"):
            config.add_variable(name)
        config.data_received_cb.add_callback(self._on_data)
        cf.log.add_config(config)
        self.config = config

    def _on_data(self, timestamp: int, data: dict[str, Any], _conf: LogConfig) -> None:
        with self._lock:
            if self._last_ts is not None:
                phase = self.phases[-1]
                phase.samples += 1
                phase.span_ms += (timestamp - self._last_ts) & 0xFFFFFF
            self._last_ts = timestamp
            self.foreign_dropped = int(data["sitl.foreignDropped"])

    def next_phase(self) -> None:
        with self._lock:
            self.phases.append(Phase())

    def wait(self, ready: Callable[[SampleCounter], bool], what: str, wait_s: float) -> None:
        deadline = time.monotonic() + wait_s
        while True:
            with self._lock:
                if ready(self):
                    return
            assert time.monotonic() < deadline, f"{what} within {wait_s:g} s"
            time.sleep(PERIOD_MS / 1000)  # samples come at the block's period; the deadline bounds it


def send_hostile(port: int, seconds: float) -> int:
    """Hostile traffic for `seconds` at HOSTILE_RATE_HZ; the number of datagrams cf-sitl counts."""
    rng = random.Random(SEED)
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(HOSTILE_SOCKETS)]
    counted = 0
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
        start = time.monotonic()
        for k in itertools.count():
            due = start + k / HOSTILE_RATE_HZ
            if due - start >= seconds:
                break
            time.sleep(max(0.0, due - time.monotonic()))  # the rate bound, not a synchronisation
            datagram = hostile_datagram(rng)
            rng.choice(socks).sendto(datagram, ("127.0.0.1", port))
            counted += is_counted(datagram)
            for s in socks:  # drop what cf-sitl answered (refusals, probe answers)
                try:
                    while s.recv(64):
                        pass
                except BlockingIOError:
                    pass
    finally:
        for s in socks:
            s.close()
    return counted


def test_soak_hostile_traffic_leaves_the_client_alone(sitl_binary: Path, tmp_path: Path) -> None:
    baseline_s = min(max(3.0, 0.05 * SOAK_SECONDS), 60.0)
    with running_sitl(sitl_binary) as sitl, connected(sitl.uri, tmp_path / "cache") as scf:
        log = SampleCounter(scf.cf)
        log.config.start()
        log.wait(lambda c: c.phases[0].samples >= 1, "the first samples", TIMEOUT_S)
        log.next_phase()
        baseline_n = int(baseline_s * 1000 / PERIOD_MS)
        log.wait(lambda c: c.phases[1].samples >= baseline_n, "the baseline's samples",
                 2 * baseline_s + TIMEOUT_S)
        log.next_phase()
        rss_start = vm_rss_kb(sitl.process.pid)
        counted = send_hostile(sitl.port, SOAK_SECONDS - baseline_s)
        # cf-sitl has handled the last hostile datagram once the owner sees them all counted
        log.wait(lambda c: c.foreign_dropped >= counted, f"{counted} foreign datagrams counted", TIMEOUT_S)
        rss_end = vm_rss_kb(sitl.process.pid)
        log.config.stop()
        _, baseline, hostile = log.phases
        foreign_dropped = log.foreign_dropped
    assert foreign_dropped == counted
    assert hostile.missing <= RATE_TOLERANCE * hostile.span_ms / PERIOD_MS, \
        f"{hostile.missing} of {hostile.span_ms // PERIOD_MS} samples lost under hostile traffic"
    assert abs(hostile.rate_hz - baseline.rate_hz) <= RATE_TOLERANCE * baseline.rate_hz, (baseline, hostile)
    assert abs(baseline.rate_hz - 1000 / PERIOD_MS) <= RATE_TOLERANCE * 1000 / PERIOD_MS, baseline
    assert rss_end - rss_start <= RSS_GROWTH_KB, f"VmRSS {rss_start} kB -> {rss_end} kB"
