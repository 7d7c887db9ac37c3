# SPDX-License-Identifier: GPL-3.0-or-later
"""The DUT's body: its true position integrates the setpoints its own firmware commands.

The DUT does not fly (SITL process, or a Crazyflie on the desk), so the bench moves it:

* Before ``engage_s`` (the scenario's take-off phase) and before its first setpoint it hovers
  above its start at the formation's altitude, flown by the Crazyflie position loop
  (:func:`emulator.afc.leader_velocity`), exactly as the emulated agents do.
* A VELOCITY setpoint (a follower) is tracked with first-order velocity dynamics (time constant
  ``tau_s``); with ``z_hold`` the altitude is held by the position loop on z.
* A POSITION setpoint (a leader) goes through the same position loop, then the same lag.

Dynamics, gains and step are the scenario's :class:`emulator.neighbours.SwarmParams`, so the DUT
moves like its emulated neighbours. Integration steps end on multiples of ``dt_s``; over a step
the command is held and the lag is integrated exactly. A setpoint takes effect from the first
step that starts at or after the bench time it was applied (the end of the lockstep window that
delivered it), so the trajectory depends only on what the DUT commanded and when.

:meth:`Plant.position` is the world's ``dut_position`` callable: it answers for any time from
about ``HISTORY_S`` in the past (kept steps) to the future (predicted with the commands known so
far, without committing them).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from emulator.neighbours import SwarmParams
from emulator.types import Vec3
from hil.link import frames as lf

HISTORY_S = 2.0
"""How far back :meth:`Plant.position` can answer (the world asks up to a few ms back)."""
_EPS = 1e-9

# The plant works on plain floats (Vec3): every operation is elementwise, so the results are bit for
# bit those of the same arithmetic on numpy arrays, several times faster for three components (the
# world asks for the DUT's position at every reception).


def lag_coefficients(tau_s: float, h: float) -> tuple[float, float]:
    """(lag, decay) of a first-order velocity lag over ``h`` s with the command c held:
    position += h c + lag (v - c), velocity = c + decay (v - c)."""
    decay = math.exp(-h / tau_s) if tau_s > 0.0 else 0.0
    return tau_s * (1.0 - decay), decay


def _position_loop(own: float, target: float, kp: float, vmax: float) -> float:
    """One axis of :func:`emulator.afc.leader_velocity` (the Crazyflie position loop)."""
    return min(max(kp * (target - own), -vmax), vmax)


Quaternion = tuple[float, float, float, float]
"""A rotation as a unit quaternion (w, x, y, z)."""
LEVEL: Quaternion = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class BodyState:
    """A drone body's true state at one time: what an IMU on it would sense, and where it is.

    World frame as the scenario's (x, y, z up); body frame x forward, z up (the Crazyflie's)."""

    t_s: float
    pos: Vec3
    vel: Vec3
    acc: Vec3
    """World acceleration, m/s^2, gravity not included (a drone at rest has (0, 0, 0))."""
    attitude: Quaternion
    """Body-to-world rotation."""
    omega: Vec3
    """Angular rate in the body frame, rad/s."""


class Body(Protocol):
    """What the runner needs of the DUT's body (:class:`Plant`, or a flying model of it)."""

    @property
    def committed_s(self) -> float: ...

    def apply(self, t_s: float, setpoint: lf.Setpoint) -> None: ...

    def commit(self, t_s: float) -> None: ...

    def state(self, t_s: float) -> tuple[Vec3, Vec3]: ...

    def position(self, t_s: float) -> Vec3: ...

    def body(self, t_s: float) -> BodyState: ...

    def estimate(self, t_s: float, sample_s: float, values: Mapping[str, float]) -> None: ...


class BodySampler:
    """The body states a DUT that takes PLANT_STATE is sent: one every ``1 / rate_hz`` s of bench
    time from 0, each as the body predicts it when its window is sent."""

    def __init__(self, rate_hz: float) -> None:
        if not rate_hz > 0.0:
            raise ValueError(f"rate_hz: must be positive, got {rate_hz}")
        self._period = 1.0 / rate_hz
        self._sent = 0

    def due(self, body: Body, t_end_s: float) -> list[BodyState]:
        """The states at the sample times in [the previous call's end, ``t_end_s``)."""
        out: list[BodyState] = []
        while self._sent * self._period < t_end_s - 1e-9:
            out.append(body.body(self._sent * self._period))
            self._sent += 1
        return out


