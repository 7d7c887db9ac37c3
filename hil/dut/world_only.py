# SPDX-License-Identifier: GPL-3.0-or-later
"""The ``none`` DUT kind: run a scenario's emulated world with NO drone under test, and say so.

Used by ``hil run --dut none`` (:data:`hil.dut.registry.NONE`): it exercises the anchors,
neighbours and channel exactly as a closed-loop run would (the DUT's receiver stays at its start
position and never transmits), and reports what the DUT would have received. No firmware runs,
so no budget is evaluated.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable

from emulator.device import DeviceId
from emulator.scenario import Scenario
from emulator.world import World

WINDOW_S = 0.01
"""Virtual time advanced per step, as the lockstep scheduler does."""


def run_world_only(scenario: Scenario, seed: int | None, progress: Callable[[float, float], None]) -> str:
    """Run the world for the scenario's duration; return a summary for the terminal."""
    world = World(scenario, seed=seed)
    received: Counter[str] = Counter()
    started = time.perf_counter()
    steps = max(1, round(scenario.duration_s / WINDOW_S))
    for k in range(1, steps + 1):
        t = min(scenario.duration_s, k * WINDOW_S)
        for reception in world.advance(t):
            received["P2P" if DeviceId.parse(reception.sender).kind == "agent" else "TDoA3"] += 1
        progress(t, scenario.duration_s)
    wall = time.perf_counter() - started
    stats = world.stats
    sent = Counter({"anchor": 0, "agent": 0})
    for name, count in stats.frames_sent.items():
        sent[DeviceId.parse(name).kind] += count
    losses = ", ".join(f"{cause} {count}" for cause, count in stats.losses.items())
    label = scenario.name + (f"/{scenario.variant}" if scenario.variant else "")
    return "\n".join((
        f"{label}: {scenario.duration_s:g} s of virtual time in {wall:.2f} s of host time "
        f"(real-time factor {scenario.duration_s / wall:.0f}x)",
        f"  frames sent (warm-up included): anchors {sent['anchor']}, emulated drones {sent['agent']}",
        f"  received by the DUT's radio at {scenario.dut.name}: TDoA3 {received['TDoA3']}, "
        f"P2P {received['P2P']}",
        f"  receptions lost at all listeners: {losses}",
    ))
