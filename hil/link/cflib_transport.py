# SPDX-License-Identifier: GPL-3.0-or-later
"""Link frames over a connected cflib ``Crazyflie``'s app channel (the only cflib user in
``hil.link``).

Everything received is decoded by a :class:`~hil.link.frames.Reassembler` in cflib's incoming
thread and appended, in arrival order, to :attr:`AppLink.events`; callers wait for what they
need with :meth:`AppLink.wait_for` (bounded by a timeout, never a sleep).

On a ``udp://`` link (cf-sitl) the DUT can send a lockstep window's log and link packets faster
than cflib's receive thread takes them, and UDP drops what overflows the socket's receive buffer
without telling anyone. :class:`AppLink` therefore enlarges that buffer (cflib's UDP driver keeps
its socket in ``link.socket``) up to what the OS allows; :attr:`AppLink.rcvbuf_bytes` says what
it got. Losses that still happen show up as sequence gaps (:class:`~hil.link.frames.RxError`),
missing log samples, or an ACK that never comes (:class:`~hil.link.port.LinkTimeoutError`).

On that link :meth:`AppLink.send_packets` also sends each packet itself, on the driver's socket,
as the one datagram cflib's UDP driver would send (the CRTP header byte, then the payload):
going through ``Crazyflie.send_packet`` cost about as much again as the syscall (a packet object,
per-byte repacking, a lock, callbacks) for each of the ~80,000 packets of a 60 s run. A send that
fails goes through cflib after all, which reports the link error its own way.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from cflib.crazyflie.platformservice import APP_CHANNEL
from cflib.crtp.crtpstack import CRTPPacket, CRTPPort
from cflib.crtp.udpdriver import UdpDriver

from hil.link import frames as lf
from hil.link.port import LinkTimeoutError

E = TypeVar("E", bound=lf.Message | lf.RxError)

APP_HEADER = CRTPPort.PLATFORM << 4 | APP_CHANNEL
"""CRTP header of an app-channel packet (port and channel; cflib sets the legacy bits)."""
UDP_RCVBUF_BYTES = 4 << 20
"""Receive buffer asked for on a UDP link (Linux grants at most net.core.rmem_max)."""


APP_HEADER_BYTE = bytes((CRTPPacket(APP_HEADER).header,))
"""The header byte cflib puts on the wire for an app-channel packet."""


def _datagram_sender(cf: Any) -> Callable[[bytes], object] | None:
    """``send`` of the socket of cflib's UDP driver, if that is ``cf``'s link."""
    link = getattr(cf, "link", None)
    if isinstance(link, UdpDriver) and isinstance(link.socket, socket.socket):
        return link.socket.send
    return None


def _enlarge_udp_buffer(cf: Any) -> int:
    sock = getattr(cf.link, "socket", None)
    if not isinstance(sock, socket.socket):
        return 0
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF_BYTES)
    return int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))


class AppLink:
    """Sends bench-to-DUT link frames and collects the DUT's frames, over cflib (a
    :class:`~hil.link.port.FrameLink`)."""

    def __init__(self, cf: Any, compact: bool | None = None) -> None:
        self._cf = cf
        self._sender = lf.Sender()
        self._reassembler = lf.Reassembler(lf.UP)
        self._cond = threading.Condition()
        self.events: list[lf.Message | lf.RxError] = []
        """Everything received (messages and local reassembly errors), in arrival order."""
        self.now_us: int | None = None
        """DUT time of the latest HELLO_ACK or ACK received through :meth:`hello` / :meth:`advance`."""
        self.rcvbuf_bytes = _enlarge_udp_buffer(cf)
        self._datagram = _datagram_sender(cf)
        """The UDP link's receive buffer in bytes after enlarging it (0: not a UDP link)."""
        self._dut_dropped_refs = False
        """Set by the receive thread on an ERROR, read by the sending one (version 3 only)."""
        self.compact_wanted = self.rcvbuf_bytes == 0 if compact is None else compact
        """Ask for link-frame version 3 (Cap.COMPACT) in HELLO: by default on every link but UDP
        (radio, USB: packets are scarce; cf-sitl over UDP keeps version 2 byte for byte)."""
        cf.appchannel.packet_received.add_callback(self._on_packet)

    def close(self) -> None:
        self._cf.appchannel.packet_received.remove_callback(self._on_packet)

    def _on_packet(self, data: bytes) -> None:
        out = self._reassembler.feed(bytes(data))
        if any(isinstance(ev, lf.ErrorReport) for ev in out):
            self._dut_dropped_refs = True  # the DUT empties its references on an error (LINK_FRAMES.md §3.2)
        with self._cond:
            self.events.extend(out)
            self._cond.notify_all()

    def packets(self, msg: lf.Down) -> list[bytes]:
        """The numbered packets of ``msg`` (consumes sequence numbers; see :meth:`send_packets`)."""
        return self._sender.packets(msg)

    def uwb_rx_packets(self, frame: bytes, rx_ticks: int, dt_us: int) -> list[bytes]:
        """``packets(UwbRx(frame, rx_ticks, dt_us))``, without building the message (the bench's hot path).
        After an ERROR from the DUT the next frame of each anchor goes in full (version 3)."""
        if self._dut_dropped_refs:
            self._dut_dropped_refs = False
            self._sender.forget()
        return self._sender.uwb_rx(frame, rx_ticks, dt_us)

    def send_packets(self, packets: Sequence[bytes]) -> None:
        """Sends raw app-channel payloads as given (tests drop or reorder them on purpose): the packets
        ``cf.appchannel.send_packet`` would build, handed to ``cf.send_packet`` directly, or on a UDP
        link, the datagrams it would send (see the module's text)."""
        datagram, send = self._datagram, self._cf.send_packet
        for p in packets:
            if len(p) > lf.MTU:
                raise ValueError(f"app-channel payload of {len(p)} bytes, the link's MTU is {lf.MTU}")
            if datagram is not None:
                try:
                    datagram(APP_HEADER_BYTE + p)
                    continue
                except OSError:  # cflib reports it (link error callback), as for its own sends
                    pass
            send(CRTPPacket(APP_HEADER, p))

    def send(self, msg: lf.Down) -> None:
        self.send_packets(self.packets(msg))

    def mark(self) -> int:
        """Index of the next event to arrive (for :meth:`wait_for`)."""
        with self._cond:
            return len(self.events)

    def wait_for(self, kind: type[E], after: int = 0, timeout: float = 10.0,
                 match: Callable[[E], bool] | None = None) -> E:
        """The first event of type ``kind`` (and ``match``) at index >= ``after``."""
        deadline = time.monotonic() + timeout
        with self._cond:
            i = after
            while True:
                while i < len(self.events):
                    ev = self.events[i]
                    i += 1
                    if isinstance(ev, kind) and (match is None or match(ev)):
                        return ev
                left = deadline - time.monotonic()
                if left <= 0:
                    raise LinkTimeoutError(f"no {kind.__name__} from the DUT within {timeout} s")
                self._cond.wait(left)

    def since(self, after: int) -> list[lf.Message | lf.RxError]:
        with self._cond:
            return list(self.events[after:])

    def hello(self, caps: int = 0, lockstep: bool = False, timeout: float = 10.0) -> lf.HelloAck:
        at = self.mark()
        want = caps | (int(lf.Cap.COMPACT) if self.compact_wanted else 0)
        self._sender.compact = False
        self.send(lf.Hello(caps=want, lockstep=lockstep))
        ack = self.wait_for(lf.HelloAck, at, timeout)
        self.now_us = ack.now_us
        self._sender.compact = bool(want & ack.caps & lf.Cap.COMPACT)
        return ack

    @property
    def compact(self) -> bool:
        """Version 3 in use: both sides announced Cap.COMPACT in the latest HELLO / HELLO_ACK."""
        return self._sender.compact

    def advance(self, t_us: int, timeout: float = 10.0) -> lf.Ack:
        """ADVANCE and its ACK; every DUT frame and log packet up to t arrived before it."""
        if self.now_us is not None and t_us - self.now_us > lf.MAX_ADVANCE_US:
            raise ValueError(f"advance.t_us: {t_us} is more than {lf.MAX_ADVANCE_US} us after the DUT's "
                             f"time {self.now_us}; step in smaller windows")
        at = self.mark()
        self.send(lf.Advance(t_us))
        ack = self.wait_for(lf.Ack, at, timeout)
        self.now_us = ack.t_us
        return ack
