# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil sitl``: a standalone simulated Crazyflie in real time, for any cflib client or cfclient.

cf-sitl (real time, ``--exit-on-stdin-eof``: it dies with the bench) plus the bench's emulated
world (the scenario's anchors and neighbours, :class:`emulator.world.World`) and plant (the DUT's
body: by default ``--plant flying``, a Crazyflie 2.1 flown by Bitcraze's controllerPid,
:class:`hil.flight.FlyingPlant`, washed by the neighbours; ``--plant ideal``, the velocity tracker
:class:`hil.plant.Plant`; the neighbours fly the same kind), behind the CRTP proxy of
:mod:`hil.standalone.proxy` on ``udp://127.0.0.1:<port>``. The flying body's controller flies on the
true state here: the bench logs nothing from cf-sitl (the user's client owns its log), so no
estimate reaches it. The loop, one window (10 ms) at a time, in real time
(:class:`hil.scheduler.RealtimeScheduler`):

1. the commander's setpoint (:mod:`hil.standalone.commander`: what the user's client commanded)
   goes to the plant;
2. the world advances to the window's end; its UWB frames heard by the DUT (at the plant's true
   position) are injected at their wall-clock times (or IDEAL_POS, with ``positioning = ideal``);
3. what cf-sitl sent back: UWB_TX to the world (the neighbours hear the DUT), and, while the user
   commanded nothing yet, the firmware's own SETPOINTs (``fc.formationControl``) to the plant;
4. the plant commits the window.

The DUT's body starts on the ground below the scenario's DUT start (a Crazyflie on the floor,
until it is told to take off). cf-sitl keeps its parameter defaults (the user's client sets what
it wants); the formation table of the scenario is uploaded. Nothing is recorded.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from emulator.flight import PlantKind
from emulator.scenario import Scenario, load_scenario
from emulator.types import Vec3
from emulator.world import World
from hil.dut.base import ClosedOnExit, DutError, DutLinkLostError
from hil.dut.sitl import build_sitl, check_binary, launch, stderr_text
from hil.flight import FlyingPlant, dut_seed, neighbour_positions
from hil.link import frames as lf
from hil.link.formation_table import encode_table
from hil.link.port import PacketLink
from hil.plant import Body, BodySampler, Plant
from hil.runner import SEED_MAX, WINDOW_S
from hil.scheduler import RealtimeScheduler
from hil.standalone.commander import Commander
from hil.standalone.proxy import CrtpProxy

DEFAULT_SCENARIO = "lps_static"
"""Eight anchors, three hovering neighbours: UWB positioning works anywhere in the cage."""
DEFAULT_PORT = 19850
"""cf-sitl's own default, the first of cflib's UDP scan range (19850-19859)."""
STOP_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class StandaloneOptions:
    scenario: str = DEFAULT_SCENARIO
    variant: str | None = None
    port: int = DEFAULT_PORT
    """The user's UDP port (0: a free one)."""
    seed: int | None = None
    duration_s: float | None = None
    """Run this long, then stop (None: until stopped)."""
    sitl_binary: Path | None = None
    window_s: float = WINDOW_S
    host: str = "127.0.0.1"
    """The address the user's port is bound to: this machine only unless asked."""
    plant: PlantKind = "flying"
    """The bodies: "flying" (Crazyflie rigid bodies, Bitcraze's controller) or "ideal" (the tracker)."""


def ground_start(scenario: Scenario) -> Vec3:
    """The body's start: on the floor below the scenario's DUT start."""
    x, y, _ = scenario.dut.start
    return (float(x), float(y), 0.0)


