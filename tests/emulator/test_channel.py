# SPDX-License-Identifier: GPL-3.0-or-later
"""Channel model: default noise against the ranging and clock-correction budgets, loss models,
independent seeded streams, air-time collisions and half duplex."""

import dataclasses

import numpy as np
import pytest

from emulator.channel import NOISE_FREE, AirFrame, AirSpace, Channel, ChannelParams, NlosLink
from emulator.constants import DW_TICK_HZ, METERS_PER_TICK

DEFAULT = ChannelParams()


def _errors(params: ChannelParams, n: int, tx: str = "A1", rx: str = "0x26", seed: int = 1) -> np.ndarray:
    link = Channel(params, seed).link(tx, rx)
    return np.array([link.error_ticks(params.rx_noise_ticks) for _ in range(n)])


def test_default_noise_gives_a_few_cm_per_stamp() -> None:
    # White (5 ticks at 3 m) and correlated (4 ticks) noise: about 3 cm per RX stamp. The TDoA noise
    # the tag's engine makes of it (4-6 cm, docs/uwb_realism.md §2) is tests/hil/test_channel_report.py's.
    errors = _errors(DEFAULT, 20000)
    per_stamp_m = np.median(np.abs(errors)) / 0.6745 * METERS_PER_TICK
    assert 0.02 < per_stamp_m < 0.04


def test_default_noise_keeps_consecutive_clock_ratios_inside_the_tag_gate() -> None:
    # Tag clock correction: ratio of two consecutive 20 ms intervals of one anchor must stay within
    # 3e-8 of the filtered value (docs/lps_tdoa3.md §4 step 4): the ratio error is (e2 - e1) / interval.
    errors = _errors(DEFAULT, 20001)
    interval_ticks = 0.020 * DW_TICK_HZ
    ratio_error = np.diff(errors) / interval_ticks
    inside = np.mean(np.abs(ratio_error) < 3e-8)
    assert inside > 0.99
    assert inside < 1.0  # the outliers do fall outside: the gate is exercised


def test_noise_free_channel_has_no_error_and_no_loss() -> None:
    link = Channel(NOISE_FREE, 3).link("A0", "A1")
    assert all(link.error_ticks(0.0) == 0.0 for _ in range(1000))
    assert all(link.loss() is None for _ in range(1000))


def test_nlos_bias_is_per_directed_link() -> None:
    params = dataclasses.replace(NOISE_FREE, nlos=(NlosLink("A2", "0x26", 0.47),))
    channel = Channel(params, 0)
    assert channel.link("A2", "0x26").error_ticks(0.0) == pytest.approx(0.47 / METERS_PER_TICK)
    assert channel.link("0x26", "A2").error_ticks(0.0) == 0.0


def test_bernoulli_loss_rate() -> None:
    params = dataclasses.replace(NOISE_FREE, loss_probability=0.2)
    link = Channel(params, 9).link("A0", "A3")
    lost = [link.loss() for _ in range(20000)]
    assert all(c in (None, "bernoulli") for c in lost)
    assert np.mean([c is not None for c in lost]) == pytest.approx(0.2, abs=0.015)


def test_gilbert_elliott_losses_come_in_bursts() -> None:
    params = dataclasses.replace(NOISE_FREE, burst_enter_probability=0.02, burst_exit_probability=0.2,
                                 burst_loss_probability=1.0)
    link = Channel(params, 4).link("0x17", "0x26")
    lost = np.array([link.loss() == "burst" for _ in range(50000)])
    # stationary share of the bad state: enter / (enter + exit)
    assert lost.mean() == pytest.approx(0.02 / 0.22, rel=0.2)
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]]))))[::2]
    assert runs.mean() == pytest.approx(1 / 0.2, rel=0.2)  # mean burst length 1 / exit


def test_outliers_are_heavy_tailed_and_rare() -> None:
    params = dataclasses.replace(NOISE_FREE, outlier_probability=0.05, outlier_scale_m=0.3)
    errors = _errors(params, 20000)
    assert np.mean(errors != 0.0) == pytest.approx(0.05, abs=0.01)
    sizes = np.abs(errors[errors != 0.0]) * METERS_PER_TICK
    assert np.max(sizes) > 10 * np.median(sizes)  # Student-t with 2 dof: a heavy tail


