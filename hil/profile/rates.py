# SPDX-License-Identifier: GPL-3.0-or-later
"""The rates of one cell, measured from its recording after the warm-up, and the rates outputs.

Rates are differences of the DUT's monotonic counters (the log blocks LOG_BLOCKS adds to the
runner's) over the measured interval of DUT time; the air's collisions and losses are differences
of the emulated world's counters over the same virtual interval. ``rates.csv`` has one row per cell
(COLUMNS documents each column and its unit), ``rates.md`` the same as a table.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from emulator.types import FloatArray
from emulator.world import WorldStats
from hil.profile.cells import WARMUP_S, Cell, ProfileError
from hil.recording import Recording
from hil.report.tables import markdown_table

LOG_BLOCKS: Mapping[str, tuple[int, tuple[str, ...]]] = {
    "profile_uwb": (100, ("sitl.uwbRx", "sitl.otherRx", "sitl.radioEvents", "sitl.txCount", "fc.latMax")),
    "profile_exec": (500, ("fc.latCount", "fc.latMean", "fc.afcMean", "fc.afcMax", "fc.ralMean",
                           "fc.ralMax")),
}
"""The profile's log blocks besides the runner's (20 and 24 bytes of values; fc.lawRuns, fc.p2pRx,
fc.latP99 and the statsCnt rates are in the runner's ``fc`` block; fc.latCount is with fc.latMean so
that the two are sampled together)."""

THESIS: Mapping[str, Mapping[tuple[str, int], float]] = {
    "control_rate_hz": {("hybrid", 4): 1100.0, ("p2p", 4): 425.0, ("p2p", 1): 0.0},
    "uwb_rx_hz": {("hybrid", 4): 600.0, ("p2p", 4): 550.0},
}
"""(mode, drones) -> the thesis's value, from the text of §3.6.2 (Fig. 3.10, 8 anchors, its own P2P
policy). In p2p mode the control rate is the P2P receive rate."""

@dataclass(frozen=True)
class CellRates:
    """One row of rates.csv (COLUMNS says what each field is)."""

    variant: str
    drones: int
    mode: str
    anchors: int
    p2p_policy: str
    measured_s: float
    control_rate_hz: float
    uwb_rx_hz: float
    tdoa_rx_hz: float
    p2p_rx_hz: float
    p2p_norm_hz: float
    uwb_event_hz: float
    dut_tx_hz: float
    control_statscnt_hz: float
    p2p_statscnt_hz: float
    air_frames_hz: float
    air_collision_hz: float
    air_half_duplex_hz: float
    air_bernoulli_hz: float
    air_burst_hz: float
    air_loss_total_hz: float
    lat_mean_us: float
    lat_p99_us: float
    lat_max_us: float
    afc_mean_us: float
    afc_max_us: float
    ral_mean_us: float
    ral_max_us: float
    link_problems: int
    host_s: float


COLUMNS: Mapping[str, str] = {
    "variant": "the cell's variant of fixtures/scenarios/profile.toml",
    "drones": "drones in the swarm N, the DUT included (count)",
    "mode": "DUT firmware mode: hybrid (law at every UWB event) or p2p (law after each P2P frame)",
    "anchors": "TDoA3 anchors (count): cage4 or cage8",
    "p2p_policy": "P2P TX policy of every drone: rate (100 Hz +- 2 ms) or thesis (on every radio event)",
    "measured_s": "measured interval, s of DUT time (after the warm-up)",
    "control_rate_hz": "law executions/s: fc.lawRuns difference / measured_s",
    "uwb_rx_hz": "UWB frames received by the DUT/s, all kinds: sitl.uwbRx",
    "tdoa_rx_hz": "TDoA3 anchor frames/s: sitl.uwbRx - fc.p2pRx - sitl.otherRx",
    "p2p_rx_hz": "P2P frames/s handed to the core, p: fc.p2pRx",
    "p2p_norm_hz": "normalised P2P rate p' = p / N (thesis eq. 3.3; N = drones)",
    "uwb_event_hz": "UWB radio events/s (receptions, TX done, timeouts): sitl.radioEvents",
    "dut_tx_hz": "the DUT's own P2P transmissions/s: sitl.txCount",
    "control_statscnt_hz": "mean of fc.controlRate (statsCnt, 500 ms windows) over the interval",
    "p2p_statscnt_hz": "mean of fc.P2PRate (statsCnt, 500 ms windows) over the interval",
    "air_frames_hz": "frames put on the air by every device/s (emulated world, virtual time)",
    "air_collision_hz": "receptions lost to air-time collisions/s, at every listener (world)",
    "air_half_duplex_hz": "receptions lost because the listener was transmitting/s (world)",
    "air_bernoulli_hz": "receptions lost to the channel's random loss/s (world)",
    "air_burst_hz": "receptions lost to the channel's burst loss/s (world)",
    "air_loss_total_hz": "receptions lost/s, every cause (world)",
    "lat_mean_us": "P2P-frame-to-setpoint latency mean over the interval, us of DUT time: fc.latMean x "
                   "fc.latCount differenced, / the fc.latCount difference",
    "lat_p99_us": "its 99th percentile since boot (histogram resolution), us: fc.latP99",
    "lat_max_us": "its maximum since boot (start-up included), us: fc.latMax",
    "afc_mean_us": "law execution time mean, us of the SITL's HOST CPU time, since boot: fc.afcMean",
    "afc_max_us": "law execution time maximum, us of host CPU time: fc.afcMax",
    "ral_mean_us": "RAL part of it (attempts for unheard neighbours too), mean, us host time: fc.ralMean",
    "ral_max_us": "RAL maximum, us of host CPU time: fc.ralMax",
    "link_problems": "lockstep link problems in the run (count; nonzero makes the cell suspect)",
    "host_s": "wall-clock time of the cell's run, s of host time",
}


def _after(t: FloatArray, from_s: float) -> tuple[int, int]:
    """First and last sample index at or after ``from_s``."""
    first = int(np.searchsorted(t, from_s - 1e-9))
    if first >= len(t) - 1:
        raise ProfileError(f"fewer than 2 log samples after {from_s:g} s")
    return first, len(t) - 1


class _Block:
    """One log block's samples after the warm-up: counter rates over DUT time, means, last values."""

    def __init__(self, recording: Recording, block: str) -> None:
        t, dut_ms, self.values = recording.log(block)
        self.first, self.last = _after(t, WARMUP_S)
        self.seconds = (float(dut_ms[self.last]) - float(dut_ms[self.first])) / 1000.0

    def count(self, name: str) -> float:
        values = self.values[name]
        return float(values[self.last] - values[self.first])

    def rate(self, name: str) -> float:
        return self.count(name) / self.seconds

    def mean(self, name: str) -> float:
        return float(np.mean(self.values[name][self.first:self.last + 1]))

    def final(self, name: str) -> float:
        return float(self.values[name][self.last])

    def interval_mean(self, mean: str, count: str) -> float:
        """The mean over the interval of non-negative samples from their since-boot mean and count
        (NaN: no sample; >= 0 although the float32 means may round the difference below 0)."""
        m, n = self.values[mean], self.values[count]
        added = self.count(count)
        total = float(m[self.last] * n[self.last] - m[self.first] * n[self.first])
        return max(total / added, 0.0) if added > 0 else math.nan


