# SPDX-License-Identifier: GPL-3.0-or-later
"""The flight ports of ``hil sitl``'s Crazyflie, decoded on the bench: commander (port 3 legacy
RPYT, port 7 generic setpoints and meta commands), external position (port 6) and high-level
commander (port 8), turned into the setpoints (:class:`hil.link.frames.Setpoint`) that move the
plant.

The high-level commander is Bitcraze's own: ``planner.c``, ``pptraj.c`` and
``pptraj_compressed.c`` of the pinned crazyflie-firmware, through its ``cffirmware`` bindings
(``make cffirmware``), called as ``crtp_commander_high_level.c`` calls them: ``plan_takeoff``,
``plan_land``, ``plan_go_to_from`` / ``plan_go_to``, ``plan_start_trajectory`` (poly4d pieces
from the trajectory memory, mirrored from the memory writes the user's client sends), ``plan_stop``
and ``plan_current_goal``, whose position, velocity and yaw are the firmware's HL setpoint. The
"last setpoint" the firmware plans from (``pos``, ``yaw``) is the goal of the running plan, or the
body's position while no plan runs (the firmware takes its state estimate there; the bench has the
true body, docs/crtp_cflib.md §10).

Priorities, as the firmware's commander: a low-level setpoint (port 7 channel 0, port 3) takes
over and disables the planner; ``notify_setpoint_stop`` hands control back to the high-level
commander, which then holds until told otherwise. Setpoints given to the plant:

* HL goal, on the flying plant (``plant = "flying"``): POSITION = the goal's position, which is what
  Bitcraze's controllerPid makes of the firmware's HL setpoint (position, velocity and acceleration
  with every axis modeAbs: position_controller_pid.c runs its position PID and overwrites the
  velocity; its feed-forward gains PID_POS_*_KFF and PID_VEL_*_KFF are 0 in platform_defaults_cf2.h,
  so the velocity and acceleration go unused), so the body lags the plan as a Crazyflie on
  controllerPid does;
* HL goal, on the ideal tracker: VELOCITY = goal velocity + ``tau_s`` goal acceleration + ``kp``
  (goal position - body position) (feed-forward for the tracker's lag plus the position loop's
  gain), so the body follows the planned trajectory closely;
* position (type 7): POSITION (the plant's own position loop);
* velocity world (type 8): VELOCITY; hover (type 10): VELOCITY with the xy velocity rotated from
  the body (yaw) frame, z held at ``zDistance``;
* stop (type 0), legacy RPYT, notify-stop, HL stop, a lost client: the motors stop and the body
  comes down to the floor below it (the plant has no free fall: its position loop takes it down).

No commander watchdog (a body keeps its last command); external position is accepted and counted
but moves nothing (the estimator in cf-sitl is fed by the bench's world). Spiral, the legacy
takeoff / land (1, 2), takeoff / land with velocity and compressed trajectories are refused and
counted (``refused``).
"""

from __future__ import annotations

import dataclasses
import math
import struct
import threading
from dataclasses import dataclass

from emulator.flight import PlantKind
from emulator.types import Vec3
from hil.link import frames as lf

try:
    import cffirmware
except ModuleNotFoundError as missing:
    raise ImportError("hil sitl needs Bitcraze's planner: run `make cffirmware`") from missing

PORT_SETPOINT, PORT_LOCALIZATION, PORT_SETPOINT_GENERIC, PORT_HL = 3, 6, 7, 8
FLIGHT_PORTS = frozenset({PORT_SETPOINT, PORT_LOCALIZATION, PORT_SETPOINT_GENERIC, PORT_HL})
TRAJ_MEMORY_BYTES = 4096
"""The firmware's trajectory memory (cf-sitl's memsys.h SITL_MEM_TRAJ_SIZE)."""
TRAJECTORIES = 10
"""NUM_TRAJECTORY_DEFINITIONS of crtp_commander_high_level.c."""
PIECE_BYTES = (4 * 8 + 1) * 4
"""One poly4d as it lies in memory: x, y, z, yaw coefficients (8 each), then its duration."""

