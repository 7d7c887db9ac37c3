# SPDX-License-Identifier: GPL-3.0-or-later
"""Python mirror of the firmware core's formation law and relative affine localisation (docs/design.md §1).

Pure functions, world frame, positions as numpy arrays of the formation's dimension d.

* Followers: ``v_i = k * sum_j Omega_ij (z_i - z_j)`` with the stress-matrix ENTRIES Omega_ij
  (off-diagonal = minus the edge weight), i.e. Zhao's ``zdot = -Omega z`` (docs/afc_ral.md §1). The
  diagonal is never read, as in fc.c. An optional speed limit clamps the norm.
* Leaders: the Crazyflie PID position loop, approximated by ``clip(kp * (target - z), +-vmax)`` per
  axis (docs/afc_ral.md §5).
* RAL: ``zhat_m = z_i - G^T (p_i - p_m)``, ``G = (H^T H)^-1 H^T X``, rows of H ``p_i - p_j`` and of X
  ``z_i - z_j`` over the known neighbours j (the form of fc.c at 0d121104, docs/afc_ral.md §6), not the
  thesis pseudocode (docs/afc_ral.md §7 bugs 1, 2, 8). Refused, never asserted, when the known
  neighbours cannot determine the affine map (:func:`emulator.formation.ral_refusal`: that is a
  property of the formation's geometry, which its checker needs too).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from emulator.formation import Formation, RalRefusal, ral_refusal
from emulator.types import FloatArray


def stress_velocities(weights: FloatArray, own: FloatArray, others: FloatArray, gain: float,
                      speed_limit: float | None) -> FloatArray:
    """The follower law for K agents at once: ``v_k = gain * sum_m w_km (own_k - others_km)``.

    weights: K x M stress entries (0 for a neighbour that is unknown or absent); own: K x d;
    others: K x M x d positions of the neighbours as each agent knows them. The norm of each v_k is
    clamped to ``speed_limit`` when one is given.
    """
    velocity: FloatArray = np.matmul(weights[:, None, :], own[:, None, :] - others)[:, 0, :]
    velocity *= gain
    if speed_limit is not None:
        norm = np.sqrt(np.einsum("kd,kd->k", velocity, velocity))
        over = norm > speed_limit
        if over.any():
            velocity[over] *= (speed_limit / norm[over])[:, None]
    return velocity


def follower_velocity(formation: Formation, i: int, own: npt.ArrayLike,
                      neighbours: Mapping[int, npt.ArrayLike]) -> FloatArray:
    """World-frame velocity of follower ``i`` from its own position and the neighbours given.

    Only the neighbours passed in count (an unknown neighbour is left out, never taken to be at the
    origin: docs/afc_ral.md §7 bug 11). Keys are agent indices and must be neighbours of ``i``.
    """
    _check_follower(formation, i)
    own_vec = _point(own, formation.d, "own")
    adjacent = formation.neighbours(i)
    order = sorted(neighbours)
    for j in order:
        if j not in adjacent:
            raise ValueError(f"neighbours: agent {j} is not a neighbour of agent {i} (Omega_ij = 0)")
    others = np.array([_point(neighbours[j], formation.d, f"neighbours[{j}]") for j in order])
    weights = formation.weights[i, order].reshape(1, len(order))
    velocity = stress_velocities(weights, own_vec[None, :], others.reshape(1, len(order), formation.d),
                                 formation.gain, formation.speed_limit)
    result: FloatArray = velocity[0]
    return result


def leader_velocity(own: npt.ArrayLike, target: npt.ArrayLike, kp: float = 2.0,
                    vmax: float = 1.1) -> FloatArray:
    """Crazyflie PID position loop as a velocity: ``clip(kp * (target - own), -vmax, vmax)`` per axis.

    kp = 2 and vmax = 1.1 m/s are the Crazyflie defaults (docs/afc_ral.md §5). Works on any matching
    shapes (one agent or N x 3 at once).
    """
    own_arr = np.asarray(own, dtype=np.float64)
    target_arr = np.asarray(target, dtype=np.float64)
    if own_arr.shape != target_arr.shape:
        raise ValueError(f"target: shape {target_arr.shape} does not match own {own_arr.shape}")
    if kp <= 0.0 or vmax <= 0.0:
        raise ValueError(f"kp and vmax must be positive, got kp={kp}, vmax={vmax}")
    velocity: FloatArray = np.minimum(np.maximum(kp * (target_arr - own_arr), -vmax), vmax)
    return velocity


def ral_infer(formation: Formation, i: int, missing: int, own: npt.ArrayLike,
              known: Mapping[int, npt.ArrayLike]) -> FloatArray | RalRefusal:
    """Agent ``i``'s estimate of its missing neighbour's position from its known neighbours.

    Noise-free and with the known agents at an affine image ``A p + b``, the result is exactly
    ``A p_missing + b`` (G = A^T; the translation cancels in the displacements).
    """
    order = _ral_known(formation, i, missing, known)
    own_vec = _point(own, formation.d, "own")
    positions = [_point(known[j], formation.d, f"known[{j}]") for j in order]
    refusal = ral_refusal(formation, i, order)
    if refusal is not None:
        return refusal
    offsets = formation.nominal[i] - formation.nominal[order]
    measured = own_vec - np.array(positions)
    affine = np.linalg.solve(offsets.T @ offsets, offsets.T @ measured)
    result: FloatArray = own_vec - affine.T @ (formation.nominal[i] - formation.nominal[missing])
    return result


def _ral_known(formation: Formation, i: int, missing: int, known: Mapping[int, npt.ArrayLike]) -> list[int]:
    _check_follower(formation, i)
    adjacent = formation.neighbours(i)
    if missing not in adjacent:
        raise ValueError(f"missing: agent {missing} is not a neighbour of agent {i}")
    order = sorted(known)
    for j in order:
        if j == missing or j not in adjacent:
            raise ValueError(f"known: agent {j} is not a known neighbour of agent {i} (missing {missing})")
    return order


def _check_follower(formation: Formation, i: int) -> None:
    if i not in formation.followers:
        role = "a leader (leaders fly to their set-points)" if i in formation.leaders else "not an agent"
        raise ValueError(f"i: agent {i} is {role} of formation {formation.name!r}")


def _point(value: npt.ArrayLike, d: int, name: str) -> FloatArray:
    point = np.asarray(value, dtype=np.float64)
    if point.shape != (d,):
        raise ValueError(f"{name}: expected {d} coordinates (d = {d}), got shape {point.shape}")
    if not np.isfinite(point).all():
        raise ValueError(f"{name}: coordinates must be finite, got {point.tolist()}")
    return point


__all__ = [
    "follower_velocity",
    "leader_velocity",
    "ral_infer",
    "stress_velocities",
]