class Standalone(ClosedOnExit):
    """cf-sitl, the proxy, the world and the plant of one ``hil sitl``. Entering starts cf-sitl and
    the proxy and says HELLO; :meth:`run` runs the loop until :meth:`stop`, the duration, or a
    dead cf-sitl; leaving stops everything."""

    def __init__(self, options: StandaloneOptions) -> None:
        self.options = options
        if options.duration_s is not None and not options.duration_s > 0.0:
            raise DutError(f"--duration {options.duration_s:g}: must be > 0 s")
        if not 0 <= options.port <= 0xFFFF:
            raise DutError(f"--port {options.port}: must be in 0..65535 (0: any free port)")
        scenario = load_scenario(options.scenario, options.variant)
        self.seed = scenario.seed if options.seed is None else options.seed
        if not 0 <= self.seed <= SEED_MAX:
            raise DutError(f"--seed {self.seed} is outside 0..{SEED_MAX}")
        start = ground_start(scenario)
        self.scenario = sc = dataclasses.replace(scenario, dut=dataclasses.replace(scenario.dut, start=start),
                                                 plant=options.plant)
        self.table = encode_table(sc.formation)
        sw = sc.swarm
        # On the floor until told to take off (d = 3: its hover point is its start), engaged at once.
        altitude = sc.formation.altitude
        self.plant: Body = (Plant(start, sw, altitude, 3, 0.0) if options.plant == "ideal" else
                            FlyingPlant(start, altitude, 3, 0.0, dut_seed(self.seed), sc.disturbance,
                                        "true", lambda: neighbour_positions(self.world)))  # no estimate here
        self._bodies = BodySampler(sc.dut.body_rate_hz)
        """The body states cf-sitl's IMU is synthesised from (PLANT_STATE)."""
        self.commander = Commander(sw.leader_kp, sw.tau_s, options.plant)
        self.world = World(sc, seed=self.seed, dut_position=self.plant.position,
                           dut_attitude=lambda t: self.plant.body(t).attitude)
        self.t_s = 0.0
        self._at: Vec3 = start  # the body at t_s, for other threads (the plant is the loop's alone)
        self.path_m = 0.0
        """Path length the body flew (m)."""
        self.top_m = start[2]
        """Highest the body went (m)."""
        self.problems = 0
        self._stop = threading.Event()
        self._stderr: IO[str] | None = None
        self._process: subprocess.Popen[str] | None = None
        self.proxy: CrtpProxy | None = None
        self.scheduler: RealtimeScheduler | None = None

    # -- life cycle ----------------------------------------------------------------------------------
    def bring_up(self) -> None:
        """cf-sitl, the proxy and the bench's session (ClosedOnExit)."""
        opts = self.options
        binary = build_sitl() if opts.sitl_binary is None else check_binary(opts.sitl_binary, "sitl")
        self._stderr = tempfile.TemporaryFile("w+")  # noqa: SIM115 (lives as long as the process)
        self._process, sitl_uri = launch(binary, self.scenario.dut.radio_id, self.seed, self._stderr,
                                         lockstep=False)
        try:
            self.proxy = CrtpProxy(int(sitl_uri.rsplit(":", 1)[1]), self.commander, opts.port, opts.host)
        except OSError as error:
            raise DutError(f"cannot listen on {opts.host}:{opts.port}: {error.strerror} (--port 0 takes a "
                           "free port)") from error
        self.proxy.start()
        self.scheduler = RealtimeScheduler(self.proxy.link, self.alive)
        ack = self.scheduler.start()
        if ack.radio_id != self.scenario.dut.radio_id:
            raise DutError(f"cf-sitl answered HELLO with radio id 0x{ack.radio_id:02x}")
        result = self.scheduler.table(self.table)
        if result.status != 0:
            raise DutError(f"cf-sitl rejected the formation table (status {result.status})")

    @property
    def uri(self) -> str:
        if self.proxy is None:
            raise DutError("hil sitl: not started")
        return self.proxy.uri

    def alive(self) -> str | None:
        if self._process is not None and (code := self._process.poll()) is not None:
            return f"cf-sitl exited with code {code}{stderr_text(self._stderr)}"
        return None

    def stop(self) -> None:
        """Ends :meth:`run` at its next window (from any thread)."""
        self._stop.set()

    def close(self) -> None:
        if self.proxy is not None:
            self.proxy.close()
            self.proxy = None
        if self._process is not None:
            if self._process.stdin is not None:
                self._process.stdin.close()  # --exit-on-stdin-eof: cf-sitl ends on its own
            try:
                self._process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:  # a cf-sitl that does not end is killed
                self._process.kill()
                self._process.wait()
            if self._process.stdout is not None:
                self._process.stdout.close()
            self._process = None
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    # -- the loop ------------------------------------------------------------------------------------
    def position(self) -> Vec3:
        """The body's true position at the end of the latest window (from any thread)."""
        return self._at

    def run(self) -> None:
        """The real-time loop (see the module); DutLinkLostError if cf-sitl dies."""
        scheduler = self.scheduler
        if scheduler is None:
            raise DutError("hil sitl: not started")
        window_s, duration = self.options.window_s, self.options.duration_s
        ideal = self.scenario.dut.positioning == "ideal"
        link = scheduler.link
        k = 0
        while not self._stop.is_set() and (duration is None or self.t_s < duration - 1e-9):
            reason = self.alive()
            if reason is not None:
                raise DutLinkLostError(self.t_s, reason)
            k += 1
            t0, t_end = self.t_s, k * window_s
            before = self.plant.position(t0)
            commanded = self.commander.commands > 0
            self.plant.apply(t0, self.commander.setpoint(t0, before))
            frames = self.world.advance(t_end)
            state = None
            if ideal:
                pos, vel = self.plant.state(t0)
                state = ((pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2]))
            bodies = self._bodies.due(self.plant, t_end) if scheduler.plant_state else []
            window = scheduler.window(t_end, frames, state, bodies)
            if isinstance(link, PacketLink):
                link.discard(scheduler.cursor)  # what the scheduler took: memory stays bounded
            for event in window.events:
                if isinstance(event, lf.Setpoint) and not commanded:
                    self.plant.apply(t_end, event)
                elif isinstance(event, lf.UwbTx):
                    tx_s = max(0.0, (event.t_us - scheduler.t0_us) * 1e-6)
                    self.world.inject_tx(tx_s, self.world.dut_name, event.frame)
            self.problems += len(window.problems)
            self.plant.commit(t_end)
            self.t_s = t_end
            after = self.plant.position(t_end)
            self._at = after
            self.path_m += math.dist(before, after)
            self.top_m = max(self.top_m, after[2])


