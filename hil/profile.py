# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil profile`` (``make profile``): the control-rate sweep of the thesis's §3.6.2 / Fig. 3.10 on
the SITL drone in lockstep, and the CPU load it implies on the Crazyflie's STM32F405.

Cells: the variants of ``fixtures/scenarios/profile.toml``, drones {1, 2, 4, 5} x DUT mode {hybrid,
p2p} x anchors {4, 8} x P2P TX policy {rate (100 Hz), thesis (on every radio event)}. Each cell is one
:func:`hil.runner.run_scenario` (its own cf-sitl on a free port, recorded to ``<out>/recordings``, no
report PNGs) of WARMUP_S + ``duration`` virtual seconds; the cells run on ``jobs`` worker processes.
Everything is measured after the warm-up, from the recording: rates are differences of the DUT's
monotonic counters over the measured interval of DUT time, the air's collisions and losses
differences of the emulated world's counters over the same virtual interval.

Outputs in ``<out>``: ``rates.csv`` (one row per cell; COLUMNS documents each column and its unit),
``rates.md`` (the same as a table, with the column documentation), ``cpu_load.md`` (rates x PIL
instructions per call / 168 MHz) and ``fig_3_10.png`` (:mod:`hil.profile_plot`).
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import importlib
import math
import multiprocessing
import re
import subprocess
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from queue import Queue
from types import ModuleType

import numpy as np

from emulator.scenario import load_scenario
from emulator.types import FloatArray
from emulator.world import World, WorldStats
from hil.dut.sitl import build_sitl
from hil.profile_plot import plot_fig_3_10
from hil.recording import Recording
from hil.report.tables import markdown_table
from hil.runner import RunOptions, run_scenario

SCENARIO = "profile"
CELL_NAME = re.compile(r"n(?P<drones>\d+)_(?P<mode>hybrid|p2p)_a(?P<anchors>\d+)_(?P<policy>rate|thesis)")
"""Variant names of the profile scenario: n<drones>_<mode>_a<anchors>_<policy>."""
WARMUP_S = 2.0
"""Virtual seconds before the measurement: four 500 ms statsCnt windows (the first averages since
boot) and the EKF's first fixes."""
MEASURE_S = 10.0
"""Default measured virtual seconds per cell."""
LOG_BLOCKS: Mapping[str, tuple[int, tuple[str, ...]]] = {
    "profile_uwb": (100, ("sitl.uwbRx", "sitl.otherRx", "sitl.radioEvents", "sitl.txCount", "fc.latMax")),
    "profile_exec": (500, ("fc.latCount", "fc.latMean", "fc.afcMean", "fc.afcMax", "fc.ralMean",
                           "fc.ralMax")),
}
"""The profile's log blocks besides the runner's (20 and 24 bytes of values; fc.lawRuns, fc.p2pRx,
fc.latP99 and the statsCnt rates are in the runner's ``fc`` block; fc.latCount is with fc.latMean so
that the two are sampled together)."""
CORE_HZ = 168e6
REPO = Path(__file__).resolve().parents[1]
PIL_DIR = REPO / "firmware" / "pil"
PIL_ELF = REPO / "build" / "fw" / "pil" / "pil.elf"
PIL_SHIFT = 7
"""firmware/pil/pil.mk's PIL_ICOUNT_SHIFT (``make profile`` passes the make variable)."""
PIL_QEMU = "qemu-system-arm"
PIL_TIMEOUT_S = 60.0
PIL_CALLS = {
    "hybrid": (("law execution", "control_rate_hz", "afc5"), ("P2P frame", "p2p_rx_hz", "p2p_store"),
               ("TDoA3 frame", "tdoa_rx_hz", "tdoa3")),
    "p2p": (("P2P frame + law", "p2p_rx_hz", "p2p_law"), ("TDoA3 frame", "tdoa_rx_hz", "tdoa3")),
}
"""Per DUT mode, the calls the core makes: (what, rate column, PIL case). Hybrid runs the law at every
UWB event and stores P2P frames; p2p runs the law inside the P2P frame's handling (one call, the
PIL case p2p_law)."""


class ProfileError(RuntimeError):
    """A cell or the PIL run failed; the message names it."""


