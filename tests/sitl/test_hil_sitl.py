# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil sitl`` (hil/standalone, docs/crtp_cflib.md §10): the bench's commander on Bitcraze's
planner, the CRTP proxy's sessions, a cflib client flying the body, and the command's Ctrl-C.

Cost: about 15 s (two short real-time runs and two CLI starts); the figure 8 of the cflib example
(about 20 s) runs with CFLIB_EXAMPLES_LONG=1 only (make soak)."""

from __future__ import annotations

import os
import runpy
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from emulator.neighbours import SwarmParams
from hil.link import frames as lf
from hil.plant import Plant
from hil.standalone.commander import PORT_HL, PORT_SETPOINT_GENERIC, Commander
from hil.standalone.run import Standalone

from .conftest import REPO, connected
from .test_sitl_cflib_examples import EXAMPLES, LONG

DT_S = 0.01


def fly(commander: Commander, plant: Plant, t0: float, t1: float) -> float:
    """Runs the commander and the plant from t0 to t1 as the loop does; the time reached."""
    t = t0
    while t < t1 - 1e-9:
        plant.apply(t, commander.setpoint(t, plant.position(t)))
        t = round(t + DT_S, 9)
        plant.commit(t)
    return t


def test_high_level_commander_flies_bitcrazes_plan() -> None:
    params = SwarmParams()
    plant = Plant((0.0, 0.0, 0.0), params, 1.0, 3, 0.0)
    commander = Commander(params.leader_kp, params.tau_s)
    t = fly(commander, plant, 0.0, 0.1)
    commander.handle(PORT_HL, 0, struct.pack("<BBff?f", 7, 0, 1.0, 0.0, False, 2.0))  # takeoff 2
    t = fly(commander, plant, t, 2.5)
    assert plant.position(t)[2] == pytest.approx(1.0, abs=0.01)
    # go_to 2, relative, 0.5 m along x in 1 s
    commander.handle(PORT_HL, 0, struct.pack("<BBBBfffff", 12, 0, 1, 0, 0.5, 0.0, 0.0, 0.0, 1.0))
    t = fly(commander, plant, t, 3.5)
    assert plant.position(t)[:2] == pytest.approx((0.5, 0.0), abs=0.02)
    # a one-piece trajectory in the memory: x(t) = 0.1 t over 2 s, relative to where the body is
    piece = [0.0, 0.1, *[0.0] * 6] + [0.0] * 24 + [2.0]
    commander.memory_write(0, struct.pack("<33f", *piece))
    commander.handle(PORT_HL, 0, struct.pack("<BBBBIB", 6, 1, 1, 0, 0, 1))  # define trajectory 1
    commander.handle(PORT_HL, 0, struct.pack("<BBBBBBf", 13, 0, 1, 0, 0, 1, 1.0))  # start it, relative
    t = fly(commander, plant, t, 6.0)
    assert plant.position(t)[0] == pytest.approx(0.7, abs=0.02)
    commander.handle(PORT_HL, 0, struct.pack("<BBff?f", 8, 0, 0.0, 0.0, False, 2.0))  # land 2
    t = fly(commander, plant, t, 8.5)
    assert plant.position(t)[2] == pytest.approx(0.0, abs=0.01)
    assert (commander.commands, commander.refused) == (5, 0)


def test_low_level_setpoints_take_over_and_the_floor_holds() -> None:
    params = SwarmParams()
    plant = Plant((0.0, 0.0, 0.0), params, 1.0, 3, 0.0)
    commander = Commander(params.leader_kp, params.tau_s)
    down = struct.pack("<Bffff", 8, 0.0, 0.0, -0.5, 0.0)  # world velocity down, from the floor
    commander.handle(PORT_SETPOINT_GENERIC, 0, down)
    t = fly(commander, plant, 0.0, 1.0)
    assert plant.position(t)[2] == pytest.approx(0.0, abs=1e-6)
    hover = struct.pack("<Bffff", 10, 0.5, 0.0, 90.0, 0.5)  # 0.5 m/s forward at 0.5 m, turning left
    commander.handle(PORT_SETPOINT_GENERIC, 0, hover)
    t = fly(commander, plant, t, 2.0)
    x, y, z = plant.position(t)
    assert z == pytest.approx(0.5, abs=0.05) and y > 0.05  # the body turned left while flying forward
    commander.handle(PORT_SETPOINT_GENERIC, 0, bytes([0]))  # stop: the motors stop, the body comes down
    sp = commander.setpoint(t, plant.position(t))
    assert sp.kind == lf.SetpointKind.POSITION and sp.v == (x, y, 0.0)
    t = fly(commander, plant, t, 4.0)
    assert plant.position(t)[2] == pytest.approx(0.0, abs=0.03)  # the plant's lag: no ground contact
    assert commander.refused == 0


def test_a_cflib_client_flies_the_body_and_a_second_is_refused(hil_sitl: Standalone,
                                                               tmp_path: Path) -> None:
    with connected(hil_sitl.uri, tmp_path / "cache") as scf:
        assert hil_sitl.proxy is not None
        owner = hil_sitl.proxy.owner
        assert owner is not None
        # a second client: its connect request is answered with the refusal on the console port
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as other:
            other.settimeout(5.0)
            other.sendto(bytes([0xF1]), ("127.0.0.1", hil_sitl.proxy.port))
            text = b""
            while not text.endswith(b"\n"):
                packet = other.recv(64)
                assert packet[0] >> 4 == 0  # the console port
                text += packet[1:]
            assert text == f"hil sitl busy: session owned by {owner[0]}:{owner[1]}\n".encode()
        assert hil_sitl.proxy.owner == owner
        hl = scf.cf.high_level_commander
        hl.takeoff(0.5, 1.0)
        time.sleep(1.6)
        assert hil_sitl.position()[2] == pytest.approx(0.5, abs=0.05)
        hl.go_to(0.3, 0.0, 0.0, 0.0, 0.8, relative=True)
        time.sleep(1.3)
        hl.land(0.0, 1.0)
        time.sleep(1.6)
    assert hil_sitl.position()[2] == pytest.approx(0.0, abs=0.05)
    assert hil_sitl.path_m > 1.2
    assert hil_sitl.commander.refused == 0
    assert hil_sitl.proxy is not None and hil_sitl.proxy.stats.foreign_dropped >= 1
    link = hil_sitl.proxy.link  # what the loop has taken is forgotten: memory stays bounded
    assert link.discarded > 0 and len(link.events) < 500, (link.discarded, len(link.events))


def test_ctrl_c_ends_hil_sitl_with_one_line(sitl_binary: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "sitl", "--port", "0", "--sitl-binary",
                             str(sitl_binary)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        assert proc.stdout is not None
        ready = proc.stdout.readline()
        assert ready.startswith("hil sitl ready udp://127.0.0.1:"), ready
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130
    assert err.strip().count("\n") == 0 and err.startswith("hil sitl: stopped (Ctrl-C)"), err


def _running(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting to be reaped does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text(encoding="ascii").rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _children(pid: int) -> list[int]:
    text = Path(f"/proc/{pid}/task/{pid}/children").read_text(encoding="ascii")
    return [int(p) for p in text.split()]


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc to find cf-sitl")
def test_cf_sitl_ends_when_hil_sitl_is_killed(sitl_binary: Path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "sitl", "--port", "0", "--sitl-binary",
                             str(sitl_binary)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().startswith("hil sitl ready")
        (child,) = _children(proc.pid)
        assert Path(f"/proc/{child}/exe").resolve() == sitl_binary.resolve()
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 10.0
        while _running(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _running(child), "cf-sitl outlived the killed hil sitl"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.skipif(not LONG, reason="flies a 7.3 s figure 8: runs with CFLIB_EXAMPLES_LONG=1 (make soak)")
def test_the_high_level_examples_flight_flies_bitcrazes_figure_8(hil_sitl: Standalone,
                                                                 tmp_path: Path) -> None:
    """autonomous_sequence_high_level.py's own upload_trajectory and run_sequence (the whole example,
    reset_estimator included, runs in test_sitl_cflib_examples.py): the body flies the figure 8 where
    Bitcraze's planner puts it, which the example itself cannot check."""
    script = EXAMPLES / "autonomy" / "autonomous_sequence_high_level.py"
    example = runpy.run_path(str(script), run_name="example")  # its functions, not its __main__
    figure8 = example["figure8"]
    start = hil_sitl.position()
    track: list[tuple[float, float, float]] = []
    done = threading.Event()

    def sample() -> None:
        while not done.wait(0.02):
            track.append(hil_sitl.position())

    sampler = threading.Thread(target=sample, daemon=True)
    with connected(hil_sitl.uri, tmp_path / "cache") as scf:
        duration = example["upload_trajectory"](scf.cf, 1, figure8)
        sampler.start()
        try:
            example["run_sequence"](scf.cf, 1, duration)
        finally:
            done.set()
            sampler.join()
    # the pieces' own extent, shifted to where the take-off put the body (relative trajectory)
    xs, ys = zip(*((np.polyval(row[8:0:-1], t), np.polyval(row[16:8:-1], t))
                   for row in figure8 for t in np.linspace(0.0, row[0], 50)), strict=True)
    high = [p for p in track if p[2] > 0.95]
    assert min(p[0] for p in high) == pytest.approx(start[0] + min(xs), abs=0.05)
    assert max(p[0] for p in high) == pytest.approx(start[0] + max(xs), abs=0.05)
    assert min(p[1] for p in high) == pytest.approx(start[1] + min(ys), abs=0.05)
    assert max(p[1] for p in high) == pytest.approx(start[1] + max(ys), abs=0.05)
    assert hil_sitl.path_m > 7.5  # 6.1 m of figure 8, 1 m up, 1 m down
    assert hil_sitl.position()[2] < 0.05
    assert hil_sitl.commander.refused == 0
