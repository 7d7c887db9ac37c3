# SPDX-License-Identifier: GPL-3.0-or-later
"""Link frames over a connected cflib ``Crazyflie``'s app channel (the only cflib user in
``hil.link``).

Everything received is decoded in cflib's incoming thread and appended, in arrival order, to
:attr:`AppLink.events` (:class:`~hil.link.port.PacketLink`); callers wait for what they need with
:meth:`AppLink.wait_for` (bounded by a timeout, never a sleep).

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
from collections.abc import Callable, Sequence
from typing import Any

from cflib.crazyflie.platformservice import APP_CHANNEL
from cflib.crtp.crtpstack import CRTPPacket, CRTPPort
from cflib.crtp.udpdriver import UdpDriver

from hil.link import frames as lf
from hil.link.port import PacketLink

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


class AppLink(PacketLink):
    """Sends bench-to-DUT link frames and collects the DUT's frames, over cflib (a
    :class:`~hil.link.port.FrameLink`)."""

    def __init__(self, cf: Any, compact: bool | None = None) -> None:
        """``compact``: ask for link-frame version 3 in HELLO; by default on every link but UDP
        (radio, USB: packets are scarce; cf-sitl over UDP keeps version 2 byte for byte)."""
        self._cf = cf
        rcvbuf_bytes = _enlarge_udp_buffer(cf)
        super().__init__(rcvbuf_bytes == 0 if compact is None else compact)
        self.rcvbuf_bytes = rcvbuf_bytes
        """The UDP link's receive buffer in bytes after enlarging it (0: not a UDP link)."""
        self._datagram = _datagram_sender(cf)
        cf.appchannel.packet_received.add_callback(self._on_packet)

    def close(self) -> None:
        self._cf.appchannel.packet_received.remove_callback(self._on_packet)

    def _on_packet(self, data: bytes) -> None:
        self.received(bytes(data))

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