def main(options: StandaloneOptions) -> int:
    """``hil sitl``: start, print the ready line, run until Ctrl-C (one line, exit 130), the
    duration (exit 0) or a dead cf-sitl (one line, exit 1)."""
    started = time.monotonic()
    standalone: Standalone | None = None
    try:
        standalone = Standalone(options)
        with standalone:
            sc = standalone.scenario
            label = sc.name + (f"/{sc.variant}" if sc.variant else "")
            print(f"hil sitl ready {standalone.uri} (scenario {label}, "
                  f"DUT {sc.dut.name}, seed {standalone.seed}); Ctrl-C to stop", flush=True)
            standalone.run()
    except KeyboardInterrupt:
        flown = "" if standalone is None else f"; the body flew {standalone.path_m:.2f} m"
        print(f"hil sitl: stopped (Ctrl-C) after {time.monotonic() - started:.1f} s{flown}", file=sys.stderr)
        return 130
    except DutLinkLostError as lost:
        print(f"hil sitl: {lost}", file=sys.stderr)
        return 1
    problems = f"; {standalone.problems} link problems (e.g. late sends)" if standalone.problems else ""
    print(f"hil sitl: {standalone.t_s:g} s run; the body flew {standalone.path_m:.2f} m{problems}",
          file=sys.stderr)
    return 0


__all__ = ["DEFAULT_PORT", "DEFAULT_SCENARIO", "Standalone", "StandaloneOptions", "ground_start", "main"]
