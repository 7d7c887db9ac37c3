# SPDX-License-Identifier: GPL-3.0-or-later
"""Bitcraze's own Kalman core, from the pinned crazyflie-firmware's Python bindings.

`make cffirmware` (firmware/crazyflie_firmware.mk) builds the `cffirmware` module and makes the
venv import it. One filter with Bitcraze's default parameters, on the ground at the origin, runs
one prediction and one TDoA update between two anchors, as `estimator_kalman.c` sequences them
(prediction, process noise, then the queued measurement). The expected values are the extended
Kalman filter's equations evaluated here, in float64, from the anchors' geometry and the filter's
own covariance; the filter computes in float32.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

try:
    import cffirmware
except ModuleNotFoundError as missing:
    raise ImportError("the cffirmware module is not built: run `make cffirmware`") from missing

N = int(cffirmware.KC_STATE_DIM)
POS = slice(cffirmware.KC_STATE_X, cffirmware.KC_STATE_Z + 1)
VX, VY, VZ = cffirmware.KC_STATE_PX, cffirmware.KC_STATE_PY, cffirmware.KC_STATE_PZ
ROLL, PITCH = cffirmware.KC_STATE_D0, cffirmware.KC_STATE_D1
GRAVITY = 9.81  # GRAVITY_MAGNITUDE in crazyflie-firmware's src/utils/interface/physicalConstants.h
PREDICT_MS = 10  # its estimator_kalman.c predicts at 100 Hz
ANCHOR_A = np.array([-2.0, -1.0, 0.5])
ANCHOR_B = np.array([2.5, 1.5, 2.5])
TRUE_POSITION = np.array([0.4, -0.3, 0.2])
TDOA_STD_M = 0.15


def floats(swig_pointer: Any, shape: tuple[int, ...]) -> npt.NDArray[np.float64]:
    """A float64 copy of a float array the bindings expose only as a pointer (SWIG's int())."""
    pointer = ctypes.cast(int(swig_pointer), ctypes.POINTER(ctypes.c_float))
    return np.ctypeslib.as_array(pointer, shape=shape).astype(np.float64)


def point(xyz: npt.NDArray[np.float64]) -> Any:
    result = cffirmware.vec3_s()
    result.x, result.y, result.z = (float(v) for v in xyz)
    return result


def distance_diff(position: npt.NDArray[np.float64]) -> float:
    """What kalmanCoreUpdateWithTdoa measures: distance to anchor B minus distance to anchor A."""
    return float(np.linalg.norm(position - ANCHOR_B) - np.linalg.norm(position - ANCHOR_A))


@dataclass
class Filter:
    core: Any
    params: Any

    def state(self) -> npt.NDArray[np.float64]:
        return floats(self.core.S, (N,))

    def covariance(self) -> npt.NDArray[np.float64]:
        return floats(self.core.P, (N, N))


@pytest.fixture()
def kalman() -> Filter:
    params = cffirmware.kalmanCoreParams_t()
    cffirmware.kalmanCoreDefaultParams(params)
    core = cffirmware.kalmanCoreData_t()
    cffirmware.kalmanCoreInit(core, params, 0)
    return Filter(core, params)


def predict(kalman: Filter) -> None:
    """On the ground at rest: the accelerometer reads gravity (m/s^2, body z up), no rotation."""
    acc = cffirmware.Axis3f()
    acc.x, acc.y, acc.z = 0.0, 0.0, GRAVITY
    gyro = cffirmware.Axis3f()
    cffirmware.kalmanCorePredict(kalman.core, kalman.params, acc, gyro, PREDICT_MS, False)


def test_prediction_at_rest_keeps_the_state_and_turns_tilt_doubt_into_velocity_doubt(kalman: Filter) -> None:
    state, cov = kalman.state(), kalman.covariance()
    predict(kalman)
    dt = PREDICT_MS / 1000
    new_state, new_cov = kalman.state(), kalman.covariance()
    np.testing.assert_allclose(new_state, state, atol=1e-9)
    # A roll/pitch error tilts gravity into the body's horizontal axes: g*dt per radian.
    assert new_cov[VX, VX] == pytest.approx(cov[VX, VX] + (GRAVITY * dt) ** 2 * cov[PITCH, PITCH], rel=1e-5)
    assert new_cov[VY, VY] == pytest.approx(cov[VY, VY] + (GRAVITY * dt) ** 2 * cov[ROLL, ROLL], rel=1e-5)
    assert new_cov[VZ, VZ] == pytest.approx(cov[VZ, VZ], rel=1e-6)
    np.testing.assert_allclose(np.diag(new_cov)[POS], np.diag(cov)[POS], rtol=1e-6)


def test_tdoa_update_moves_the_estimate_onto_the_measurement_and_shrinks_its_variance(kalman: Filter) -> None:
    predict(kalman)
    cffirmware.kalmanCoreAddProcessNoise(kalman.core, kalman.params, PREDICT_MS)
    state, cov = kalman.state(), kalman.covariance()

    tdoa = cffirmware.tdoaMeasurement_t()
    tdoa.anchorIdA, tdoa.anchorIdB = 0, 1
    tdoa.anchorPositionA, tdoa.anchorPositionB = point(ANCHOR_A), point(ANCHOR_B)
    tdoa.distanceDiff = distance_diff(TRUE_POSITION)
    tdoa.stdDev = TDOA_STD_M
    outlier_filter = cffirmware.OutlierFilterTdoaState_t()
    cffirmware.outlierFilterTdoaReset(outlier_filter)  # open: the first samples all pass
    cffirmware.kalmanCoreUpdateWithTdoa(kalman.core, tdoa, PREDICT_MS, outlier_filter)
    new_state, new_cov = kalman.state(), kalman.covariance()

    # The measurement's gradient at the estimate: unit vector from A minus unit vector from B.
    position = state[POS]
    h = np.zeros(N)
    h[POS] = ((position - ANCHOR_B) / np.linalg.norm(position - ANCHOR_B)
              - (position - ANCHOR_A) / np.linalg.norm(position - ANCHOR_A))
    innovation = float(tdoa.distanceDiff) - distance_diff(position)
    variance = float(h @ cov @ h)  # of the measured quantity, before the update
    noise = TDOA_STD_M**2
    gain = cov @ h / (variance + noise)
    assert abs(innovation) > 0.3, "the geometry must leave something to correct"

    np.testing.assert_allclose(new_state, state + gain * innovation, rtol=1e-4, atol=1e-9)
    # Linearised, the update leaves innovation * noise / (variance + noise) (here ~1e-4 m) of the
    # innovation; the rest is the hyperbola's curvature over the step.
    assert abs(float(tdoa.distanceDiff) - distance_diff(new_state[POS])) < abs(innovation) / 50
    assert float(h @ new_cov @ h) == pytest.approx(variance * noise / (variance + noise), rel=1e-3)
    assert float(h @ new_cov @ h) < noise
    np.testing.assert_allclose(new_cov, cov - np.outer(gain, gain) * (variance + noise),
                               atol=1e-6 * float(np.abs(cov).max()))
