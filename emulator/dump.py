# SPDX-License-Identifier: GPL-3.0-or-later
"""``python -m emulator dump``: the frames one receiver gets in a scenario, as JSON lines.

One object per received frame ``{"t_ns", "rx_ticks", "receiver", "sender", "hex"}`` and, every
10 ms of virtual time (from t = 0), a truth record ``{"t_ns", "truth": {"0xNN": [x, y, z]},
"anchors": {"<id>": [x, y, z]}}``, in time order (a truth record follows the frames up to its time).
``t_ns`` is virtual time in nanoseconds; ``rx_ticks`` the receiver's 40-bit DW1000 stamp.
"""

from __future__ import annotations

import json
from typing import IO

from emulator.device import DeviceId
from emulator.world import Reception, Truth, World

TRUTH_PERIOD_S = 0.01


def dump(world: World, seconds: float, out: IO[str]) -> int:
    """Run ``world`` for ``seconds`` and write the records; returns the number of frames written."""
    steps = max(1, round(seconds / TRUTH_PERIOD_S))
    frames = 0
    out.write(_truth_line(world.truth()))
    for k in range(1, steps + 1):
        t_end = min(k * TRUTH_PERIOD_S, seconds)
        for reception in world.advance(t_end):
            out.write(_frame_line(reception))
            frames += 1
        out.write(_truth_line(world.truth()))
    return frames


def _ns(t_s: float) -> int:
    return round(t_s * 1e9)


def _frame_line(r: Reception) -> str:
    record = {"t_ns": _ns(r.t_s), "rx_ticks": r.rx_ticks, "receiver": r.receiver, "sender": r.sender,
              "hex": r.frame.hex()}
    return json.dumps(record) + "\n"


def _truth_line(truth: Truth) -> str:
    record = {
        "t_ns": _ns(truth.t_s),
        "truth": {name: list(xyz) for name, xyz in truth.agents.items()},
        "anchors": {str(DeviceId.parse(name).id): list(xyz) for name, xyz in truth.anchors.items()},
    }
    return json.dumps(record) + "\n"


__all__ = ["TRUTH_PERIOD_S", "dump"]
