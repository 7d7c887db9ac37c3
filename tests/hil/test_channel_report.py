# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil channel-report``: the default channel, run from the emulator alone on lps_static (the DUT at
p1 among the 8 anchors, the neighbours' radios off, as the published figures' tag), gives each
statistic of docs/uwb_realism.md §2-5 within its stated tolerance, with the scenario's seed.

Tolerances (hil.channel_report.Statistic.low/high): TDoA noise 0.035-0.07 m (published 4-6 cm);
largest static pair offset 0.03-0.2 m (published up to about 0.1 m: the factor 2 covers the 56
pairs' largest of a spread sized for the flight figure); per-pair bias spread in flight 0.05-0.2 m
(published roughly 0.1 m); gross share <= 1 % (published well under 1 %); TDoA rate 150-250/s
(published about 200/s); clock drift within 20 ppm. About 3 s.
"""

from __future__ import annotations

import pytest

from emulator.scenario import load_scenario
from hil.channel_report import report
from hil.cli import main


def test_default_channel_reproduces_the_published_lps_statistics() -> None:
    rows = {row.key: row for row in report(load_scenario("lps_static", "p1"), 10.0, anchors_only=True)}
    assert set(rows) == {"tdoa_noise_m", "static_offset_max_m", "bias_spread_m", "gross_share",
                         "tdoa_rate_hz", "max_drift_ppm", "collision_share"}
    outside = {key: row.value for key, row in rows.items() if not row.ok}
    assert not outside
    assert rows["tdoa_rate_hz"].value == pytest.approx(200.0, rel=0.25)
    assert rows["tdoa_noise_m"].value == pytest.approx(0.05, rel=0.3)
    assert rows["bias_spread_m"].value == pytest.approx(0.1, rel=0.5)


def test_the_command_prints_each_statistic_beside_its_source(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["channel-report", "lps_static", "--variant", "p1", "--seconds", "3", "--seed", "5"])
    out = capsys.readouterr().out
    assert out.startswith("channel of lps_static/p1, seed 5: 3 s static + 3 s flight, with the scenario's")
    assert out.count("docs/uwb_realism.md §2") == 5
    assert code in (0, 1)
