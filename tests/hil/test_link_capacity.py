# SPDX-License-Identifier: GPL-3.0-or-later
"""Link capacity: the packet counts of LINK_FRAMES.md §7 and the refusal of a scenario that cannot
fit the link of its DUT kind."""

from __future__ import annotations

import dataclasses

import pytest

from emulator.anchors import load_anchor_layout
from emulator.scenario import P2pSpec, load_scenario
from hil.cli import main
from hil.dut.registry import live_kind
from hil.link import capacity as lc
from hil.runner import LOG_BLOCKS, bench_log_blocks

LOG_HZ = sum(1000.0 / period for period, _ in LOG_BLOCKS.values())
REALTIME_LOG_HZ = sum(1000.0 / period for period, _ in bench_log_blocks(lockstep=False).values())
"""What the bench logs on a real-time link (the state block at 50 Hz)."""


@pytest.mark.parametrize(("anchors", "packets"), [(4, 2), (6, 3), (8, 3), (9, 4)])
def test_packets_per_anchor_frame(anchors: int, packets: int) -> None:
    """LINK_FRAMES.md §7 (form 3): 8 anchors take 3 packets per frame, 9 (8 entries) take 4."""
    assert lc.anchor_packets(anchors) == packets


def test_the_spec_table_eight_anchors_four_neighbours() -> None:
    sc = load_scenario("ral_drift", "with_ral")
    sc = dataclasses.replace(sc, p2p=P2pSpec("rate", 50.0, 0.002))
    need = lc.needed(sc, lc.RADIO, None, log_hz=0.0, dut_tx_hz=0.0, version=2)
    # 8 anchors, each hearing 7: 400/8 = 50 Hz, 3 packets each, plus 4 x 50 Hz P2P: 1400 down, plus
    # the body state at 100 Hz in 2 packets (PLANT_STATE)
    assert need.down == pytest.approx(1400.0 + 200.0)


def test_the_spec_table_four_anchors_three_neighbours() -> None:
    sc = load_scenario("afc_converge")
    sc = dataclasses.replace(sc, anchors=load_anchor_layout("cage4"), p2p=P2pSpec("rate", 50.0, 0.002))
    need = lc.needed(sc, lc.RADIO, None, log_hz=0.0, dut_tx_hz=0.0, version=2)
    # 4 anchors, each hearing 3: 400/4 = 100 -> clamped 50 Hz, 2 packets each, plus 3 x 50 Hz P2P: 550 down,
    # plus PLANT_STATE's 200
    assert need.down == pytest.approx(550.0 + 200.0)


def test_a_scenario_that_cannot_fit_the_radio_is_refused_with_the_numbers() -> None:
    sc = load_scenario("ral_drift", "with_ral")
    need = lc.needed(sc, live_kind("radio://0/80/2M").link, None, log_hz=110.0, dut_tx_hz=100.0)
    assert need.fits is False
    with pytest.raises(lc.LinkCapacityError, match=r"needs \d+ CRTP packets/s .* carries about 500"):
        lc.check(need)
    over_udp = lc.needed(sc, live_kind("sitl").link, 0.01, log_hz=110.0, dut_tx_hz=100.0)
    assert over_udp.fits is True
    lc.check(over_udp)


def test_a_link_without_a_figure_is_not_judged() -> None:
    sc = load_scenario("afc_converge")
    need = lc.needed(sc, live_kind("serial:///dev/ttyUSB0").link, None, log_hz=110.0, dut_tx_hz=100.0)
    assert need.fits is None
    assert "no capacity figure" in need.describe()
    lc.check(need)


def test_the_bench_speaks_version_3_on_every_link_but_udp() -> None:
    assert lc.link_version(lc.UDP) == 2
    assert {lc.link_version(link) for link in (lc.RADIO, lc.USB, lc.SERIAL)} == {3}


@pytest.mark.parametrize(("anchors", "low", "high"), [("cage4", 1.2, 1.6), ("cage8", 2.4, 2.9)])
def test_version_3_cost_is_measured_on_the_scenarios_frames(anchors: str, low: float, high: float) -> None:
    """LINK_FRAMES.md §3.2: about 1.2 packets per TDoA3 frame with 4 anchors (v2: 2), 2.4 with 8 (v2: 3)
    on the channel of docs/uwb_realism.md §1. The calibrated channel (§7) delivers fewer of each
    anchor's packets to the DUT (same frame lengths, 96 bytes with 8 anchors), so the delta against
    the anchor's previous frame spans more change and is longer: 1.47 and 2.74."""
    sc = dataclasses.replace(load_scenario("lps_static", "p1"), anchors=load_anchor_layout(anchors))
    cost = lc.measured_anchor_packets(sc)
    assert low <= cost.packets <= high
    assert cost.packets < lc.measured_anchor_packets(sc, 2).packets


@pytest.mark.parametrize(("name", "variant"), [("lps_static", "hw"), ("ral_drift", "hw_with_ral")])
def test_the_hw_variants_fit_the_radio_only_with_version_3(name: str, variant: str) -> None:
    sc = load_scenario(name, variant)
    link = live_kind("radio://0/80/2M").link
    assert lc.needed(sc, link, None, REALTIME_LOG_HZ, lc.dut_tx_hz(sc), version=2).fits is False
    need = lc.needed(sc, link, None, REALTIME_LOG_HZ, lc.dut_tx_hz(sc))
    assert need.version == 3 and need.fits is True
    lc.check(need)


def test_linkbudget_prints_each_link_in_both_versions(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["linkbudget", "lps_static", "--variant", "hw"]) == 0
    out = capsys.readouterr().out.splitlines()
    radio = [line.split() for line in out if line.startswith("radio ")]
    assert [(r[3], r[-1]) for r in radio] == [("v2", "NO"), ("v3", "yes")]
    links = {line.split()[0] for line in out if line.split()[-1] in ("yes", "NO", "judged")}
    assert links >= {"udp", "radio", "usb", "serial"}
