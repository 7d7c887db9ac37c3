# SPDX-License-Identifier: GPL-3.0-or-later
"""Closed-loop bench throughput, run by ``make bench``: prints figures, asserts nothing about time.

One run of ral_drift/with_ral (60 s of virtual time) through cf-sitl in lockstep, with recording,
exactly as ``hil run`` does it (with the scenario's plant, the flying one by default). Reported
from that one run (host time, time.perf_counter):

- real-time factor: virtual seconds per host second, DUT start, recording and budgets included;
  target >= 4x;
- recorder overhead: host time the loop's thread spends in recorder calls (validation and
  hand-over) over the rest of the run's host time; target <= 10 %. The feeder thread that hands
  the queue to the writer process is in the bench process too, and takes the GIL for its batches:
  that cost is inside the rest of the run, so inside the real-time factor. Printed beside it: the
  CPU time of the recorder's writer process (protobuf, MCAP records, compression, file writes),
  which runs beside the bench on the other core;
- budget evaluation: host time to open the run's 60 s recording and judge every budget on it.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from emulator.scenario import load_scenario
from hil.budgets.evaluate import evaluate
from hil.budgets.spec import load_budget_dir
from hil.recording import Recording
from hil.runner import RunOptions, run_scenario

RTF_TARGET = 4.0
OVERHEAD_TARGET = 0.10


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        result = run_scenario("ral_drift", "with_ral", RunOptions(record_dir=Path(tmp), report=False))
        if result.failure:
            raise SystemExit(f"bench_bench: {result.failure}")
        overhead = result.recorder_s / (result.host_s - result.recorder_s)
        size = result.path.stat().st_size
        started = time.perf_counter()
        results = evaluate(Recording.open(result.path), load_budget_dir())
        judged = time.perf_counter() - started
    plant = load_scenario("ral_drift", "with_ral").plant
    print(f"ral_drift/with_ral through cf-sitl ({plant} plant, lockstep, 10 ms windows, {size / 1e6:.1f} MB "
          "recorded):")
    print(f"  real-time factor   {result.real_time_factor:6.1f}x   ({result.virtual_s:g} s virtual in "
          f"{result.host_s:.2f} s host; target >= {RTF_TARGET:g}x)")
    print(f"  recorder overhead  {overhead * 100:6.1f} %   ({result.recorder_s:.2f} s host in recorder "
          f"calls; target <= {OVERHEAD_TARGET * 100:g} %)")
    print(f"  writer process     {result.recorder_writer_s:6.2f} s   CPU, beside the bench (its start "
          f"included)")
    print(f"  budget evaluation  {judged:6.2f} s   ({len(results)} budgets judged on the 60 s recording)")


if __name__ == "__main__":
    main()
