# SPDX-License-Identifier: GPL-3.0-or-later
"""Where a link's error comes from in space: antenna patterns, antenna delays, obstacles, path loss.

Everything here depends on the geometry of one link (positions, and the attitudes of its two ends)
and on values drawn once per device or per link from the world's seed; the per-frame random part
(white and correlated noise, outliers) is :class:`emulator.channel.Link`'s.

- **Antenna pattern** (docs/uwb_realism.md §2): every device has a smooth, zero-mean bias as a function
  of the direction of the link in its body frame, a polynomial of degree 2 in the direction's unit
  vector (dipole and quadrupole terms: smooth in azimuth and elevation), its coefficients drawn from
  the device's own Generator and scaled to a standard deviation of ``pattern_bias_m`` over the sphere.
  An RX stamp carries the sender's pattern towards the receiver plus the receiver's towards the sender.
  Anchors are fixed and their body frame is the world frame; an agent is level unless its body
  reports an attitude (a body-to-world quaternion w, x, y, z).
- **Antenna delay**: every device's true delay differs from the nominal K by a constant drawn with
  standard deviation ``antenna_delay_error_m``; half of it delays what the device sends, half what it
  receives.
- **Obstacles** (docs/uwb_realism.md §3): axis-aligned boxes of a named material. A link whose
  straight path crosses a box gets an extra path length drawn once for that pair of devices and that
  box, uniform within the material's range, and extra white noise. A ``blocking`` box (a metal plate
  that blocks the direct path completely) leaves only a reflected path: the extra length of the
  shortest path around the box by one of its corners, metres for a large plate, which jumps in
  and out as the link's geometry crosses the box's edges.
- **Path loss** (docs/uwb_realism.md §5, capture): free-space power, -20 log10(d) dB relative to 1 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from emulator.constants import METERS_PER_TICK


@dataclass(frozen=True)
class Material:
    """What crossing a box of one material does to a link (docs/uwb_realism.md §3)."""

    bias_min_m: float
    """Extra path length, low end of the range (the draw per link is uniform in [min, max])."""
    bias_max_m: float
    sigma_m: float
    """Extra white noise (standard deviation), added in quadrature to the line-of-sight noise."""


MATERIALS: Final = {
    # docs/uwb_realism.md §3: metal +0.2 to +0.6 m; the NLOS noise grows to a sigma of 6-10 cm, from
    # the 4-6 cm of line of sight (§2): about 6 cm more in quadrature for metal, less for the others.
    "metal": Material(0.2, 0.6, 0.06),
    # docs/uwb_realism.md §3: wooden shelf or cabinet up to about +0.4 m.
    "wood": Material(0.05, 0.4, 0.04),
    # docs/uwb_realism.md §3: plastic below about +0.1 m.
    "plastic": Material(0.0, 0.1, 0.02),
    # docs/uwb_realism.md §3: cardboard and foam nearly nothing.
    "cardboard": Material(0.0, 0.01, 0.0),
    "foam": Material(0.0, 0.01, 0.0),
}
"""The named materials an ``[[obstacle]]`` may be made of."""


@dataclass(frozen=True)
class Obstacle:
    """An axis-aligned box of a material (``[[obstacle]]`` of a scenario)."""

    name: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    material: str
    blocking: bool = False
    """The box blocks the direct path completely (a metal plate): only a reflected path remains."""


def crosses(obstacle: Obstacle, a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Whether the segment a-b passes through the box (slab test; touching a face does not count)."""
    t0, t1 = 0.0, 1.0
    lo, hi = obstacle.lo, obstacle.hi
    for k in range(3):
        start = a[k]
        step = b[k] - start
        if step == 0.0:
            if start <= lo[k] or start >= hi[k]:
                return False
            continue
        u = (lo[k] - start) / step
        v = (hi[k] - start) / step
        if u > v:
            u, v = v, u
        t0 = max(t0, u)
        t1 = min(t1, v)
        if t0 >= t1:
            return False
    return True


