# SPDX-License-Identifier: GPL-3.0-or-later
"""The DUT's plant: take-off hover, first-order velocity tracking, the leader's position loop,
setpoint timing, and independence from how often the world asks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulator.neighbours import SwarmParams
from hil.link import frames as lf
from hil.plant import Plant, lag_coefficients

PARAMS = SwarmParams(tau_s=0.25, leader_kp=2.0, leader_vmax=1.1, dt_s=0.005)


def velocity(vx: float, vy: float, seq: int = 1, z: float = 1.5) -> lf.Setpoint:
    return lf.Setpoint(seq, 0, lf.SetpointKind.VELOCITY, 1, True, (vx, vy, 0.0), z)


def run(plant: Plant, until: float, step: float = 0.01) -> None:
    t = 0.0
    while t < until - 1e-12:
        t = round(t + step, 9)
        plant.commit(t)


def test_hovers_above_its_start_before_any_setpoint() -> None:
    plant = Plant((1.0, -0.5, 0.0), PARAMS, altitude=1.5, d=2, engage_s=2.0)
    run(plant, 4.0)
    x, y, z = plant.position(4.0)
    assert (x, y) == (1.0, -0.5)
    assert z == pytest.approx(1.5, abs=0.01)


def test_velocity_setpoint_is_tracked_with_the_first_order_lag() -> None:
    plant = Plant((0.0, 0.0, 1.5), PARAMS, altitude=1.5, d=2, engage_s=0.0)
    plant.apply(0.0, velocity(0.2, -0.1))
    run(plant, 1.0)
    t = 1.0
    expected = 0.2 * (t - 0.25 * (1.0 - math.exp(-t / 0.25)))
    x, y, z = plant.position(t)
    assert x == pytest.approx(expected, rel=1e-9)
    assert y == pytest.approx(-expected / 2, rel=1e-9)
    assert z == pytest.approx(1.5, abs=1e-9)
    vel = plant.state(t)[1]
    assert vel[0] == pytest.approx(0.2 * (1.0 - math.exp(-t / 0.25)), rel=1e-9)


def test_setpoints_before_engage_are_ignored() -> None:
    plant = Plant((0.0, 0.0, 1.5), PARAMS, altitude=1.5, d=2, engage_s=2.0)
    plant.apply(0.5, velocity(0.5, 0.0))
    run(plant, 2.0)
    assert plant.position(2.0)[0] == pytest.approx(0.0, abs=1e-12)
    run_from = plant.committed_s
    assert run_from == pytest.approx(2.0)
    plant.commit(3.0)
    assert plant.position(3.0)[0] > 0.2


def test_position_setpoint_flies_the_crazyflie_position_loop_to_the_target() -> None:
    plant = Plant((0.0, 0.0, 1.5), PARAMS, altitude=1.5, d=2, engage_s=0.0)
    plant.apply(0.0, lf.Setpoint(1, 0, lf.SetpointKind.POSITION, 0, False, (0.75, -0.75, 1.0), 0.0))
    run(plant, 8.0)
    assert plant.position(8.0) == pytest.approx((0.75, -0.75, 1.0), abs=1e-3)


def test_trajectory_does_not_depend_on_how_often_it_is_queried() -> None:
    quiet = Plant((0.0, 0.0, 0.0), PARAMS, altitude=1.5, d=2, engage_s=0.3)
    busy = Plant((0.0, 0.0, 0.0), PARAMS, altitude=1.5, d=2, engage_s=0.3)
    rng = np.random.default_rng(7)
    for k in range(1, 101):
        t = k * 0.01
        for plant in (quiet, busy):
            if k % 10 == 0:
                plant.apply(t, velocity(0.1 * math.sin(k), 0.05, seq=k))
        for q in rng.uniform(t - 0.01, t + 0.002, 5):
            busy.position(float(q))
        quiet.commit(t)
        busy.commit(t)
    for t in (0.25, 0.5, 0.777, 1.0):
        assert quiet.position(t) == busy.position(t)


def test_past_beyond_the_history_and_bad_setpoints_are_refused() -> None:
    plant = Plant((0.0, 0.0, 1.5), PARAMS, altitude=1.5, d=2, engage_s=0.0)
    run(plant, 3.0)
    with pytest.raises(ValueError, match="older than the plant keeps"):
        plant.position(0.1)
    with pytest.raises(ValueError, match="non-finite"):
        plant.apply(3.0, velocity(math.nan, 0.0))
    with pytest.raises(ValueError, match="before the committed time"):
        plant.apply(1.0, velocity(0.1, 0.0))
    with pytest.raises(ValueError, match="start"):
        Plant((0.0, math.inf, 0.0), PARAMS, altitude=1.5, d=2, engage_s=0.0)


def test_lag_coefficients() -> None:
    lag, decay = lag_coefficients(0.25, 0.005)
    assert decay == pytest.approx(math.exp(-0.02))
    assert lag == pytest.approx(0.25 * (1 - math.exp(-0.02)))
    assert lag_coefficients(0.0, 0.005) == (0.0, 0.0)
