# SPDX-License-Identifier: GPL-3.0-or-later
"""What the bench needs of a link to the DUT, whatever carries it: send link frames, collect the
DUT's frames in arrival order, wait for one (bounded). :class:`PacketLink` is what every
implementation shares: numbering, reassembly, the list of arrivals and the bounded waits; a
transport adds how packets are sent and calls :meth:`PacketLink.received` with each one that
arrives. :class:`~hil.link.cflib_transport.AppLink` (cflib's app channel: UDP, radio, USB, serial)
and :class:`~hil.link.rtt_transport.RttLink` (SEGGER RTT through OpenOCD) are the transports; a
DUT kind (:mod:`hil.dut.registry`) names the one it is reached through."""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Protocol, TypeVar

from hil.link import frames as lf

E = TypeVar("E", bound=lf.Message | lf.RxError)


class LinkTimeoutError(TimeoutError):
    """The DUT did not send what was waited for in time."""


class FrameLink(Protocol):
    """A link of link frames (``firmware/LINK_FRAMES.md``), as the schedulers use it."""

    def hello(self, caps: int = 0, lockstep: bool = False, timeout: float = 10.0) -> lf.HelloAck:
        """HELLO and its HELLO_ACK (LinkTimeoutError after ``timeout`` s)."""
        ...

    def send(self, msg: lf.Down) -> None: ...

    def send_packets(self, packets: Sequence[bytes]) -> None:
        """Send the numbered packets as given (from :meth:`uwb_rx_packets`, or a tests' reordering)."""
        ...

    def uwb_rx_packets(self, frame: bytes, rx_ticks: int, dt_us: int) -> list[bytes]:
        """The numbered packets of a UWB_RX (consumes sequence numbers)."""
        ...

    def mark(self) -> int:
        """Index of the next DUT frame to arrive."""
        ...

    def wait_for(self, kind: type[E], after: int = 0, timeout: float = 10.0,
                 match: Callable[[E], bool] | None = None) -> E:
        """The first DUT frame of type ``kind`` at index >= ``after`` (LinkTimeoutError after
        ``timeout`` s)."""
        ...

    def since(self, after: int) -> list[lf.Message | lf.RxError]:
        """The DUT frames (and local reassembly errors) from index ``after`` on."""
        ...


class PacketLink(ABC):
    """The part of a :class:`FrameLink` that does not depend on the transport. Everything
    received is decoded by a :class:`~hil.link.frames.Reassembler` in the transport's receiving
    thread and appended, in arrival order, to :attr:`events`; callers wait for what they need with
    :meth:`wait_for` (bounded by a timeout, never a sleep). Subclasses implement
    :meth:`send_packets`."""

    def __init__(self, compact: bool) -> None:
        self._sender = lf.Sender()
        self._reassembler = lf.Reassembler(lf.UP)
        self._cond = threading.Condition()
        self.events: list[lf.Message | lf.RxError] = []
        """Everything received (messages and local reassembly errors), in arrival order, from index
        :attr:`discarded` on."""
        self.discarded = 0
        """Events dropped from the front of :attr:`events` by :meth:`discard` (indices stay those of
        arrival: event i is ``events[i - discarded]``)."""
        self.now_us: int | None = None
        """DUT time of the latest HELLO_ACK or ACK received through :meth:`hello` / :meth:`advance`."""
        self.compact_wanted = compact
        """Ask for link-frame version 3 (Cap.COMPACT) in HELLO (LINK_FRAMES.md §3.2)."""
        self._dut_dropped_refs = False
        """Set by the receive thread on an ERROR, read by the sending one (version 3 only)."""

    def received(self, packet: bytes) -> None:
        """One packet from the DUT (called by the transport's receiving thread)."""
        out = self._reassembler.feed(packet)
        if any(isinstance(ev, lf.ErrorReport) for ev in out):
            self._dut_dropped_refs = True  # the DUT empties its references on an error (LINK_FRAMES.md §3.2)
        self.append(out)

    def append(self, events: Sequence[lf.Message | lf.RxError]) -> None:
        """Events the transport found itself (its own framing errors), in arrival order."""
        with self._cond:
            self.events.extend(events)
            self._cond.notify_all()

    @abstractmethod
    def send_packets(self, packets: Sequence[bytes]) -> None:
        """Send the numbered packets as given (from :meth:`packets`, or a tests' reordering)."""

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

    def send(self, msg: lf.Down) -> None:
        self.send_packets(self.packets(msg))

    def mark(self) -> int:
        """Index of the next event to arrive (for :meth:`wait_for`)."""
        with self._cond:
            return self.discarded + len(self.events)

    def discard(self, before: int) -> None:
        """Forget the events before index ``before`` (a long-running user that has read them: memory
        stays bounded); waiting for one of them afterwards finds nothing."""
        with self._cond:
            drop = min(max(0, before - self.discarded), len(self.events))
            del self.events[:drop]
            self.discarded += drop

    def wait_for(self, kind: type[E], after: int = 0, timeout: float = 10.0,
                 match: Callable[[E], bool] | None = None) -> E:
        """The first event of type ``kind`` (and ``match``) at index >= ``after``."""
        deadline = time.monotonic() + timeout
        with self._cond:
            i = max(after, self.discarded)
            while True:
                while i - self.discarded < len(self.events):
                    ev = self.events[i - self.discarded]
                    i += 1
                    if isinstance(ev, kind) and (match is None or match(ev)):
                        return ev
                left = deadline - time.monotonic()
                if left <= 0:
                    raise LinkTimeoutError(f"no {kind.__name__} from the DUT within {timeout} s")
                self._cond.wait(left)

    def since(self, after: int) -> list[lf.Message | lf.RxError]:
        with self._cond:
            return list(self.events[max(0, after - self.discarded):])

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


__all__ = ["FrameLink", "LinkTimeoutError", "PacketLink"]
