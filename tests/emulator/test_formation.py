# SPDX-License-Identifier: GPL-3.0-or-later
"""Formation fixtures, the loader's errors and every condition of the stress checker.

Reference numbers are those of docs/afc_ral.md, computed there independently of this code.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from emulator import afc
from emulator.errors import FixtureError
from emulator.fixture import FIXTURES
from emulator.formation import Formation, RalRefusal, check_formation, load_formation, ral_cases

VALID = ("five", "seven", "square4")

# fc.c at 0d121104, the commented 7-drone block: the stress rounded to 4 decimals.
SEVEN_FIRMWARE = np.array([
    [0.2741, -0.2741, -0.2741, 0.1370, 0.1370, 0, 0],
    [-0.2741, 0.6852, 0, -0.5482, 0, 0, 0.1370],
    [-0.2741, 0, 0.6852, 0, -0.5482, 0.1370, 0],
    [0.1370, -0.5482, 0, 0.7537, -0.0685, -0.2741, 0],
    [0.1370, 0, -0.5482, -0.0685, 0.7537, 0, -0.2741],
    [0, 0, 0.1370, -0.2741, 0, 0.2741, -0.1370],
    [0, 0.1370, 0, 0, -0.2741, -0.1370, 0.2741],
])


def conditions(f: Formation) -> set[str]:
    return {failure.condition for failure in check_formation(f)}


def projector_formation(nominal: list[tuple[float, float]]) -> Formation:
    """Complete graph with the stress I - P (P+ of [p 1]): PSD, rank N - 3, independent of any basis."""
    p = np.array(nominal)
    lifted = np.hstack([p, np.ones((len(p), 1))])
    stress = np.eye(len(p)) - lifted @ np.linalg.pinv(lifted)
    return Formation("projector", 2, tuple(range(len(p))), (0, 1, 2), p, p[:3], stress, 1.5)


@pytest.mark.parametrize("name", VALID)
def test_shipped_formations_pass_the_checker(name: str) -> None:
    formation = load_formation(name)
    assert formation.name == name
    assert check_formation(formation) == []
    assert formation.source


def test_every_shipped_file_is_known() -> None:
    shipped = {file.stem for file in (FIXTURES / "formations").glob("*.toml")}
    assert shipped == {*VALID, "square4_d1"}


def test_d1_listing_is_rejected_with_its_reasons() -> None:
    with pytest.raises(FixtureError) as error:
        load_formation("square4_d1")
    assert error.value.path == "fixtures/formations/square4_d1.toml"
    assert error.value.field == "leaders_span,omega_ff_pd"
    assert "2 leaders < d + 1 = 3" in error.value.reason
    assert "eigenvalues {0, 2}" in error.value.reason
    assert "singular" in error.value.reason
    d1 = load_formation("square4_d1", validate=False)
    assert conditions(d1) == {"leaders_span", "omega_ff_pd"}
    with pytest.raises(ValueError, match="omega_ff"):
        d1.targets()
    with pytest.raises(ValueError, match="leaders"):
        d1.affine_map()


def test_five_targets_are_the_affine_image() -> None:
    five = load_formation("five")
    assert five.ids == (0x17, 0x18, 0x19, 0x20, 0x26)
    assert five.followers == (3, 4)
    matrix, offset = five.affine_map()
    np.testing.assert_allclose(matrix, np.diag([0.67, 1.0]), atol=1e-12)
    np.testing.assert_allclose(offset, [-0.34, 0.0], atol=1e-12)
    targets = five.targets()
    np.testing.assert_allclose(targets[3:], [[-1.01, 1.0], [-1.01, -1.0]], atol=1e-12)
    np.testing.assert_allclose(targets, five.nominal @ matrix.T + offset, atol=1e-12)
    assert not np.allclose(targets, five.nominal)  # the RSE reference is A p + b, not p (bug 14)
    eigenvalues = np.linalg.eigvalsh(five.weights)
    np.testing.assert_allclose(eigenvalues, [0, 0, 0, 1.3181, 1.3214], atol=1e-4)


def test_square_follower_target() -> None:
    square = load_formation("square4")
    assert square.ids == (0x26, 0x27, 0x28, 0x33)
    np.testing.assert_allclose(square.targets()[3], [-0.75, 0.75], atol=1e-15)
    np.testing.assert_allclose(np.linalg.eigvalsh(square.weights), [0, 0, 0, 4], atol=1e-12)


def seven_edges(weights: np.ndarray) -> list[tuple[int, int]]:
    n = len(weights)
    return [(i, j) for i in range(n) for j in range(i + 1, n) if weights[i, j] != 0.0]


def test_seven_is_the_exact_one_dimensional_stress() -> None:
    seven = load_formation("seven")
    edges = seven_edges(seven.weights)
    assert len(edges) == 12
    assert edges == seven_edges(SEVEN_FIRMWARE)
    # Equilibrium sum_j w_ij (p_j - p_i) = 0 as a 14 x 12 linear system in the edge weights.
    p = seven.nominal
    system = np.zeros((2 * len(p), len(edges)))
    for k, (i, j) in enumerate(edges):
        system[2 * i: 2 * i + 2, k] = p[j] - p[i]
        system[2 * j: 2 * j + 2, k] = p[i] - p[j]
    singular_values = np.linalg.svd(system, compute_uv=False)
    assert singular_values[-1] < 1e-12 < singular_values[-2]  # a 1-D solution space
    weights = np.linalg.svd(system)[2][-1]
    stress = np.zeros((len(p), len(p)))
    for k, (i, j) in enumerate(edges):
        stress[i, j] = stress[j, i] = -weights[k]
    stress -= np.diag(stress.sum(axis=1))
    stress *= np.sign(np.trace(stress))
    np.testing.assert_allclose(seven.weights, stress, atol=1e-14)  # unit-norm edge weights
    assert np.abs(seven.weights - SEVEN_FIRMWARE).max() < 7.5e-5
    np.testing.assert_allclose(np.linalg.eigvalsh(seven.weights)[3:], [0.338, 0.597, 1.322, 1.443], atol=1e-3)


def test_seven_firmware_rounding_is_rejected_and_biases_by_5_mm() -> None:
    seven = load_formation("seven")
    rounded = dataclasses.replace(seven, weights=SEVEN_FIRMWARE)
    found = check_formation(rounded)
    assert "equilibrium" in {failure.condition for failure in found}
    message = next(failure.message for failure in found if failure.condition == "equilibrium")
    assert "5.10 mm" in message  # docs/afc_ral.md §3: the rounding biases the followers by 5.1 mm
    matrix, offset = seven.affine_map()
    image = seven.nominal @ matrix.T + offset
    assert np.abs(rounded.targets() - image).max() > 1e-3  # at the cage set-points still ~3 mm
    assert np.abs(seven.targets() - image).max() < 1e-13


def test_each_condition_is_reported_by_name() -> None:
    square = load_formation("square4")
    asymmetric = square.weights.copy()
    asymmetric[0, 1] += 1e-3
    assert "symmetry" in conditions(dataclasses.replace(square, weights=asymmetric))
    moved = square.nominal.copy()
    moved[3] = [-1.0, 1.2]
    assert conditions(dataclasses.replace(square, nominal=moved)) == {"equilibrium"}
    assert "rank" in conditions(dataclasses.replace(square, weights=np.zeros((4, 4))))
    assert conditions(dataclasses.replace(square, weights=-square.weights)) == {"psd", "omega_ff_pd"}
    seven = load_formation("seven")
    collinear = dataclasses.replace(seven, leaders=(1, 3, 5), leader_targets=seven.nominal[[1, 3, 5]])
    found = check_formation(collinear)
    assert "leaders_span" in {failure.condition for failure in found}
    assert any("affinely dependent" in failure.message for failure in found)


def test_tolerance_accepts_float32_storage() -> None:
    for name in VALID:
        formation = load_formation(name)
        stored = formation.weights.astype(np.float32).astype(np.float64)
        assert check_formation(dataclasses.replace(formation, weights=stored)) == []


def test_ral_cases_of_the_shipped_formations() -> None:
    five = {(c.agent, c.missing): c for c in ral_cases(load_formation("five"))}
    assert five[(4, 3)].status == "ok" and five[(3, 4)].status == "ok"
    assert "-0.1059" in five[(4, 3)].message  # drone 5's loop gain 0.367 -> 0.106 (docs/afc_ral.md §6)
    leaders = [case for case in five.values() if case.missing in (0, 1, 2)]
    assert len(leaders) == 6 and all(case.status == "leader_unsupported" for case in leaders)
    assert "zero eigenvalue" in five[(3, 0)].message and "-0.6363" in five[(3, 0)].message
    seven = ral_cases(load_formation("seven"))
    freezes = {(c.agent, c.missing) for c in seven if c.status == "freezes"}
    assert freezes == {(5, 3), (5, 6), (6, 4), (6, 5)}  # agents with 3 neighbours (docs/afc_ral.md §6)
    square = ral_cases(load_formation("square4"))
    assert {c.status for c in square} == {"leader_unsupported"}


def test_ill_conditioned_ral_is_infeasible(monkeypatch: pytest.MonkeyPatch) -> None:
    five = load_formation("five")
    offsets = five.nominal[4] - five.nominal[[0, 1, 2]]
    assert np.linalg.cond(offsets.T @ offsets) == pytest.approx(11.4, abs=0.05)  # docs/afc_ral.md §6
    monkeypatch.setattr("emulator.formation.RAL_COND_MAX", 10.0)
    found = check_formation(five)
    assert {failure.condition for failure in found} == {"ral_feasible"}
    assert any("agent 4 (0x26)" in failure.message and "singular" in failure.message for failure in found)


def test_ral_can_destabilise_and_the_checker_says_so() -> None:
    # A complete graph on six points where losing follower 4 and letting 3 and 5 run RAL for it leaves
    # the followers' closed loop with one eigenvalue of real part +0.0045/s.
    nominal = [(-0.5, 1.5), (0.5, 1.0), (-1.5, 1.0), (1.0, -0.5), (0.0, -1.5), (1.5, 0.0)]
    formation = projector_formation(nominal)
    found = check_formation(formation)
    assert [failure.condition for failure in found] == ["ral_feasible"]
    assert "agent 4 (0x04) missing" in found[0].message and "unstable" in found[0].message
    # Independently: run the law on RAL inferences of agent 4 and watch a small offset grow.
    targets = formation.targets()
    z = targets.copy()
    z[[3, 5]] += [[0.01, 0.0], [0.0, 0.01]]
    for _ in range(5000):
        velocities = {}
        for i in (3, 5):
            known = {j: z[j] for j in formation.neighbours(i) if j != 4}
            inferred = afc.ral_infer(formation, i, 4, z[i], known)
            assert not isinstance(inferred, RalRefusal)
            velocities[i] = afc.follower_velocity(formation, i, z[i], {**known, 4: inferred})
        for i, velocity in velocities.items():
            z[i] = z[i] + 0.2 * velocity
    assert np.abs(z[[3, 5]] - targets[[3, 5]]).max() > 0.1  # 1000 s at +0.0045/s: about 85 x


def test_formation_methods() -> None:
    seven = load_formation("seven")
    assert seven.index_of(0x26) == 4
    with pytest.raises(ValueError, match="0x99"):
        seven.index_of(0x99)
    assert seven.neighbours(3) == (0, 1, 4, 5)
    with pytest.raises(ValueError, match="not an agent index"):
        seven.neighbours(7)
    with pytest.raises(ValueError, match="read-only"):
        seven.weights[0, 0] = 1.0
    assert seven.label(4) == "agent 4 (0x26)"


FIVE_TEXT = (FIXTURES / "formations" / "five.toml").read_text()


@pytest.mark.parametrize(("old", "new", "field"), [
    ("d = 2", "d = 4", "d"),
    ("d = 2", "d = true", "d"),
    ("0x18, 0x19", "0x18, 0x18", "ids[2]"),
    ("[0x17,", "[0x117,", "ids[0]"),
    ("leaders = [0, 1, 2]", "leaders = [0, 1, 9]", "leaders[2]"),
    ("leaders = [0, 1, 2]", "leaders = [0, 1, 1]", "leaders[2]"),
    ("[2.0, 0.0], [1.0, 1.0],", "[1.0, 1.0],", "nominal"),
    ("[2.0, 0.0], [1.0, 1.0],", "[2.0, 0.0, 0.0], [1.0, 1.0],", "nominal[0]"),
    ("[[1.0, 0.0], [0.33, 1.0], [0.33, -1.0]]", "[[1.0, 0.0], [0.33, 1.0]]", "leader_targets"),
    ("-0.000826728085900423, -0.440179596624837", '"x", -0.440179596624837', "weights[1][2]"),
    ("[0.585805498607917,", "[nan,", "weights[0][0]"),
    ("altitude = 1.5", "altitude = -1.5", "altitude"),
    ("gain = 1.0", "gain = 0.0", "gain"),
    ("gain = 1.0", "gain = 1.0\nspeed_limit = -0.3", "speed_limit"),
    ("gain = 1.0", "gain = 1.0\nweigths = 1", "weigths"),
    ('name = "five"', 'name = ""', "name"),
    ("d = 2\n", "", "d"),
    ("source = ", "# source = ", "source"),
    ("altitude = 1.5", "altitude = [1.5]", "altitude"),
    ("ids = [", "ids = 5 #", "ids"),
])
def test_broken_formation_names_the_field(tmp_path: Path, old: str, new: str, field: str) -> None:
    assert old in FIVE_TEXT
    file = tmp_path / "broken.toml"
    file.write_text(FIVE_TEXT.replace(old, new, 1))
    with pytest.raises(FixtureError) as error:
        load_formation(file)
    assert error.value.field == field
    assert error.value.path == str(file)


def test_unknown_formation_name() -> None:
    with pytest.raises(FixtureError) as error:
        load_formation("hexagon")
    assert error.value.field == "file"
    assert "five" in error.value.reason
