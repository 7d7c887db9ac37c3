# SPDX-License-Identifier: GPL-3.0-or-later
"""The DUT's flying body (hil.flight.FlyingPlant): setpoints, history, prediction, IMU state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulator.flight import Disturbance, Feedback
from emulator.scenario import load_scenario
from hil.flight import ESTIMATE_POSITION, ESTIMATE_VELOCITY, FlyingPlant
from hil.link import frames as lf


def _velocity(seq: int, vx: float, vy: float, z: float) -> lf.Setpoint:
    return lf.Setpoint(seq, 0, lf.SetpointKind.VELOCITY, 1, True, (vx, vy, 0.0), z)


def _plant(start: tuple[float, float, float] = (0.0, 0.0, 1.0), engage_s: float = 0.0,
           feedback: Feedback = "estimate") -> FlyingPlant:
    return FlyingPlant(start, 1.0, 2, engage_s, 7, Disturbance(), feedback)


def _fly_on_offset_estimate(plant: FlyingPlant, until_s: float, offset: tuple[float, float, float],
                            velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
    """Commit window by window, logging an estimate every 10 ms that is the truth plus ``offset``
    (and the true velocity plus ``velocity``), sampled 3 ms before its delivery as cf-sitl's are."""
    t = plant.committed_s
    while t < until_s - 1e-9:
        t = round(t + 0.01, 6)
        pos, vel = plant.state(t - 0.003)
        estimate = np.array([*pos, *vel]) + np.array([*offset, *velocity])
        values = dict(zip(ESTIMATE_POSITION + ESTIMATE_VELOCITY, estimate.tolist(), strict=True))
        plant.estimate(t, t - 0.003, values)
        plant.commit(t)


def test_hovers_at_its_start_then_follows_a_velocity_setpoint_with_z_hold() -> None:
    plant = _plant()
    plant.commit(1.0)
    assert math.dist(plant.position(1.0), (0.0, 0.0, 1.0)) < 0.03
    plant.apply(1.0, _velocity(1, 0.4, 0.0, 1.2))
    plant.commit(4.0)
    (x, y, z), (vx, _, _) = plant.state(4.0)
    assert plant.applied == 1
    assert 0.8 < x < 1.3 and abs(y) < 0.15 and abs(z - 1.2) < 0.05  # no position hold in x, y: wobble drifts
    assert abs(vx - 0.4) < 0.05


def test_prediction_is_what_the_commit_gives() -> None:
    plant = _plant()
    plant.commit(0.5)
    plant.apply(0.5, _velocity(1, 0.5, -0.2, 1.0))
    ahead = [plant.position(0.5 + k * 0.0037) for k in range(1, 12)]
    body = plant.body(0.53)
    plant.commit(0.55)
    assert ahead == [plant.position(0.5 + k * 0.0037) for k in range(1, 12)]
    assert body == plant.body(0.53)


def test_setpoints_before_engage_are_held_back_and_old_times_refused() -> None:
    plant = _plant((0.5, 0.5, 0.0), engage_s=2.0)
    plant.apply(0.0, _velocity(1, 0.5, 0.0, 1.0))
    plant.commit(2.0)
    x, y, z = plant.position(2.0)
    assert abs(x - 0.5) < 0.03 and abs(y - 0.5) < 0.03 and z > 0.7  # took off, no x motion yet
    assert plant.applied == 0
    plant.commit(3.0)
    assert plant.applied == 1 and plant.position(3.0)[0] > 0.6
    plant.commit(6.0)
    with pytest.raises(ValueError, match="older than the plant keeps"):
        plant.position(1.0)
    with pytest.raises(ValueError, match="before the committed time"):
        plant.apply(5.0, _velocity(2, 0.0, 0.0, 1.0))


def test_body_reports_tilt_rates_and_acceleration_while_accelerating() -> None:
    plant = _plant()
    plant.commit(0.5)
    plant.apply(0.5, lf.Setpoint(1, 0, lf.SetpointKind.POSITION, 0, False, (1.0, 0.0, 1.0), 0.0))
    plant.commit(0.6)
    body = plant.body(0.6)
    assert body.acc[0] > 1.0  # accelerating in +x
    assert body.attitude[2] > 0.02  # pitched nose down (rotation about +y)
    level = _plant().body(0.0)
    assert level.attitude == (1.0, 0.0, 0.0, 0.0) and level.acc == (0.0, 0.0, 0.0)


