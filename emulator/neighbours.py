# SPDX-License-Identifier: GPL-3.0-or-later
"""The emulated swarm: every agent of the formation except the drone under test.

Each emulated agent is a thesis non-DUT drone: it runs plain AFC (no RAL) on what it has heard.

* Leaders fly to their set-points with the Crazyflie PID position loop (``afc.leader_velocity``);
  followers run the stress law (``afc.stress_velocities``) in x, y (and z when d = 3) on their own
  position ESTIMATE and the latest position each neighbour has broadcast to them; with d = 2 they
  hold the formation's altitude with the PID loop. A neighbour never heard is left out of the sum,
  never taken to be at the origin (docs/afc_ral.md §7 bug 11). Both laws are evaluated agent by agent
  on floats (the step's hot path); tests/emulator/test_neighbours.py holds them equal to afc's.
* Before ``engage_s`` every agent hovers above its start at the formation's altitude (take-off).
* Velocity tracking is first order with time constant ``tau_s``, integrated exactly for a command
  held over each step; or, with ``flight`` (the scenario's flying plant), each agent is a Crazyflie
  rigid body (:mod:`emulator.flight`) whose Bitcraze controller is given the command as a world
  velocity setpoint, all agents stepped by one native call per step (the DUT's body washes them).
  The estimate each agent flies on and broadcasts is truth plus a Gauss-Markov error about a
  constant offset of its own (std ``estimate_noise_m``, correlation time ``estimate_tau_s``, 0 =
  white; the offset's std ``estimate_bias_m``): the scenarios' default is :data:`LPS_ESTIMATE_ERROR`,
  measured on the DUT's own Kalman estimate.
* Time: integration steps end on multiples of ``dt_s`` and on every event/engage time, whatever the
  pattern of ``step_to`` calls; a reception counts from the first step that starts at or after
  its time (so the trajectory does not depend on when the world calls ``step_to`` or ``hear``, as
  long as it delivers a reception before the swarm passes the reception's time).
  ``positions()``/``broadcast()`` extrapolate the last step linearly to the time asked: exact at
  constant velocity; within a 5 ms step and the default 0.25 s lag at most about 0.1 mm off (with
  ``tau_s`` = 0 up to one step of travel, e.g. 5.5 mm at 1.1 m/s).
* Events: ``drift`` (from t_s the agent stops running the law and flies at ``velocity``, still
  broadcasting), ``silent`` (stops broadcasting, keeps flying), ``resume`` (broadcasts again).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
import numpy.typing as npt

from emulator.flight import TICK_S, VELOCITY, Bodies, Disturbance
from emulator.formation import Formation
from emulator.types import FloatArray, Vec3

EventKind = Literal["drift", "silent", "resume"]
_EVENT_KINDS: Final = ("drift", "silent", "resume")
_EPS: Final = 1e-9
"""Times within 1 ns are the same time (event times versus the dt grid)."""
_NEVER: Final = -math.inf
"""The reception time of a neighbour never heard."""


@dataclass(frozen=True)
class SwarmParams:
    """Dynamics, estimate error and timing of the emulated agents (docs/afc_ral.md §5 defaults)."""

    tau_s: float = 0.25
    """First-order velocity tracking time constant (0 = ideal integrator)."""
    leader_kp: float = 2.0
    """Position-loop gain of the leaders (and of every agent's altitude hold and take-off)."""
    leader_vmax: float = 1.1
    """Per-axis velocity clip of that position loop, m/s."""
    estimate_noise_m: float = 0.0
    """Standard deviation of each axis of the position-estimate error about its offset."""
    estimate_tau_s: float = 0.5
    """Correlation time of the estimate error (0 = white, redrawn every step)."""
    estimate_bias_m: float = 0.0
    """Standard deviation of each axis of an agent's constant estimate offset (drawn once per agent
    from the run's seed: LPS's pose-dependent bias, about constant while an agent holds its place)."""
    engage_s: float = 0.0
    """Agents hover above their start until this time, then run the formation."""
    dt_s: float = 0.005
    """Integration step."""

    def __post_init__(self) -> None:
        for name in ("tau_s", "leader_kp", "leader_vmax", "estimate_noise_m", "estimate_tau_s",
                     "estimate_bias_m", "engage_s", "dt_s"):
            value = getattr(self, name)
            positive = name in ("leader_kp", "leader_vmax", "dt_s")
            if not math.isfinite(value) or value < 0.0 or (positive and value == 0.0):
                need = "positive" if positive else "non-negative"
                raise ValueError(f"{name}: must be {need} and finite, got {value}")


LPS_ESTIMATE_ERROR: Final = {"estimate_bias_m": 0.046, "estimate_noise_m": 0.028, "estimate_tau_s": 0.95}
"""The emulated agents' estimate error in a scenario by default (unless ``[swarm] feedback = "true"``,
emulator.scenario), measured on the DUT's own estimate: Bitcraze's Kalman filter in cf-sitl with the
calibrated channel, ``stateEstimate`` minus the truth (the ``state`` log block at its DUT times, the
DUT's ``/truth`` interpolated there, after 5 s) in the five flying 8-anchor recordings of ``make
record`` at 70276c6 (ral_drift with and without RAL, afc_converge, neighbour_silent, p2p_burst_loss;
``pytest tests/hil/test_estimate_error.py -s`` prints these numbers). Per run and axis the error is a
constant offset plus a fluctuation: the offsets' rms over runs and axes 0.046 m (x 0.030, y 0.059,
z 0.043), the fluctuation's std 0.028 m (x 0.029, y 0.029, z 0.025), its 1/e autocorrelation time a
median 0.95 s (0.60-1.25 s, one z at 5.3 s). On the recordings re-made since (the recalibrated
channel, the controller on the estimated position) the same test prints 0.036 m, 0.024 m and 0.85 s,
within its 30 %. The DUT's velocity estimate errs by 0.070 m/s std in x, y
(0.011 in z), correlated over 0.9 s (one ral_drift run with stateEstimate.vx/vy/vz logged): not
modelled here, as the agents' laws command velocities and their bodies track them on the true
velocity."""


@dataclass(frozen=True)
class AgentEvent:
    """A scripted change of one emulated agent at virtual time ``t_s``."""

    t_s: float
    agent: int
    kind: EventKind
    velocity: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in _EVENT_KINDS:
            raise ValueError(f"kind: must be one of {', '.join(_EVENT_KINDS)}, got {self.kind!r}")
        if not math.isfinite(self.t_s) or self.t_s < 0.0:
            raise ValueError(f"t_s: must be a finite time >= 0, got {self.t_s}")
        if len(self.velocity) != 3 or not all(math.isfinite(v) for v in self.velocity):
            raise ValueError(f"velocity: must be 3 finite numbers, got {self.velocity}")


class _Body:
    """One agent's true position and velocity at the end of the last step and its estimate error
    (native floats when compiled: a step updates them without boxing a float)."""

    __slots__ = ("bx", "by", "bz", "ex", "ey", "ez", "px", "py", "pz", "vx", "vy", "vz")

    def __init__(self, position: Sequence[float], error: Sequence[float], bias: Sequence[float]) -> None:
        self.px, self.py, self.pz = position[0], position[1], position[2]
        self.vx = self.vy = self.vz = 0.0
        self.bx, self.by, self.bz = bias[0], bias[1], bias[2]
        self.ex, self.ey, self.ez = bias[0] + error[0], bias[1] + error[1], bias[2] + error[2]


class _Heard:
    """A P2P position an emulated agent received, waiting for the step it counts from (a native
    object: the compiled module passes it on from step to step without re-boxing its fields)."""

    __slots__ = ("receiver", "sender", "t_s", "x", "y", "z")

    def __init__(self, t_s: float, receiver: int, sender: int, x: float, y: float, z: float) -> None:
        self.t_s = t_s
        self.receiver = receiver
        self.sender = sender
        self.x = x
        self.y = y
        self.z = z


class Swarm:
    """The emulated agents of one run; ``dut_index`` is the agent the DUT replaces (None = none).

    The state is kept per agent in plain floats, stepped agent by agent: for five agents that is
    far cheaper than a dozen numpy calls per 5 ms step.
    """

    def __init__(self, formation: Formation, starts: npt.ArrayLike, dut_index: int | None,
                 params: SwarmParams, events: Sequence[AgentEvent], rng: np.random.Generator,
                 flight: Disturbance | None = None) -> None:
        n, d = len(formation.ids), formation.d
        start = np.array(starts, dtype=np.float64)
        if start.shape != (n, 3) or not np.isfinite(start).all():
            raise ValueError(f"starts: must be {n} x 3 finite positions, got shape {start.shape}")
        if dut_index is not None and not 0 <= dut_index < n:
            raise ValueError(f"dut_index: {dut_index} is not an agent index (N = {n})")
        self.formation = formation
        self.params = params
        self.emulated: tuple[int, ...] = tuple(i for i in range(n) if i != dut_index)
        self.rejected_receptions = 0
        """Receptions dropped because a coordinate was not finite (a lying or broken sender)."""
        self._n, self._d, self._rng = n, d, rng
        self._dut = -1 if dut_index is None else dut_index
        errors = (rng.standard_normal((n, 3)) * params.estimate_noise_m).tolist()
        biases = (rng.standard_normal((n, 3)) * params.estimate_bias_m).tolist() if params.estimate_bias_m \
            else [[0.0] * 3] * n
        self._bodies = [_Body(at, error, bias)
                        for at, error, bias in zip(start.tolist(), errors, biases, strict=True)]
        """True positions and velocities at the end of the last step, and the estimate errors: what each
        agent flies on and broadcasts is position + error."""
        self._flying: Bodies | None = None
        """The emulated agents' flying bodies (rows in the order of ``emulated``), or None (the lag)."""
        self._dut_source = np.zeros((1, 3))
        if flight is not None:
            seeds = [int(seed) for seed in rng.integers(0, 2**63, size=len(self.emulated))]
            self._flying = Bodies(start[list(self.emulated)], seeds, flight)
            self._flying.command([VELOCITY] * len(self.emulated), np.zeros((len(self.emulated), 3)))
        self._heard = [0.0] * (n * n * d)
        """What agent i last heard of agent j (law axes), at (i n + j) d."""
        self._heard_t = [[_NEVER] * n for _ in range(n)]
        self._pending: list[_Heard] = []
        stress = formation.weights.copy()
        np.fill_diagonal(stress, 0.0)  # the law never reads the diagonal (fc.c)
        self._stress: list[float] = stress.ravel().tolist()
        self._known_stress = [0.0] * (n * n)
        """Stress entry (i, j) at i n + j once agent i has heard agent j, else 0 (left out of the sum)."""
        self._hover_goal: list[float] = []
        for x, y in start[:, :2].tolist():
            self._hover_goal += (x, y, formation.altitude)
        self._formation_goal = list(self._hover_goal)
        for leader, target in zip(formation.leaders, formation.leader_targets.tolist(), strict=True):
            self._formation_goal[3 * leader:3 * leader + d] = target
        self._followers = [i in formation.followers and i != dut_index for i in range(n)]
        self._drifting = [False] * n
        self._drift = [0.0] * (3 * n)
        self._events = sorted(self._checked(events), key=lambda event: event.t_s)
        self._silence = self._silence_timelines()
        self._boundaries = sorted({event.t_s for event in self._events} | {params.engage_s})
        self._next_event = 0
        self._next_boundary = 0
        self._t = 0.0
        self._t_now = 0.0
        self._k = 0
        self._engaged = False
        self._step = self._coefficients(params.dt_s)
        self._noise: list[float] = []
        self._noise_at = 0
        self._goal = self._hover_goal
        self._law = [False] * n
        """Per agent: it runs the stress law this step (an engaged follower that is not drifting)."""
        self._apply_due()
        self._next_stop = self._schedule()

    def step_to(self, t_s: float) -> None:
        """Integrate every emulated agent up to ``t_s`` (virtual seconds, never decreasing)."""
        if not t_s >= self._t_now - _EPS:
            raise ValueError(f"t_s: {t_s} is before the swarm's time {self._t_now} (time only moves forward)")
        self._t_now = max(self._t_now, t_s)
        while self._next_stop <= t_s + _EPS:
            self._advance(self._next_stop - self._t)
            self._t = self._next_stop
            if self._t >= (self._k + 1) * self.params.dt_s - _EPS:
                self._k += 1
            self._apply_due()
            self._next_stop = self._schedule()

    def hear(self, receiver: int, sender: int, position: Sequence[float], t_s: float) -> None:
        """Emulated agent ``receiver`` received ``sender``'s P2P position (sent at ``t_s``).

        It counts from the first integration step starting at or after ``t_s``; one older than the
        reception already used is ignored; one with a non-finite coordinate is dropped and counted
        in ``rejected_receptions``.
        """
        if receiver == self._dut or not 0 <= receiver < self._n:
            raise ValueError(f"receiver: {receiver} is not an emulated agent")
        if sender == receiver or not 0 <= sender < self._n:
            raise ValueError(f"sender: {sender} is not another agent of the formation")
        if len(position) != 3:
            raise ValueError(f"position: must be (x, y, z), got {position}")
        if not _finite(t_s):
            raise ValueError(f"t_s: reception time must be finite, got {t_s}")
        # Indexed, not unpacked: unpacking a generic sequence goes through the iterator protocol.
        x, y, z = position[0], position[1], position[2]
        if not (_finite(x) and _finite(y) and _finite(z)):
            self.rejected_receptions += 1
            return
        self._pending.append(_Heard(t_s, receiver, sender, x, y, z))

    def set_dut_position(self, position: Sequence[float] | FloatArray) -> None:
        """Set the DUT's true position (the bench's plant integrates it)."""
        if self._dut < 0:
            raise ValueError("set_dut_position: this swarm has no DUT (dut_index is None)")
        point = [float(v) for v in position] if len(position) == 3 else []
        if len(point) != 3 or not all(math.isfinite(v) for v in point):
            raise ValueError(f"position: must be 3 finite numbers, got {position}")
        body = self._bodies[self._dut]
        body.px, body.py, body.pz = point[0], point[1], point[2]

    def positions(self) -> FloatArray:
        """N x 3 true positions at the latest ``step_to`` time."""
        return np.array([self.position(i) for i in range(self._n)])

    def position(self, index: int) -> Vec3:
        """The true position of agent ``index`` at the latest ``step_to`` time."""
        if not 0 <= index < self._n:
            raise ValueError(f"index: {index} is not an agent index (N = {self._n})")
        b, h = self._bodies[index], self._t_now - self._t
        return (b.px + b.vx * h, b.py + b.vy * h, b.pz + b.vz * h)

    def broadcast(self, index: int, t_s: float) -> Vec3 | None:
        """The position emulated agent ``index`` sends in its P2P frame at ``t_s``: its estimate
        (truth + estimate error), or None while it is silent."""
        if index == self._dut or not 0 <= index < self._n:
            raise ValueError(f"index: {index} is not an emulated agent")
        times, silent = self._silence[index]
        if times and (k := bisect_right(times, t_s + _EPS)) and silent[k - 1]:
            return None
        b, h = self._bodies[index], t_s - self._t
        return (b.px + b.vx * h + b.ex, b.py + b.vy * h + b.ey, b.pz + b.vz * h + b.ez)

    def _advance(self, h: float) -> None:
        """One step of ``h`` seconds: every agent's command from its estimate, then the exact update."""
        if self._pending:
            self._deliver()
        full_step = abs(h - self.params.dt_s) <= _EPS
        lag, decay, memory, kick = self._step if full_step else self._coefficients(h)
        bodies = self._bodies
        estimate = [0.0, 0.0, 0.0]
        command = [0.0, 0.0, 0.0]
        setpoints = None if self._flying is None else self._flying.setpoints
        row = 0
        for i in range(self._n):
            # Agent i's estimate is read before its own update, the same as if all were read first:
            # the commands depend on no other agent's state of this step.
            b = bodies[i]
            estimate[0], estimate[1], estimate[2] = b.px + b.ex, b.py + b.ey, b.pz + b.ez
            self._command(i, estimate, command)
            cx, cy, cz = command[0], command[1], command[2]
            if setpoints is not None:
                if i != self._dut:
                    setpoints[row] = (cx, cy, cz)
                    row += 1
                continue
            b.px = b.px + lag * b.vx + (h - lag) * cx
            b.vx = decay * b.vx + (1.0 - decay) * cx
            b.py = b.py + lag * b.vy + (h - lag) * cy
            b.vy = decay * b.vy + (1.0 - decay) * cy
            b.pz = b.pz + lag * b.vz + (h - lag) * cz
            b.vz = decay * b.vz + (1.0 - decay) * cz
        if setpoints is not None:
            self._fly(self._t + h)
        if kick > 0.0:
            if full_step:
                noise, at = self._full_step_noise()
            else:
                noise, at = (kick * self._rng.standard_normal(3 * self._n)).tolist(), 0
            for b in bodies:
                b.ex = b.bx + (b.ex - b.bx) * memory + noise[at]
                b.ey = b.by + (b.ey - b.by) * memory + noise[at + 1]
                b.ez = b.bz + (b.ez - b.bz) * memory + noise[at + 2]
                at += 3

    def _fly(self, t_s: float) -> None:
        """Fly the emulated agents' bodies to ``t_s`` on this step's commands (their setpoints)."""
        bodies = self._flying
        assert bodies is not None
        sources = None
        if self._dut >= 0:
            b = self._bodies[self._dut]
            sources = self._dut_source
            sources[0] = (b.px, b.py, b.pz)
        states = bodies.step(round(t_s / TICK_S) - bodies.tick, sources).tolist()
        for agent, state in zip(self.emulated, states, strict=True):
            b = self._bodies[agent]
            b.px, b.py, b.pz, b.vx, b.vy, b.vz = state[0], state[1], state[2], state[3], state[4], state[5]

    def _command(self, i: int, estimate: list[float], out: list[float]) -> None:
        """Agent ``i``'s velocity command into ``out`` from its ``estimate`` (x, y, z): the position
        loop to its goal (leaders, the altitude hold, take-off), overridden by the stress law or a
        drift; zero for the DUT."""
        base = 3 * i
        if i == self._dut:
            out[0] = out[1] = out[2] = 0.0
            return
        if self._drifting[i]:
            out[:] = self._drift[base:base + 3]
            return
        p = self.params
        kp, vmax, goal = p.leader_kp, p.leader_vmax, self._goal
        for a in range(3):
            c = kp * (goal[base + a] - estimate[a])
            out[a] = -vmax if c < -vmax else vmax if c > vmax else c
        if self._law[i]:
            self._law_velocity(i, estimate, out)

    def _law_velocity(self, i: int, estimate: list[float], out: list[float]) -> None:
        """``v_i = gain * sum_j Omega_ij (z_i - z_j)`` over the heard neighbours (law axes), norm-clamped;
        afc.stress_velocities for one agent (tests/emulator/test_neighbours.py holds them equal)."""
        n, d = self._n, self._d
        row = i * n
        stress, heard = self._known_stress, self._heard
        gain, limit = self.formation.gain, self.formation.speed_limit
        for a in range(d):
            own = estimate[a]
            total = 0.0
            for j in range(n):
                total += stress[row + j] * (own - heard[(row + j) * d + a])
            out[a] = total * gain
        if limit is not None:
            norm = math.sqrt(sum(out[a] * out[a] for a in range(d)))
            if norm > limit:
                scale = limit / norm
                for a in range(d):
                    out[a] *= scale

    def _deliver(self) -> None:
        """Make the receptions due by the start of this step the latest known positions."""
        later: list[_Heard] = []
        n, d = self._n, self._d
        due = self._t + _EPS
        heard = self._heard
        for reception in self._pending:
            t_s = reception.t_s
            if t_s > due:
                later.append(reception)
                continue
            receiver, sender = reception.receiver, reception.sender
            times = self._heard_t[receiver]
            if t_s < times[sender]:
                continue
            if times[sender] == _NEVER:
                self._known_stress[receiver * n + sender] = self._stress[receiver * n + sender]
            times[sender] = t_s
            at = (receiver * n + sender) * d
            heard[at] = reception.x
            if d > 1:
                heard[at + 1] = reception.y
            if d > 2:
                heard[at + 2] = reception.z
        self._pending = later

    def _coefficients(self, h: float) -> tuple[float, float, float, float]:
        """Exact step over ``h`` seconds of the first-order velocity lag with the command held
        (position += h c + lag (v - c), velocity = c + decay (v - c)) and of the Gauss-Markov error:
        (lag, decay, memory, kick)."""
        p = self.params
        decay = math.exp(-h / p.tau_s) if p.tau_s > 0.0 else 0.0
        lag = p.tau_s * (1.0 - decay)
        memory = math.exp(-h / p.estimate_tau_s) if p.estimate_tau_s > 0.0 else 0.0
        return lag, decay, memory, p.estimate_noise_m * math.sqrt(1.0 - memory * memory)

    def _full_step_noise(self) -> tuple[list[float], int]:
        """The estimate-error innovation of one full step (a block and the offset of its 3 N values),
        drawn 256 steps at a time."""
        size = 3 * self._n
        if self._noise_at == len(self._noise):
            self._noise = (self._rng.standard_normal((256, self._n, 3)) * self._step[3]).ravel().tolist()
            self._noise_at = 0
        self._noise_at += size
        return self._noise, self._noise_at - size

    def _apply_due(self) -> None:
        changed = False
        while self._next_event < len(self._events) and self._events[self._next_event].t_s <= self._t + _EPS:
            event = self._events[self._next_event]
            self._next_event += 1
            if event.kind == "drift":
                self._drifting[event.agent] = True
                self._drift[3 * event.agent:3 * event.agent + 3] = event.velocity
                changed = True
        if not self._engaged and self._t >= self.params.engage_s - _EPS:
            self._engaged = True
            changed = True
        if changed:
            self._goal = self._formation_goal if self._engaged else self._hover_goal
            self._law = [follower and not drifting and self._engaged
                         for follower, drifting in zip(self._followers, self._drifting, strict=True)]

    def _schedule(self) -> float:
        """The end of the next integration step: the next dt multiple or event/engage time."""
        boundaries = self._boundaries
        while self._next_boundary < len(boundaries) and boundaries[self._next_boundary] <= self._t + _EPS:
            self._next_boundary += 1
        grid = (self._k + 1) * self.params.dt_s
        if self._next_boundary < len(boundaries) and boundaries[self._next_boundary] < grid - _EPS:
            return boundaries[self._next_boundary]
        return grid

    def _checked(self, events: Sequence[AgentEvent]) -> list[AgentEvent]:
        for k, event in enumerate(events):
            if event.agent == self._dut or not 0 <= event.agent < self._n:
                dut = self._dut if self._dut >= 0 else None
                raise ValueError(f"events[{k}].agent: {event.agent} is not an emulated agent (the DUT is "
                                 f"{dut}); scripted events act on emulated agents only")
        return list(events)

    def _silence_timelines(self) -> list[tuple[list[float], list[bool]]]:
        timelines: list[tuple[list[float], list[bool]]] = [([], []) for _ in range(self._n)]
        for event in self._events:
            if event.kind in ("silent", "resume"):
                times, silent = timelines[event.agent]
                times.append(event.t_s)
                silent.append(event.kind == "silent")
        return timelines


def _finite(value: float) -> bool:
    """``math.isfinite(value)`` in the float primitives the compiled module runs natively."""
    return not (math.isinf(value) or math.isnan(value))


__all__ = ["LPS_ESTIMATE_ERROR", "AgentEvent", "EventKind", "Swarm", "SwarmParams"]
