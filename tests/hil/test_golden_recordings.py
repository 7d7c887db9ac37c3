# SPDX-License-Identifier: GPL-3.0-or-later
"""Golden-recording regression: the emulator, re-run with a recording's seed and fed the recorded
DUT transmissions and setpoints (through the same plant), regenerates exactly the injected frame
bytes, RX stamps and times of the recording. Any change of the world's output shows up here."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import pytest

from emulator.scenario import load_scenario
from emulator.world import World
from hil.flight import dut_body, neighbour_positions
from hil.link import frames as lf
from hil.recording import Recording

GOLDEN = Path(__file__).resolve().parents[2] / "recordings" / "golden_afc_converge.mcap"


@pytest.mark.replay
def test_golden_recording_regenerates_the_injected_frames() -> None:
    if not GOLDEN.exists():
        pytest.fail(f"{GOLDEN.name} is missing: run `make record`")
    rec = Recording.open(GOLDEN)
    prov = rec.provenance
    assert prov["dut"] == "sitl"
    variant = None if prov["variant"] == "base" else prov["variant"]
    sc = load_scenario(prov["scenario"], variant)
    window = float(rec.metadata("bench")["window_s"])
    end_s = float(rec.metadata("trim")["end_s"])
    plant = dut_body(sc, int(prov["seed"]), lambda: neighbour_positions(world))
    world = World(sc, seed=int(prov["seed"]), dut_position=plant.position,
                  dut_attitude=lambda t: plant.body(t).attitude)

    setpoints = defaultdict(list)
    for row in rec.setpoints():
        k = round(float(row["t_s"]) / window)
        kind = lf.SetpointKind(int(row["mode"]))
        if kind == lf.SetpointKind.POSITION:
            v, hold, z = (float(row["x"]), float(row["y"]), float(row["z"])), False, 0.0
        else:
            v = (float(row["vx"]), float(row["vy"]), float(row["vz"]))
            hold, z = sc.formation.d == 2, float(row["z"])
        setpoints[k].append(lf.Setpoint(int(row["seq"]), int(row["dut_time_us"]), kind, 0, hold, v, z))
    estimates = defaultdict(list)  # the DUT's log samples, which its flying body's controller flies on
    for block in rec.log_blocks():
        t_log, dut_ms, columns = rec.log(block)
        for row, (t_s, ms) in enumerate(zip(t_log, dut_ms, strict=True)):
            values = {name: float(column[row]) for name, column in columns.items()}
            estimates[round(float(t_s) / window)].append((int(ms), values))  # in each block's order
    transmissions = defaultdict(list)
    for frame in rec.dut_p2p():
        transmissions[max(1, -(-frame.t_ns // round(window * 1e9)))].append(frame)
    recorded = [(f.t_ns, f.sender, f.rx_ticks, f.data) for f in rec.injected()]

    regenerated = []
    world.agent_positions()  # as the runner records the truth
    steps = int(end_s / window + 1e-9) - 1
    for k in range(1, steps + 1):
        t_end = k * window
        frames = world.advance(t_end)
        regenerated += [(max(0, round(r.t_s * 1e9)), r.sender, r.rx_ticks, r.frame) for r in frames]
        for frame in transmissions[k]:
            world.inject_tx(frame.t_ns * 1e-9, world.dut_name, frame.data)
        for setpoint in setpoints[k]:
            plant.apply(t_end, setpoint)
        for ms, values in estimates[k]:
            plant.estimate(t_end, ms * 1e-3, values)  # lockstep: DUT time 0 is bench time 0
        plant.commit(t_end)
        world.agent_positions()
    inside = [r for r in recorded if r[0] <= round(steps * window * 1e9)]
    assert len(inside) > 500  # about 650 with the calibrated channel's receiver turnaround (1000+ before)
    assert len(regenerated) == len(inside)
    pairs = zip(regenerated, inside, strict=True)
    first = next((i for i, (a, b) in enumerate(pairs) if a != b), None)
    assert first is None, (regenerated[first], inside[first])
