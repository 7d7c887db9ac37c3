# SPDX-License-Identifier: GPL-3.0-or-later
"""The host build of the Crazyflie app as the DUT (``cfhost``, and ``cfhost-san`` under ASan+UBSan):
cf-hostapp (firmware/crazyflie/host/hostapp.mk) runs the app's own code (link task, core glue,
setpoint capture, fake DW1000 bus) with Bitcraze's Loco deck driver, TDoA engine, Kalman estimator
and CRTP stack from the pinned firmware on FreeRTOS's POSIX port, in real time. The bench builds it
if needed, starts it as it starts cf-sitl (a free port, ``--exit-on-stdin-eof``, the readiness line
``cf-hostapp ready udp://127.0.0.1:<port> radio-id 0x<id>``, hil.dut.sitl), and talks to it with
cflib over ``udp://`` like to a Crazyflie (:class:`~hil.dut.cflib_dut.CflibDut`). Real time only:
the scheduler sends each frame at its wall-clock time, and the app's overflow reports make a run
that fell behind INCONCLUSIVE.
"""

from __future__ import annotations

from pathlib import Path

from hil.dut.base import DutSetup, LiveKind
from hil.dut.sitl import SitlDut, build

BINARIES = {"cfhost": Path("build/fw/crazyflie/host/plain/cf-hostapp"),
            "cfhost-san": Path("build/fw/crazyflie/host/san/cf-hostapp")}
"""Repo-relative path of each kind's binary (the make target of the same name builds it)."""


class CfhostDut(SitlDut):
    """cf-hostapp as the DUT, with the radio id of the scenario's DUT agent."""

    PROGRAM = "cf-hostapp"

    @classmethod
    def open(cls, kind: LiveKind, spec: str, setup: DutSetup) -> CfhostDut:
        """The factory of the ``cfhost`` kinds."""
        return cls(kind, setup.radio_id, setup.seed, setup.cache_dir)

    def launchable(self) -> tuple[Path, str]:
        return build(BINARIES[self.kind.spec], self.PROGRAM), f"{self.PROGRAM}:"


__all__ = ["BINARIES", "CfhostDut"]
