# SPDX-License-Identifier: GPL-3.0-or-later
"""Link frames over SEGGER RTT, through OpenOCD's RTT TCP server (``firmware/LINK_FRAMES.md`` §10).

The Crazyflie app keeps an RTT control block (``firmware/link/rtt.h``) with one up and one down
buffer; OpenOCD, attached over SWD (``make rtt-server``), polls them and serves each channel on
a TCP port: what the bench writes to the socket goes into the down buffer, what the app writes
to the up buffer comes out of the socket. RTT is a byte stream, so every numbered packet of the
app channel travels as one length byte (1..30) followed by the packet.

A reader thread reads the socket and hands each complete packet to the
:class:`~hil.link.port.PacketLink`'s reassembler; waits are bounded by their timeouts. A length
byte of 0 or more than 30 cannot come from the app (it writes each packet whole or not at all):
it is counted in :attr:`RttLink.framing_errors`, reported as a MALFORMED
:class:`~hil.link.frames.RxError` and skipped, one byte at a time, as the app does downstream.
"""

from __future__ import annotations

import contextlib
import socket
import threading
from collections.abc import Sequence

from hil.link import frames as lf
from hil.link.port import PacketLink

CONNECT_TIMEOUT_S = 5.0
RECV_BYTES = 1 << 16


def frame_packets(packets: Sequence[bytes]) -> bytes:
    """The RTT byte stream of ``packets``: each one's length byte, then the packet."""
    out = bytearray()
    for p in packets:
        if not 1 <= len(p) <= lf.MTU:
            raise ValueError(f"link packet of {len(p)} bytes; RTT carries 1..{lf.MTU}")
        out.append(len(p))
        out += p
    return bytes(out)


class Deframer:
    """Splits the RTT byte stream back into packets (bytes arrive in any chunks)."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.bad_lengths = 0
        """Length bytes of 0 or more than the MTU, skipped."""

    def feed(self, data: bytes) -> list[bytes | None]:
        """The packets completed by ``data``, in order; None for each bad length byte skipped."""
        self._buf += data
        out: list[bytes | None] = []
        at = 0
        while at < len(self._buf):
            n = self._buf[at]
            if not 1 <= n <= lf.MTU:
                self.bad_lengths += 1
                out.append(None)
                at += 1
                continue
            if len(self._buf) - at < n + 1:
                break
            out.append(bytes(self._buf[at + 1:at + 1 + n]))
            at += n + 1
        del self._buf[:at]
        return out


class RttLink(PacketLink):
    """A :class:`~hil.link.port.FrameLink` over a TCP connection to OpenOCD's RTT server (or
    anything serving an RTT channel the same way)."""

    def __init__(self, host: str, port: int, timeout: float = CONNECT_TIMEOUT_S,
                 compact: bool = True) -> None:
        """``compact``: ask for link-frame version 3 in HELLO, as on every link but UDP (the link
        budget counts the RTT link's need in version 3, hil.link.capacity.link_version)."""
        super().__init__(compact)
        self.address = f"{host}:{port}"
        self._sock = socket.create_connection((host, port), timeout=timeout)
        self._sock.settimeout(None)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._deframer = Deframer()
        self.closed_reason: str | None = None
        """Why the connection ended (None while it is open)."""
        self._reader = threading.Thread(target=self._read, name=f"rtt {self.address}", daemon=True)
        self._reader.start()

    @property
    def framing_errors(self) -> int:
        """Bad length bytes skipped in the up stream."""
        return self._deframer.bad_lengths

    def _read(self) -> None:
        try:
            while True:
                data = self._sock.recv(RECV_BYTES)
                if not data:
                    self.closed_reason = f"{self.address}: the RTT server closed the connection"
                    break
                for packet in self._deframer.feed(data):
                    if packet is None:
                        self.append([lf.RxError(lf.ErrorCode.MALFORMED, 0, 0, 0)])
                    else:
                        self.received(packet)
        except OSError as error:
            self.closed_reason = f"{self.address}: {error}"

    def send_packets(self, packets: Sequence[bytes]) -> None:
        """Sends the packets as given (tests drop or reorder them on purpose), length-prefixed."""
        self._sock.sendall(frame_packets(packets))

    def close(self) -> None:
        """Closes the connection and joins the reader (idempotent)."""
        with contextlib.suppress(OSError):  # already closed by the other end
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()
        self._reader.join()


__all__ = ["Deframer", "RttLink", "frame_packets"]
