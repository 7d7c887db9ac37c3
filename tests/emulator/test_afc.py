# SPDX-License-Identifier: GPL-3.0-or-later
"""The Python mirror of the formation law and RAL, against the independent numbers of docs/afc_ral.md."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from emulator.afc import follower_velocity, leader_velocity, ral_infer
from emulator.formation import Formation, RalRefusal, load_formation, ral_coefficients, ral_weights


def integrate_followers(f: Formation, z: np.ndarray, seconds: float, dt: float,
                        sign: float = 1.0) -> np.ndarray:
    """Euler-integrate every follower's law with the leaders held where z puts them."""
    z = z.copy()
    for _ in range(round(seconds / dt)):
        velocity = {i: follower_velocity(f, i, z[i], {j: z[j] for j in f.neighbours(i)}) for i in f.followers}
        for i, v in velocity.items():
            z[i] = z[i] + sign * dt * v
    return z


def test_five_followers_converge_to_the_affine_image() -> None:
    five = load_formation("five")
    rng = np.random.default_rng(7)
    z = np.zeros((5, 2))
    z[list(five.leaders)] = five.leader_targets
    z[[3, 4]] = rng.uniform([-2.0, -1.75], [2.0, 1.75], size=(2, 2))
    end = integrate_followers(five, z, seconds=300.0, dt=0.1)
    assert np.abs(end[3:] - [[-1.01, 1.0], [-1.01, -1.0]]).max() < 1e-6
    matrix, offset = five.affine_map()
    assert np.abs(end[3:] - (five.nominal[3:] @ matrix.T + offset)).max() < 1e-6


def test_flipped_sign_diverges() -> None:
    five = load_formation("five")
    z = five.targets()
    z[3] += 0.01
    end = integrate_followers(five, z, seconds=30.0, dt=0.1, sign=-1.0)
    assert np.abs(end[3:] - five.targets()[3:]).max() > 100.0  # +0.661/s for 30 s


def test_law_eigenvalues_are_minus_those_of_omega_ff() -> None:
    five = load_formation("five")
    base = five.targets()
    columns = []
    for i, axis in [(3, 0), (4, 0)]:
        moved = base.copy()
        moved[i, axis] += 1e-6
        velocity = [follower_velocity(five, k, moved[k], {j: moved[j] for j in five.neighbours(k)})[0]
                    for k in five.followers]
        columns.append(np.array(velocity) / 1e-6)
    jacobian = np.array(columns).T
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(jacobian).real), [-0.6607, -0.0732], atol=1e-4)


def test_gain_and_speed_limit() -> None:
    five = load_formation("five")
    z = five.targets()
    z[4] += [0.4, -0.3]
    known = {j: z[j] for j in five.neighbours(4)}
    base = follower_velocity(five, 4, z[4], known)
    doubled = follower_velocity(dataclasses.replace(five, gain=2.0), 4, z[4], known)
    np.testing.assert_allclose(doubled, 2.0 * base, rtol=1e-15)
    limit = 0.5 * float(np.linalg.norm(base))
    clamped = follower_velocity(dataclasses.replace(five, speed_limit=limit), 4, z[4], known)
    assert np.linalg.norm(clamped) == pytest.approx(limit, rel=1e-12)
    np.testing.assert_allclose(clamped / np.linalg.norm(clamped), base / np.linalg.norm(base), rtol=1e-12)
    slow = follower_velocity(dataclasses.replace(five, speed_limit=10.0), 4, z[4], known)
    np.testing.assert_allclose(slow, base, rtol=1e-15)


def test_unknown_neighbours_are_left_out_not_at_the_origin() -> None:
    five = load_formation("five")
    z = five.targets() + 0.1
    partial = follower_velocity(five, 3, z[3], {0: z[0], 1: z[1]})
    expected = five.weights[3, 0] * (z[3] - z[0]) + five.weights[3, 1] * (z[3] - z[1])
    np.testing.assert_allclose(partial, expected, rtol=1e-14)
    np.testing.assert_array_equal(follower_velocity(five, 3, z[3], {}), [0.0, 0.0])


@pytest.mark.parametrize(("i", "own", "neighbours", "match"), [
    (0, [0.0, 0.0], {}, "leader"),
    (9, [0.0, 0.0], {}, "not an agent"),
    (3, [0.0, 0.0, 1.5], {}, "expected 2 coordinates"),
    (3, [0.0, np.nan], {}, "finite"),
    (3, [0.0, 0.0], {3: [0.0, 0.0]}, "not a neighbour"),
    (3, [0.0, 0.0], {1: [0.0]}, r"neighbours\[1\]"),
])
def test_follower_velocity_rejects_bad_input(i: int, own: list[float], neighbours: dict[int, list[float]],
                                             match: str) -> None:
    with pytest.raises(ValueError, match=match):
        follower_velocity(load_formation("five"), i, own, neighbours)


