# SPDX-License-Identifier: GPL-3.0-or-later
"""What the bench needs of a link to the DUT, whatever carries it: send link frames, collect the
DUT's frames in arrival order, wait for one (bounded). :class:`~hil.link.cflib_transport.AppLink`
(cflib's app channel: UDP, radio, USB, serial) is the one implementation so far; a DUT kind
reached another way (:mod:`hil.dut.registry`) brings its own."""

from __future__ import annotations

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


__all__ = ["FrameLink", "LinkTimeoutError"]
