# SPDX-License-Identifier: GPL-3.0-or-later
"""SITL injection rate, run by ``make bench``: prints figures, asserts nothing about time.

The frames are the DUT's receptions in lps_static (8 TDoA3 anchors, 3 neighbours broadcasting
P2P at 100 Hz, default channel), generated before timing starts and grouped in 10 ms lockstep
windows. The same windows are injected into cf-sitl (started by :class:`hil.dut.sitl.SitlDut`)
twice, each time into a fresh process, in lockstep (HELLO, then each window's UWB_RX link frames
followed by ADVANCE and its ACK):

- raw UDP: a plain socket sends each link-frame packet as one CRTP app-channel datagram;
- cflib: :class:`hil.link.cflib_transport.AppLink` over cflib's ``udp://`` driver, the bench's own
  injection path (it sends each datagram on the driver's socket itself, and receives the DUT's
  packets through cflib's receive and incoming-packet threads).

Reported per path, from one run: frames the DUT acknowledged (the last ACK's cumulative count,
checked against what was sent, with its CRC) per second of wall-clock time (host, encoding and
round trips included), and that rate against the thesis cage's traffic: ~1,000 frames/s as the
bench's round figure (the thesis, section 3.6.2, measured ~550-600 UWB packets/s received per
drone with 4 drones).
"""

from __future__ import annotations

import argparse
import socket
import sys
import tempfile
import time
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol, TypeVar
from urllib.parse import urlparse

from cflib.crazyflie.platformservice import APP_CHANNEL
from cflib.crtp.crtpstack import CRTPPort

from emulator.scenario import load_scenario
from emulator.world import World
from hil.dut.registry import SITL
from hil.dut.sitl import SitlDut
from hil.link import frames as lf

WINDOW_US = 10_000
CAGE_FRAMES_PER_S = 1_000
SEED = 1
TIMEOUT_S = 10.0
APP_HEADER = (CRTPPort.PLATFORM << 4) | (3 << 2) | APP_CHANNEL
"""The CRTP header cflib puts on app-channel packets (link bits 3-2 set, as cflib does)."""

E = TypeVar("E", lf.HelloAck, lf.Ack)


class Injector(Protocol):
    def hello(self, caps: int = 0, lockstep: bool = False, timeout: float = 10.0) -> lf.HelloAck: ...
    def send(self, msg: lf.Down) -> None: ...
    def advance(self, t_us: int, timeout: float = 10.0) -> lf.Ack: ...


class RawLink:
    """Link frames over a plain UDP socket: one CRTP app-channel packet per datagram."""

    def __init__(self, port: int) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.connect(("127.0.0.1", port))
        self._sender = lf.Sender()
        self._reassembler = lf.Reassembler(lf.UP)

    def close(self) -> None:
        self._sock.close()

    def send(self, msg: lf.Down) -> None:
        header = bytes([APP_HEADER])
        for packet in self._sender.packets(msg):
            self._sock.send(header + packet)

    def hello(self, caps: int = 0, lockstep: bool = False, timeout: float = TIMEOUT_S) -> lf.HelloAck:
        self.send(lf.Hello(caps=caps, lockstep=lockstep))
        return self._wait_for(lf.HelloAck, timeout)

    def advance(self, t_us: int, timeout: float = TIMEOUT_S) -> lf.Ack:
        self.send(lf.Advance(t_us))
        return self._wait_for(lf.Ack, timeout)

    def _wait_for(self, kind: type[E], timeout: float) -> E:
        self._sock.settimeout(timeout)
        while True:
            try:
                datagram = self._sock.recv(64)
            except TimeoutError:
                raise TimeoutError(f"raw UDP: no {kind.__name__} from cf-sitl within {timeout:g} s") from None
            if not datagram or datagram[0] >> 4 != CRTPPort.PLATFORM or datagram[0] & 0x03 != APP_CHANNEL:
                continue  # not a link frame
            for event in self._reassembler.feed(datagram[1:]):
                if isinstance(event, kind):
                    return event


Window = list[lf.UwbRx]


def world_windows(seconds: float) -> list[Window]:
    """The DUT's receptions in lockstep windows (RX time relative to each window's start)."""
    world = World(load_scenario("lps_static"), seed=SEED)
    windows = []
    for k in range(1, round(seconds * 1e6 / WINDOW_US) + 1):
        base_us = (k - 1) * WINDOW_US
        windows.append([lf.UwbRx(r.frame, r.rx_ticks, round(r.t_s * 1e6) - base_us)
                        for r in world.advance(k * WINDOW_US * 1e-6)])
    return windows


def inject(link: Injector, windows: Sequence[Window]) -> tuple[float, lf.Ack]:
    """Lockstep injection of every window; (wall seconds, last ACK)."""
    t0 = link.hello(lockstep=True).now_us
    ack = None
    start = time.perf_counter()
    for k, window in enumerate(windows):
        for msg in window:
            link.send(msg)
        ack = link.advance(t0 + (k + 1) * WINDOW_US)
    wall = time.perf_counter() - start
    if ack is None:
        raise ValueError("windows: nothing to inject")
    return wall, ack


def through_raw_udp(dut: SitlDut, windows: Sequence[Window]) -> tuple[float, lf.Ack]:
    dut.start()
    port = urlparse(dut.uri).port
    if port is None:
        raise ValueError(f"cf-sitl uri {dut.uri!r} has no port")
    link = RawLink(port)
    try:
        return inject(link, windows)
    finally:
        link.close()


def through_cflib(dut: SitlDut, windows: Sequence[Window]) -> tuple[float, lf.Ack]:
    dut.start()
    dut.connect()
    return inject(dut.link, windows)


def report(path: str, windows: Sequence[Window], wall: float, ack: lf.Ack) -> float:
    frames = [msg.frame for window in windows for msg in window]
    crc = "matches" if ack.frames_crc == zlib.crc32(b"".join(frames)) else "DIFFERS"
    rate = ack.frames / wall
    print(f"  {path}: {ack.frames:,} of {len(frames):,} frames acked (CRC {crc}, {ack.errors} link errors) "
          f"in {wall:.2f} s wall (host): {rate:,.0f} frames/s, {rate / CAGE_FRAMES_PER_S:.1f}x the cage's "
          f"~{CAGE_FRAMES_PER_S:,} frames/s")
    return rate


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0,
                        help="virtual seconds of lps_static (default 20)")
    args = parser.parse_args()
    windows = world_windows(args.seconds)
    frames = sum(len(w) for w in windows)
    print(f"cf-sitl injection: lps_static {args.seconds:g} s (8 anchors, 3 neighbours, default channel), "
          f"{frames:,} frames for the DUT in {len(windows):,} lockstep windows of {WINDOW_US // 1000} ms")
    radio_id = load_scenario("lps_static").dut.radio_id
    rates = {}
    with tempfile.TemporaryDirectory() as cache:
        for path, run in (("raw UDP", through_raw_udp), ("cflib app channel", through_cflib)):
            dut = SitlDut(SITL, radio_id, SEED, Path(cache))
            try:
                rates[path] = report(path, windows, *run(dut, windows))
            finally:
                dut.close()
    print(f"  cflib / raw UDP: {rates['cflib app channel'] / rates['raw UDP']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
