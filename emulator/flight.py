# SPDX-License-Identifier: GPL-3.0-or-later
"""The flying plant's bodies: Crazyflie 2.1 rigid bodies flown by Bitcraze's PID controller.

The model is C (firmware/plant/plant.h, built as build/fw/plant/libcfplant.so by
``make build/fw/plant/libcfplant.so``, which every ``make test``/``hil``/``bench`` builds): 6 DoF
bodies with the published mass, inertia, thrust, torque and drag constants, first-order motor lag,
flown by Bitcraze's own ``controllerPid`` and quadrotor power distribution compiled from the pinned
crazyflie-firmware, at the firmware's rates (1 kHz stabilizer tick, attitude 500 Hz, position
100 Hz). Each body keeps its own copy of the controller's static state, so bodies never share it.
The controller flies on an estimate: the true state with :attr:`Bodies.est_errors` added to its
position and velocity (0, the true state, unless the caller sets it: :mod:`hil.flight` sets the DUT's from its
own Kalman estimate; the emulated agents' laws already command from their estimates,
:mod:`emulator.neighbours`).

:class:`Bodies` is a batch stepped by one C call for all its bodies (the emulated neighbours);
the DUT's body is a batch of one (:mod:`hil.flight`). ``[swarm]`` in a scenario chooses the plant
(:data:`PLANT_KINDS`) and the :class:`Disturbance`.
"""

from __future__ import annotations

import ctypes
import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Literal

import numpy as np

from emulator.types import FloatArray

PlantKind = Literal["flying", "ideal"]
PLANT_KINDS: Final = ("flying", "ideal")
Feedback = Literal["estimate", "position", "true"]
FEEDBACKS: Final = ("estimate", "position", "true")
"""What the controllers fly on (``[swarm] feedback``): "position", the default (the DUT's body on the
position of its own Kalman estimate and its true velocity, hil.flight; the emulated agents on truth
plus emulator.neighbours.LPS_ESTIMATE_ERROR in position unless ``[neighbours]`` sets their error);
"estimate", as a real Crazyflie's controller does (the DUT's estimated velocity as well); or "true",
the true state (the agents' estimate errors 0 unless ``[neighbours]`` sets them: fast unit tests).

Why "position" is the default, measured (``hil run`` on the calibrated channel, afc_converge seed 4242
and ral_drift with RAL seed 20250537): with "estimate" the follower of afc_converge settles after
28.5 s with 0.121 m RMSE, 1.8 times the cage's 0.068 m and more than twice its ≈12 s (thesis Table
3.6); with "position" 5.3 s and 0.068 m. Sending the body state at 1 kHz instead of 100 Hz changes
neither (28.5 s, 0.121 m), so the IMU's sampling is not the cause: cf-sitl's velocity estimate errs by
0.070 m/s (emulator.neighbours.LPS_ESTIMATE_ERROR), more than the cage's flights allow. ral_drift with
RAL gives 0.148 m with "estimate" and 0.070 m with "position" (thesis 0.1769 m)."""
TICK_S: Final = 0.001
"""The controller tick (Bitcraze's RATE_MAIN_LOOP, 1 kHz)."""
HOVER, VELOCITY, VELOCITY_ZHOLD = 0, 1, 2
"""Setpoint modes (plant.h enum plant_mode): absolute position; world velocity; world velocity in
x, y with an absolute altitude."""
ROW: Final = 16
"""Values per body in :meth:`Bodies.states`: pos (3), vel (3), acc (3), quat w x y z (4), omega (3)."""
LIBRARY = Path(__file__).resolve().parents[1] / "build" / "fw" / "plant" / "libcfplant.so"
SOURCES = Path(__file__).resolve().parents[1] / "firmware" / "plant"
"""The library's own sources (its Bitcraze part changes only with the pinned tree)."""