_SP_STOP, _SP_POSITION, _SP_VELOCITY_WORLD, _SP_HOVER = 0, 7, 8, 10
_HL_SET_GROUP_MASK, _HL_STOP, _HL_GO_TO, _HL_START_TRAJECTORY, _HL_DEFINE_TRAJECTORY = 0, 3, 4, 5, 6
_HL_TAKEOFF_2, _HL_LAND_2, _HL_GO_TO_2, _HL_START_TRAJECTORY_2 = 7, 8, 12, 13
_LOCATION_MEM, _TYPE_POLY4D = 1, 0


@dataclass(frozen=True)
class _Trajectory:
    offset: int
    pieces: int


def floored(sp: lf.Setpoint, z: float, kp: float) -> lf.Setpoint:
    """``sp`` kept from driving the body through the floor (z = 0): a target height of at least 0,
    and a descent of at most ``kp`` z (the position loop's speed towards the floor)."""
    if sp.kind == lf.SetpointKind.POSITION:
        if sp.v[2] >= 0.0:
            return sp
        return dataclasses.replace(sp, v=(sp.v[0], sp.v[1], 0.0))
    vz = max(sp.v[2], -kp * z)
    if vz == sp.v[2] and sp.z_hold_m >= 0.0:
        return sp
    return dataclasses.replace(sp, v=(sp.v[0], sp.v[1], vz), z_hold_m=max(0.0, sp.z_hold_m))