def test_a_setpoint_due_inside_a_prediction_replaces_it() -> None:
    def flown(peek: bool) -> list[tuple[float, float, float]]:
        plant = _plant()
        plant.commit(0.5)
        if peek:
            plant.position(0.58)  # predicted without the setpoint below
        plant.apply(0.52, _velocity(1, 0.5, 0.0, 1.0))
        plant.commit(0.6)
        return [plant.position(0.5 + k * 0.01) for k in range(11)]

    assert flown(True) == flown(False)


def test_a_body_whose_estimate_is_off_settles_off_by_as_much_in_truth() -> None:
    plant = _plant()
    _fly_on_offset_estimate(plant, 4.0, (0.2, 0.0, -0.1))
    x, y, z = plant.position(4.0)
    assert x == pytest.approx(-0.2, abs=0.03) and abs(y) < 0.03 and z == pytest.approx(1.1, abs=0.02)
    assert plant.estimates == 400
    true = _plant(feedback="true")
    _fly_on_offset_estimate(true, 4.0, (0.2, 0.0, -0.1))
    assert math.dist(true.position(4.0), (0.0, 0.0, 1.0)) < 0.03 and true.estimates == 0


def test_a_velocity_estimate_that_is_off_moves_the_truth_the_other_way() -> None:
    plant = _plant()
    plant.apply(0.0, _velocity(1, 0.0, 0.0, 1.0))
    _fly_on_offset_estimate(plant, 3.0, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0))
    (_, _, z), (vx, _, _) = plant.state(3.0)
    assert vx == pytest.approx(-0.1, abs=0.02) and z == pytest.approx(1.0, abs=0.02)


def test_estimates_before_engage_act_at_once_and_stay_in_tick_order() -> None:
    plant = _plant(engage_s=2.0)
    plant.apply(0.0, _velocity(1, 0.3, 0.0, 1.0))  # waits for engage
    _fly_on_offset_estimate(plant, 1.9, (0.0, 0.15, 0.0))
    assert plant.position(1.9)[1] == pytest.approx(-0.15, abs=0.03) and plant.applied == 0
    plant.commit(3.0)
    assert plant.applied == 1 and plant.position(3.0)[0] > 0.1


def test_the_scenarios_fly_on_the_estimated_position_by_default_with_measured_neighbour_errors() -> None:
    """emulator.flight.FEEDBACKS: with the estimated velocity too, afc_converge came out 1.8 times the
    cage's RMSE; the default is the estimated position."""
    sc = load_scenario("afc_converge")
    assert sc.feedback == "position"
    swarm = sc.swarm
    assert (swarm.estimate_bias_m, swarm.estimate_noise_m, swarm.estimate_tau_s) == (0.046, 0.028, 0.95)


def test_the_dut_is_pushed_down_by_the_wash_of_a_neighbour_above() -> None:
    def lowest(neighbour: tuple[float, float, float]) -> float:
        quiet = Disturbance(wobble_force_n=0.0, wobble_torque_nm=0.0)
        plant = FlyingPlant((0.0, 0.0, 1.0), 1.0, 2, 0.0, 7, quiet, "true", lambda: [neighbour])
        heights = []
        for k in range(1, 61):
            plant.commit(k * 0.01)
            heights.append(plant.position(k * 0.01)[2])
        return min(heights)

    assert lowest((0.02, 0.0, 1.3)) < 1.0 - 0.01  # inside the wash, as emulator.flight's bodies feel it
    assert lowest((0.5, 0.0, 1.3)) > 1.0 - 0.002  # beside it


def test_position_feedback_takes_the_estimated_position_and_the_true_velocity() -> None:
    plant = _plant(feedback="position")
    plant.apply(0.0, _velocity(1, 0.0, 0.0, 1.0))
    _fly_on_offset_estimate(plant, 3.0, (0.0, 0.0, 0.1), (0.1, 0.0, 0.0))
    (_, _, z), (vx, _, _) = plant.state(3.0)
    assert abs(vx) < 0.03 and z == pytest.approx(0.9, abs=0.02)
