# SPDX-License-Identifier: GPL-3.0-or-later
"""The one table of DUT kinds (python-can's ``interfaces.BACKENDS``, cflib's one driver per URI
scheme): how a ``--dut`` spec names each kind, its features, its link and its factory.

Nothing else in the bench interprets a spec: the runner, the CLI and the pytest plugin ask
:func:`resolve` (or :func:`live_kind`, :func:`replay_path`). A new kind is one more row of
:data:`KINDS`: a :class:`~hil.dut.base.LiveKind` (its firmware runs) whose factory makes an object
implementing :class:`~hil.dut.base.Dut`, or a plain :class:`~hil.dut.base.DutKind`.
"""

from __future__ import annotations

from pathlib import Path

from hil.dut.base import DutError, DutKind, LiveKind
from hil.dut.cfhost import CfhostDut
from hil.dut.cflib_dut import CflibDut
from hil.dut.rtt_dut import RttDut
from hil.dut.sitl import SitlDut
from hil.link.capacity import RADIO, RTT, SERIAL, UDP, USB

_CRAZYFLIE = frozenset({"live", "hardware"})

SITL = LiveKind("sitl", "sitl", "sitl", frozenset({"live", "lockstep", "sitl"}),
                "sitl: cf-sitl, started and stopped by the bench (lockstep virtual time; the default)",
                UDP, SitlDut.open)
REPLAY = DutKind("replay", "replay:", "replay", frozenset({"replay"}),
                 "replay:<file.mcap>: a recording, its budgets judged again; nothing runs")
NONE = DutKind("none", "none", "none", frozenset(),
               "none: the emulated world alone; no firmware runs, no budget is judged (hil run)")
KINDS: tuple[DutKind, ...] = (
    SITL,
    LiveKind("udp", "udp://", "udp", frozenset({"live", "lockstep"}),
             "udp://<host>:<port>: a cf-sitl the bench did not start (lockstep)", UDP, CflibDut.open),
    LiveKind("radio", "radio://", "crazyflie", _CRAZYFLIE,
             "radio://<n>/<channel>/<rate>/<address>: a Crazyflie over a Crazyradio (real time)", RADIO,
             CflibDut.open),
    LiveKind("usb", "usb://", "crazyflie", _CRAZYFLIE, "usb://<n>: a Crazyflie over USB (real time)", USB,
             CflibDut.open),
    LiveKind("serial", "serial://", "crazyflie", _CRAZYFLIE,
             "serial://<port>: a Crazyflie over a serial port (real time)", SERIAL, CflibDut.open),
    LiveKind("rtt", "rtt://", "crazyflie", _CRAZYFLIE,
             "rtt://<host>:<port>?cflib=<cflib URI>: a Crazyflie's link frames over SWD (OpenOCD's RTT "
             "server, make rtt-server), params and logs over cflib (real time)", RTT, RttDut.open),
    LiveKind("cfhost", "cfhost", "cfhost", frozenset({"live"}),
             "cfhost: the Crazyflie app with Bitcraze's Loco, TDoA, Kalman and CRTP code on the host "
             "(cf-hostapp over UDP, started by the bench; real time)", UDP, CfhostDut.open),
    LiveKind("cfhost-san", "cfhost-san", "cfhost", frozenset({"live"}),
             "cfhost-san: cfhost built with ASan and UBSan (real time)", UDP, CfhostDut.open),
    REPLAY,
    NONE,
)
"""Every kind of DUT, in the order the list of kinds shows them."""


def _is_prefix(kind: DutKind) -> bool:
    return kind.spec.endswith((":", "://"))


def _matches(kind: DutKind, spec: str) -> bool:
    return spec.startswith(kind.spec) if _is_prefix(kind) else spec == kind.spec


def _described() -> str:
    """The kinds, one per line (what an unknown spec's error lists)."""
    return "\n".join(f"  {kind.summary}" for kind in KINDS)


def resolve(spec: str) -> DutKind:
    """The kind of DUT ``spec`` names; DutError listing the kinds if it names none."""
    for kind in KINDS:
        if _matches(kind, spec):
            return kind
    raise DutError(f"dut: {spec!r} is not a kind of DUT; the kinds are:\n{_described()}")


def live_kind(spec: str) -> LiveKind:
    """The kind of ``spec`` if its firmware runs (DutError otherwise)."""
    kind = resolve(spec)
    if not isinstance(kind, LiveKind):
        raise DutError(f"dut: {spec!r} runs no firmware; a scenario needs sitl, a cflib URI or rtt://")
    return kind


def replay_path(spec: str) -> Path | None:
    """The recording a ``replay:`` spec names; None for a spec of another kind."""
    if resolve(spec) is not REPLAY:
        return None
    path = spec[len(REPLAY.spec):]
    if not path:
        raise DutError(f"dut: {spec!r} is not replay:<file.mcap>")
    return Path(path)


__all__ = ["KINDS", "NONE", "REPLAY", "SITL", "live_kind", "replay_path", "resolve"]
