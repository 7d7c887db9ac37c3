# SPDX-License-Identifier: GPL-3.0-or-later
"""The ``none`` DUT kind: run a scenario's emulated world with NO drone under test, and say so.

Used by ``hil run --dut none`` (:data:`hil.dut.registry.NONE`): it exercises the anchors,
neighbours and channel exactly as a closed-loop run would (the DUT's receiver stays at its start
position and never transmits), and reports what the DUT would have received. No firmware runs,
so no budget is evaluated.

The run is recorded like a closed-loop run, into ``<record dir>/<scenario>[_<variant>].mcap``
(provenance ``dut`` = ``none``): the truth of every agent at 100 Hz, the frames the DUT's radio
would have received (``/uwb/injected``), the scenario events and the bench's note on ``/events``,
the formation targets and the scenario file. There are no DUT topics and no ``/budgets``.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from emulator.device import DeviceId
from emulator.scenario import Scenario
from emulator.world import World
from hil.dut.base import DutInfo
from hil.dut.registry import NONE
from hil.recording import Recorder, RunClock
from hil.recording.writer import RecordTap
from hil.runner import (
    TRUTH_PERIOD_S,
    event_text,
    formation_targets,
    provenance,
    scenario_text,
)

WINDOW_S = 0.01
"""Virtual time advanced per step, as the lockstep scheduler does."""
NOTE = "DUT none: the emulated world alone; no firmware runs, no budget is judged"
"""The bench's event at t = 0 of a world-only recording."""


@dataclass(frozen=True)
class WorldOnlyRun:
    """What a world-only run did: its summary for the terminal and the recording it wrote."""

    summary: str
    path: Path


def _ns(t_s: float) -> int:
    return max(0, round(t_s * 1e9))


def run_world_only(source: str | Path, scenario: Scenario, seed: int | None, path: Path,
                   progress: Callable[[float, float], None], live: RecordTap | None = None,
                   overwrite: bool = False) -> WorldOnlyRun:
    """Run the world for the scenario's duration and record it to ``path`` (a finished recording
    there is replaced only with ``overwrite``, as for ``hil run``); ``source`` is the name or path
    ``scenario`` was loaded from (its file goes into the recording); ``live`` also gets the records
    (``hil run --live``)."""
    world = World(scenario, seed=seed)
    run_seed = scenario.seed if seed is None else seed
    path.parent.mkdir(parents=True, exist_ok=True)
    info = DutInfo(NONE.provenance, NONE.spec, "none (no firmware runs)", NONE.features)
    received: Counter[str] = Counter()
    started = time.perf_counter()
    steps = max(1, round(scenario.duration_s / WINDOW_S))
    with Recorder(path, provenance(scenario, run_seed, info), RunClock.start("virtual"),
                  overwrite=overwrite, tap=live) as recorder:
        recorder.formation(formation_targets(scenario))
        recorder.scenario(scenario_text(source))
        recorder.metadata("bench", {"window_s": repr(WINDOW_S), "truth_period_s": repr(TRUTH_PERIOD_S)})
        recorder.event(0, "bench", NOTE)
        events = list(scenario.events)
        next_truth = 0.0

        def record_due(t_s: float) -> None:
            """The scenario events and the truth samples due by ``t_s``."""
            nonlocal next_truth
            while events and events[0].t_s <= t_s + 1e-9:
                event = events.pop(0)
                recorder.event(_ns(event.t_s), "scenario", event_text(scenario, event))
            while next_truth <= t_s + 1e-9:
                for agent, xyz in world.agent_positions().items():
                    recorder.truth(_ns(next_truth), agent, xyz)
                next_truth += TRUTH_PERIOD_S

        record_due(0.0)
        for k in range(1, steps + 1):
            t = min(scenario.duration_s, k * WINDOW_S)
            for reception in world.advance(t):
                received["P2P" if DeviceId.parse(reception.sender).kind == "agent" else "TDoA3"] += 1
                recorder.injected(_ns(reception.t_s), reception.receiver, reception.sender,
                                  reception.rx_ticks, reception.frame)
            record_due(t)
            progress(t, scenario.duration_s)
        recorder.run_end(covered_s=scenario.duration_s, duration_s=scenario.duration_s)
    wall = time.perf_counter() - started
    stats = world.stats
    sent = Counter({"anchor": 0, "agent": 0})
    for name, count in stats.frames_sent.items():
        sent[DeviceId.parse(name).kind] += count
    losses = ", ".join(f"{cause} {count}" for cause, count in stats.losses.items())
    label = scenario.name + (f"/{scenario.variant}" if scenario.variant else "")
    return WorldOnlyRun("\n".join((
        f"{label}: {scenario.duration_s:g} s of virtual time in {wall:.2f} s of host time "
        f"(real-time factor {scenario.duration_s / wall:.0f}x), recorded to {path}",
        f"  frames sent (warm-up included): anchors {sent['anchor']}, emulated drones {sent['agent']}",
        f"  received by the DUT's radio at {scenario.dut.name}: TDoA3 {received['TDoA3']}, "
        f"P2P {received['P2P']}",
        f"  receptions lost at all listeners: {losses}",
    )), path)