@dataclass(frozen=True)
class _Step:
    """State at the start of step k and the command held over it."""

    pos: Vec3
    vel: Vec3
    command: Vec3


class Plant:
    """True position and velocity of the DUT (world frame)."""

    def __init__(self, start: Sequence[float], params: SwarmParams, altitude: float, d: int,
                 engage_s: float) -> None:
        if len(start) != 3 or not all(math.isfinite(v) for v in start):
            raise ValueError(f"start: must be 3 finite numbers, got {start}")
        if params.leader_kp <= 0.0 or params.leader_vmax <= 0.0:
            raise ValueError(f"kp and vmax must be positive, got kp={params.leader_kp}, "
                             f"vmax={params.leader_vmax}")
        self.params = params
        self._dt = params.dt_s
        self._engage_k = max(0, math.ceil(engage_s / self._dt - _EPS))
        hover_z = altitude if d == 2 else float(start[2])
        self._hover: Vec3 = (float(start[0]), float(start[1]), hover_z)
        self._k = 0
        self._pos: Vec3 = (float(start[0]), float(start[1]), float(start[2]))
        self._vel: Vec3 = (0.0, 0.0, 0.0)
        self._current: lf.Setpoint | None = None
        self._pending: deque[tuple[int, lf.Setpoint]] = deque()
        self._history: deque[tuple[int, _Step]] = deque(maxlen=max(2, round(HISTORY_S / self._dt)))
        self._full = lag_coefficients(params.tau_s, self._dt)
        self._ahead: list[tuple[Vec3, Vec3, lf.Setpoint | None, Vec3]] = []
        """Predicted (position, velocity, setpoint held, command) of steps k, k + 1, ... from the
        committed one on; cleared when a setpoint arrives or steps are committed."""
        self.applied = 0
        """Setpoints that took effect (the ones before engage_s are ignored, as the pilot holds the DUT)."""

    @property
    def committed_s(self) -> float:
        """Time up to which the trajectory is fixed."""
        return self._k * self._dt

    def apply(self, t_s: float, setpoint: lf.Setpoint) -> None:
        """A setpoint the DUT issued, delivered to the bench at bench time ``t_s``."""
        if not t_s >= self.committed_s - _EPS:
            raise ValueError(f"t_s: {t_s} is before the committed time {self.committed_s}")
        if not all(math.isfinite(v) for v in setpoint.v):
            raise ValueError(f"setpoint {setpoint.sp_seq}: non-finite components {setpoint.v}")
        k = max(self._engage_k, math.ceil(t_s / self._dt - _EPS))
        self._pending.append((k, setpoint))
        self._ahead.clear()

    def commit(self, t_s: float) -> None:
        """Fix the trajectory up to ``t_s`` (the end of a lockstep window)."""
        target = math.floor(t_s / self._dt + _EPS)
        if self._k < target:
            self._ahead.clear()
        while self._k < target:
            while self._pending and self._pending[0][0] <= self._k:
                self._current = self._pending.popleft()[1]
                self.applied += 1
            command = self._command(self._pos, self._current)
            self._history.append((self._k, _Step(self._pos, self._vel, command)))
            self._pos, self._vel = self._advance(self._pos, self._vel, command, self._full)
            self._k += 1

    def state(self, t_s: float) -> tuple[Vec3, Vec3]:
        """(position, velocity) at ``t_s``: from the kept steps, the committed state, or predicted."""
        t = max(0.0, t_s)
        k = math.floor(t / self._dt + _EPS)
        ahead = k - self._k
        if ahead < 0:
            step = self._kept(k)
            pos, vel, command = step.pos, step.vel, step.command
        elif ahead < len(self._ahead):  # predicted already (the world asks for every frame)
            pos, vel, _, command = self._ahead[ahead]
        else:
            pos, vel, command = self._predicted(k)
        h = t - k * self._dt
        if h <= _EPS:
            return pos, vel
        return self._advance(pos, vel, command, lag_coefficients(self.params.tau_s, h), h)

    def position(self, t_s: float) -> Vec3:
        """True position at ``t_s`` (the world's ``dut_position``)."""
        return self.state(t_s)[0]

    def body(self, t_s: float) -> BodyState:
        """The body at ``t_s``: this model has no attitude (level, not rotating); its acceleration
        is the lag's, (command - velocity) / tau."""
        t = max(0.0, t_s)
        pos, vel = self.state(t)
        k = math.floor(t / self._dt + _EPS)
        command = self._kept(k).command if k < self._k else self._predicted(k)[2]
        tau = self.params.tau_s
        acc: Vec3 = ((0.0, 0.0, 0.0) if tau <= 0.0 else
                     ((command[0] - vel[0]) / tau, (command[1] - vel[1]) / tau, (command[2] - vel[2]) / tau))
        return BodyState(t, pos, vel, acc, LEVEL, (0.0, 0.0, 0.0))

    def estimate(self, t_s: float, sample_s: float, values: Mapping[str, float]) -> None:
        """A log sample of the DUT (hil.flight.FlyingPlant flies on its estimate): this tracker has no
        controller to feed, it follows the setpoints on the true state."""

    def _predicted(self, k: int) -> tuple[Vec3, Vec3, Vec3]:
        """(position, velocity, command held) of step ``k`` >= the committed one, predicted with the
        setpoints known so far."""
        ahead = self._ahead
        if not ahead:
            current = self._due(self._k, self._current)
            ahead.append((self._pos, self._vel, current, self._command(self._pos, current)))
        while len(ahead) <= k - self._k:
            pos, vel, current, command = ahead[-1]
            pos, vel = self._advance(pos, vel, command, self._full)
            current = self._due(self._k + len(ahead), current)
            ahead.append((pos, vel, current, self._command(pos, current)))
        pos, vel, _, command = ahead[k - self._k]
        return pos, vel, command

    def _kept(self, k: int) -> _Step:
        oldest = self._history[0][0] if self._history else self._k
        if k < oldest:
            raise ValueError(f"t_s: {k * self._dt:.3f} s is older than the plant keeps "
                             f"({oldest * self._dt:.3f} s)")
        return self._history[k - oldest][1]

    def _due(self, k: int, current: lf.Setpoint | None) -> lf.Setpoint | None:
        for due, setpoint in self._pending:
            if due > k:
                break
            current = setpoint
        return current

    def _command(self, pos: Vec3, setpoint: lf.Setpoint | None) -> Vec3:
        kp, vmax = self.params.leader_kp, self.params.leader_vmax
        if setpoint is None or setpoint.kind == lf.SetpointKind.POSITION:
            target = self._hover if setpoint is None else setpoint.v
            return (_position_loop(pos[0], target[0], kp, vmax), _position_loop(pos[1], target[1], kp, vmax),
                    _position_loop(pos[2], target[2], kp, vmax))
        vx, vy, vz = (float(v) for v in setpoint.v)
        if setpoint.z_hold:
            vz = _position_loop(pos[2], setpoint.z_hold_m, kp, vmax)
        return (vx, vy, vz)

    def _advance(self, pos: Vec3, vel: Vec3, command: Vec3, coefficients: tuple[float, float],
                 h: float | None = None) -> tuple[Vec3, Vec3]:
        lag, decay = coefficients
        step = self._dt if h is None else h
        ox, oy, oz = vel[0] - command[0], vel[1] - command[1], vel[2] - command[2]
        return ((pos[0] + step * command[0] + lag * ox, pos[1] + step * command[1] + lag * oy,
                 pos[2] + step * command[2] + lag * oz),
                (command[0] + decay * ox, command[1] + decay * oy, command[2] + decay * oz))


__all__ = ["HISTORY_S", "LEVEL", "Body", "BodySampler", "BodyState", "Plant", "Quaternion",
           "lag_coefficients"]
