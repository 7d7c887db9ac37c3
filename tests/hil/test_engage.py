# SPDX-License-Identifier: GPL-3.0-or-later
"""The formation law starts when the plant engages: configure writes fc.formationControl = 0, the
runner writes 1 at the scenario's ``swarm.engage_s`` (as in the thesis's flights, formation control
is enabled after take-off). The DUT then issues no setpoint while the bench holds it, and its
estimate follows the plant (cf-sitl's IMU is synthesised from the plant's body states). A scenario
whose plant never engages (rates_p2p_vs_hybrid: the DUT held in place, its law profiled) has the
law on from configure time."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from emulator.scenario import load_scenario
from hil.budgets.evaluate import Run
from hil.dut.configure import ENGAGE_PARAM, law_on_s, scenario_params
from hil.recording import Recording
from hil.runner import RunOptions, run_scenario

SCENARIO = "afc_converge"
RUN_S = 6.0
"""Past the engage time (2 s) by the span where, with the law on from t = 0, the estimate error of
cf-sitl peaked at 1.04 m (2-6 s)."""
LIMIT_M = 0.10
"""common.position_estimate_rmse's limit (fixtures/budgets/common.toml), over xy."""


def test_configure_leaves_the_law_off_until_the_plant_engages() -> None:
    flight = load_scenario(SCENARIO, None)
    assert law_on_s(flight) == flight.swarm.engage_s == 2.0
    assert dict(scenario_params(flight))[ENGAGE_PARAM] == 0
    held = load_scenario("rates_p2p_vs_hybrid", "n4_p2p")
    assert held.swarm.engage_s > held.duration_s
    assert law_on_s(held) == 0.0
    assert dict(scenario_params(held))[ENGAGE_PARAM] == 1


@pytest.mark.sitl
def test_no_setpoint_before_engage_and_the_estimate_follows(tmp_path: Path) -> None:
    engage_s = load_scenario(SCENARIO, None).swarm.engage_s
    assert 0.0 < engage_s < RUN_S
    blocks = {"imu": (500, ("sitl.plantStates", "sitl.plantRefused"))}
    result = run_scenario(SCENARIO, None, RunOptions(record_dir=tmp_path, report=False, duration_s=RUN_S,
                                                     extra_log_blocks=blocks))
    assert result.failure is None
    recording = Recording.open(result.path)
    # the bench sent cf-sitl its body state at dut.body_rate_hz (100 Hz), all taken for the IMU
    _, dut_ms, imu = recording.log("imu")
    assert imu["sitl.plantRefused"][-1] == 0
    assert abs(imu["sitl.plantStates"][-1] - 100 * dut_ms[-1] / 1000) <= 2
    t_setpoint = recording.setpoints()["t_s"]
    assert t_setpoint.size > 100
    assert t_setpoint.min() >= engage_s
    engaged = [e for e in recording.events() if e.message == f"{ENGAGE_PARAM} = 1 (engage)"]
    assert [e.t_s for e in engaged] == [pytest.approx(engage_s)]

    error = Run(recording).estimate_rmse(engage_s, math.inf, "xy")
    assert error.samples > 100
    assert error.value <= LIMIT_M
