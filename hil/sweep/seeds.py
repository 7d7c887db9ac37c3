# SPDX-License-Identifier: GPL-3.0-or-later
"""One seeded run of a sweep (:func:`run_seed`, what a worker process or a Ray task executes) and the
local pool that runs them on every core (:func:`run_local`).

Each run is :func:`hil.runner.run_scenario` with the seed as ``RunOptions.seed`` (the scenario seed
every random draw of the emulated world and of cf-sitl comes from, as ``hil run --seed``), recorded
into a directory of its own (``SeedTask.work_dir``), without the report's plots. On the ``sitl`` DUT
each run starts its own cf-sitl, which binds a port the kernel picks (``--port 0``,
hil.dut.sitl), so parallel runs never share a port or a process. A run that raises is a run that did
not complete: its seed says why, and the sweep goes on.
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from hil.budgets.evaluate import BudgetResult, evaluate
from hil.recording import Recording
from hil.runner import RunOptions, prepare, run_scenario
from hil.sweep.stats import SeedRun, SeedValue

LOCAL_RAY = "local"
"""``--ray local``: a Ray cluster started on this machine for the sweep (what the tests use)."""
Ship = Literal["path", "bytes"]
"""How a run's recording comes back: its path (the sweep reads the same file system), or its bytes
(a Ray node elsewhere; the node's copy is deleted)."""


@dataclass(frozen=True)
class SeedTask:
    """Everything one seeded run needs, picklable for a worker process or a Ray task."""

    scenario: str
    """A scenario name, or the absolute path of a scenario file."""
    variant: str | None
    seed: int
    dut: str
    budget_dir: Path
    work_dir: Path | None
    """This run's own directory (absolute): its recording and cflib's TOC cache; None: a new temporary
    directory on the node that runs it (a Ray cluster's node)."""
    sitl_binary: Path | None = None
    ship: Ship = "path"
    keep: bool = True
    """Whether the recording may be wanted (``--keep-worst`` > 0); if not, it is deleted at once."""


def _value(result: BudgetResult) -> SeedValue:
    return SeedValue(result.value, result.verdict, result.samples, result.reason)


def _failed(task: SeedTask, work_dir: Path, why: str, started: float) -> SeedRun:
    shutil.rmtree(work_dir, ignore_errors=True)
    return SeedRun(task.variant, task.seed, why, {}, time.perf_counter() - started)


def run_seed(task: SeedTask) -> SeedRun:
    """Run one seed: every applicable budget's value (statistical ones measured on the recording the
    run wrote), and the recording as ``task.ship`` says when ``task.keep``."""
    started = time.perf_counter()
    work_dir = task.work_dir or Path(tempfile.mkdtemp(prefix=f"hil-sweep-{task.seed}-"))
    options = RunOptions(dut=task.dut, record_dir=work_dir, seed=task.seed, budget_dir=task.budget_dir,
                         report=False, overwrite=True, sitl_binary=task.sitl_binary)
    try:
        _, budgets, _ = prepare(task.scenario, task.variant, task.budget_dir, task.seed)
        result = run_scenario(task.scenario, task.variant, options)
        statistical = [b for b in budgets if b.over_seeds is not None]
        results = list(result.results)
        if result.failure is None and statistical:
            results += evaluate(Recording.open(result.path), statistical, over_seeds=True)
    except Exception as error:  # one seed's crash is that seed's result, not the sweep's
        return _failed(task, work_dir, f"{type(error).__name__}: {error}", started)
    values = {r.budget.name: _value(r) for r in results}
    host_s = time.perf_counter() - started
    if not task.keep:
        shutil.rmtree(work_dir, ignore_errors=True)
        return SeedRun(task.variant, task.seed, result.failure, values, host_s)
    if task.ship == "bytes":
        data = result.path.read_bytes()
        shutil.rmtree(work_dir, ignore_errors=True)
        return SeedRun(task.variant, task.seed, result.failure, values, host_s, data=data)
    return SeedRun(task.variant, task.seed, result.failure, values, host_s, recording=result.path)


def run_local(tasks: Sequence[SeedTask], jobs: int, done: Callable[[SeedRun], None]) -> None:
    """Run ``tasks`` on ``jobs`` worker processes, handing each result to ``done`` as it finishes (a
    worker that dies is its seed's failure)."""
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(jobs, mp_context=spawn) as pool:
        futures: dict[Future[SeedRun], SeedTask] = {pool.submit(run_seed, task): task for task in tasks}
        for future in as_completed(futures):
            error = future.exception()
            if error is None:
                done(future.result())
            else:
                task = futures[future]
                done(SeedRun(task.variant, task.seed, f"worker process: {type(error).__name__}: {error}", {}))


__all__ = ["LOCAL_RAY", "SeedTask", "Ship", "run_local", "run_seed"]
