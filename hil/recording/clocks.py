# SPDX-License-Identifier: GPL-3.0-or-later
"""The recording's clocks (CONTRACT.md, "Time"): the run's bench time and its wall-clock epoch
(``RunClock``), and the mapping of the DUT's clock stamps to bench time (``DutClockMap``)."""

from __future__ import annotations

import datetime
import threading
import time
from dataclasses import dataclass

from hil.recording.checks import check_uint
from hil.recording.mcapfile import RecordInputError

DUT_CLOCK_RESTART_NS = 1_000_000_000
"""A DUT stamp this far behind the newest one means the DUT clock restarted (reboot)."""
DUT_OFFSET_METHOD = (
    "running minimum of (t_ns - dut_ns) over DUT samples (log dut_time_ms, setpoint dut_time_us); "
    "reset when the DUT clock goes back by more than 1 s"
)


def utc_iso(ns: int) -> str:
    """The wall-clock time ``ns`` (Unix epoch) as ISO-8601 UTC to the second, e.g. 2026-01-01T00:00:00Z."""
    stamp = datetime.datetime.fromtimestamp(ns // 1_000_000_000, datetime.UTC)
    return stamp.isoformat(timespec="seconds").replace("+00:00", "Z")


@dataclass(frozen=True)
class RunClock:
    """The run's time base. Bench time ``t_ns`` counts from the run start (virtual time in lockstep,
    host monotonic time in real-time runs); MCAP log_time = ``wall0_ns + t_ns``."""

    wall0_ns: int
    """Wall clock (Unix epoch, ns) at the run start."""
    domain: str
    """"virtual" (lockstep) or "host" (real time)."""
    mono0_ns: int = 0
    """Host monotonic clock at the run start; only meaningful in the "host" domain."""

    def __post_init__(self) -> None:
        check_uint("clock.wall0_ns", self.wall0_ns, 63)
        if self.domain not in ("virtual", "host"):
            raise RecordInputError("clock.domain", f"{self.domain!r} is neither 'virtual' nor 'host'")

    @classmethod
    def start(cls, domain: str) -> RunClock:
        """A clock anchored now: wall clock for the epoch, monotonic clock for host bench time."""
        return cls(time.time_ns(), domain, time.monotonic_ns())

    def host_t_ns(self) -> int:
        """Bench time of a real-time run: host monotonic time since the start (never jumps with NTP)."""
        if self.domain != "host":
            raise RecordInputError("clock.domain", "host_t_ns() needs a 'host' clock (lockstep is virtual)")
        return time.monotonic_ns() - self.mono0_ns

    def metadata(self) -> dict[str, str]:
        """The ``clock`` metadata record."""
        return {
            "wall0_ns": str(self.wall0_ns),
            "wall0_utc": utc_iso(self.wall0_ns),
            "domain": self.domain,
            "t_ns": f"bench time in ns since the run start ({self.domain} time)",
            "log_time": "wall0_ns + t_ns",
            "publish_time": "DUT stamp mapped to the log_time epoch for DUT messages, else log_time",
            "dut_offset_method": DUT_OFFSET_METHOD,
        }


class DutClockMap:
    """Maps DUT clock stamps to bench time (docs/mcap.md §2): the offset is the running minimum of
    ``t_ns - dut_ns``, which picks the lowest-latency sample. Thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.offset_ns: int | None = None
        self.samples = 0
        self.restarts = 0
        self._newest_dut_ns = 0

    def map(self, t_ns: int, dut_ns: int) -> int:
        """Bench time of the DUT stamp ``dut_ns`` received at bench time ``t_ns``."""
        with self._lock:
            if self.samples and dut_ns < self._newest_dut_ns - DUT_CLOCK_RESTART_NS:
                self.offset_ns = None
                self.restarts += 1
                self._newest_dut_ns = dut_ns
            self._newest_dut_ns = max(self._newest_dut_ns, dut_ns)
            difference = t_ns - dut_ns
            if self.offset_ns is None or difference < self.offset_ns:
                self.offset_ns = difference
            self.samples += 1
            return dut_ns + self.offset_ns

    def metadata(self) -> dict[str, str]:
        """The ``dut_clock`` metadata record written when the recording is finished."""
        with self._lock:
            return {
                "offset_ns": "" if self.offset_ns is None else str(self.offset_ns),
                "samples": str(self.samples),
                "restarts": str(self.restarts),
                "method": DUT_OFFSET_METHOD,
            }


__all__ = ["DUT_CLOCK_RESTART_NS", "DUT_OFFSET_METHOD", "DutClockMap", "RunClock", "utc_iso"]