def _f32(data: bytes | bytearray, at: int, n: int) -> tuple[float, ...]:
    return struct.unpack_from(f"<{n}f", data, at)


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class Commander:
    """The Crazyflie's commander and high-level commander, on the bench. Thread-safe: packets come
    from the proxy's thread, :meth:`setpoint` from the run loop's."""

    def __init__(self, kp: float, tau_s: float, plant: PlantKind = "ideal") -> None:
        self.kp = kp
        self.tau_s = tau_s
        self.plant = plant
        """The body the setpoints move (the module says how each kind is given the planner's goal)."""
        self._lock = threading.Lock()
        self._planner = cffirmware.planner()
        cffirmware.plan_init(self._planner)
        self._memory = bytearray(TRAJ_MEMORY_BYTES)
        self._defined: dict[int, _Trajectory] = {}
        self._flying: tuple[object, object] | None = None  # (piecewise_traj, pieces) in use
        self._low: lf.Setpoint | None = None
        self._hover: tuple[float, float, float, float] | None = None  # vx, vy (body), yaw rate, z
        self._hold = True
        self._hold_at: Vec3 | None = None
        self._yaw_rate = 0.0
        self.yaw_rad = 0.0
        self._pos: Vec3 = (0.0, 0.0, 0.0)
        self._t_s = 0.0
        self._seq = 0
        self.commands = 0
        """Flight packets acted on."""
        self.refused = 0
        """Flight packets not understood or not supported."""

    # -- packets -----------------------------------------------------------------------------------
    def memory_write(self, address: int, data: bytes) -> None:
        """A write to the trajectory memory (mirrored from the user's port-4 writes; cf-sitl refuses
        one outside the memory, so does the mirror)."""
        if address >= 0 and address + len(data) <= TRAJ_MEMORY_BYTES:
            with self._lock:
                self._memory[address:address + len(data)] = data

    def handle(self, port: int, channel: int, data: bytes) -> None:
        """One CRTP packet on a flight port, at the time of the latest :meth:`setpoint`."""
        with self._lock:
            if port == PORT_SETPOINT:
                ok = self._take_low(None)
            elif port == PORT_SETPOINT_GENERIC:
                ok = self._generic(channel, data)
            elif port == PORT_LOCALIZATION:
                ok = channel in (0, 1) and len(data) >= 1
            else:
                ok = channel == 0 and self._high_level(data)
            if ok:
                self.commands += 1
            else:
                self.refused += 1

    def link_lost(self) -> None:
        """The user's client went away: the planner stops, the body comes down to the floor."""
        with self._lock:
            cffirmware.plan_stop(self._planner)
            self._take_low(None)

    # -- the plant's input -------------------------------------------------------------------------
    def setpoint(self, t_s: float, pos: Vec3) -> lf.Setpoint:
        """What the plant is told at bench time ``t_s``, the body being at ``pos``, kept above the
        floor (:func:`floored`)."""
        with self._lock:
            return floored(self._setpoint(t_s, pos), pos[2], self.kp)

    def _setpoint(self, t_s: float, pos: Vec3) -> lf.Setpoint:
        dt = max(0.0, t_s - self._t_s)
        self._t_s, self._pos = t_s, pos
        self.yaw_rad += math.radians(self._yaw_rate) * dt
        if self._planning():
            ev = cffirmware.plan_current_goal(self._planner, t_s)
            if cffirmware.is_traj_eval_valid(ev):
                self.yaw_rad = float(ev.yaw)
                if self.plant == "flying":
                    goal = (float(ev.pos.x), float(ev.pos.y), float(ev.pos.z))
                    return self._make(lf.SetpointKind.POSITION, goal)
                v = tuple(float(getattr(ev.vel, a)) + self.tau_s * float(getattr(ev.acc, a))
                          + self.kp * (float(getattr(ev.pos, a)) - pos[i]) for i, a in enumerate("xyz"))
                return self._make(lf.SetpointKind.VELOCITY, (v[0], v[1], v[2]))
            cffirmware.plan_disable(self._planner)  # the firmware's answer to an invalid goal
        if self._hover is not None:
            vx, vy, _, z = self._hover
            c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
            return self._make(lf.SetpointKind.VELOCITY, (c * vx - s * vy, s * vx + c * vy, 0.0), z)
        if self._low is not None:
            return self._low
        if self._hold_at is None:
            self._hold_at = (pos[0], pos[1], 0.0)
        return self._make(lf.SetpointKind.POSITION, self._hold_at)

    # -- internals (under the lock) ----------------------------------------------------------------
    def _make(self, kind: lf.SetpointKind, v: Vec3, z_hold: float | None = None) -> lf.Setpoint:
        self._seq = (self._seq + 1) & 0xFFFF
        return lf.Setpoint(self._seq, round(self._t_s * 1e6), kind, 0, z_hold is not None, v,
                           0.0 if z_hold is None else z_hold)

    def _planning(self) -> bool:
        return not (cffirmware.plan_is_stopped(self._planner) or cffirmware.plan_is_disabled(self._planner))

    def _take_low(self, setpoint: lf.Setpoint | None, hover: tuple[float, float, float, float] | None = None,
                  yaw_rate: float = 0.0) -> bool:
        """A low-level command (None with no hover: motors off): it takes over from the planner."""
        if self._planning():
            cffirmware.plan_disable(self._planner)
        self._low, self._hover, self._yaw_rate = setpoint, hover, yaw_rate
        self._hold_at = None
        return True

    def _generic(self, channel: int, data: bytes) -> bool:
        if channel == 1:  # meta: notify-setpoint-stop hands over to the high-level commander
            ok = len(data) >= 1 and data[0] == 0
            if ok:
                self._low, self._hover, self._yaw_rate, self._hold_at = None, None, 0.0, None
            return ok
        if channel != 0 or len(data) < 1:
            return False
        kind = data[0]
        if kind == _SP_STOP:
            return self._take_low(None)
        if kind not in (_SP_POSITION, _SP_VELOCITY_WORLD, _SP_HOVER) or len(data) < 17:
            return False
        a, b, c, d = _f32(data, 1, 4)
        if not _finite(a, b, c, d):
            return False
        if kind == _SP_POSITION:
            self.yaw_rad = math.radians(d)
            return self._take_low(self._make(lf.SetpointKind.POSITION, (a, b, c)))
        if kind == _SP_VELOCITY_WORLD:
            return self._take_low(self._make(lf.SetpointKind.VELOCITY, (a, b, c)), yaw_rate=d)
        return self._take_low(None, hover=(a, b, c, d), yaw_rate=c)

    def _goal(self) -> tuple[Vec3, float]:
        """The firmware's "last setpoint": the running plan's goal now, else the body."""
        if self._planning():
            ev = cffirmware.plan_current_goal(self._planner, self._t_s)
            if cffirmware.is_traj_eval_valid(ev):
                return (float(ev.pos.x), float(ev.pos.y), float(ev.pos.z)), float(ev.yaw)
        return self._pos, self.yaw_rad

    def _high_level(self, d: bytes) -> bool:
        if len(d) < 2:
            return False
        command, t = d[0], self._t_s
        if command == _HL_SET_GROUP_MASK:
            return True  # one Crazyflie: every group is its
        if command == _HL_STOP:
            cffirmware.plan_stop(self._planner)
            return self._release()
        if command in (_HL_TAKEOFF_2, _HL_LAND_2):  # [cmd, mask, height, yaw, use current yaw, duration]
            if len(d) < 15:
                return False
            (height, yaw), current, (duration,) = _f32(d, 2, 2), d[10] != 0, _f32(d, 11, 1)
            if not _finite(height, yaw, duration):
                return False
            pos, now_yaw = self._goal()
            plan = cffirmware.plan_takeoff if command == _HL_TAKEOFF_2 else cffirmware.plan_land
            hover_yaw = now_yaw if current else yaw
            return self._started(plan(self._planner, cffirmware.mkvec(*pos), now_yaw, height, hover_yaw,
                                      duration, t))
        if command in (_HL_GO_TO, _HL_GO_TO_2):  # [cmd, mask, relative, (linear,) x, y, z, yaw, duration]
            at = 3 if command == _HL_GO_TO else 4
            if len(d) < at + 20:
                return False
            x, y, z, yaw, duration = _f32(d, at, 5)
            if not _finite(x, y, z, yaw, duration):
                return False
            relative, linear = d[2] != 0, command == _HL_GO_TO_2 and d[3] != 0
            target = cffirmware.mkvec(x, y, z)
            if self._planning():
                result = cffirmware.plan_go_to(self._planner, relative, linear, target, yaw, duration, t)
            else:
                ev = cffirmware.traj_eval_zero()
                ev.pos = cffirmware.mkvec(*self._pos)
                ev.yaw = self.yaw_rad
                result = cffirmware.plan_go_to_from(self._planner, ev, relative, linear, target, yaw,
                                                    duration, t)
            return self._started(result)
        if command == _HL_DEFINE_TRAJECTORY:  # [cmd, id, location, type, offset u32, pieces]
            if len(d) < 9 or d[1] >= TRAJECTORIES or d[2] != _LOCATION_MEM or d[3] != _TYPE_POLY4D:
                return False
            offset = struct.unpack_from("<I", d, 4)[0]
            self._defined[d[1]] = _Trajectory(offset, d[8])
            return True
        if command == _HL_START_TRAJECTORY:  # [cmd, mask, relative, reversed, id, timescale]
            return len(d) >= 9 and self._trajectory(d[4], d[2] != 0, False, d[3] != 0, _f32(d, 5, 1)[0])
        if command == _HL_START_TRAJECTORY_2:  # [cmd, mask, relative, relative yaw, reversed, id, timescale]
            return len(d) >= 10 and self._trajectory(d[5], d[2] != 0, d[3] != 0, d[4] != 0, _f32(d, 6, 1)[0])
        return False

    def _release(self) -> bool:
        self._low, self._hover, self._yaw_rate, self._hold_at = None, None, 0.0, None
        return True

    def _started(self, result: int) -> bool:
        """A plan the planner accepted (0) flies: the high-level commander has the body."""
        if result != 0:
            return False
        return self._release()

    def _trajectory(self, ident: int, relative: bool, relative_yaw: bool, reversed_: bool,
                    timescale: float) -> bool:
        definition = self._defined.get(ident)
        if definition is None or not (math.isfinite(timescale) and timescale > 0.0) \
                or definition.pieces == 0 \
                or definition.offset + definition.pieces * PIECE_BYTES > TRAJ_MEMORY_BYTES:
            return False
        pieces = cffirmware.poly4d_malloc(definition.pieces)
        traj = cffirmware.piecewise_traj()
        traj.pieces = pieces
        traj.n_pieces = definition.pieces
        traj.t_begin = self._t_s
        traj.timescale = timescale
        for k in range(definition.pieces):
            values = _f32(self._memory, definition.offset + k * PIECE_BYTES, 33)
            piece = cffirmware.piecewise_get(traj, k)
            for axis in range(4):
                for coef in range(8):
                    cffirmware.poly4d_set(piece, axis, coef, values[axis * 8 + coef])
            piece.duration = values[32]
        pos, yaw = self._goal()
        result = cffirmware.plan_start_trajectory(self._planner, traj, reversed_, relative, relative_yaw,
                                                  cffirmware.mkvec(*pos), yaw)
        if result != 0:
            cffirmware.poly4d_free(pieces)
            return False
        old, self._flying = self._flying, (traj, pieces)
        if old is not None:
            cffirmware.poly4d_free(old[1])
        return self._release()
