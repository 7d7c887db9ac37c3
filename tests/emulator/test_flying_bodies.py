# SPDX-License-Identifier: GPL-3.0-or-later
"""The flying plant's bodies (emulator.flight): Bitcraze's controller on a Crazyflie rigid body."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from emulator.errors import FixtureError
from emulator.flight import HOVER, VELOCITY, VELOCITY_ZHOLD, Bodies, Disturbance
from emulator.scenario import _plant, load_scenario
from emulator.types import FloatArray

QUIET = Disturbance(wobble_force_n=0.0, wobble_torque_nm=0.0)


def _fly(bodies: Bodies, ticks: int) -> FloatArray:
    trace = np.zeros((ticks, bodies.n, 16))
    bodies.step(ticks, trace=trace)
    return trace


def _tilt_deg(row: FloatArray) -> float:
    """Angle between the body's z axis and the world's."""
    _, x, y, _ = row[9:13]
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))


def test_hover_holds_its_position_within_a_few_cm() -> None:
    bodies = Bodies(np.array([[0.5, -0.5, 1.0]]), [3], Disturbance())
    bodies.command([HOVER], np.array([[0.5, -0.5, 1.0]]))
    trace = _fly(bodies, 20_000)[:, 0]
    error = trace[:, :3] - (0.5, -0.5, 1.0)
    assert np.abs(error).max() < 0.05
    rms = np.sqrt(np.mean(error[:, :2] ** 2))
    assert 0.004 < rms < 0.02  # the wobble's documented size: about 1 cm per horizontal axis


def test_velocity_step_is_tracked_with_the_lag_and_tilt_of_bitcraze_s_loop() -> None:
    bodies = Bodies(np.array([[0.0, 0.0, 1.0]]), [1], QUIET)
    bodies.command([HOVER], np.array([[0.0, 0.0, 1.0]]))
    bodies.step(500)
    bodies.command([VELOCITY_ZHOLD], np.array([[0.5, 0.0, 1.0]]))
    trace = _fly(bodies, 3000)[:, 0]
    vx = trace[:, 3]
    assert 0.1 < vx[199] < 0.4  # 0.2 s in: still accelerating
    assert vx[999] > 0.4
    assert abs(vx[2999] - 0.5) < 0.05
    assert np.abs(trace[:, 4]).max() < 0.01 and np.abs(trace[:, 2] - 1.0).max() < 0.02
    tilt = max(_tilt_deg(row) for row in trace[:500])
    assert 4.0 < tilt < 20.0  # PID_VEL_X_KP 25 deg per m/s of error, limited to 20 deg
    assert trace[100, 11] > 0.0  # nose down (positive rotation about y) to accelerate in +x
    assert _tilt_deg(trace[-1]) < 1.0


def test_take_off_from_the_ground_to_the_hover_point() -> None:
    """A position step from the floor: Bitcraze's loop climbs at its 1.1 m/s limit, overshoots
    (about 13 cm: the z integrators wound up) and settles back."""
    bodies = Bodies(np.array([[0.0, 0.0, 0.0]]), [2], QUIET)
    bodies.command([HOVER], np.array([[0.0, 0.0, 1.0]]))
    trace = _fly(bodies, 10_000)[:, 0]
    assert trace[0, 2] < 0.001
    assert 0.5 < trace[700, 2] < 1.0
    assert 1.05 < trace[:, 2].max() < 1.2
    assert abs(trace[-1, 2] - 1.0) < 0.04


def test_first_tick_is_bitcraze_s_pid_with_its_default_gains() -> None:
    """Hand-derived from controller_pid.c, position_controller_pid.c and platform_defaults_cf2.h:
    at rest 0.1 m below its setpoint, z PID (kp 2, ki 0.5, 100 Hz) asks 0.2005 m/s, vz PID (kp 25,
    ki 15) 5.042575, thrust 36000 + 1000 x 5.042575 = 41042 (int) on every motor (legacy mixer),
    i.e. 41042 / 65535 x THRUST_MAX 0.12 N each, through the 15 ms motor lag over the 1 ms tick."""
    bodies = Bodies(np.array([[0.0, 0.0, 1.0]]), [0], QUIET)
    bodies.command([HOVER], np.array([[0.0, 0.0, 1.1]]))
    acc_z = _fly(bodies, 1)[0, 0, 8]
    hover = 0.027 * 9.81 / 4.0
    command = 41042 / 65535.0 * float(np.float32(0.12))  # THRUST_MAX is a C float
    alpha = 1.0 - math.exp(-0.001 / 0.015)
    motor = hover + (command - hover) * alpha  # at rest: no drag yet
    assert acc_z == pytest.approx(4.0 * motor / 0.027 - 9.81, rel=1e-9)


def test_bodies_do_not_share_controller_state() -> None:
    """A body flies the same, bit for bit, alone, beside another in its batch, and interleaved with
    another batch whose controller is busy with other setpoints."""
    def alone() -> FloatArray:
        bodies = Bodies(np.array([[0.0, 0.0, 1.0]]), [5], Disturbance())
        bodies.command([VELOCITY], np.array([[0.3, -0.2, 0.1]]))
        return _fly(bodies, 1500)[:, 0]

    together = Bodies(np.array([[0.0, 0.0, 1.0], [5.0, 5.0, 0.0]]), [5, 6], Disturbance())
    together.command([VELOCITY, HOVER], np.array([[0.3, -0.2, 0.1], [5.0, 6.0, 1.5]]))
    beside = _fly(together, 1500)[:, 0]
    first = Bodies(np.array([[0.0, 0.0, 1.0]]), [5], Disturbance())
    first.command([VELOCITY], np.array([[0.3, -0.2, 0.1]]))
    other = Bodies(np.array([[-3.0, 0.0, 0.5]]), [9], Disturbance())
    other.command([HOVER], np.array([[-2.0, 1.0, 2.0]]))
    parts = []
    for _ in range(15):
        parts.append(_fly(first, 100)[:, 0])
        other.step(37)
    reference = alone()
    assert np.array_equal(reference, beside)
    assert np.array_equal(reference, np.concatenate(parts))
    assert abs(other.states()[0, 2] - 0.5) > 0.1  # the other one did fly


def test_same_seed_same_flight_other_seed_other_flight() -> None:
    def flight(seed: int) -> FloatArray:
        bodies = Bodies(np.array([[0.0, 0.0, 1.0]]), [seed], Disturbance())
        bodies.command([HOVER], np.array([[0.0, 0.0, 1.0]]))
        return _fly(bodies, 1000)

    assert np.array_equal(flight(11), flight(11))
    assert not np.array_equal(flight(11), flight(12))


def test_copy_flies_exactly_as_the_original() -> None:
    bodies = Bodies(np.array([[0.0, 0.0, 1.0]]), [4], Disturbance())
    bodies.command([VELOCITY_ZHOLD], np.array([[0.2, 0.0, 1.0]]))
    bodies.step(250)
    twin = bodies.copy()
    assert np.array_equal(_fly(bodies, 300), _fly(twin, 300))


def test_propeller_wash_pushes_the_drone_below_down() -> None:
    def lowest(above: float) -> float:
        bodies = Bodies(np.array([[0.0, 0.0, 1.0], [0.02, 0.0, 1.0 + above]]), [1, 2], QUIET)
        bodies.command([HOVER, HOVER], np.array([[0.0, 0.0, 1.0], [0.02, 0.0, 1.0 + above]]))
        return float(_fly(bodies, 400)[:, 0, 2].min())

    assert lowest(0.3) < 1.0 - 0.01
    assert lowest(1.0) > 1.0 - 0.002  # beyond the wash height
    source = Bodies(np.array([[0.0, 0.0, 1.0]]), [1], QUIET)
    source.command([HOVER], np.array([[0.0, 0.0, 1.0]]))
    source.step(400, sources=np.array([[0.0, 0.0, 1.2]]))
    assert source.states()[0, 2] < 1.0 - 0.01


def test_scenarios_fly_by_default_and_name_the_ideal_tracker() -> None:
    assert load_scenario("ral_drift").plant == "flying"
    ideal = _plant({"plant": "ideal", "wobble_force_n": 0.0}, "x.toml")
    assert ideal == ("ideal", "position", Disturbance(wobble_force_n=0.0))
    assert _plant({"feedback": "true"}, "x.toml")[1] == "true"
    with pytest.raises(FixtureError, match=r"swarm\.feedback"):
        _plant({"feedback": "truth"}, "x.toml")
    with pytest.raises(FixtureError, match=r"swarm\.plant"):
        _plant({"plant": "fast"}, "x.toml")
    with pytest.raises(FixtureError, match=r"swarm\.wash_radius_m"):
        _plant({"wash_radius_m": -1.0}, "x.toml")


def test_the_controller_flies_on_the_estimate_errors_it_is_given() -> None:
    bodies = Bodies(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]), [1, 2], QUIET)
    bodies.command([HOVER, VELOCITY_ZHOLD], np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]))
    bodies.est_errors[0] = (0.2, 0.0, -0.1, 0.0, 0.0, 0.0)  # its position estimate is off
    bodies.est_errors[1] = (0.0, 0.0, 0.0, 0.1, 0.0, 0.0)  # its velocity estimate is off
    state = bodies.step(4000)
    np.testing.assert_allclose(state[0, :3], (-0.2, 0.0, 1.1), atol=0.01)  # the estimate on the setpoint
    assert state[1, 3] == pytest.approx(-0.1, abs=0.01)  # the estimated velocity on the setpoint, 0
    assert state[1, 2] == pytest.approx(1.0, abs=0.01)


def test_a_library_older_than_its_sources_is_refused_not_called(tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """An interface changed under an old build would be called with the wrong arguments: a crash."""
    from emulator import flight  # noqa: PLC0415 (its module attributes are patched)

    source = tmp_path / "plant.c"
    source.write_text("/* newer than the library */\n", encoding="utf-8")
    built = flight.LIBRARY.stat().st_mtime
    os.utime(source, (built + 10, built + 10))
    monkeypatch.setattr(flight, "SOURCES", tmp_path)
    with pytest.raises(OSError, match=r"built before the last change of firmware/plant/plant\.c: rebuild it"):
        flight._check_fresh()
    os.utime(source, (built - 10, built - 10))
    flight._check_fresh()
