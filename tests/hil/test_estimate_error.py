# SPDX-License-Identifier: GPL-3.0-or-later
"""The emulated agents' default estimate error (emulator.neighbours.LPS_ESTIMATE_ERROR) is the DUT's
own, measured in the recordings: ``pytest tests/hil/test_estimate_error.py -s`` prints the numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from emulator.neighbours import LPS_ESTIMATE_ERROR
from emulator.types import FloatArray
from hil.flight import ESTIMATE_POSITION
from hil.recording import Recording

RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"
FLYING = ("ral_drift_with_ral", "ral_drift_without_ral", "afc_converge", "neighbour_silent", "p2p_burst_loss")
"""The flying 8-anchor runs without obstacles or outages."""
SETTLED_S = 5.0
"""Take-off and the filter's first seconds are left out."""


def estimate_error(rec: Recording) -> tuple[FloatArray, FloatArray]:
    """(t_s, N x 3) of the DUT's logged stateEstimate minus its truth at the samples' DUT times."""
    t, dut_ms, values = rec.log("state")
    est = np.column_stack([values[name] for name in ESTIMATE_POSITION])
    ok = np.isfinite(est).all(axis=1)
    # A sample is delivered in the window after it was taken: the smallest delay is the clock offset.
    taken = dut_ms[ok] / 1000.0 + np.min(t[ok] - dut_ms[ok] / 1000.0)
    t_truth, truth = rec.truth(rec.provenance["dut_agent"])
    ref = np.column_stack([np.interp(taken, t_truth, truth[:, k]) for k in range(3)])
    keep = taken > SETTLED_S
    return taken[keep], (est[ok] - ref)[keep]


def correlation_time(t: FloatArray, x: FloatArray) -> float:
    """Lag at which the autocorrelation of ``x`` (evenly sampled) first falls below 1/e."""
    x0 = x - x.mean()
    acf = np.correlate(x0, x0, "full")[x0.size - 1:]
    return float(np.argmax(acf / acf[0] < np.exp(-1.0)) * np.median(np.diff(t)))


@pytest.mark.replay
def test_default_estimate_error_is_the_dut_s_measured_one() -> None:
    offsets, stds, taus = [], [], []
    for name in FLYING:
        path = RECORDINGS / f"{name}.mcap"
        if not path.exists():
            pytest.fail(f"{path.name} is missing: run `make record`")
        t, error = estimate_error(Recording.open(path))
        offsets.append(error.mean(axis=0))
        stds.append(error.std(axis=0))
        taus += [correlation_time(t, error[:, k]) for k in range(3)]
        print(f"{name}: offset {np.round(offsets[-1], 3)} m, std {np.round(stds[-1], 3)} m, "
              f"1/e time {np.round(taus[-3:], 2)} s")
    bias, noise, tau = (float(np.sqrt(np.mean(np.square(offsets)))), float(np.sqrt(np.mean(np.square(stds)))),
                        float(np.median(taus)))
    print(f"offset rms {bias:.3f} m, fluctuation std {noise:.3f} m, median 1/e time {tau:.2f} s")
    assert LPS_ESTIMATE_ERROR["estimate_bias_m"] == pytest.approx(bias, rel=0.3)
    assert LPS_ESTIMATE_ERROR["estimate_noise_m"] == pytest.approx(noise, rel=0.3)
    assert LPS_ESTIMATE_ERROR["estimate_tau_s"] == pytest.approx(tau, rel=0.3)
