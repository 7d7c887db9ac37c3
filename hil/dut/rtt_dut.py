# SPDX-License-Identifier: GPL-3.0-or-later
"""A Crazyflie whose link frames travel over SWD: SEGGER RTT through OpenOCD's RTT server
(:class:`~hil.link.rtt_transport.RttLink`), while params and log blocks still go through cflib.

RTT carries only the link frames (``firmware/LINK_FRAMES.md`` §10): the firmware's param and log
services speak CRTP, which RTT does not carry, so the spec names a cflib URI as well:
``rtt://<host>:<port>?cflib=<cflib URI>``, e.g.
``rtt://127.0.0.1:9090?cflib=radio://0/80/2M/E7E7E7E726``. The cflib link carries a few log
packets per period and the param writes of configuring; the scenario's frames, the heavy part,
go over RTT. The app answers on the transport that carried the latest HELLO.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from emulator.scenario import Scenario
from hil.dut import configure
from hil.dut.base import (
    ClosedOnExit,
    Configuration,
    DutError,
    DutInfo,
    DutSetup,
    LiveKind,
    LogBlocks,
    LogCallback,
    Session,
)
from hil.dut.cflib_dut import CflibDut
from hil.link.rtt_transport import RttLink


@dataclass(frozen=True)
class RttSpec:
    """What an ``rtt://`` spec names: OpenOCD's RTT server and the cflib URI."""

    host: str
    port: int
    cflib_uri: str

    @classmethod
    def parse(cls, spec: str) -> RttSpec:
        """The parts of ``rtt://<host>:<port>?cflib=<uri>`` (DutError saying what is missing)."""
        parts = urlsplit(spec)
        cflib_uri = parse_qs(parts.query).get("cflib", [""])[0]
        try:
            port = parts.port
        except ValueError:  # not a number, or out of range
            port = None
        if not parts.hostname or port is None or not cflib_uri:
            raise DutError(f"dut: {spec!r} is not rtt://<host>:<port>?cflib=<cflib URI> (RTT carries the "
                           "link frames; params and log blocks need cflib, over radio or USB)")
        return cls(parts.hostname, port, cflib_uri)


class RttDut(ClosedOnExit):
    """A :class:`~hil.dut.base.Dut`: a Crazyflie reached through cflib (params, log blocks) and
    OpenOCD's RTT server (link frames). Use as a context manager: entering connects both."""

    def __init__(self, kind: LiveKind, spec: str, rtt: RttSpec, cache_dir: Path) -> None:
        self.kind = kind
        self.spec = spec
        self.rtt = rtt
        self._cflib = CflibDut(kind, rtt.cflib_uri, cache_dir)
        self._link: RttLink | None = None

    @classmethod
    def open(cls, kind: LiveKind, spec: str, setup: DutSetup) -> RttDut:
        """The factory of the ``rtt`` kind."""
        return cls(kind, spec, RttSpec.parse(spec), setup.cache_dir)

    def bring_up(self) -> None:
        """Connect cflib, then the RTT server (ClosedOnExit)."""
        self._cflib.connect()
        self._link = self._connect_rtt()

    def _connect_rtt(self) -> RttLink:
        try:
            return RttLink(self.rtt.host, self.rtt.port)
        except OSError as error:
            raise DutError(f"{self.spec}: no RTT server at {self.rtt.host}:{self.rtt.port} ({error}); "
                           "start OpenOCD with make rtt-server") from error

    def close(self) -> None:
        """Closes the RTT connection and the cflib link (idempotent)."""
        if self._link is not None:
            self._link.close()
            self._link = None
        self._cflib.close()

    def alive(self) -> str | None:
        if self._link is not None and self._link.closed_reason is not None:
            return self._link.closed_reason
        return self._cflib.alive()

    @property
    def link(self) -> RttLink:
        if self._link is None:
            raise DutError(f"{self.spec}: not connected")
        return self._link

    @property
    def info(self) -> DutInfo:
        return DutInfo(self.kind.provenance, self.spec, self._cflib.firmware(), self.kind.features)

    def set_param(self, name: str, value: float) -> None:
        self._cflib.set_param(name, value)

    def has_log(self, name: str) -> bool:
        return self._cflib.has_log(name)

    def start_log(self, block: str, period_ms: int, variables: Sequence[str], callback: LogCallback) -> None:
        self._cflib.start_log(block, period_ms, variables, callback)

    def configure(self, session: Session, scenario: Scenario, table: bytes, blocks: LogBlocks,
                  on_log: LogCallback) -> Configuration:
        """HELLO and table over RTT, params and logs over cflib (:func:`hil.dut.configure.configure`)."""
        return configure.configure(self, session, scenario, table, blocks, on_log)


__all__ = ["RttDut", "RttSpec"]