def air_rates(start: WorldStats, end: WorldStats, seconds: float) -> dict[str, float]:
    """The world's frames on the air and lost receptions per cause, per virtual second."""
    def per_s(now: int, before: int) -> float:
        return (now - before) / seconds

    rates = {f"air_{cause}_hz": per_s(end.losses[cause], start.losses[cause]) for cause in end.losses}
    rates["air_frames_hz"] = per_s(sum(end.frames_sent.values()), sum(start.frames_sent.values()))
    rates["air_loss_total_hz"] = per_s(sum(end.losses.values()), sum(start.losses.values()))
    return rates


def cell_rates(cell: Cell, recording: Recording, air: Mapping[str, float], problems: int,
               host_s: float) -> CellRates:
    """The row of a cell from its recording, its air rates (``air_rates``), its link problems and
    its wall-clock time."""
    fc, uwb, execution = (_Block(recording, b) for b in ("fc", "profile_uwb", "profile_exec"))
    p2p_hz = fc.rate("fc.p2pRx")
    frames = uwb.count("sitl.uwbRx") - uwb.count("sitl.otherRx")
    tdoa_hz = frames / uwb.seconds - p2p_hz
    return CellRates(
        cell.variant, cell.drones, cell.mode, cell.anchors, cell.policy, fc.seconds,
        control_rate_hz=fc.rate("fc.lawRuns"), uwb_rx_hz=uwb.rate("sitl.uwbRx"), tdoa_rx_hz=tdoa_hz,
        p2p_rx_hz=p2p_hz, p2p_norm_hz=p2p_hz / cell.drones, uwb_event_hz=uwb.rate("sitl.radioEvents"),
        dut_tx_hz=uwb.rate("sitl.txCount"), control_statscnt_hz=fc.mean("fc.controlRate"),
        p2p_statscnt_hz=fc.mean("fc.P2PRate"), air_frames_hz=air["air_frames_hz"],
        air_collision_hz=air["air_collision_hz"], air_half_duplex_hz=air["air_half_duplex_hz"],
        air_bernoulli_hz=air["air_bernoulli_hz"], air_burst_hz=air["air_burst_hz"],
        air_loss_total_hz=air["air_loss_total_hz"],
        lat_mean_us=execution.interval_mean("fc.latMean", "fc.latCount"),
        lat_p99_us=fc.final("fc.latP99"), lat_max_us=uwb.final("fc.latMax"),
        afc_mean_us=execution.final("fc.afcMean"), afc_max_us=execution.final("fc.afcMax"),
        ral_mean_us=execution.final("fc.ralMean"), ral_max_us=execution.final("fc.ralMax"),
        link_problems=problems, host_s=host_s)