_FIELDS: Final = ("wobble_force_n", "wobble_torque_nm", "wobble_tau_s", "wash_radius_m", "wash_height_m",
                  "wash_force_ratio")


@dataclass(frozen=True)
class Disturbance:
    """Seeded disturbances on every flying body (each draw from the body's seed).

    The hover wobble is a force and a torque noise, each axis a Gauss-Markov process. Its defaults
    are not a measurement of a real Crazyflie: they are sized so that a body hovering on its true
    state wanders about 1 cm rms per horizontal axis (0.5 cm in z, tilt about 0.8 degrees rms;
    measured on this model, 30 s of hover, by tests/emulator/test_flying_bodies.py), the order of a
    motion-capture-flown Crazyflie's hover. The propeller wash radius follows the Crazyswarm's
    downwash ellipsoid (Hönig et al. 2018, "Trajectory planning for quadrotor swarms", radius
    0.12 m, half height 0.3 m; the wash height is twice that half height); its peak force ratio is
    an assumption (Shi et al. 2021, Neural-swarm2, measure downwash forces of several grams between
    closely stacked Crazyflies, a sizeable part of a 27 g drone's weight)."""

    wobble_force_n: float = 0.003
    """Std of each axis of the force noise (a Gauss-Markov process), N."""
    wobble_torque_nm: float = 5e-6
    """Std of each axis of the torque noise (a Gauss-Markov process), N m."""
    wobble_tau_s: float = 0.5
    """Correlation time of both noises (0 = white, redrawn every 1 ms tick)."""
    wash_radius_m: float = 0.12
    """Horizontal radius of a drone's propeller wash."""
    wash_height_m: float = 0.6
    """How far below a drone its wash reaches (twice the ellipsoid's half height)."""
    wash_force_ratio: float = 0.3
    """Peak downward wash force, over the weight of the drone below (tapers to 0 at the edges)."""

    def __post_init__(self) -> None:
        for name in _FIELDS:
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{name}: must be non-negative and finite, got {value}")


class _Disturbance(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in _FIELDS]


_P = ctypes.c_void_p
_U32 = ctypes.c_uint32


def _check_fresh() -> None:
    """Refuse a library older than a source it is built from: an interface that changed under an old
    build would be called with the wrong arguments (a crash, not an error)."""
    built = LIBRARY.stat().st_mtime
    for source in sorted(SOURCES.glob("*.[ch]")):
        if source.stat().st_mtime > built:
            raise OSError(f"{LIBRARY}: built before the last change of firmware/plant/{source.name}: "
                          "rebuild it (make build/fw/plant/libcfplant.so, which make test, make hil and "
                          "make bench run)")


@functools.cache
def library() -> ctypes.CDLL:
    """The loaded plant library (loaded once)."""
    if not LIBRARY.is_file():
        raise FileNotFoundError(f"{LIBRARY}: not built (make build/fw/plant/libcfplant.so; make test, "
                                "make hil and make bench build it)")
    _check_fresh()
    lib = ctypes.CDLL(str(LIBRARY))
    lib.plant_body_size.restype = _U32
    lib.plant_ctl_state_size.restype = _U32
    lib.plant_init.argtypes = [_P, _P, ctypes.c_uint64]
    lib.plant_step.argtypes = [_P, _U32, _U32, _P, _P, _P, _P, _P, _U32, _P, _P]
    lib.plant_get.argtypes = [_P, _U32, _P]
    if lib.plant_ctl_state_size() == 0:
        raise RuntimeError(f"{LIBRARY}: Bitcraze's controller state does not fit PLANT_CTL_STATE_MAX")
    return lib


