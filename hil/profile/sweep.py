# SPDX-License-Identifier: GPL-3.0-or-later
"""The sweep: each cell one :func:`hil.runner.run_scenario` (its own cf-sitl on a free port,
recorded to ``<out>/recordings``, no report PNGs) of WARMUP_S + ``duration`` virtual seconds, on
``jobs`` worker processes, with the progress of all of them; and :func:`run_profile`, the sweep and
its outputs."""

from __future__ import annotations

import copy
import math
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from queue import Queue

from emulator.world import World, WorldStats
from hil.dut.sitl import build_sitl
from hil.profile.cells import MEASURE_S, SCENARIO, WARMUP_S, Cell, ProfileError, cells, check_cell, select
from hil.profile.cpu import PIL_SHIFT, cpu_markdown, pil_instructions
from hil.profile.plot import plot_fig_3_10
from hil.profile.rates import LOG_BLOCKS, CellRates, air_rates, cell_rates, rates_markdown, write_csv
from hil.recording import Recording
from hil.runner import RunOptions, run_scenario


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
              queue: Queue[tuple[int, float | None]], sitl_binary: Path | None) -> CellRates:
    check_cell(cell)
    snapshot = _WorldSnapshot(WARMUP_S)
    options = RunOptions(dut="sitl", record_dir=record_dir, report=False,
                         progress=_CellProgress(queue, index), on_world=snapshot,
                         extra_log_blocks=LOG_BLOCKS, duration_s=WARMUP_S + duration_s, overwrite=True,
                         sitl_binary=sitl_binary)
    result = run_scenario(SCENARIO, cell.variant, options)
    if result.failure or snapshot.stats is None or result.world_stats is None:
        raise ProfileError(f"{cell.variant}: {result.failure or 'the run ended before the warm-up'}")
    air = air_rates(snapshot.stats, result.world_stats, result.virtual_s - snapshot.t_s)
    return cell_rates(cell, Recording.open(result.path), air, len(result.problems), result.host_s)


# -- the sweep -------------------------------------------------------------------------------------
def sweep(todo: Sequence[Cell], out: Path, duration_s: float, jobs: int,
          progress: Callable[[float, float], None] | None,
          sitl_binary: Path | None = None) -> tuple[list[CellRates], list[str]]:
    """Run the cells on ``jobs`` processes (on ``sitl_binary``, or the bench's own cf-sitl); (rows of
    the cells that ran, in order; failures)."""
    if sitl_binary is None:
        build_sitl()  # once, before the workers would all try
    run_s = WARMUP_S + duration_s
    total = run_s * len(todo)
    done = dict.fromkeys(range(len(todo)), 0.0)
    spawn = multiprocessing.get_context("spawn")
    with spawn.Manager() as manager, ProcessPoolExecutor(jobs, mp_context=spawn) as pool:
        queue: Queue[tuple[int, float | None]] = manager.Queue()
        futures: list[Future[CellRates]] = []
        for index, cell in enumerate(todo):
            future = pool.submit(_run_cell, cell, index, out / "recordings", duration_s, queue, sitl_binary)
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
    sitl_binary: Path | None = None
    """The cf-sitl build to profile instead of the bench's own (``--sitl-binary``)."""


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
    rows, failures = sweep(todo, options.out, options.duration_s, options.jobs, progress, options.sitl_binary)
    rates_md, cpu_md = rates_markdown(rows, options.duration_s), cpu_markdown(rows, insns)
    written = [write_csv(rows, options.out / "rates.csv")]
    for name, text in (("rates.md", rates_md), ("cpu_load.md", cpu_md)):
        path = options.out / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    if rows:
        written.append(plot_fig_3_10(rows, options.out / "fig_3_10.png"))
    return ProfileResult(rows, failures, written, rates_md + "\n" + cpu_md)


__all__ = ["ProfileOptions", "ProfileResult", "run_profile", "sweep"]
