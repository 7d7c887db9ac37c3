# SPDX-License-Identifier: GPL-3.0-or-later
"""A live DUT behind any cflib URI: connect (bounded in time), params, log blocks, app link.

The same class talks to cf-sitl (``udp://``) and to a Crazyflie (``radio://``, ``usb://``,
``serial://``): the bench has no private shortcut to the SITL.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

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
from hil.link.cflib_transport import AppLink

CONNECT_TIMEOUT_S = 20.0
PARAM_TIMEOUT_S = 5.0
FIRMWARE_PARAMS = ("firmware.revision0", "firmware.revision1", "firmware.modified")
"""The stock Crazyflie firmware's build id params."""


class CflibDut(ClosedOnExit):
    """A :class:`~hil.dut.base.Dut` reached through cflib: the kinds named by a cflib URI (and
    cf-sitl, :class:`~hil.dut.sitl.SitlDut`). Use as a context manager: entering connects."""

    def __init__(self, kind: LiveKind, uri: str, cache_dir: Path) -> None:
        self.kind = kind
        self.uri = uri
        self._cache_dir = cache_dir
        self._scf: SyncCrazyflie | None = None
        self._link: AppLink | None = None
        self._logs: list[LogConfig] = []

    # -- life cycle ------------------------------------------------------------------------------
    @classmethod
    def open(cls, kind: LiveKind, spec: str, setup: DutSetup) -> CflibDut:
        """The factory of the cflib URI kinds: the spec is the URI."""
        return cls(kind, spec, setup.cache_dir)

    def bring_up(self) -> None:
        """Start the DUT, then connect (ClosedOnExit)."""
        self.start()
        self.connect()

    def start(self) -> None:
        """Bring the DUT up before connecting (nothing to do for an external one)."""

    def connect(self) -> None:
        """Open the cflib link and wait until every param is read (fully connected), bounded."""
        cflib.crtp.init_drivers()
        self._cache_dir.mkdir(parents=True, exist_ok=True)
        scf = SyncCrazyflie(self.uri, cf=Crazyflie(rw_cache=str(self._cache_dir)))
        failure: list[BaseException] = []

        def run() -> None:
            try:
                scf.open_link()
                scf.wait_for_params()
            except BaseException as error:  # re-raised by the joining thread
                failure.append(error)

        thread = threading.Thread(target=run, name=f"connect {self.uri}", daemon=True)
        thread.start()
        thread.join(CONNECT_TIMEOUT_S)
        if thread.is_alive():
            raise DutError(f"{self.uri}: cflib did not reach fully connected within {CONNECT_TIMEOUT_S:g} s")
        if failure:
            raise DutError(f"{self.uri}: cflib could not connect: {failure[0]}") from failure[0]
        # cflib's latency pinger sends from its own thread; on a link error cflib joins it from the
        # thread that hit the error while holding the send lock the pinger waits for (a deadlock
        # when the DUT dies mid-send). The bench measures its own link health, so it is stopped.
        scf.cf.link_statistics.stop()
        self._scf = scf
        self._link = AppLink(scf.cf)

    def close(self) -> None:
        """Stop log blocks and close the link (idempotent)."""
        if self._link is not None:
            self._link.close()
            self._link = None
        if self._scf is not None:
            if self.alive() is None:
                for config in self._logs:
                    config.stop()
            self._scf.close_link()
            self._scf = None
        self._logs = []

    def alive(self) -> str | None:
        """None while the DUT can answer; otherwise why it cannot."""
        if self._scf is not None and not self._scf.is_link_open():
            return "the cflib link closed"
        return None

    # -- what a run uses ---------------------------------------------------------------------------
    @property
    def cf(self) -> Any:
        if self._scf is None:
            raise DutError(f"{self.uri}: not connected")
        return self._scf.cf

    @property
    def link(self) -> AppLink:
        if self._link is None:
            raise DutError(f"{self.uri}: not connected")
        return self._link

    @property
    def info(self) -> DutInfo:
        return DutInfo(self.kind.provenance, self.uri, self.firmware(), self.kind.features)

    def configure(self, session: Session, scenario: Scenario, table: bytes, blocks: LogBlocks,
                  on_log: LogCallback) -> Configuration:
        """HELLO, table, params, log blocks (:func:`hil.dut.configure.configure`)."""
        return configure.configure(self, session, scenario, table, blocks, on_log)

    def firmware(self) -> str:
        """The stock firmware's revision params, as the Crazyflie reports them."""
        values = []
        for name in FIRMWARE_PARAMS:
            if not self.has_param(name):
                return f"unknown (the DUT has no {name} param)"
            values.append(f"{name.split('.')[1]}={self.cf.param.get_value(name)}")
        return ", ".join(values)

    def has_param(self, name: str) -> bool:
        group, _, short = name.partition(".")
        return bool(self.cf.param.toc.get_element(group, short))

    def has_log(self, name: str) -> bool:
        group, _, short = name.partition(".")
        return bool(self.cf.log.toc.get_element(group, short))

    def set_param(self, name: str, value: float) -> None:
        """Write a param and wait for the DUT's echo, so later packets see the new value."""
        if not self.has_param(name):
            raise DutError(f"{self.uri}: the DUT has no param {name}")
        echoed = threading.Event()
        group, _, short = name.partition(".")

        def on_update(_name: str, text: str) -> None:
            number = float(text)
            if math.isclose(number, value, rel_tol=1e-6, abs_tol=1e-6):
                echoed.set()

        self.cf.param.add_update_callback(group=group, name=short, cb=on_update)
        try:
            self.cf.param.set_value(name, value)
            if not echoed.wait(PARAM_TIMEOUT_S):
                raise DutError(f"{self.uri}: param {name} = {value:g} was not confirmed within "
                               f"{PARAM_TIMEOUT_S:g} s")
        finally:
            self.cf.param.remove_update_callback(group=group, name=short, cb=on_update)

    def start_log(self, block: str, period_ms: int, variables: Sequence[str], callback: LogCallback) -> None:
        """Start a log block of ``variables`` (all in the DUT's TOC) delivering to ``callback``."""
        missing = [v for v in variables if not self.has_log(v)]
        if missing:
            raise DutError(f"{self.uri}: log block {block!r}: the DUT has no {', '.join(missing)}")
        config = LogConfig(name=block, period_in_ms=period_ms)
        for variable in variables:
            config.add_variable(variable)
        started = threading.Event()

        def on_data(timestamp: int, data: dict[str, Any], _config: LogConfig) -> None:
            callback(block, int(timestamp), {k: float(v) for k, v in data.items()})

        def on_started(_config: LogConfig, ok: bool) -> None:
            if ok:
                started.set()

        config.data_received_cb.add_callback(on_data)
        config.started_cb.add_callback(on_started)
        self.cf.log.add_config(config)
        if not config.valid:
            raise DutError(f"{self.uri}: log block {block!r} does not fit one CRTP packet")
        config.start()
        if not started.wait(PARAM_TIMEOUT_S):
            raise DutError(f"{self.uri}: log block {block!r} did not start within {PARAM_TIMEOUT_S:g} s")
        self._logs.append(config)


__all__ = ["CONNECT_TIMEOUT_S", "CflibDut"]