class Bodies:
    """``n`` flying bodies stepped together (every body's propeller wash acts on the others).

    Their setpoints are :attr:`modes` and :attr:`setpoints` (n x 3), and the errors of the estimates
    their controllers fly on :attr:`est_errors` (n x 6: position estimate minus true position, m,
    then velocity estimate minus true velocity, m/s; zero at the start), all read at every
    :meth:`step`: write them in place or with :meth:`command`. Calls pass preallocated buffers by
    address (the swarm steps every 5 ms)."""

    def __init__(self, starts: FloatArray, seeds: list[int], disturbance: Disturbance) -> None:
        lib = library()
        start = np.ascontiguousarray(starts, dtype=np.float64).reshape(-1, 3)
        if len(seeds) != len(start) or not np.isfinite(start).all():
            raise ValueError(f"starts/seeds: need one finite start and one seed per body, got {len(start)} "
                             f"and {len(seeds)}")
        self.n = len(start)
        self._size = int(lib.plant_body_size())
        self._buffer = ctypes.create_string_buffer(self._size * self.n)
        base = ctypes.addressof(self._buffer)
        for i, (at, seed) in enumerate(zip(start, seeds, strict=True)):
            lib.plant_init(base + i * self._size, np.ascontiguousarray(at).ctypes.data, seed % 2**64)
        self._disturbance = _Disturbance(*(getattr(disturbance, name) for name in _FIELDS))
        self.modes = np.full(self.n, HOVER, dtype=np.int32)
        self.setpoints = start.copy()
        self.est_errors = np.zeros((self.n, 6))
        self._out = np.zeros((self.n, ROW))
        self.tick = 0
        """Ticks stepped since the start."""
        self._addresses()

    def _addresses(self) -> None:
        self._args = (ctypes.addressof(self._buffer), self.n, ctypes.addressof(self._disturbance),
                      self.modes.ctypes.data, self.setpoints.ctypes.data, self.est_errors.ctypes.data,
                      self._out.ctypes.data)

    def copy(self) -> Bodies:
        """An independent copy (controller state, noise generator, setpoints and all)."""
        other = Bodies.__new__(Bodies)
        other.n, other._size, other.tick = self.n, self._size, self.tick
        other._buffer = ctypes.create_string_buffer(self._buffer.raw, len(self._buffer))
        other._disturbance = _Disturbance.from_buffer_copy(self._disturbance)
        other.modes, other.setpoints, other._out = self.modes.copy(), self.setpoints.copy(), self._out.copy()
        other.est_errors = self.est_errors.copy()
        other._addresses()
        return other

    def command(self, modes: list[int], setpoints: FloatArray) -> None:
        """Each body's setpoint: a mode (:data:`HOVER`, :data:`VELOCITY`, :data:`VELOCITY_ZHOLD`) and
        three values (n x 3), held until changed."""
        self.modes[:] = modes
        self.setpoints[:] = setpoints

    def step(self, ticks: int, sources: FloatArray | None = None,
             trace: FloatArray | None = None) -> FloatArray:
        """Advance every body by ``ticks`` controller ticks; the n x :data:`ROW` states after (a buffer
        the next step overwrites). ``sources`` (m x 3, C-contiguous float64): other drones whose wash
        acts on these; ``trace`` (ticks x n x ROW, C-contiguous), if given, receives the states after
        each tick."""
        if ticks > 0:
            body, n, disturbance, modes, setpoints, errors, out = self._args
            ns = 0 if sources is None else len(sources)
            library().plant_step(body, n, ticks, disturbance, modes, setpoints, errors,
                                 None if ns == 0 or sources is None else sources.ctypes.data, ns,
                                 None if trace is None else trace.ctypes.data, out)
            self.tick += ticks
        return self._out

    def states(self) -> FloatArray:
        """n x :data:`ROW` current states (a fresh array)."""
        out = np.zeros((self.n, ROW))
        library().plant_get(self._args[0], self.n, out.ctypes.data)
        return out


__all__ = ["FEEDBACKS", "HOVER", "LIBRARY", "PLANT_KINDS", "ROW", "TICK_S", "VELOCITY", "VELOCITY_ZHOLD",
           "Bodies", "Disturbance", "Feedback", "PlantKind", "library"]