@dataclass(frozen=True)
class Cell:
    """One cell of the sweep: a variant of the profile scenario."""

    variant: str
    drones: int
    mode: str
    anchors: int
    policy: str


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


def cells() -> list[Cell]:
    """Every cell of the profile scenario, in the file's order, from the variant names (loading each
    variant would take seconds; the worker checks the name against the loaded variant)."""
    found = []
    for variant in load_scenario(SCENARIO).variants:
        match = CELL_NAME.fullmatch(variant)
        if match is None:
            raise ProfileError(f"{SCENARIO}.toml: variant {variant!r} is not named {CELL_NAME.pattern}")
        drones, mode, anchors, policy = match["drones"], match["mode"], match["anchors"], match["policy"]
        found.append(Cell(variant, int(drones), mode, int(anchors), policy))
    return found


def _check_cell(cell: Cell) -> None:
    """The variant is what its name says."""
    sc = load_scenario(SCENARIO, cell.variant)
    loaded = Cell(cell.variant, len(sc.present), sc.dut.mode, len(sc.anchors.anchors), sc.p2p.policy)
    if loaded != cell:
        raise ProfileError(f"{SCENARIO}.toml: variant {cell.variant!r} is {loaded}, not what its name says")


def select(all_cells: Iterable[Cell], drones: Sequence[int] | None = None, modes: Sequence[str] | None = None,
           anchors: Sequence[int] | None = None, policies: Sequence[str] | None = None) -> list[Cell]:
    """The cells matching every given filter (None: any value)."""
    def keep(value: object, wanted: Sequence[object] | None) -> bool:
        return wanted is None or value in wanted

    return [c for c in all_cells if keep(c.drones, drones) and keep(c.mode, modes)
            and keep(c.anchors, anchors) and keep(c.policy, policies)]


# -- PIL ------------------------------------------------------------------------------------------
def _pil_module() -> ModuleType:
    """firmware/pil/pil_run.py, the harness runner and parser tests/firmware/test_pil.py uses."""
    if str(PIL_DIR) not in sys.path:
        sys.path.insert(0, str(PIL_DIR))
    return importlib.import_module("pil_run")


