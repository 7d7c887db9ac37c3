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

from emulator.flight import Disturbance
from emulator.neighbours import SwarmParams
from hil.cli import build_parser
from hil.flight import FlyingPlant
from hil.link import frames as lf
from hil.plant import Body, Plant
from hil.standalone.commander import PORT_HL, PORT_SETPOINT_GENERIC, Commander
from hil.standalone.run import Standalone

from .conftest import REPO, connected
from .test_sitl_cflib_examples import EXAMPLES, LONG

DT_S = 0.01


def fly(commander: Commander, plant: Body, t0: float, t1: float) -> float:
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


def test_high_level_commander_flies_bitcrazes_plan_on_the_flying_plant() -> None:
    """The planner's goal is a position setpoint to Bitcraze's controllerPid (its velocity and
    acceleration unused, as in the firmware): the body lags the plan and settles on its end.
    Tolerances measured over seeds 1, 2, 3, 5: the z loop's integrator, wound up on the floor, holds
    the body 4.7-6.8 cm above a 1 m take-off 3 s after it; 1.8 cm off a go_to's end 2 s after it."""
    params = SwarmParams()
    plant = FlyingPlant((0.0, 0.0, 0.0), 1.0, 3, 0.0, 5, Disturbance())
    commander = Commander(params.leader_kp, params.tau_s, "flying")
    t = fly(commander, plant, 0.0, 0.1)
    commander.handle(PORT_HL, 0, struct.pack("<BBff?f", 7, 0, 1.0, 0.0, False, 2.0))  # takeoff 2
    sp = commander.setpoint(t, plant.position(t))
    assert sp.kind == lf.SetpointKind.POSITION and sp.v[2] == pytest.approx(0.0, abs=0.01)
    t = fly(commander, plant, t, 5.0)
    assert plant.position(t)[2] == pytest.approx(1.0, abs=0.08)
    commander.handle(PORT_HL, 0, struct.pack("<BBBBfffff", 12, 0, 1, 0, 0.5, 0.0, 0.0, 0.0, 1.0))
    t = fly(commander, plant, t, 8.0)
    assert plant.position(t)[:2] == pytest.approx((0.5, 0.0), abs=0.03)
    piece = [0.0, 0.1, *[0.0] * 6] + [0.0] * 24 + [2.0]
    commander.memory_write(0, struct.pack("<33f", *piece))
    commander.handle(PORT_HL, 0, struct.pack("<BBBBIB", 6, 1, 1, 0, 0, 1))  # define trajectory 1
    commander.handle(PORT_HL, 0, struct.pack("<BBBBBBf", 13, 0, 1, 0, 0, 1, 1.0))  # start it, relative
    t = fly(commander, plant, t, 12.0)
    assert plant.position(t)[0] == pytest.approx(0.7, abs=0.03)
    commander.handle(PORT_HL, 0, struct.pack("<BBff?f", 8, 0, 0.0, 0.0, False, 2.0))  # land 2
    t = fly(commander, plant, t, 15.0)
    assert plant.position(t)[2] == 0.0  # on the floor, never through it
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


FIGURE_8_TOLERANCE_M = {"ideal": 0.05, "flying": 0.08}
"""How far the figure 8's extremes may lie from its pieces' own. The ideal tracker is fed the plan's
velocity and acceleration and follows it within 5 cm. Bitcraze's controllerPid on the flying plant
uses the plan's position only (commander.py), so it lags the plan and cuts its turns. Measured on
lps_static (seed 3401) in two runs: the flying body's worst extreme 5.0 and 4.4 cm off the pieces'
(y min; the others 1.0-2.6 cm), the ideal tracker's 0.4 cm. Real time on a loaded 2-core machine
adds jitter, hence 8 cm, not 5."""


@pytest.mark.skipif(not LONG, reason="flies a 7.3 s figure 8: runs with CFLIB_EXAMPLES_LONG=1 (make soak)")
@pytest.mark.parametrize("hil_sitl", ["flying", "ideal"], indirect=True)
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
    high = np.array([p for p in track if p[2] > 0.95])
    flown = [high[:, 0].min(), high[:, 0].max(), high[:, 1].min(), high[:, 1].max()]
    planned = [start[0] + min(xs), start[0] + max(xs), start[1] + min(ys), start[1] + max(ys)]
    misses = np.round(np.subtract(flown, planned), 3).tolist()
    print(f"{hil_sitl.options.plant}: extremes off the pieces' by {misses} m (x min, x max, y min, y max)")
    assert np.abs(misses).max() <= FIGURE_8_TOLERANCE_M[hil_sitl.options.plant], misses
    assert hil_sitl.path_m > 7.5  # 6.1 m of figure 8, 1 m up, 1 m down
    assert hil_sitl.position()[2] < 0.05
    assert hil_sitl.commander.refused == 0


def test_hil_sitl_flies_the_flying_plant_unless_told_ideal() -> None:
    assert build_parser().parse_args(["sitl"]).plant == "flying"
    assert build_parser().parse_args(["sitl", "--plant", "ideal"]).plant == "ideal"
