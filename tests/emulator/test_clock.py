# SPDX-License-Identifier: GPL-3.0-or-later
"""DW1000 clocks: tick rate and drift, 40/32-bit wrap-around, inverse, bounded reproducible walk."""

import math

import numpy as np
import pytest

from emulator.clock import ClockParams, Dw1000Clock
from emulator.constants import DW_TICK_HZ, MASK32, MASK40

WRAP40_S = (MASK40 + 1) / DW_TICK_HZ
WRAP32_S = (MASK32 + 1) / DW_TICK_HZ


def test_wrap_periods_match_the_facts() -> None:
    assert abs(WRAP40_S - 17.21) < 0.01
    assert abs(WRAP32_S - 0.0672) < 1e-4


def test_drift_sets_the_tick_rate() -> None:
    clock = Dw1000Clock(1000.0, 7.5)
    assert clock.ticks(1.0) - clock.ticks(0.0) == pytest.approx(DW_TICK_HZ * (1 + 7.5e-6), abs=1e-3)
    assert clock.ticks(0.0) == 1000.0


def test_40_bit_stamp_wraps_every_17_2_s() -> None:
    start = float(MASK40 - 1000)  # 1000 ticks before the wrap at t = 0
    clock = Dw1000Clock(start, 0.0)
    assert clock.stamp40(0.0) == MASK40 - 1000
    after = clock.stamp40(2000 / DW_TICK_HZ)
    assert after == 999  # MASK40 - 1000 + 2000 wrapped
    assert clock.stamp40(WRAP40_S) == clock.stamp40(0.0)


def test_on_air_stamp_is_the_low_32_bits_and_wraps_every_67_ms() -> None:
    clock = Dw1000Clock(12345.0, 0.0)
    for t in (0.0, 0.03, 0.07, 1.0, 16.0, 18.0):
        assert clock.stamp32(t) == clock.stamp40(t) & MASK32
    assert clock.stamp32(WRAP32_S) == clock.stamp32(0.0)
    assert clock.stamp40(WRAP32_S) != clock.stamp40(0.0)


def test_time_of_inverts_ticks_with_and_without_walk() -> None:
    steady = Dw1000Clock(5.0e11, -9.0, start_s=-3.0)
    walking = Dw1000Clock.draw(np.random.default_rng(3), ClockParams(walk_ppm_per_sqrt_s=0.05), start_s=-3.0)
    for clock in (steady, walking):
        for t in (-2.9, 0.0, 0.4, 13.7, 42.0):
            assert clock.time_of(clock.ticks(t)) == pytest.approx(t, abs=1e-13)


def test_random_walk_is_bounded_and_reflected() -> None:
    params = ClockParams(max_drift_ppm=2.0, walk_ppm_per_sqrt_s=0.5, walk_step_s=0.5)
    clock = Dw1000Clock.draw(np.random.default_rng(11), params)
    clock.ticks(5000.0)
    knots = np.array(clock.knots())
    assert np.all(np.abs(knots) <= 2.0)
    assert knots.std() > 0.5  # it does wander across the range
    assert abs(clock.drift_at(1234.5)) <= 2.0


def test_random_walk_is_reproducible_and_independent_of_query_order() -> None:
    params = ClockParams(walk_ppm_per_sqrt_s=0.01)
    forward = Dw1000Clock.draw(np.random.default_rng(5), params)
    backward = Dw1000Clock.draw(np.random.default_rng(5), params)
    times = [0.1, 3.3, 250.0, 999.9]
    first = [forward.ticks(t) for t in times]
    second = [backward.ticks(t) for t in reversed(times)][::-1]
    assert first == second
    other = Dw1000Clock.draw(np.random.default_rng(6), params)
    assert other.ticks(999.9) != first[-1]


def test_walk_changes_the_rate_slowly() -> None:
    clock = Dw1000Clock(0.0, 1.0, walk_ppm_per_sqrt_s=0.01, rng=np.random.default_rng(2))
    rate_0 = clock.ticks(0.02) - clock.ticks(0.0)
    rate_1 = clock.ticks(0.04) - clock.ticks(0.02)
    # consecutive 20 ms intervals differ far less than the tag's 0.03 ppm gate
    assert abs(rate_1 / rate_0 - 1.0) < 3e-9


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"offset_ticks": -1.0, "drift_ppm": 0.0}, "offset_ticks"),
        ({"offset_ticks": float(MASK40 + 1), "drift_ppm": 0.0}, "offset_ticks"),
        ({"offset_ticks": 0.0, "drift_ppm": 11.0}, "drift_ppm"),
        ({"offset_ticks": 0.0, "drift_ppm": 0.0, "walk_ppm_per_sqrt_s": 0.1}, "rng"),
        ({"offset_ticks": 0.0, "drift_ppm": 0.0, "start_s": 1.0}, "start_s"),
    ],
)
def test_bad_arguments_name_the_field(kwargs: dict[str, float], field: str) -> None:
    offset, drift = kwargs.pop("offset_ticks"), kwargs.pop("drift_ppm")
    with pytest.raises(ValueError, match=field):
        Dw1000Clock(offset, drift, walk_ppm_per_sqrt_s=kwargs.get("walk_ppm_per_sqrt_s", 0.0),
                    start_s=kwargs.get("start_s", 0.0))


def test_time_before_the_clock_start_is_refused() -> None:
    clock = Dw1000Clock(0.0, 0.0, walk_ppm_per_sqrt_s=0.1, rng=np.random.default_rng(0), start_s=-1.0)
    with pytest.raises(ValueError, match="t_s"):
        clock.ticks(-2.0)


def test_clock_params_reject_bad_values() -> None:
    with pytest.raises(ValueError, match="walk_step_s"):
        ClockParams(walk_step_s=0.0)
    with pytest.raises(ValueError, match="max_drift_ppm"):
        ClockParams(max_drift_ppm=float("nan"))


def test_warm_up_relaxes_to_the_settled_drift_and_stays_invertible() -> None:
    params = ClockParams(max_drift_ppm=20.0, warmup_ppm=3.0, warmup_tau_s=30.0)
    warm = Dw1000Clock.draw(np.random.default_rng(4), params, start_s=-3.0, warm_up=True)
    cold = Dw1000Clock.draw(np.random.default_rng(4), params, start_s=-3.0)
    assert abs(warm.warmup_ppm) > 0.0 and cold.warmup_ppm == 0.0
    assert cold.drift_at(0.0) == cold.initial_drift_ppm
    settled = warm.initial_drift_ppm
    assert warm.drift_at(-3.0) == pytest.approx(settled + warm.warmup_ppm)
    assert warm.drift_at(27.0) == pytest.approx(settled + warm.warmup_ppm / math.e)
    assert abs(warm.drift_at(400.0) - settled) < 1e-5
    assert warm.ticks(0.0) == pytest.approx(warm.offset_ticks)
    for t in (0.0, 1.5, 40.0, 200.0):
        assert warm.time_of(warm.ticks(t)) == pytest.approx(t, abs=1e-12)
    with pytest.raises(ValueError, match="max_drift_ppm: must be at most 20"):
        ClockParams(max_drift_ppm=25.0)
    with pytest.raises(ValueError, match="warmup_ppm"):
        ClockParams(warmup_ppm=-1.0)
