# SPDX-License-Identifier: GPL-3.0-or-later
"""Link capacity: the packet counts of LINK_FRAMES.md §7 and the refusal of a scenario that cannot
fit the link of its DUT kind."""

from __future__ import annotations

import dataclasses

import pytest

from emulator.anchors import load_anchor_layout
from emulator.scenario import P2pSpec, load_scenario
from hil.dut.registry import live_kind
from hil.link import capacity as lc


@pytest.mark.parametrize(("anchors", "packets"), [(4, 2), (6, 3), (8, 3), (9, 4)])
def test_packets_per_anchor_frame(anchors: int, packets: int) -> None:
    """LINK_FRAMES.md §7 (form 3): 8 anchors take 3 packets per frame, 9 (8 entries) take 4."""
    assert lc.anchor_packets(anchors) == packets


def test_the_spec_table_eight_anchors_four_neighbours() -> None:
    sc = load_scenario("ral_drift", "with_ral")
    sc = dataclasses.replace(sc, p2p=P2pSpec("rate", 50.0, 0.002))
    need = lc.needed(sc, lc.RADIO, None, log_hz=0.0, dut_tx_hz=0.0)
    # 8 anchors, each hearing 7: 400/8 = 50 Hz, 3 packets each, plus 4 x 50 Hz P2P: 1400 down
    assert need.down == pytest.approx(1400.0)


def test_the_spec_table_four_anchors_three_neighbours() -> None:
    sc = load_scenario("afc_converge")
    sc = dataclasses.replace(sc, anchors=load_anchor_layout("cage4"), p2p=P2pSpec("rate", 50.0, 0.002))
    need = lc.needed(sc, lc.RADIO, None, log_hz=0.0, dut_tx_hz=0.0)
    # 4 anchors, each hearing 3: 400/4 = 100 -> clamped 50 Hz, 2 packets each, plus 3 x 50 Hz P2P: 550 down
    assert need.down == pytest.approx(550.0)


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