# -- outputs ---------------------------------------------------------------------------------------
def write_csv(rows: Sequence[CellRates], path: Path) -> Path:
    with path.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(list(COLUMNS))
        writer.writerows([list(dataclasses.astuple(r)) for r in rows])
    return path


RATES_TABLE = ("drones", "mode", "anchors", "p2p_policy", "control_rate_hz", "uwb_rx_hz", "tdoa_rx_hz",
               "p2p_rx_hz", "p2p_norm_hz", "uwb_event_hz", "air_collision_hz", "air_loss_total_hz",
               "lat_mean_us", "lat_p99_us", "lat_max_us", "afc_mean_us", "afc_max_us")


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return "n/a" if math.isnan(value) else f"{value:.1f}"
    return str(value)


def rates_markdown(rows: Sequence[CellRates], duration_s: float) -> str:
    lines = [
        "# Control and UWB rates per cell (`make profile`; thesis §3.6.2, Fig. 3.10)",
        "",
        f"SITL DUT in lockstep; each cell {WARMUP_S:g} s of warm-up, then {duration_s:g} s measured "
        "(virtual time). Rates are differences of the DUT's monotonic counters over the measured "
        "interval of DUT time; the air's collisions and losses come from the emulated world over the same "
        "virtual interval, at every listener (anchors and drones). The latency mean is over the measured "
        "interval; its p99 and max and the execution times are the DUT's statistics since boot, read at the "
        "end of the run. The execution times are HOST CPU times of "
        "the SITL process, not the Crazyflie's: the MCU's cost is the PIL table (`make pil`, cpu_load.md).",
        "",
        *markdown_table(RATES_TABLE, ([_fmt(getattr(r, c)) for c in RATES_TABLE] for r in rows)),
        "",
        "## Columns of rates.csv",
        "",
        *markdown_table(("column", "meaning (unit)"), COLUMNS.items()),
    ]
    return "\n".join(lines) + "\n"


__all__ = ["COLUMNS", "LOG_BLOCKS", "RATES_TABLE", "THESIS", "CellRates", "air_rates", "cell_rates",
           "rates_markdown", "write_csv"]
