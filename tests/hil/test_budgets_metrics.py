# SPDX-License-Identifier: GPL-3.0-or-later
"""The metric functions on hand-made arrays with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.budgets import metrics as m


def test_rse_is_the_euclidean_distance_over_the_chosen_axes() -> None:
    positions = np.array([[3.0, 4.0, 12.0], [0.0, 0.0, 0.0]])
    target = np.zeros(3)
    assert m.rse(positions, target, "xy").tolist() == [5.0, 0.0]
    assert m.rse(positions, target, "xyz").tolist() == [13.0, 0.0]


def test_rmse_is_root_of_mean_square_not_mean() -> None:
    result = m.rmse(np.array([3.0, 4.0]))
    assert result.value == pytest.approx(math.sqrt(12.5))
    assert result.samples == 2
    empty = m.rmse(np.empty(0))
    assert math.isnan(empty.value) and empty.samples == 0 and empty.note


def test_tracking_rmse_interpolates_the_truth_and_ignores_estimates_outside_it() -> None:
    t_truth = np.array([0.0, 10.0])
    truth = np.array([[0.0, 0.0, 1.0], [10.0, 0.0, 1.0]])
    t_est = np.array([-1.0, 2.5, 5.0, 7.5, 11.0])
    est = np.column_stack([t_est + 0.3, np.zeros(5), np.ones(5)])  # 0.3 m ahead in x
    est[0] = est[4] = [100.0, 100.0, 100.0]  # outside the truth's span: never compared
    result = m.tracking_rmse(t_est, est, t_truth, truth, "xyz")
    assert result.value == pytest.approx(0.3)
    assert result.samples == 3
    assert math.isnan(m.tracking_rmse(t_est, est, t_truth[:1], truth[:1], "xy").value)


def test_convergence_time_is_the_start_of_the_last_entry_below_that_stays() -> None:
    t = np.arange(10.0)
    errors = np.array([0.5, 0.3, 0.08, 0.2, 0.09, 0.05, 0.04, 0.03, 0.02, 0.01])
    assert m.convergence_time(t, errors, 0.10).value == 4.0
    # held for 2 s is enough: the first dip (one sample, 0 s long) is not, the second is
    assert m.convergence_time(t, errors, 0.10, hold_s=2.0).value == 4.0
    late_excursion = errors.copy()
    late_excursion[8] = 0.15
    assert m.convergence_time(t, late_excursion, 0.10).value == 9.0
    assert m.convergence_time(t, late_excursion, 0.10, hold_s=2.0).value == 4.0


def test_settling_time_is_the_first_time_the_rest_of_the_run_is_within_the_threshold_as_an_rmse() -> None:
    t = np.arange(10.0)
    # a transient, then noise that crosses 0.10 m now and then: every-sample convergence only at the end
    errors = np.array([0.5, 0.3, 0.12, 0.06, 0.11, 0.05, 0.12, 0.04, 0.11, 0.03])
    assert m.convergence_time(t, errors, 0.10).value == 9.0
    # RMSE of [0.12 .. 0.03] is 0.0890 <= 0.10; from 1 s on it is 0.1358
    assert m.settling_time(t, errors, 0.10).value == 2.0
    # an excursion late enough to pull the rest of the run above 0.10 m moves it on
    late = errors.copy()
    late[7:] = 0.3
    assert m.settling_time(t, late, 0.10).value == math.inf
    assert m.settling_time(t[:0], errors[:0], 0.10).samples == 0


def test_never_converging_is_infinite_and_no_data_is_undefined() -> None:
    t = np.arange(5.0)
    assert m.convergence_time(t, np.full(5, 0.2), 0.10).value == math.inf
    assert m.convergence_time(t, np.full(5, 0.05), 0.10, hold_s=10.0).value == math.inf
    assert math.isnan(m.convergence_time(np.empty(0), np.empty(0), 0.10).value)


@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=60), st.floats(0.01, 0.99))
def test_after_convergence_every_error_is_below_and_just_before_it_is_not(
    values: list[float], threshold: float
) -> None:
    t = np.arange(float(len(values)))
    errors = np.array(values)
    result = m.convergence_time(t, errors, threshold)
    if math.isinf(result.value):
        assert errors[-1] >= threshold
        return
    k = int(result.value)
    assert (errors[k:] < threshold).all()
    assert k == 0 or errors[k - 1] >= threshold


@given(st.lists(st.floats(0.0, 100.0), min_size=1, max_size=50))
def test_rmse_is_at_least_the_mean_and_at_most_the_max(values: list[float]) -> None:
    errors = np.array(values)
    value = m.rmse(errors).value
    assert errors.mean() - 1e-9 <= value <= errors.max() + 1e-9


def test_time_to_first_counts_from_the_window_start_and_never_is_infinite() -> None:
    t = np.array([12.0, 12.25, 12.5, 12.75])
    result = m.time_to_first(t, np.array([False, False, True, True]), 12.0)
    assert result.value == 0.5 and result.samples == 4
    assert m.time_to_first(t, np.zeros(4, dtype=bool), 12.0).value == math.inf
    assert math.isnan(m.time_to_first(np.empty(0), np.empty(0, dtype=bool), 12.0).value)


def test_tracking_errors_are_the_rse_at_the_estimate_times_inside_the_truth() -> None:
    t_truth = np.array([0.0, 10.0])
    truth = np.array([[0.0, 0.0, 1.0], [10.0, 0.0, 1.0]])
    t_est = np.array([-1.0, 5.0, 7.5])
    est = np.column_stack([t_est, np.full(3, 0.4), np.ones(3)])  # 0.4 m off in y
    times, errors = m.tracking_errors(t_est, est, t_truth, truth, "xy")
    assert times.tolist() == [5.0, 7.5]
    assert errors == pytest.approx([0.4, 0.4])


def test_minimum() -> None:
    assert m.minimum(np.array([425.0, 380.0, 401.0])) == m.Measurement(380.0, 3)
    assert math.isnan(m.minimum(np.empty(0)).value)


def test_counter_excess_counts_from_the_window_start() -> None:
    received = np.array([1000.0, 1100.0, 1200.0, 1300.0])
    assert m.counter_excess(received.copy(), received).value == 0.0
    # the DUT ran the law 40 times more than P2P arrived before the window: not this window's business
    assert m.counter_excess(received + 40.0, received).value == 0.0
    assert m.counter_excess(received + np.array([0.0, 0.0, 5.0, 3.0]), received).value == 5.0
    assert m.counter_excess(received - np.array([0.0, 2.0, 4.0, 6.0]), received).value == 0.0
    flat = np.full(4, 7.0)
    assert math.isnan(m.counter_excess(flat, flat).value)
    assert math.isnan(m.counter_excess(flat[:1], flat[:1]).value)


def test_rate_ratio_and_its_error() -> None:
    control = np.array([420.0, 430.0])
    p2p = np.array([210.0, 215.0])
    assert m.rate_ratio(control, p2p).value == pytest.approx(2.0)
    assert m.rate_ratio_error(control, p2p).value == pytest.approx(1.0)
    assert m.rate_ratio_error(p2p * 0.99, p2p).value == pytest.approx(0.01)
    assert m.rate_ratio(control, np.zeros(2)).value == math.inf
    assert math.isnan(m.rate_ratio(np.zeros(2), np.zeros(2)).value)
    assert math.isnan(m.rate_ratio_error(np.zeros(2), np.zeros(2)).value)


def test_last_percentile_takes_the_last_reading_and_its_count() -> None:
    counts = np.array([0.0, 120.0, 250.0])
    p99 = np.array([0.0, 900.0, 310.0])
    assert m.last_percentile(counts, p99) == m.Measurement(310.0, 250)
    assert math.isnan(m.last_percentile(np.zeros(2), np.zeros(2)).value)
    assert math.isnan(m.last_percentile(np.empty(0), np.empty(0)).value)


def test_max_gap_sorts_and_converts_to_ms() -> None:
    stamps = np.array([4_200_000.0, 3_000_000.0, 3_100_000.0, 3_650_000.0])
    assert m.max_gap_ms(stamps) == m.Measurement(550.0, 4)
    assert math.isnan(m.max_gap_ms(stamps[:1]).value)


def test_as_xyz_pads_a_planar_target() -> None:
    padded = m.as_xyz(np.array([1.0, 2.0]))
    assert padded[:2].tolist() == [1.0, 2.0] and math.isnan(padded[2])
