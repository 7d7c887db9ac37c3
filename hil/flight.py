# SPDX-License-Identifier: GPL-3.0-or-later
"""The DUT's flying body: a Crazyflie 2.1 rigid body flown by Bitcraze's controller
(:mod:`emulator.flight`), a :class:`hil.plant.Body` like the ideal :class:`hil.plant.Plant`.

Bitcraze's controller flies on the DUT's own estimate, as on a real Crazyflie, where
``controllerPid`` acts on the Kalman estimate, so the truth is off by what LPS gets wrong: its
position (``feedback = "position"``, the scenarios' default) or its position and velocity
(``feedback = "estimate"``; emulator.flight.FEEDBACKS says why the default leaves the velocity true).
Each ``stateEstimate`` sample the DUT logs (x, y, z in the ``state`` block; vx, vy, vz in the
``velocity`` block, in lockstep only: a real-time link has no room for it,
hil.runner.bench_log_blocks) gives the estimate's error, the sample minus the body's true state at
the sample's own DUT time, and the controller flies on the true state plus that error from the first
tick at or after the bench time the sample was delivered, held until the next sample. Holding the
error, not the estimate, is the honest treatment of the sample's age: between its updates the real
filter moves its estimate with the body (IMU prediction at 100 Hz), so the error changes slowly
(correlated over about 1 s, emulator.neighbours.LPS_ESTIMATE_ERROR) where a held estimate would lag
the body by its speed times the age (up to 10 ms in lockstep, 20 ms in real time). Attitude and body
rates are the true ones: in a cf-sitl ral_drift run (seed 20250537, stabilizer.roll/pitch logged at
100 Hz against the body's attitude) the estimate's roll and pitch err by 0.32 and 0.34 degrees std
(means below 0.15 degrees), a lateral acceleration error of 0.06 m/s^2 the velocity loop absorbs,
against 0.78 degrees of true tilt. Before the first sample, and with ``feedback = "true"``, the
controller flies on the true state; with ``feedback = "position"`` on the estimated position and the
true velocity.

The DUT feels its neighbours' propeller wash, the model the emulated agents feel
(:class:`emulator.flight.Disturbance`, the scenario's, computed in firmware/plant/plant.c from the
neighbours' positions): the emulated agents' true positions are read at each commit (the world's, at
the window's end) and wash the DUT over the next window, a lag of at most one window (10 ms, about
1 cm of a neighbour's travel, against a wash radius of 0.12 m).

Setpoints are read as the ideal plant reads them: before ``engage_s`` and before the first
setpoint the controller holds the hover point above the start (the formation's altitude when
d = 2); a POSITION setpoint is an absolute position; a VELOCITY setpoint is a world velocity, with
``z_hold`` an absolute altitude. A setpoint takes effect from the first controller tick (1 ms) at
or after the bench time it was applied.

:meth:`FlyingPlant.state` answers from the kept ticks (``HISTORY_S`` back), the committed state,
or a prediction with the setpoints known so far (the body is copied and flown ahead, noise and
all: a prediction is exactly what a commit gives unless a setpoint arrives that takes effect
before its end, so a commit adopts the prediction instead of flying the ticks again). Between ticks the
state is extrapolated from the tick before (exact to a few micrometres within 1 ms).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from emulator.channel import Purpose, generator
from emulator.flight import HOVER, ROW, TICK_S, VELOCITY, VELOCITY_ZHOLD, Bodies, Disturbance, Feedback
from emulator.scenario import Scenario
from emulator.types import FloatArray, Vec3
from emulator.world import World
from hil.link import frames as lf
from hil.plant import HISTORY_S, Body, BodyState, Plant

_EPS = 1e-9
_CHUNK = 10
"""A prediction is flown to the next multiple of this many ticks (10 ms, the lockstep window the
runner uses by default): one native call per window, and its end is where the next commit falls,
so the commit adopts it."""
_DUT_KEY = 0xD0
"""Spawn key of the DUT body's seed under Purpose.SWARM (the world's swarm generator has none)."""
Command = tuple[int, Vec3]
"""A plant input: a setpoint, mode (emulator.flight HOVER, VELOCITY, VELOCITY_ZHOLD) and three values,
or an estimate error, :data:`_POSITION_ERROR` or :data:`_VELOCITY_ERROR` and the error."""
_POSITION_ERROR, _VELOCITY_ERROR = -1, -2
ESTIMATE_POSITION = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z")
ESTIMATE_VELOCITY = ("stateEstimate.vx", "stateEstimate.vy", "stateEstimate.vz")
"""The DUT's log variables the controller's estimate comes from."""


class FlyingPlant:
    """True state of the DUT's flying body (world frame)."""

    def __init__(self, start: Sequence[float], altitude: float, d: int, engage_s: float, seed: int,
                 disturbance: Disturbance, feedback: Feedback = "position",
                 neighbours: Callable[[], Sequence[Vec3]] | None = None) -> None:
        if len(start) != 3 or not all(math.isfinite(v) for v in start):
            raise ValueError(f"start: must be 3 finite numbers, got {start}")
        self._engage_k = max(0, math.ceil(engage_s / TICK_S - _EPS))
        hover_z = altitude if d == 2 else float(start[2])
        self._hover = (HOVER, (float(start[0]), float(start[1]), hover_z))
        self._body = Bodies(np.array([start], dtype=np.float64), [seed], disturbance)
        self._body.command([HOVER], np.array([self._hover[1]]))
        self._current = self._hover
        self._pending: deque[tuple[int, Command]] = deque()
        keep = max(2, round(HISTORY_S / TICK_S))
        self._history: list[list[float]] = [[]] * keep
        """Row k % keep: the state at tick k (k from committed - keep + 1 to committed)."""
        self._history[0] = self._body.states()[0].tolist()
        self._oldest = 0
        self._ahead: list[list[float]] = []
        """Predicted states of ticks committed + 1, ..., ``_ahead_body.tick`` (dropped when a setpoint
        arrives that takes effect before the prediction's last tick)."""
        self._ahead_body: Bodies | None = None
        self._ahead_current = self._current
        self.applied = 0
        """Setpoints that took effect (the ones before engage_s are ignored, as the pilot holds the DUT)."""
        self._feedback = feedback
        self._neighbours = neighbours
        """The other drones' true positions now (at the last commit's end), whose wash acts on this one."""
        self._sources: FloatArray | None = None
        """Their positions read at the last commit, washing the ticks after it (None: no other drone)."""
        self.estimates = 0
        """Estimate samples taken (unless feedback is "true"; a sample older than the kept ticks is not)."""

    @property
    def committed_s(self) -> float:
        return self._body.tick * TICK_S

    def apply(self, t_s: float, setpoint: lf.Setpoint) -> None:
        """A setpoint the DUT issued, delivered to the bench at bench time ``t_s``."""
        if not t_s >= self.committed_s - _EPS:
            raise ValueError(f"t_s: {t_s} is before the committed time {self.committed_s}")
        if not all(math.isfinite(v) for v in setpoint.v):
            raise ValueError(f"setpoint {setpoint.sp_seq}: non-finite components {setpoint.v}")
        self._input(max(self._engage_k, math.ceil(t_s / TICK_S - _EPS)), _command(setpoint))

    def estimate(self, t_s: float, sample_s: float, values: Mapping[str, float]) -> None:
        """A log sample of the DUT taken at bench time ``sample_s`` (its DUT time), delivered at
        ``t_s``: its :data:`ESTIMATE_POSITION` and :data:`ESTIMATE_VELOCITY` values, where present,
        give the estimate error the controller flies with (no effect with feedback "true"; the
        position alone with feedback "position")."""
        if self._feedback == "true":
            return
        kinds = ((_POSITION_ERROR, ESTIMATE_POSITION), (_VELOCITY_ERROR, ESTIMATE_VELOCITY))
        wanted = [(kind, names) for kind, names in kinds[:1 if self._feedback == "position" else 2]
                  if all(math.isfinite(values.get(name, math.nan)) for name in names)]
        at_s = min(sample_s, t_s)  # a sample is never from after its delivery
        if not wanted or math.floor(max(0.0, at_s) / TICK_S + _EPS) < self._oldest:
            return
        k = math.ceil(t_s / TICK_S - _EPS)
        truth = self.state(at_s)
        for kind, names in wanted:
            true = truth[0] if kind == _POSITION_ERROR else truth[1]
            error = (values[names[0]] - true[0], values[names[1]] - true[1], values[names[2]] - true[2])
            self._input(k, (kind, error))
        self.estimates += 1

    def _input(self, k: int, command: Command) -> None:
        """``command`` takes effect from tick ``k`` (>= the committed one); the pending inputs stay in
        tick order (a setpoint before engage_s waits for it, estimates do not)."""
        at = len(self._pending)
        while at > 0 and self._pending[at - 1][0] > k:
            at -= 1
        self._pending.insert(at, (k, command))
        if self._ahead_body is not None and self._ahead_body.tick > k:
            self._ahead_body = None  # the prediction flew past the tick this input takes effect
            self._ahead = []

    def commit(self, t_s: float) -> None:
        """Fix the trajectory up to ``t_s`` (the end of a lockstep window)."""
        target = math.floor(t_s / TICK_S + _EPS)
        committed = self._body.tick
        if committed >= target:
            return
        predicted = self._ahead_body
        if predicted is not None and predicted.tick <= target:
            # The prediction is what this commit gives: fly it on to the target and adopt it.
            self._predict(target)
            rows, self._ahead = self._ahead, []
            self._body, self._current, self._ahead_body = predicted, self._ahead_current, None
            while self._pending and self._pending[0][0] < target:
                self.applied += self._pending.popleft()[1][0] >= 0
        else:
            trace, self._current, switched = _fly(self._body, target, self._pending, self._current,
                                                  self._sources)
            self.applied += switched
            rows = trace.tolist()
            self._ahead = self._ahead[target - committed:]
        keep = len(self._history)
        for j, row in enumerate(rows):
            self._history[(committed + 1 + j) % keep] = row
        self._oldest = max(self._oldest, target - keep + 1)
        if self._neighbours is not None:
            positions = np.array(self._neighbours(), dtype=np.float64).reshape(-1, 3)
            self._sources = positions if len(positions) else None
            self._ahead_body, self._ahead = None, []  # flown ahead in the old positions' wash

    def state(self, t_s: float) -> tuple[Vec3, Vec3]:
        """(position, velocity) at ``t_s``: from the kept ticks, the committed state, or predicted."""
        row, h = self._row(t_s)
        pos = (row[0] + h * (row[3] + 0.5 * h * row[6]), row[1] + h * (row[4] + 0.5 * h * row[7]),
               row[2] + h * (row[5] + 0.5 * h * row[8]))
        vel = (row[3] + h * row[6], row[4] + h * row[7], row[5] + h * row[8])
        return pos, vel

    def position(self, t_s: float) -> Vec3:
        """True position at ``t_s`` (the world's ``dut_position``)."""
        return self.state(t_s)[0]

    def body(self, t_s: float) -> BodyState:
        """The body at ``t_s``: attitude, body rates and world acceleration of the tick before."""
        pos, vel = self.state(t_s)
        row, _ = self._row(t_s)
        return BodyState(max(0.0, t_s), pos, vel, (row[6], row[7], row[8]),
                         (row[9], row[10], row[11], row[12]), (row[13], row[14], row[15]))

    def _row(self, t_s: float) -> tuple[list[float], float]:
        t = max(0.0, t_s)
        k = math.floor(t / TICK_S + _EPS)
        h = max(0.0, t - k * TICK_S)
        committed = self._body.tick
        if k <= committed:
            if k < self._oldest:
                raise ValueError(f"t_s: {t_s:.3f} s is older than the plant keeps "
                                 f"({self._oldest * TICK_S:.3f} s)")
            return self._history[k % len(self._history)], h
        self._predict(-(-k // _CHUNK) * _CHUNK)
        return self._ahead[k - committed - 1], h

    def _predict(self, k: int) -> None:
        """Extend the prediction (ticks committed + 1, ...) to tick ``k``, with the setpoints known."""
        if self._ahead_body is None:
            self._ahead_body = self._body.copy()
            self._ahead_current = self._current
            self._ahead = []
        body = self._ahead_body
        if body.tick < k:
            # The pending setpoints it has not switched to yet: the ones due from its tick on.
            pending = deque(item for item in self._pending if item[0] >= body.tick)
            trace, self._ahead_current, _ = _fly(body, k, pending, self._ahead_current, self._sources)
            self._ahead += trace.tolist()


def dut_body(scenario: Scenario, seed: int, neighbours: Callable[[], Sequence[Vec3]] | None = None) -> Body:
    """The DUT's body by the scenario's plant kind; the flying one's noise drawn from the run's seed
    (a stream of its own: the swarm's generator with a key), washed by the drones at ``neighbours()``
    (:func:`neighbour_positions`)."""
    sc = scenario
    if sc.plant == "ideal":
        return Plant(sc.dut.start, sc.swarm, sc.formation.altitude, sc.formation.d, sc.swarm.engage_s)
    return FlyingPlant(sc.dut.start, sc.formation.altitude, sc.formation.d, sc.swarm.engage_s, dut_seed(seed),
                       sc.disturbance, sc.feedback, neighbours)


def dut_seed(seed: int) -> int:
    """The seed of the DUT's flying body in a run with ``seed``."""
    return int(generator(seed, Purpose.SWARM, _DUT_KEY).integers(2**63))


def neighbour_positions(world: World) -> list[Vec3]:
    """The true positions of the world's drones other than the DUT, now."""
    return [xyz for name, xyz in world.agent_positions().items() if name != world.dut_name]


def _fly(body: Bodies, target: int, pending: deque[tuple[int, Command]], current: Command,
         sources: FloatArray | None) -> tuple[FloatArray, Command, int]:
    """Fly ``body`` to tick ``target`` in the wash of the drones at ``sources``, switching to each
    pending input as it falls due (popped); (the state after each tick flown, the setpoint held at
    the end, setpoints switched to)."""
    trace = np.zeros((target - body.tick, 1, ROW))
    done = switched = 0
    while body.tick < target:
        while pending and pending[0][0] <= body.tick:
            mode, values = pending.popleft()[1]
            if mode < 0:  # an estimate error
                at = 0 if mode == _POSITION_ERROR else 3
                body.est_errors[0, at:at + 3] = values
                continue
            current = (mode, values)
            body.modes[0] = mode
            body.setpoints[0] = values
            switched += 1
        stop = min(target, pending[0][0]) if pending else target
        ticks = stop - body.tick
        body.step(ticks, sources, trace=trace[done:done + ticks])
        done += ticks
    return trace[:, 0, :], current, switched


def _command(setpoint: lf.Setpoint) -> Command:
    v = (float(setpoint.v[0]), float(setpoint.v[1]), float(setpoint.v[2]))
    if setpoint.kind == lf.SetpointKind.POSITION:
        return HOVER, v
    if setpoint.z_hold:
        return VELOCITY_ZHOLD, (v[0], v[1], float(setpoint.z_hold_m))
    return VELOCITY, v


__all__ = ["ESTIMATE_POSITION", "ESTIMATE_VELOCITY", "FlyingPlant", "dut_body", "dut_seed",
           "neighbour_positions"]
