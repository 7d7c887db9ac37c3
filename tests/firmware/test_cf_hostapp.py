# SPDX-License-Identifier: GPL-3.0-or-later
"""cf-hostapp, the Crazyflie app on the host with Bitcraze's Loco, TDoA, Kalman and CRTP code
(firmware/crazyflie/host/hostapp.mk), through its DUT kinds (hil.dut.cfhost): both builds, and a
short live run of lps_static's hw variant on the ASan+UBSan build, in real time (about 15 s):
cflib connects and finds the bench's log and param names, the injected frames reach Bitcraze's
Kalman filter through the fake DW1000 (the estimate converges on the plant), the neighbours' P2P
frames reach the core, and every P2P frame the core transmits comes back upstream byte-exact as
a P2P frame of the DUT; the app channel's overflow, with the link task stalled, comes back as
ERROR QUEUE_FULL; and a burst the link cannot carry comes back as ERROR frames. Run by
``make crazyflie-hostapp-test`` (``make test``)."""

from __future__ import annotations

import contextlib
import math
import os
import socket
import tempfile
import time
from pathlib import Path

from emulator.codecs.p2p import decode_frame, encode_frame
from emulator.scenario import load_scenario
from hil.budgets.evaluate import Run
from hil.dut.base import DutSetup
from hil.dut.cfhost import BINARIES
from hil.dut.registry import live_kind
from hil.dut.sitl import REPO, build, launch
from hil.link import frames as lf
from hil.recording import Recording
from hil.runner import RunOptions, run_scenario

SCENARIO, VARIANT = "lps_static", "hw"
RUN_S = 10.0
SETTLED_S = 3.0
"""The estimate is judged from here (the Kalman filter starts at the origin)."""
LIMIT_M = 0.10
"""lps_static.position_rmse's limit (fixtures/budgets)."""
APP_CHANNEL = 0xD2
"""The CRTP header of the app channel (port 13, channel 2)."""
BURST = 5000
"""UWB frames sent back to back, unpaced: far more than the socket's and CRTP's queues hold."""
LOSS_CODES = {lf.ErrorCode.SEQ_GAP, lf.ErrorCode.SEQ_STALE, lf.ErrorCode.ORPHAN_CONT,
              lf.ErrorCode.INTERRUPTED, lf.ErrorCode.QUEUE_FULL}
"""The ERROR codes that report packets lost on the way (firmware/LINK_FRAMES.md §5)."""
STALL_MS = 300
"""hil.stallMs of the overflow test: the link task sleeps this long once."""
STALLED_FRAMES = 60
"""UWB frames sent 2 ms apart from the stall on: 120 ms of them, far more than the 10 slots."""
COUNTERS = {"app": (500, ("hil.injected", "hil.queueFull", "hil.upDropped", "fc.p2pRx", "fc.p2pTx",
                          "hil.plantStates"))}


def test_both_builds_are_executables() -> None:
    for spec, binary in BINARIES.items():
        path = build(binary, spec)
        assert path == REPO / binary
        assert os.access(path, os.X_OK)


def test_a_short_live_run_on_the_sanitizer_build(tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIO, VARIANT)
    result = run_scenario(SCENARIO, VARIANT, RunOptions(dut="cfhost-san", record_dir=tmp_path, report=False,
                                                        duration_s=RUN_S, extra_log_blocks=COUNTERS))
    assert result.failure is None
    recording = Recording.open(result.path)
    assert recording.provenance["dut"] == "cfhost"
    t_log, _, n = recording.log("app")
    assert n["hil.injected"][-1] > 1000
    assert n["hil.queueFull"][-1] == 0
    assert n["hil.upDropped"][-1] == 0
    assert n["hil.plantStates"][-1] > 0
    assert n["fc.p2pRx"][-1] > 0

    error = Run(recording).estimate_rmse(SETTLED_S, math.inf, "xy")
    assert error.samples > 100
    assert error.value <= LIMIT_M

    sent = list(recording.dut_p2p())
    assert len(sent) > 0
    # every frame the core counted by the last counter sample reached the bench (give or take the
    # ones in flight around that sample)
    before = sum(1 for frame in sent if frame.t_s <= t_log[-1])
    assert abs(before - n["fc.p2pTx"][-1]) <= 2
    for frame in sent:
        decoded = decode_frame(frame.data)
        assert decoded.sender_id == scenario.dut.radio_id
        assert encode_frame(decoded) == frame.data


def test_the_app_channel_s_overflow_comes_back_as_queue_full(tmp_path: Path) -> None:
    """The app channel's 10 slots overflow while the link task is stalled (the param hil.stallMs, a
    fault the bench can inject on a Crazyflie too): the link task counts it (hil.overflows) and sends
    ERROR QUEUE_FULL upstream, which makes a run INCONCLUSIVE. Without the stall the app task
    (priority 3) drains the app channel faster than the CRTP tasks feed it."""
    kind = live_kind("cfhost")
    with kind.open("cfhost", DutSetup(0x26, 1, tmp_path)) as dut:
        dut.link.hello(caps=int(lf.Cap.TX_MIRROR | lf.Cap.SETPOINT))
        at = dut.link.mark()
        dut.set_param("hil.stallMs", STALL_MS)
        frame = bytes(range(30))
        for i in range(STALLED_FRAMES):  # one frame every 2 ms, well within the link's rate
            dut.link.send_packets(dut.link.uwb_rx_packets(frame, 1000 * i, 0))
            time.sleep(0.002)
        error = dut.link.wait_for(lf.ErrorReport, at, timeout=5.0,
                                  match=lambda e: e.code == lf.ErrorCode.QUEUE_FULL)
    assert error.code == lf.ErrorCode.QUEUE_FULL


def test_a_burst_the_link_cannot_carry_is_reported() -> None:
    """The frames lost on the way (the UDP socket's buffer, crtp.c's port queue) are reported by the
    app's link task as sequence ERROR frames upstream, as a Crazyflie reports them."""
    binary = build(BINARIES["cfhost"], "cf-hostapp")
    with tempfile.TemporaryFile("w+") as stderr:
        process, uri = launch(binary, 0x26, 1, stderr, lockstep=False, program="cf-hostapp")
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
                sock.connect(("127.0.0.1", int(uri.rsplit(":", 1)[1])))
                sock.settimeout(0.5)
                sender = lf.Sender()
                for packet in sender.packets(lf.Hello()):
                    sock.send(bytes((APP_CHANNEL,)) + packet)
                frame = bytes(range(30))
                for i in range(BURST):
                    for packet in sender.uwb_rx(frame, 1000 * i, 0):
                        sock.send(bytes((APP_CHANNEL,)) + packet)
                up = lf.Reassembler(lf.UP)
                events: list[object] = []
                deadline = time.monotonic() + 5.0
                with contextlib.suppress(TimeoutError):
                    while time.monotonic() < deadline:
                        data = sock.recv(64)
                        if data[0] == APP_CHANNEL:
                            events += up.feed(data[1:])
        finally:
            assert process.stdin is not None
            process.stdin.close()
            process.wait(timeout=5)
    assert any(isinstance(e, lf.HelloAck) for e in events)
    errors = [e for e in events if isinstance(e, lf.ErrorReport)]
    assert errors
    assert {e.code for e in errors} <= LOSS_CODES
