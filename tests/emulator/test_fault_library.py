# SPDX-License-Identifier: GPL-3.0-or-later
"""The fault library's mechanics (emulator.faults): scenario validation, anchors switched off and on,
late anchors, bursts of P2P loss and pinned clocks, on the shipped fault scenarios' worlds."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from emulator.anchor_radio import AnchorRadio
from emulator.clock import Dw1000Clock
from emulator.codecs import decode_frame
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.errors import FixtureError
from emulator.faults import Faults
from emulator.scenario import Scenario, load_scenario
from emulator.tdoa_engine import TdoaEngine
from emulator.world import Reception, World

SCENARIOS = Path(__file__).resolve().parents[2] / "fixtures" / "scenarios"


def _receptions(scenario: Scenario, until_s: float) -> list[Reception]:
    return World(scenario).advance(until_s)


def _listing(receptions: list[Reception], anchor: int) -> Counter[int]:
    """Per 250 ms bin (t // 0.25), the other anchors' packets that list ``anchor`` as a remote."""
    bins: Counter[int] = Counter()
    for r in receptions:
        if r.sender.startswith("A") and r.sender != f"A{anchor}":
            body = decode_frame(r.frame).body
            assert isinstance(body, Tdoa3Packet)
            if any(e.anchor_id == anchor for e in body.remotes):
                bins[int(r.t_s // 0.25)] += 1
    return bins


def test_an_anchor_switched_off_is_silent_and_the_others_list_it_for_one_to_two_seconds() -> None:
    received = _receptions(load_scenario("anchor_outage"), 16.0)  # anchor 6 off from 8 s to 14 s
    own = [r.t_s for r in received if r.sender == "A6"]
    assert own and not [t for t in own if 8.0 <= t < 14.0]
    listed = _listing(received, 6)
    # The others keep its last seq and RX stamp until a list update finds it unheard for a whole second.
    last = max(b for b in listed if b < 14 * 4) * 0.25
    assert 8.75 <= last < 10.0
    # Back on: it boots afresh (seq 1 first), and the others list it again within about a second.
    first_after = next(decode_frame(r.frame).body for r in received if r.sender == "A6" and r.t_s >= 14.0)
    assert isinstance(first_after, Tdoa3Packet) and first_after.seq == 1 and first_after.remotes == ()
    relisted = min(b for b in listed if b >= 14 * 4) * 0.25
    assert 14.0 <= relisted < 15.5


def test_a_late_anchor_is_unknown_to_everyone_until_it_boots() -> None:
    received = _receptions(load_scenario("late_anchor"), 10.0)  # anchor 6 powers up at 8 s
    own = [r.t_s for r in received if r.sender == "A6"]
    assert own and min(own) >= 8.0
    listed = _listing(received, 6)
    assert listed and min(listed) * 0.25 >= 8.0


def test_an_anchor_switched_off_for_good_never_transmits_again() -> None:
    clock = Dw1000Clock(0.0, 0.0, start_s=-1.0)
    rng = np.random.default_rng(1)
    radio = AnchorRadio(3, (0.0, 0.0, 0.0), clock, 0.0, rng, np.random.default_rng(2),
                        outages=[(0.5, math.inf)])
    while radio.next_setup_s < math.inf:
        assert radio.transmit().setup_s < 0.5
    radio.receive(0.6, 1234, 1, 5, 5000, ())  # off: nothing is heard either
    assert radio.context(1) is None


def test_p2p_bursts_drop_only_p2p_frames_in_their_windows_and_leave_every_other_draw() -> None:
    scenario = load_scenario("p2p_burst_loss")  # 90 % 13-14 s, 80 % 16-17.5 s, 100 % 20-20.4 s
    world = World(scenario)
    received = world.advance(21.0)
    p2p = Counter(int(r.t_s * 10) for r in received if not r.sender.startswith("A"))
    clean = [p2p[k] for k in range(110, 130)]
    assert min(clean) > 10  # 3 neighbours at 100 Hz in 0.1 s bins, less collisions and losses
    assert sum(p2p[k] for k in range(130, 140)) < 0.2 * sum(clean) / 2
    assert sum(p2p[k] for k in range(200, 204)) == 0
    assert world.stats.p2p_burst_losses > 0
    without = World(dataclasses.replace(scenario, faults=Faults())).advance(21.0)
    anchors_only = [r for r in received if r.sender.startswith("A")]
    assert anchors_only == [r for r in without if r.sender.startswith("A")]


def test_pinned_clocks_get_their_drift_and_the_others_keep_their_draw() -> None:
    scenario = load_scenario("clock_extremes")
    pinned = World(scenario)
    assert pinned.clock("A0").drift_at(5.0) == 20.0 and pinned.clock("A1").drift_at(5.0) == -20.0
    assert pinned.clock("0x26").drift_at(5.0) == 20.0
    free = World(dataclasses.replace(scenario, faults=Faults()))
    assert pinned.clock("A0").offset_ticks == free.clock("A0").offset_ticks
    assert abs(free.clock("A0").drift_at(5.0)) < 20.0


def test_at_the_extremes_only_anchors_within_20_ppm_of_the_tag_give_it_measurements() -> None:
    """40 ppm apart, a clock ratio is never accepted (docs/lps_tdoa3.md §4 step 4): the anchors do not
    list each other, and the tag at +20 ppm measures between the four +20 ppm anchors only."""
    received = _receptions(load_scenario("clock_extremes"), 6.0)
    engine = TdoaEngine()
    pairs = set()
    for r in received:
        measurement = engine.process_frame(r.rx_ticks, decode_frame(r.frame), int(r.t_s * 1000))
        if measurement is not None:
            pairs.add(frozenset(measurement.anchor_ids))
    used = set().union(*pairs)
    assert pairs and used == {0, 2, 5, 7}


def _write(tmp_path: Path, base: str, replace: str, by: str) -> Path:
    text = (SCENARIOS / f"{base}.toml").read_text(encoding="utf-8")
    assert replace in text
    path = tmp_path / f"{base}.toml"
    path.write_text(text.replace(replace, by), encoding="utf-8")
    return path


@pytest.mark.parametrize(("base", "replace", "by", "field", "reason"), [
    ("anchor_outage", "anchor = 6\n\n[[event]]", "anchor = 9\n\n[[event]]", "event[0].anchor",
     "must be an anchor id of layout 'cage8'"),
    ("anchor_outage", 'kind = "anchor_on"', 'kind = "anchor_off"', "event[1].kind", "already switched off"),
    ("late_anchor", "anchor = 6", 'anchor = 6\nagent = 1', "event[0].agent", "unknown key"),
    ("anchor_outage", "t_s = 14.0", "t_s = 7.0", "event[1].t_s", "time order"),
    ("anchor_outage", 'kind = "anchor_off"', 'kind = "anchor_of"', "event[0].kind", "must be one of"),
    ("p2p_burst_loss", "probability = 0.9", "probability = 0.0", "event[0].probability", "(0, 1]"),
    ("p2p_burst_loss", "duration_s = 0.4", "duration_s = 4.5", "event[2].duration_s", "after the run"),
    ("p2p_burst_loss", "probability = 1.0", "probability = 1.0\nagent = 7", "event[2].agent", ""),
    ("clock_extremes", "A0 = 20.0", "A9 = 20.0", "clocks.drift_ppm.A9", "not a device of this world"),
    ("clock_extremes", "A0 = 20.0", "A0 = 25.0", "clocks.drift_ppm.A0", "beyond clocks.max_drift_ppm"),
])
def test_fault_fields_are_checked_with_the_field_named(tmp_path: Path, base: str, replace: str, by: str,
                                                       field: str, reason: str) -> None:
    with pytest.raises(FixtureError) as raised:
        load_scenario(_write(tmp_path, base, replace, by))
    assert raised.value.field == field
    assert reason in raised.value.reason


def test_fault_events_are_told_on_the_timeline() -> None:
    timeline = load_scenario("anchor_outage").faults.timeline()
    assert timeline == [(8.0, "anchor_off A6"), (14.0, "anchor_on A6")]
    bursts = load_scenario("p2p_burst_loss").faults.timeline()
    assert bursts[0] == (13.0, "p2p_loss 1 s at p = 0.9 (every receiver)")
    assert load_scenario("late_anchor").faults.outages(6) == ((-math.inf, 8.0),)