def detour_m(obstacle: Obstacle, a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """Extra length of the shortest path a - corner - b around the box (the reflected path)."""
    direct = math.dist(a, b)
    best = math.inf
    lo, hi = obstacle.lo, obstacle.hi
    for x in (lo[0], hi[0]):
        for y in (lo[1], hi[1]):
            for z in (lo[2], hi[2]):
                corner = (x, y, z)
                best = min(best, math.dist(a, corner) + math.dist(corner, b))
    return best - direct


def power_db(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """Received power relative to 1 m in free space: -20 log10(d) (d floored at 0.1 m)."""
    return -20.0 * math.log10(max(math.dist(a, b), 0.1))


_SPHERE: Final = 400
"""Points of the Fibonacci sphere a pattern's spread is normalised on."""


class AntennaPattern:
    """A smooth zero-mean bias over directions (metres): ``c . u + u' M u`` minus its sphere mean,
    scaled to a given standard deviation over the sphere."""

    __slots__ = ("_c", "_m")

    def __init__(self, rng: np.random.Generator, std_m: float) -> None:
        c = rng.standard_normal(3)
        m = rng.standard_normal((3, 3))
        m = (m + m.T) / 2.0
        m -= np.eye(3) * (np.trace(m) / 3.0)  # traceless: u' M u has zero mean over the sphere
        k = np.arange(_SPHERE) + 0.5
        z = 1.0 - 2.0 * k / _SPHERE
        r = np.sqrt(1.0 - z * z)
        phi = math.pi * (3.0 - math.sqrt(5.0)) * k
        u = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
        values = u @ c + np.einsum("ni,ij,nj->n", u, m, u)
        spread = float(values.std())
        scale = std_m / spread if spread > 0.0 else 0.0
        self._c: list[float] = (c * scale).tolist()
        self._m: list[float] = (m * scale).ravel().tolist()

    def bias_m(self, x: float, y: float, z: float) -> float:
        """The bias towards the unit direction (x, y, z) of the device's body frame."""
        c, m = self._c, self._m
        return (c[0] * x + c[1] * y + c[2] * z
                + m[0] * x * x + m[4] * y * y + m[8] * z * z
                + 2.0 * (m[1] * x * y + m[2] * x * z + m[5] * y * z))


def body_direction(q: tuple[float, ...] | None, dx: float, dy: float,
                   dz: float) -> tuple[float, float, float]:
    """The world vector (dx, dy, dz), normalised, in the body frame of attitude ``q`` (body-to-world
    quaternion w, x, y, z; None = level and facing +x)."""
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n == 0.0:
        return (0.0, 0.0, 1.0)
    dx, dy, dz = dx / n, dy / n, dz / n
    if q is None:
        return (dx, dy, dz)
    w, x, y, z = q[0], -q[1], -q[2], -q[3]  # the conjugate rotates world into body
    # v' = v + 2 w (r x v) + 2 r x (r x v), r = (x, y, z)
    cx = y * dz - z * dy
    cy = z * dx - x * dz
    cz = x * dy - y * dx
    return (dx + 2.0 * (w * cx + y * cz - z * cy),
            dy + 2.0 * (w * cy + z * cx - x * cz),
            dz + 2.0 * (w * cz + x * cy - y * cx))


class Device:
    """One device's drawn constants: its antenna pattern and its antenna-delay error (metres)."""

    __slots__ = ("delay_m", "pattern")

    def __init__(self, pattern: AntennaPattern, delay_m: float) -> None:
        self.pattern = pattern
        self.delay_m = delay_m


class Geometry:
    """The geometric error terms of links between devices, in ticks."""

    __slots__ = ("_noise_exponent", "_noise_m", "_noise_ref", "_obstacle_bias", "obstacles")

    def __init__(self, noise_ticks: float, noise_ref_m: float, noise_exponent: float,
                 obstacles: tuple[Obstacle, ...], obstacle_bias: dict[tuple[str, str, int], float]) -> None:
        self._noise_m = noise_ticks * METERS_PER_TICK
        self._noise_ref = noise_ref_m
        self._noise_exponent = noise_exponent
        self.obstacles = obstacles
        self._obstacle_bias = obstacle_bias
        """Per (pair of device names in sorted order, obstacle index): the drawn extra path length."""

    def terms(self, tx: Device, rx: Device, pair: tuple[str, str], a: tuple[float, ...], b: tuple[float, ...],
              qa: tuple[float, ...] | None, qb: tuple[float, ...] | None) -> tuple[float, float]:
        """(bias, white-noise sigma) of an RX stamp at ``b`` of a frame sent at ``a``, ticks."""
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        ux, uy, uz = body_direction(qa, dx, dy, dz)
        vx, vy, vz = body_direction(qb, -dx, -dy, -dz)
        bias = (tx.pattern.bias_m(ux, uy, uz) + rx.pattern.bias_m(vx, vy, vz)
                + 0.5 * (tx.delay_m + rx.delay_m))
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        sigma = self._noise_m * (max(d, 0.5) / self._noise_ref) ** self._noise_exponent
        variance = sigma * sigma
        for k, obstacle in enumerate(self.obstacles):
            if crosses(obstacle, a, b):
                material = MATERIALS[obstacle.material]
                if obstacle.blocking:
                    bias += detour_m(obstacle, a, b)
                else:
                    bias += self._obstacle_bias[(pair[0], pair[1], k)]
                variance += material.sigma_m * material.sigma_m
        return bias / METERS_PER_TICK, math.sqrt(variance) / METERS_PER_TICK


__all__ = [
    "MATERIALS",
    "AntennaPattern",
    "Device",
    "Geometry",
    "Material",
    "Obstacle",
    "body_direction",
    "crosses",
    "detour_m",
    "power_db",
]
