# SPDX-License-Identifier: GPL-3.0-or-later
"""The CRTP proxy of ``hil sitl``: the user's client talks to the bench, the bench to cf-sitl.

cf-sitl serves one session, owned by one socket (firmware/sitl/session.h). In ``hil sitl`` that
owner is the bench, for the whole run: its upstream socket carries the bench's link frames (HELLO,
the formation table, UWB_RX from the emulated world; SETPOINT and UWB_TX back, app channel 13:2,
firmware/LINK_FRAMES.md) and, multiplexed on it, the user's CRTP. The user's client (cflib,
cfclient) reaches the proxy's own loopback port as it would reach cf-sitl (docs/crtp_cflib.md §10):

* user -> cf-sitl: every packet passes through unchanged, except the flight ports (3, 6, 7, 8),
  which go to the bench's commander (:mod:`hil.standalone.commander`: the plant is the bench's),
  and the app channel (13:2), which belongs to the bench (dropped, counted ``app_dropped``);
  trajectory-memory writes (4:2) pass through and are mirrored to the commander;
* cf-sitl -> user: every packet but the app channel's, which goes to the bench's link;
* sessions, as cf-sitl's own (session.h): the first non-null packet while none is live makes its
  sender the owner; another sender's packets are dropped and counted (``foreign_dropped``), its
  connect request (15:1) answered with the console line ``hil sitl busy: session owned by
  127.0.0.1:<port>`` and held until the session ends; null packets (cflib's scan probe) are
  answered to anyone. The session ends when its owner has been silent for 1 s: the proxy then
  deletes the owner's log blocks in cf-sitl (log RESET), the commander stops the motors, and the
  held request (if any) is served;
* between sessions the proxy keeps cf-sitl's session (its own) alive with a link sink packet
  (15:2, which the firmware ignores) every KEEPALIVE_S.
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

from hil.link.port import PacketLink
from hil.standalone.commander import FLIGHT_PORTS, Commander

SESSION_TIMEOUT_S = 1.0
"""A user client silent this long has gone (cf-sitl's real-time timeout; cflib pings every 0.1 s)."""
KEEPALIVE_S = 0.2
"""The bench's own packet to cf-sitl at least this often (its session must never expire)."""
PORT_CONSOLE, PORT_MEM, PORT_LOG, PORT_PLATFORM, PORT_LINK = 0, 4, 5, 13, 15
APP_CHANNEL, LINK_SOURCE, LINK_SINK = 2, 1, 2
MAX_DATAGRAM = 32
NULL_REPLY = bytes((PORT_LINK << 4 | 3,))
SINK = bytes((PORT_LINK << 4 | LINK_SINK,))
LOG_RESET = bytes((PORT_LOG << 4 | 1, 0x05))
"""Log control RESET: the firmware's answer to a dropped link (its blocks are deleted)."""
APP_HEADER_BYTE = bytes((PORT_PLATFORM << 4 | 0x0C | APP_CHANNEL,))


@dataclass
class ProxyStats:
    forwarded_up: int = 0
    forwarded_down: int = 0
    flight: int = 0
    app_dropped: int = 0
    foreign_dropped: int = 0
    sessions: int = 0


def _port(header: int) -> int:
    return header >> 4


def _channel(header: int) -> int:
    return header & 0x03


def _is_null(header: int) -> bool:
    return (header & 0xF3) == 0xF3


class ProxyLink(PacketLink):
    """The bench's link frames on the proxy's upstream socket (a :class:`~hil.link.port.FrameLink`)."""

    def __init__(self, upstream: socket.socket) -> None:
        super().__init__(compact=False)
        self._upstream = upstream

    def send_packets(self, packets: Sequence[bytes]) -> None:
        for p in packets:
            self._upstream.send(APP_HEADER_BYTE + p)


class CrtpProxy:
    """Listens on ``127.0.0.1:port`` (0: a free port) for the user, talks to cf-sitl at
    ``127.0.0.1:sitl_port``. Runs in its own thread from :meth:`start` to :meth:`close`."""

    def __init__(self, sitl_port: int, commander: Commander, port: int = 0, host: str = "127.0.0.1") -> None:
        self.commander = commander
        self.stats = ProxyStats()
        self._user = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._upstream = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._user.bind((host, port))
            self._upstream.bind(("127.0.0.1", 0))
            self._upstream.connect(("127.0.0.1", sitl_port))
        except OSError:
            self.close_sockets()
            raise
        self.host, self.port = self._user.getsockname()[:2]
        self.link = ProxyLink(self._upstream)
        self._owner: tuple[str, int] | None = None
        self._owner_rx = 0.0
        self._held: tuple[tuple[str, int], bytes] | None = None
        self._last_up = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="hil sitl proxy", daemon=True)

    @property
    def uri(self) -> str:
        return f"udp://{self.host}:{self.port}"

    @property
    def owner(self) -> tuple[str, int] | None:
        return self._owner

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.close_sockets()

    def close_sockets(self) -> None:
        self._user.close()
        self._upstream.close()

    # -- the thread --------------------------------------------------------------------------------
    def _serve(self) -> None:
        with selectors.DefaultSelector() as sel:
            sel.register(self._user, selectors.EVENT_READ, self._from_user)
            sel.register(self._upstream, selectors.EVENT_READ, self._from_sitl)
            while not self._stop.is_set():
                for key, _ in sel.select(KEEPALIVE_S / 2):
                    with contextlib.suppress(OSError):  # cf-sitl gone (ECONNREFUSED): the run sees it
                        key.data()
                now = time.monotonic()
                self._expire(now)
                if now - self._last_up >= KEEPALIVE_S:
                    self._send_up(SINK, now)

    def _send_up(self, datagram: bytes, now: float) -> None:
        self._last_up = now
        self._upstream.send(datagram)

    def _expire(self, now: float) -> None:
        if self._owner is None or now - self._owner_rx <= SESSION_TIMEOUT_S:
            return
        self._owner = None
        self._send_up(LOG_RESET, now)
        self.commander.link_lost()
        if self._held is not None:
            (peer, datagram), self._held = self._held, None
            self._begin(peer, now)
            self._handle(datagram, now)

    def _begin(self, peer: tuple[str, int], now: float) -> None:
        self._owner, self._owner_rx = peer, now
        self.stats.sessions += 1

    def _from_user(self) -> None:
        datagram, peer = self._user.recvfrom(64)
        if not 0 < len(datagram) <= MAX_DATAGRAM:
            return
        header = datagram[0]
        if _is_null(header):
            self._user.sendto(NULL_REPLY, peer)
            return
        now = time.monotonic()
        if self._owner is None:
            self._begin(peer, now)
        elif peer != self._owner:
            self.stats.foreign_dropped += 1
            if _port(header) == PORT_LINK and _channel(header) == LINK_SOURCE:
                self._held = (peer, datagram)
                self._refuse(peer)
            return
        self._owner_rx = now
        self._handle(datagram, now)

    def _handle(self, datagram: bytes, now: float) -> None:
        header, data = datagram[0], datagram[1:]
        port, channel = _port(header), _channel(header)
        if port in FLIGHT_PORTS:
            self.stats.flight += 1
            self.commander.handle(port, channel, data)
            return
        if port == PORT_PLATFORM and channel == APP_CHANNEL:
            self.stats.app_dropped += 1
            return
        if port == PORT_MEM and channel == 2 and len(data) >= 5 and data[0] == 0:
            self.commander.memory_write(int.from_bytes(data[1:5], "little"), data[5:])
        self.stats.forwarded_up += 1
        self._send_up(datagram, now)

    def _refuse(self, peer: tuple[str, int]) -> None:
        assert self._owner is not None
        text = f"hil sitl busy: session owned by {self._owner[0]}:{self._owner[1]}\n".encode()
        for at in range(0, len(text), MAX_DATAGRAM - 1):
            self._user.sendto(bytes((PORT_CONSOLE << 4,)) + text[at:at + MAX_DATAGRAM - 1], peer)

    def _from_sitl(self) -> None:
        datagram = self._upstream.recv(64)
        if not datagram:
            return
        header = datagram[0]
        if _port(header) == PORT_PLATFORM and _channel(header) == APP_CHANNEL:
            self.link.received(datagram[1:])
            return
        if self._owner is not None:
            self.stats.forwarded_down += 1
            self._user.sendto(datagram, self._owner)


__all__ = ["KEEPALIVE_S", "SESSION_TIMEOUT_S", "CrtpProxy", "ProxyLink", "ProxyStats"]