def test_streams_are_seeded_and_independent() -> None:
    a = [Channel(DEFAULT, 7).link("A0", "A1").error_ticks(5.0) for _ in range(3)]
    assert a == [Channel(DEFAULT, 7).link("A0", "A1").error_ticks(5.0) for _ in range(3)]
    assert _errors(DEFAULT, 50, seed=7).tolist() != _errors(DEFAULT, 50, seed=8).tolist()
    assert _errors(DEFAULT, 50, "A0", "A1").tolist() != _errors(DEFAULT, 50, "A0", "A2").tolist()
    # Switching the outliers off leaves the Bernoulli draws exactly as they were.
    with_outliers = Channel(DEFAULT, 5).link("A0", "A1")
    without = Channel(dataclasses.replace(DEFAULT, outlier_probability=0.0), 5).link("A0", "A1")
    assert [with_outliers.loss() for _ in range(3000)] == [without.loss() for _ in range(3000)]


def test_airtime_matches_6m8_bitrate_and_preamble() -> None:
    p2p = DEFAULT.airtime_s(35)
    assert p2p == pytest.approx(128 * 1017.63e-9 + 8 * 1017.63e-9 + 21 / 850e3 + 37 * 8 / 6.8e6)
    assert DEFAULT.shr_s + DEFAULT.after_rmarker_s(35) == pytest.approx(p2p)


def _frame(sender: str, start: float, length_s: float = 200e-6, lead_s: float = 400e-6) -> AirFrame:
    return AirFrame(sender, start - lead_s, start, start + 140e-6, start + length_s)


def _space() -> AirSpace:
    return AirSpace(max_prop_s=1e-7, enabled=True)


def _no_prop(tx: str, rx: str) -> float:
    return 0.0


DEVICES = ("A0", "A1", "0x26", "0x17")


def test_overlapping_frames_collide_at_third_receivers() -> None:
    space = _space()
    first, second = _frame("A0", 0.0), _frame("A1", 150e-6)
    space.add(first, DEVICES, _no_prop)
    space.add(second, DEVICES, _no_prop)
    for rx in ("0x26", "0x17"):
        assert first.lost[rx] == "collision"
        assert second.lost[rx] == "collision"


def test_separated_frames_do_not_collide() -> None:
    space = _space()
    first, second = _frame("A0", 0.0), _frame("A1", 1e-3)
    space.add(first, DEVICES, _no_prop)
    space.add(second, DEVICES, _no_prop)
    assert first.lost == {} and second.lost == {}


def test_a_device_setting_up_or_sending_hears_nothing() -> None:
    space = _space()
    # A1 sets up its TX 400 us before sending: A0's frame lands in that window.
    first, second = _frame("A0", 0.0), _frame("A1", 300e-6)
    space.add(first, DEVICES, _no_prop)
    space.add(second, DEVICES, _no_prop)
    assert first.lost["A1"] == "half_duplex"
    assert "A0" not in second.lost  # A0 was listening again when A1's frame arrived
    assert "0x26" not in first.lost  # no overlap in air time: third receivers get both


def test_collisions_can_be_switched_off() -> None:
    space = AirSpace(max_prop_s=1e-7, enabled=False)
    first, second = _frame("A0", 0.0), _frame("A1", 50e-6)
    space.add(first, DEVICES, _no_prop)
    space.add(second, DEVICES, _no_prop)
    assert first.lost == {} and second.lost == {}


def test_released_frames_are_no_longer_compared() -> None:
    space = _space()
    first = _frame("A0", 0.0)
    space.add(first, DEVICES, _no_prop)
    space.release(1.0)
    late = _frame("A1", 100e-6)
    space.add(late, DEVICES, _no_prop)
    assert late.lost == {}


def test_channel_table_errors_name_the_field() -> None:
    with pytest.raises(ValueError, match=r"channel\.loss_probability"):
        ChannelParams.from_table({"loss_probability": 1.5}, "x.toml")
    with pytest.raises(ValueError, match=r"channel\.nlos\[0\]\.tx"):
        ChannelParams.from_table({"nlos": [{"tx": "B3", "rx": "A1", "bias_m": 0.1}]}, "x.toml")


def test_nlos_links_name_devices_as_the_world_does() -> None:
    params = ChannelParams.from_table({"nlos": [{"tx": "A2", "rx": "0x2a", "bias_m": 0.47}]}, "x.toml")
    assert params.nlos == (NlosLink("A2", "0x2A", 0.47),)
    assert Channel(params, 1).link("A2", "0x2A").bias_ticks == pytest.approx(0.47 / METERS_PER_TICK)