def pil_instructions(shift: int = PIL_SHIFT) -> dict[str, int]:
    """Instructions per call of every PIL case: builds the harness (make pil-build, a no-op when up
    to date) and runs it under QEMU -icount."""
    done = subprocess.run(["make", "-s", "pil-build"], cwd=REPO, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise ProfileError(f"make pil-build failed:\n{done.stdout}{done.stderr}")
    pil = _pil_module()
    try:
        run = pil.parse_uart(pil.run_qemu(pil.qemu_command(PIL_QEMU, PIL_ELF, shift), PIL_TIMEOUT_S))
    except pil.PilError as error:
        raise ProfileError(f"PIL: {error}") from None
    return {case.name: int(case.insns) for case in run.cases}


# -- one cell (in a worker process) ---------------------------------------------------------------
class _CellProgress:
    """A cell's progress for the parent's loop: its virtual time from the worker (once per virtual
    second), and that it ended (the future's done-callback, in the parent, either way it ended)."""

    def __init__(self, queue: Queue[tuple[int, float | None]], index: int) -> None:
        self.queue = queue
        self.index = index
        self.sent = 0

    def __call__(self, t: float, total: float) -> None:
        second = math.floor(t + 1e-9)
        if second > self.sent or t >= total:
            self.sent = second
            self.queue.put((self.index, t))

    def finished(self, _future: Future[CellRates]) -> None:
        self.queue.put((self.index, None))


class _WorldSnapshot:
    """The world's counters at the first window ending at or after ``from_s``."""

    def __init__(self, from_s: float) -> None:
        self.from_s = from_s
        self.t_s = math.nan
        self.stats: WorldStats | None = None

    def __call__(self, t_end: float, world: World) -> None:
        if self.stats is None and t_end >= self.from_s - 1e-9:
            self.stats = copy.deepcopy(world.stats)
            self.t_s = t_end


def _run_cell(cell: Cell, index: int, record_dir: Path, duration_s: float,
              queue: Queue[tuple[int, float | None]]) -> CellRates:
    _check_cell(cell)
    snapshot = _WorldSnapshot(WARMUP_S)
    options = RunOptions(dut="sitl", record_dir=record_dir, report=False,
                         progress=_CellProgress(queue, index), on_world=snapshot,
                         extra_log_blocks=LOG_BLOCKS, duration_s=WARMUP_S + duration_s)
    result = run_scenario(SCENARIO, cell.variant, options)
    if result.failure or snapshot.stats is None or result.world_stats is None:
        raise ProfileError(f"{cell.variant}: {result.failure or 'the run ended before the warm-up'}")
    air = _air_rates(snapshot.stats, result.world_stats, result.virtual_s - snapshot.t_s)
    return _cell_rates(cell, Recording.open(result.path), air, len(result.problems), result.host_s)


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


def _air_rates(start: WorldStats, end: WorldStats, seconds: float) -> dict[str, float]:
    """The world's frames on the air and lost receptions per cause, per virtual second."""
    def per_s(now: int, before: int) -> float:
        return (now - before) / seconds

    rates = {f"air_{cause}_hz": per_s(end.losses[cause], start.losses[cause]) for cause in end.losses}
    rates["air_frames_hz"] = per_s(sum(end.frames_sent.values()), sum(start.frames_sent.values()))
    rates["air_loss_total_hz"] = per_s(sum(end.losses.values()), sum(start.losses.values()))
    return rates


def _cell_rates(cell: Cell, recording: Recording, air: Mapping[str, float], problems: int,
                host_s: float) -> CellRates:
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


# -- the sweep -------------------------------------------------------------------------------------
def sweep(todo: Sequence[Cell], out: Path, duration_s: float, jobs: int,
          progress: Callable[[float, float], None] | None) -> tuple[list[CellRates], list[str]]:
    """Run the cells on ``jobs`` processes; (rows of the cells that ran, in order; failures)."""
    build_sitl()  # once, before the workers would all try
    run_s = WARMUP_S + duration_s
    total = run_s * len(todo)
    done = dict.fromkeys(range(len(todo)), 0.0)
    spawn = multiprocessing.get_context("spawn")
    with spawn.Manager() as manager, ProcessPoolExecutor(jobs, mp_context=spawn) as pool:
        queue: Queue[tuple[int, float | None]] = manager.Queue()
        futures: list[Future[CellRates]] = []
        for index, cell in enumerate(todo):
            future = pool.submit(_run_cell, cell, index, out / "recordings", duration_s, queue)
            future.add_done_callback(_CellProgress(queue, index).finished)
            futures.append(future)
        finished, shown = 0, 0.0
        while finished < len(todo):
            index, t = queue.get()
            finished += t is None
            done[index] = run_s if t is None else max(done[index], t)
            if progress is not None and sum(done.values()) > shown:
                shown = sum(done.values())
                progress(shown, total)
    rows = [f.result() for f in futures if f.exception() is None]
    failures = [f"{cell.variant}: {f.exception()}" for cell, f in zip(todo, futures, strict=True)
                if f.exception() is not None]
    return rows, failures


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


def _cpu_terms(row: CellRates, insns: Mapping[str, int]) -> list[tuple[str, float, str, int]]:
    """(what, calls/s, PIL case, instructions per call) of every call kind of the row's mode."""
    calls = PIL_CALLS[row.mode]
    return [(what, float(getattr(row, column)), case, insns[case]) for what, column, case in calls]


def cpu_share(row: CellRates, insns: Mapping[str, int]) -> float:
    """Share of a 168 MHz Cortex-M4 at one instruction per cycle: sum of rate x instructions / 168e6."""
    return sum(rate * count for _, rate, _, count in _cpu_terms(row, insns)) / CORE_HZ


def _share_tables(rows: Sequence[CellRates], insns: Mapping[str, int]) -> list[str]:
    """Per (anchors, policy): a row per mode, a column per swarm size, the CPU share in each."""
    lines: list[str] = []
    for anchors, policy in sorted({(r.anchors, r.p2p_policy) for r in rows}):
        group = [r for r in rows if (r.anchors, r.p2p_policy) == (anchors, policy)]
        sizes = sorted({r.drones for r in group})
        share = {(r.mode, r.drones): cpu_share(r, insns) for r in group}
        body = [[mode] + [f"{100.0 * share[mode, n]:.2f} %" if (mode, n) in share else "-" for n in sizes]
                for mode in sorted({r.mode for r in group})]
        lines += ["", f"## {anchors} anchors, P2P policy {policy}: share of the CPU per swarm size", "",
                  *markdown_table(["mode", *(f"{n} drone{'s' * (n > 1)}" for n in sizes)], body)]
    return lines


def _terms_text(row: CellRates, insns: Mapping[str, int]) -> str:
    return "; ".join(f"{what} {rate:.0f}/s x {count} ({case})" for what, rate, case, count in
                     _cpu_terms(row, insns))


def cpu_markdown(rows: Sequence[CellRates], insns: Mapping[str, int]) -> str:
    lines = [
        "# CPU load of the firmware core on the Crazyflie's STM32F405 (issue 5 §3)",
        "",
        "share = sum over the core's call kinds of (calls/s measured by `make profile`) x (instructions "
        "per call from the PIL harness, `make pil`: QEMU netduinoplus2 under -icount) / 168e6, ASSUMING "
        "one instruction per cycle at 168 MHz. A real Cortex-M4 needs more (loads 2 cycles, taken branches "
        "2-4, flash wait states; the PIL table says typically 1.2-2x): read the shares as lower bounds.",
        "",
        "Call kinds: hybrid mode runs the law at every UWB event (PIL `afc5`) and stores each P2P frame "
        "(`p2p_store`); p2p mode runs the law inside the P2P frame's handling (`p2p_law`); both decode "
        "every TDoA3 anchor frame (`tdoa3`, 7 remotes: with 4 anchors the frames carry 3, so it is an "
        "upper estimate there). `afc5` is the 5-drone law with 4 neighbours; the square4 cells' law has 3. "
        "Not included: the TDoA engine and EKF update per anchor frame and the rest of the Crazyflie "
        "firmware (stabilizer, radio, ...), and with 1 or 2 drones the law's RAL attempt for the formation "
        "neighbours that are absent (refused early: too few known neighbours).",
        "",
        "PIL instructions per call: " + ", ".join(f"{case} {count}" for case, count in sorted(insns.items())),
    ]
    lines += _share_tables(rows, insns)
    lines += ["", "## Terms per cell (calls/s x instructions per call)", ""]
    lines += markdown_table(("cell", "share", "terms"), ([r.variant, f"{100.0 * cpu_share(r, insns):.2f} %",
                                                            _terms_text(r, insns)] for r in rows))
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class ProfileOptions:
    out: Path = Path("out/profile")
    duration_s: float = MEASURE_S
    jobs: int = 2
    drones: Sequence[int] | None = None
    modes: Sequence[str] | None = None
    anchors: Sequence[int] | None = None
    policies: Sequence[str] | None = None
    pil_shift: int = PIL_SHIFT


@dataclass(frozen=True)
class ProfileResult:
    rows: list[CellRates]
    failures: list[str]
    written: list[Path]
    tables: str


def run_profile(options: ProfileOptions, progress: Callable[[float, float], None] | None) -> ProfileResult:
    """The sweep and its outputs. The PIL costs are taken first (nothing runs when they cannot be)."""
    todo = select(cells(), options.drones, options.modes, options.anchors, options.policies)
    if not todo:
        raise ProfileError("no cell matches the filters")
    if not options.duration_s > 0.0 or options.jobs < 1:
        raise ProfileError("--duration must be > 0 and --jobs >= 1")
    insns = pil_instructions(options.pil_shift)
    options.out.mkdir(parents=True, exist_ok=True)
    rows, failures = sweep(todo, options.out, options.duration_s, options.jobs, progress)
    rates_md, cpu_md = rates_markdown(rows, options.duration_s), cpu_markdown(rows, insns)
    written = [write_csv(rows, options.out / "rates.csv")]
    for name, text in (("rates.md", rates_md), ("cpu_load.md", cpu_md)):
        path = options.out / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    if rows:
        written.append(plot_fig_3_10(rows, options.out / "fig_3_10.png"))
    return ProfileResult(rows, failures, written, rates_md + "\n" + cpu_md)


__all__ = ["COLUMNS", "LOG_BLOCKS", "MEASURE_S", "WARMUP_S", "Cell", "CellRates", "ProfileError",
           "ProfileOptions", "ProfileResult", "cells", "cpu_markdown", "cpu_share", "pil_instructions",
           "rates_markdown", "run_profile", "select", "sweep", "write_csv"]
