# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil channel-report``: the default channel, run from the emulator alone on lps_static (the DUT at
p1 among the 8 anchors, the neighbours' radios off, as the published figures' tag), gives each
statistic of docs/uwb_realism.md §2-5 within its stated tolerance, with the scenario's seed.

Tolerances (hil.channel_report.Statistic.low/high): TDoA noise 0.035-0.07 m (published 4-6 cm);
largest static pair offset 0.03-0.2 m (published up to about 0.1 m: the factor 2 covers the 56
pairs' largest of a spread sized for the flight figure); per-pair bias spread in flight 0.05-0.2 m
(published roughly 0.1 m); gross share <= 1 % (published well under 1 %); TDoA rate 150-250/s
(published about 200/s); clock drift within 20 ppm. With the thesis's P2P policy and 3 neighbours
(rates_p2p_vs_hybrid n4_p2p) the tag's P2P and UWB receive rates are within 30 % of the thesis's
≈425/s and ≈550/s (Fig. 3.10), which the defaults' capture of the first-locked frame and the short
P2P turnaround are calibrated on: the symmetric capture alone, or the TDoA3 frame's turnaround after
P2P frames too, give about 260 and 210 P2P frames/s. About 12 s.
"""

from __future__ import annotations

import pytest

from emulator.scenario import load_scenario
from hil.channel_report import report
from hil.cli import main


def test_default_channel_reproduces_the_published_lps_statistics() -> None:
    rows = {row.key: row for row in report(load_scenario("lps_static", "p1"), 10.0, anchors_only=True)}
    assert set(rows) == {"tdoa_noise_m", "static_offset_max_m", "bias_spread_m", "gross_share",
                         "tdoa_rate_hz", "max_drift_ppm", "collision_share", "p2p_rate_hz", "p2p_loss_share",
                         "uwb_rx_hz"}
    outside = {key: row.value for key, row in rows.items() if not row.ok}
    assert not outside
    assert rows["tdoa_rate_hz"].value == pytest.approx(200.0, rel=0.25)
    assert rows["tdoa_noise_m"].value == pytest.approx(0.05, rel=0.3)
    assert rows["bias_spread_m"].value == pytest.approx(0.1, rel=0.5)
    assert rows["static_offset_max_m"].value < 0.15  # published up to about 0.1 m (0.17 before the resizing)
    assert rows["p2p_rate_hz"].value == 0.0 and rows["uwb_rx_hz"].value > rows["tdoa_rate_hz"].value


def test_the_thesis_swarm_gives_the_thesis_p2p_and_uwb_rates() -> None:
    rows = {row.key: row for row in report(load_scenario("rates_p2p_vs_hybrid", "n4_p2p"), 5.0)}
    for key, thesis in (("p2p_rate_hz", 425.0), ("uwb_rx_hz", 550.0)):
        assert rows[key].ok and rows[key].low == pytest.approx(0.7 * thesis), (key, rows[key].value)
    assert rows["p2p_loss_share"].value > 0.3  # the neighbours flood the air: most P2P frames are lost


def test_with_the_scenario_p2p_at_100_hz_the_tag_keeps_most_frames() -> None:
    rows = {row.key: row for row in report(load_scenario("lps_static", "p1"), 5.0)}
    assert rows["tdoa_rate_hz"].ok
    assert 150.0 < rows["p2p_rate_hz"].value < 300.0  # 3 neighbours at 100 Hz (1.2 ms turnaround: 157)


def test_the_command_prints_each_statistic_beside_its_source(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["channel-report", "lps_static", "--variant", "p1", "--seconds", "3", "--seed", "5"])
    out = capsys.readouterr().out
    assert out.startswith("channel of lps_static/p1, seed 5: 3 s static + 3 s flight, with the scenario's")
    assert out.count("docs/uwb_realism.md §2") == 5
    assert out.count("thesis §3.6.2, Fig. 3.10") == 2
    assert code in (0, 1)