def test_leader_velocity_is_the_clipped_position_loop() -> None:
    np.testing.assert_allclose(leader_velocity([0.0, 0.0, 0.0], [3.0, 0.2, -1.0]), [1.1, 0.4, -1.1])
    np.testing.assert_allclose(leader_velocity([1.0, 1.0], [1.5, 0.0], kp=1.0, vmax=0.3), [0.3, -0.3])
    with pytest.raises(ValueError, match="shape"):
        leader_velocity([0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="positive"):
        leader_velocity([0.0], [1.0], kp=0.0)


def random_affine(rng: np.random.Generator, d: int) -> tuple[np.ndarray, np.ndarray]:
    matrix = rng.normal(size=(d, d))
    while abs(np.linalg.det(matrix)) < 0.1:
        matrix = rng.normal(size=(d, d))
    return matrix, rng.normal(size=d)


@pytest.mark.parametrize(("name", "agent", "missing"), [("five", 4, 3), ("five", 3, 4), ("seven", 3, 4),
                                                         ("seven", 4, 6)])
def test_ral_is_exact_on_affine_images(name: str, agent: int, missing: int) -> None:
    f = load_formation(name)
    rng = np.random.default_rng(agent * 10 + missing)
    for _ in range(200):
        matrix, offset = random_affine(rng, f.d)
        z = f.nominal @ matrix.T + offset
        known = {j: z[j] for j in f.neighbours(agent) if j != missing}
        inferred = ral_infer(f, agent, missing, z[agent], known)
        assert not isinstance(inferred, RalRefusal)
        assert np.abs(inferred - z[missing]).max() < 1e-9


def test_ral_is_exact_in_three_dimensions() -> None:
    rng = np.random.default_rng(3)
    nominal = rng.uniform(-1.0, 1.0, size=(7, 3))
    lifted = np.hstack([nominal, np.ones((7, 1))])
    stress = np.eye(7) - lifted @ np.linalg.pinv(lifted)
    f = Formation("cube", 3, tuple(range(7)), (0, 1, 2, 3), nominal, nominal[:4], stress, 1.0)
    for _ in range(100):
        matrix, offset = random_affine(rng, 3)
        z = nominal @ matrix.T + offset
        known = {j: z[j] for j in f.neighbours(5) if j != 6}
        inferred = ral_infer(f, 5, 6, z[5], known)
        assert not isinstance(inferred, RalRefusal)
        assert np.abs(inferred - z[6]).max() < 1e-9


def test_ral_avoids_the_thesis_bugs() -> None:
    five = load_formation("five")
    z = five.targets()
    known = {j: z[j] for j in (0, 1, 2)}
    inferred = ral_infer(five, 4, 3, z[4], known)
    assert not isinstance(inferred, RalRefusal)
    np.testing.assert_allclose(inferred, [-1.01, 1.0], atol=1e-12)
    # Alg. 4 line 16 as printed (z_ij - z_i) would give (1.01, 3.0); the pre-0d121104 code (absolute
    # X, zero base) (0.11, -1.89): both far from the answer above (docs/afc_ral.md §6, §7 bugs 2 and 8).
    assert np.abs(inferred - [1.01, 3.0]).min() > 1.0
    assert np.linalg.norm(inferred - [0.11, -1.89]) > 1.0


def test_ral_refusals() -> None:
    seven = load_formation("seven")
    z = seven.targets()
    too_few = ral_infer(seven, 5, 3, z[5], {2: z[2]})
    assert too_few == RalRefusal("too_few_neighbours")
    collinear = ral_infer(seven, 3, 4, z[3], {1: z[1], 5: z[5]})  # (0,1) - (1,1) and (0,1) - (-1,1)
    assert collinear == RalRefusal("not_spanning")
    with pytest.raises(ValueError, match="missing"):
        ral_infer(seven, 5, 0, z[5], {})  # 0 is not a neighbour of 5
    with pytest.raises(ValueError, match="known"):
        ral_infer(seven, 5, 3, z[5], {3: z[3], 2: z[2], 6: z[6]})


def test_ill_conditioned_inference_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    five = load_formation("five")
    z = five.targets()
    known = {j: z[j] for j in (0, 1, 2)}
    assert not isinstance(ral_infer(five, 4, 3, z[4], known), RalRefusal)
    monkeypatch.setattr("emulator.formation.RAL_COND_MAX", 10.0)  # drone 5's cond(H^T H) is 11.4
    assert ral_infer(five, 4, 3, z[4], known) == RalRefusal("singular")


def test_square_follower_freezes_without_a_leader() -> None:
    square = load_formation("square4")
    rng = np.random.default_rng(11)
    for _ in range(50):
        z = rng.uniform(-2.0, 2.0, size=(4, 2))
        known = {1: z[1], 2: z[2]}
        inferred = ral_infer(square, 3, 0, z[3], known)
        assert not isinstance(inferred, RalRefusal)
        velocity = follower_velocity(square, 3, z[3], {**known, 0: inferred})
        assert np.linalg.norm(velocity) < 1e-12


def test_drone5_coefficients_and_loop_gain() -> None:
    five = load_formation("five")
    beta = ral_coefficients(five, 4, 3, [0, 1, 2])
    assert not isinstance(beta, RalRefusal)
    np.testing.assert_allclose(beta, [-0.222, 1.111, -0.778], atol=5e-4)
    assert five.weights[4, 4] == pytest.approx(0.367, abs=5e-4)
    assert ral_weights(five, 3)[4, 4] == pytest.approx(0.106, abs=5e-4)


def test_ral_weights_match_the_substituted_law() -> None:
    five = load_formation("five")
    rng = np.random.default_rng(5)
    effective = ral_weights(five, 3)
    for _ in range(20):
        z = rng.uniform(-2.0, 2.0, size=(5, 2))
        known = {j: z[j] for j in (0, 1, 2)}
        inferred = ral_infer(five, 4, 3, z[4], known)
        assert not isinstance(inferred, RalRefusal)
        law = follower_velocity(five, 4, z[4], {**known, 3: inferred})
        np.testing.assert_allclose(law, -(effective[4] @ z), atol=1e-12)
        assert effective[4, 3] == 0.0
