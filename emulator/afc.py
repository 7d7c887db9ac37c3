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
  neighbours cannot determine the affine map.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from emulator.formation import Formation

FloatArray = npt.NDArray[np.float64]

RAL_COND_MAX = 1e3
"""Largest cond(H^T H) at which RAL still inverts. cond(H^T H) = (s_max / s_min)^2 of the nominal
offsets; the error of the inferred position grows with s_max / s_min, which is about 32 here: a
5 cm position error can then become a metre-scale inference error. Every RAL case of the shipped
formations is below 25 (the 5-drone drone 5: 11.4), and the firmware inverts in float32."""
RAL_SPAN_TOL = 1e-6
"""Relative singular value of H below which the known neighbours do not span R^d at all."""

RalReason = Literal["too_few_neighbours", "not_spanning", "singular"]


@dataclass(frozen=True)
class RalRefusal:
    """Why an inference was refused: fewer than d known neighbours, offsets that do not span R^d,
    or an H^T H too ill-conditioned to invert (cond > RAL_COND_MAX)."""

    reason: RalReason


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


def ral_refusal(formation: Formation, i: int, known: Sequence[int]) -> RalRefusal | None:
    """Whether agent ``i`` can infer a missing neighbour from the ``known`` ones (None = it can)."""
    if len(known) < formation.d:
        return RalRefusal("too_few_neighbours")
    offsets = formation.nominal[i] - formation.nominal[list(known)]
    singular_values = np.linalg.svd(offsets, compute_uv=False)
    if singular_values[-1] <= RAL_SPAN_TOL * singular_values[0]:
        return RalRefusal("not_spanning")
    if (singular_values[0] / singular_values[-1]) ** 2 > RAL_COND_MAX:
        return RalRefusal("singular")
    return None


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


def ral_coefficients(formation: Formation, i: int, missing: int,
                     known: Sequence[int]) -> FloatArray | RalRefusal:
    """beta with ``z_i - zhat_m = sum_j beta_j (z_i - z_j)`` over ``known`` (in the order given).

    These are the least-squares coefficients of ``p_i - p_m`` on the offsets ``p_i - p_j``: with
    RAL, agent i's law becomes ``sum_j (Omega_ij + Omega_im beta_j)(z_i - z_j)`` (docs/afc_ral.md §6).
    """
    refusal = ral_refusal(formation, i, known)
    if refusal is not None:
        return refusal
    offsets = formation.nominal[i] - formation.nominal[list(known)]
    target = formation.nominal[i] - formation.nominal[missing]
    beta: FloatArray = offsets @ np.linalg.solve(offsets.T @ offsets, target)
    return beta


def ral_weights(formation: Formation, missing: int) -> FloatArray:
    """The stress entries the agents effectively use while ``missing`` is lost and every follower
    next to it runs RAL: row i gets ``Omega_ij + Omega_im beta_j`` on its known neighbours, 0 on the
    missing one; every diagonal is minus the row's off-diagonal sum, since the law never reads the
    diagonal. The followers' closed loop (without the missing one) is then
    ``zdot_F = -gain * W_FF z_F + (leader terms)``.

    ValueError if a follower next to ``missing`` would refuse to infer it.
    """
    weights = formation.weights.copy()
    for i in formation.followers:
        if i == missing or missing not in formation.neighbours(i):
            continue
        known = [j for j in formation.neighbours(i) if j != missing]
        beta = ral_coefficients(formation, i, missing, known)
        if isinstance(beta, RalRefusal):
            raise ValueError(f"agent {i} refuses to infer agent {missing}: {beta.reason}")
        weights[i, known] += weights[i, missing] * beta
        weights[i, missing] = 0.0
    np.fill_diagonal(weights, 0.0)
    np.fill_diagonal(weights, -weights.sum(axis=1))
    return weights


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
    "RAL_COND_MAX",
    "FloatArray",
    "RalRefusal",
    "follower_velocity",
    "leader_velocity",
    "ral_coefficients",
    "ral_infer",
    "ral_refusal",
    "ral_weights",
    "stress_velocities",
]
