# SPDX-License-Identifier: GPL-3.0-or-later
"""Oracle: the reference TDoA engine, fed with the DUT's reception stream, recovers the geometry.

Every frame the emulated world delivers to the DUT is decoded with the codecs and processed by
:class:`emulator.tdoa_engine.TdoaEngine` exactly as the TDoA3 tag's receive callback would (P2P
frames only count in stRx). Scenario ``lps_static``: 8 anchors, the DUT stationary among three
P2P-broadcasting neighbours.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field

import pytest

from emulator.channel import NOISE_FREE
from emulator.clock import ClockParams
from emulator.codecs import decode_frame
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.constants import DW_TICK_HZ, MASK32, MASK40, METERS_PER_TICK
from emulator.device import anchor_name
from emulator.scenario import Scenario, load_scenario
from emulator.tdoa_engine import REMOTE_RX_MAX_AGE_MARGIN, TdoaEngine
from emulator.world import Reception, World

SCENARIO = "lps_static"
WRAP40_S = (MASK40 + 1) / DW_TICK_HZ / (1 - 10e-6)
"""Longest possible period of a 40-bit DW1000 counter (slowest clock, -10 ppm): 17.21 s."""
STALE_GAP = MASK32 - REMOTE_RX_MAX_AGE_MARGIN
"""Tag-side gap from which upstream (PR #1705) rejects a candidate as a 32-bit alias."""


@dataclass
class Sample:
    """One measurement: error against the geometry and what its quantisation bound needs."""

    anchor_ids: tuple[int, int]
    error_ticks: float
    true_diff_m: float
    delta_an_ticks: int
    """tof_ArAn + trunc32(tx_An - rx_Ar^An): Ar's TX to An's TX in An ticks, as the engine used it."""
    rx_ticks: int
    tag_gap_ticks: int
    """trunc40(rx_An^T - rx_Ar^T): how long before An's packet the tag got Ar's."""


@dataclass
class Fed:
    """What feeding one reception stream into an engine produced."""

    samples: list[Sample] = field(default_factory=list)
    tdoa3: int = 0
    reliable: int = 0
    rx_ticks: list[int] = field(default_factory=list)
    tx_stamps: dict[int, list[int]] = field(default_factory=dict)
    seqs: dict[int, list[int]] = field(default_factory=dict)


@dataclass(frozen=True)
class Stream:
    """The DUT's receptions of one run and the true geometry they come from."""

    receptions: list[Reception]
    tag: tuple[float, float, float]
    anchors: dict[int, tuple[float, float, float]]


def record(world: World, t_end_s: float) -> Stream:
    """Run ``world`` to ``t_end_s``: what the DUT received, where it and the anchors are."""
    receptions = world.advance(t_end_s)
    truth = world.truth()
    anchors = {int(name[1:]): position for name, position in truth.anchors.items()}
    return Stream(receptions, truth.agents[world.dut_name], anchors)


def feed(stream: Stream, engine: TdoaEngine) -> Fed:
    """Process the DUT's receptions with ``engine`` as the TDoA3 tag's receive callback does."""
    tag, anchors = stream.tag, stream.anchors
    fed = Fed()
    for rec in stream.receptions:
        frame = decode_frame(rec.frame)
        now_ms = int(rec.t_s * 1000)
        measurement = engine.process_frame(rec.rx_ticks, frame, now_ms)
        fed.rx_ticks.append(rec.rx_ticks)
        body = frame.body
        if not isinstance(body, Tdoa3Packet):
            continue
        fed.tdoa3 += 1
        fed.reliable += engine.last_reliable
        fed.tx_stamps.setdefault(frame.header.source_id, []).append(body.tx_time)
        fed.seqs.setdefault(frame.header.source_id, []).append(body.seq)
        if measurement is None:
            continue
        ar, an = measurement.anchor_ids
        true_diff = math.dist(tag, anchors[an]) - math.dist(tag, anchors[ar])
        slot_an = engine.storage.get_create(an, now_ms)[0]
        slot_ar = engine.storage.get_create(ar, now_ms)[0]
        delta_an = slot_an.tof(ar, now_ms) + ((body.tx_time - slot_an.remote_rx_time(ar, now_ms)) & MASK32)
        fed.samples.append(Sample(
            (ar, an), (measurement.distance_diff - true_diff) / METERS_PER_TICK, true_diff, delta_an,
            rec.rx_ticks, (rec.rx_ticks - slot_ar.rx_time) & MASK40,
        ))
    return fed


def _intervals(stamps: list[int]) -> list[int]:
    return [(b - a) & MASK32 for a, b in itertools.pairwise(stamps)]


@pytest.fixture(scope="module")
def noise_free() -> tuple[Scenario, World, Fed]:
    """17.3 s, longer than any 40-bit period, noise-free channel, constant drifts within +-10 ppm."""
    scenario = dataclasses.replace(load_scenario(SCENARIO), clocks=ClockParams(max_drift_ppm=10.0))
    world = World(scenario, seed=1, channel=NOISE_FREE)
    return scenario, world, feed(record(world, WRAP40_S + 0.1), TdoaEngine())


def test_noise_free_stream_covers_drift_wraps_and_every_pair(noise_free: tuple[Scenario, World, Fed]) -> None:
    scenario, world, fed = noise_free
    ids = [a.id for a in scenario.anchors.anchors]
    drifts = [world.truth().clocks[anchor_name(i)].drift_ppm for i in ids]
    assert all(abs(d) <= 10.0 for d in drifts)
    assert max(drifts) - min(drifts) > 10.0
    wraps40 = [k for k in range(1, len(fed.rx_ticks)) if fed.rx_ticks[k] < fed.rx_ticks[k - 1]]
    assert len(wraps40) == 1  # the DUT's 40-bit counter wrapped once in the run
    assert any(s.rx_ticks < fed.rx_ticks[wraps40[0] - 1] for s in fed.samples[-100:])
    for i in ids:
        stamps = fed.tx_stamps[i]
        assert sum(b < a for a, b in itertools.pairwise(stamps)) > 200  # 32-bit wraps
        # the DUT heard every packet of every anchor, which the bound below relies on
        assert all((b - a) & 0x7F == 1 for a, b in itertools.pairwise(fed.seqs[i]))
    assert {s.anchor_ids for s in fed.samples} == {(r, n) for r in ids for n in ids if r != n}
    assert len(fed.samples) > 0.99 * fed.tdoa3


def test_noise_free_distance_differences_are_geometric(noise_free: tuple[Scenario, World, Fed]) -> None:
    """Every measurement equals |p_T - p_An| - |p_T - p_Ar| up to timestamp quantisation.

    Stamps are whole ticks (1 tick = 4.69 mm). Error terms of one measurement, in ticks:

    - rx_An^T and rx_Ar^T: rounding, 0.5 each;
    - rx_Ar^An: rounding, 0.5 (times cc ~ 1);
    - tof_ArAn: the anchors measure it by two-way exchange like the node firmware,
      ``(trunc32(rx - own_tx) - int(trunc32(remote_tx - remote_rx) * cc)) // 2``: two roundings
      (0.5 + 0.5), the int() truncation (1), the anchor's clock-correction error over the remote's
      turnaround R (R / D_min, with R at most the longest TX interval D_max), halved, then the
      floor division (0.5): E_tof = (2 + D_max / D_min) / 2 + 0.5;
    - the tag's clock correction: each candidate has two rounded RX stamps over one An interval
      (>= D_min), the filter output is a convex mix of candidates, so |dcc| <= 1 / D_min; it scales
      Delta_An (Ar's TX to An's TX in An ticks, taken from the engine's storage): Delta_An / D_min;
    - the conversion of the TDoA to int64 (truncation toward zero): < 1;
    - the tag's drift scales the result (ticks of the tag, converted with the nominal F): |d| * ppm.

    D_min / D_max are the shortest / longest TX intervals of any anchor in the run. The bound is
    a worst case; the RMS is asserted below one tick, the issue's "within one tick".
    """
    _, world, fed = noise_free
    intervals = [d for i in fed.tx_stamps for d in _intervals(fed.tx_stamps[i])]
    d_min, d_max = min(intervals), max(intervals)
    tag_ppm = abs(world.truth().clocks[world.dut_name].drift_ppm)
    cc_max = 1 + 2e-5
    e_tof = (0.5 + 0.5 * cc_max + 1.0 + d_max / d_min) / 2 + 0.5
    worst = 0.0
    for s in fed.samples:
        bound = (1.0 + cc_max * (0.5 + e_tof) + s.delta_an_ticks / d_min + 1.0
                 + abs(s.true_diff_m) / METERS_PER_TICK * (tag_ppm * 1e-6 + 2**-23))
        assert abs(s.error_ticks) <= bound, s
        worst = max(worst, bound)
    errors = [s.error_ticks for s in fed.samples]
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    assert rms < 1.0
    assert worst < 8.0  # the bound itself stays a few ticks (about 6 here)


@pytest.mark.parametrize("variant", ["p1", "p2", "p3", "p4"])
def test_default_channel_keeps_clock_correction_reliable(variant: str) -> None:
    """At least 70 % of the DUT's TDoA3 packets give a reliable clock-correction sample.

    The default channel has RX noise, outliers, loss and collisions. Alongside, the engine of the
    facts is compared with the upstream stale-remote rejection (PR #1705): every gross error
    (> 10 m) of the former is a 32-bit alias, an Ar packet a full wrap older than An's.
    """
    stream = record(World(load_scenario(SCENARIO, variant)), 6.0)
    fed = feed(stream, TdoaEngine())
    # The calibrated channel (docs/uwb_realism.md §2): the tag re-arms its receiver 1.2 ms after each
    # frame and shares the air with 300 P2P frames/s, so it gets about 160 of the 390 anchor frames/s
    # (1500 in 6 s before the calibration); its losses leave more gaps between an anchor's packets.
    assert fed.tdoa3 > 800
    assert fed.reliable / fed.tdoa3 >= 0.70
    gross = [s for s in fed.samples if abs(s.error_ticks) * METERS_PER_TICK > 10.0]
    assert all(s.tag_gap_ticks >= STALE_GAP for s in gross)
    upstream = TdoaEngine(reject_stale_remote=True)
    checked = feed(stream, upstream)
    assert upstream.stats.remote_rx_wrap_rejected >= len(gross)
    assert not [s for s in checked.samples if s.tag_gap_ticks >= STALE_GAP]
