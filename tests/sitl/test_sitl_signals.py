# SPDX-License-Identifier: GPL-3.0-or-later
"""The log variables the budgets read (hil.budgets.evaluate.SIGNALS) are in cf-sitl's log TOC,
with the types and the meaning the budgets assume.

The DUT is the follower 0x33 of square4 with its formation table, its position fed ideally; known
numbers of P2P and TDoA3 frames go in, in lockstep:

- fc.p2pRx counts every P2P frame handed to the core (unknown senders too), fc.lawRuns the law's
  executions: in p2p mode one per stored frame, so never ahead of fc.p2pRx (the budget's check);
- fc.latCount / fc.latP99: P2P-to-setpoint latencies (us of DUT time), zero in p2p mode, the
  time to the next radio event in hybrid mode;
- fc.controlRate, fc.P2PRate: the same events as rates (1/s); fc.rxRate: TDoA3 frames received.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from emulator.codecs import p2p, tdoa3
from emulator.formation import load_formation
from hil.budgets import metrics
from hil.budgets.evaluate import SIGNALS
from hil.link import frames as lf
from hil.link.cflib_transport import AppLink
from hil.link.formation_table import encode_table
from hil.runner import APP_BLOCK

from .conftest import LogCollector, connected, running_sitl, set_param

DUT = 0x33
NEIGHBOURS = (0x26, 0x27, 0x28)
STRANGER = 0x55
"""Not in the formation: its frames are counted by fc.p2pRx but never run the law."""
WINDOW_US = 10_000
WINDOWS = 200
TDOA3_PER_WINDOW = 2
TYPES = {
    "fc.spStatus": "uint8_t",
    **{name: "uint32_t" for name in ("fc.lawRuns", "fc.p2pRx", "fc.latCount", "fc.latP99")},
    **{name: "float" for name in ("fc.controlRate", "fc.P2PRate", "fc.rxRate", "stateEstimate.x",
                                  "stateEstimate.y", "stateEstimate.z")},
}
APP_ONLY = {name for _, names in APP_BLOCK.values() for name in names}
"""Signals only the Crazyflie app logs (hil.stackFree, for fixtures/budgets/hardware.toml)."""
COUNTS = ["fc.lawRuns", "fc.p2pRx", "fc.latCount", "fc.latP99"]
RATES = ["fc.controlRate", "fc.P2PRate", "fc.rxRate"]


class Dut:
    """cf-sitl as square4's follower, connected, its table accepted, fed its position ideally."""

    def __init__(self, scf: Any, link: AppLink) -> None:
        self.cf = scf.cf
        self.link = link
        self.t0 = 0

    def start(self, mode: int) -> None:
        self.t0 = self.link.hello(lockstep=True).now_us
        at = self.link.mark()
        self.link.send(lf.Table(encode_table(load_formation("square4"))))
        assert self.link.wait_for(lf.TableResult, at).status == 0
        for name, value in (("fc.mode", mode), ("fc.posSource", 1), ("fc.formationControl", 1)):
            set_param(self.cf, name, value)
        self.link.send(lf.IdealPos(0, (-0.75, 0.75, 1.5), (0.0, 0.0, 0.0)))

    def window(self, k: int, frames: list[tuple[int, bytes]]) -> lf.Ack:
        """Window k (from 0): ``frames`` as (dt us, frame), then ADVANCE to its end."""
        for dt_us, frame in frames:
            self.link.send(lf.UwbRx(frame, 0, dt_us))
        return self.link.advance(self.t0 + (k + 1) * WINDOW_US)


@pytest.fixture
def dut(sitl_binary: Path, tmp_path: Path) -> Iterator[Dut]:
    with (running_sitl(sitl_binary, "--radio-id", f"0x{DUT:02x}") as sitl,
          connected(sitl.uri, tmp_path / "cache") as scf):
        link = AppLink(scf.cf)
        try:
            yield Dut(scf, link)
        finally:
            link.close()


def p2p_frame(sender: int) -> bytes:
    return p2p.encode_frame(p2p.P2pFrame(sender, (0.1 * sender, -0.5, 1.5)))


def anchor_frame(anchor_id: int, seq: int) -> bytes:
    return tdoa3.encode_frame(anchor_id, tdoa3.Tdoa3Packet(seq, 0x1000 * seq, (), (0.0, 0.0, 0.0)))


def test_every_budget_signal_is_in_the_log_toc(dut: Dut) -> None:
    assert set(SIGNALS.values()) - APP_ONLY == set(TYPES)
    toc = dut.cf.log.toc
    for name, ctype in TYPES.items():
        group, _, short = name.partition(".")
        element = toc.get_element(group, short)
        assert element is not None, f"{name} is not in cf-sitl's log TOC"
        assert element.ctype == ctype, (name, element.ctype)


def test_counters_in_p2p_mode(dut: Dut) -> None:
    dut.start(mode=0)
    counts = LogCollector(dut.cf, "counts", 100, COUNTS)
    rates = LogCollector(dut.cf, "rates", 100, RATES)
    counts.start()
    rates.start()
    stored = strangers = 0
    for k in range(WINDOWS):
        frames = [(1000 + 3000 * i, p2p_frame(n)) for i, n in enumerate(NEIGHBOURS)]
        frames += [(500 + 5000 * i, anchor_frame(i, k & 0x7F)) for i in range(TDOA3_PER_WINDOW)]
        if k % 10 == 0:
            frames.append((9500, p2p_frame(STRANGER)))
            strangers += 1
        stored += len(NEIGHBOURS)
        ack = dut.window(k, sorted(frames))
    assert ack.errors == 0
    samples = [s for _, s in counts.snapshot()]
    law = np.array([s["fc.lawRuns"] for s in samples], dtype=np.float64)
    received = np.array([s["fc.p2pRx"] for s in samples], dtype=np.float64)
    last = samples[-1]
    assert (last["fc.p2pRx"], last["fc.lawRuns"]) == (stored + strangers, stored)
    assert metrics.counter_excess(law, received).value <= 0
    assert last["fc.latCount"] == stored and last["fc.latP99"] == 0   # the law runs on reception
    _, rate = rates.snapshot()[-1]
    seconds = WINDOW_US * 1e-6
    expected = {"fc.controlRate": len(NEIGHBOURS) / seconds, "fc.P2PRate": (len(NEIGHBOURS) + 0.1) / seconds,
                "fc.rxRate": TDOA3_PER_WINDOW / seconds}
    for name, value in expected.items():
        assert rate[name] == pytest.approx(value, rel=0.05), (name, rate)


def test_latency_in_hybrid_mode(dut: Dut) -> None:
    dut.start(mode=1)
    set_param(dut.cf, "fc.p2pTxRate", 1)  # the DUT's own P2P TX (a radio event when sent): at 0.5 ms
    counts = LogCollector(dut.cf, "counts", 100, COUNTS)
    counts.start()
    dut.window(0, [(500, anchor_frame(0, 1)), (2000, p2p_frame(NEIGHBOURS[0])), (4500, anchor_frame(1, 1))])
    dut.window(19, [])  # to 200 ms: two log samples
    _, last = counts.snapshot()[-1]
    # hybrid: the law runs at every radio event; the first after the P2P frame is 2.5 ms later
    assert last["fc.latCount"] == 1 and last["fc.latP99"] == 2500
    assert last["fc.lawRuns"] > last["fc.p2pRx"] == 1
