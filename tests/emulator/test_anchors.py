# SPDX-License-Identifier: GPL-3.0-or-later
"""Anchor layouts: the shipped cage layouts and a clear error for every kind of broken file."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from emulator.anchors import load_anchor_layout
from emulator.errors import FixtureError
from emulator.fixture import FIXTURES

GOOD = """\
name = "two"
[[anchors]]
id = 0
position = [0.0, 0.0, 0.25]
[[anchors]]
id = 1
position = [1.0, 0.0, 2.0]
"""


def test_cage8_is_the_thesis_cage() -> None:
    layout = load_anchor_layout("cage8")
    assert layout.name == "cage8"
    assert [a.id for a in layout.anchors] == list(range(8))
    positions = np.array([a.position for a in layout.anchors])
    # Corner poles of the 4 x 3.5 m cage, one anchor at 0.25 m and one at 2.0 m on each (thesis §3.5).
    poles = {(x, y) for x, y in positions[:, :2].tolist()}
    assert poles == {(-2.0, -1.75), (2.0, -1.75), (2.0, 1.75), (-2.0, 1.75)}
    for pole in poles:
        heights = sorted(z for x, y, z in positions.tolist() if (x, y) == pole)
        assert heights == [0.25, 2.0]
    # Anchor k + 4 sits above anchor k.
    for k in range(4):
        assert layout.by_id(k + 4).position[:2] == layout.by_id(k).position[:2]


def test_cage4_is_not_coplanar() -> None:
    layout = load_anchor_layout("cage4")
    positions = np.array([a.position for a in layout.anchors])
    assert len(positions) == 4
    volume = abs(np.linalg.det(positions[1:] - positions[0])) / 6.0
    assert volume > 1.0  # m^3: a real tetrahedron around the flight volume, not a flat set
    cage8 = {a.id: a.position for a in load_anchor_layout("cage8").anchors}
    assert all(cage8[a.id] == a.position for a in layout.anchors)


def test_every_shipped_layout_loads() -> None:
    files = sorted((FIXTURES / "anchors").glob("*.toml"))
    assert files
    for file in files:
        layout = load_anchor_layout(file.stem)
        pairs = itertools.combinations(layout.anchors, 2)
        assert all(a.id != b.id and a.position != b.position for a, b in pairs)


def test_by_id_names_the_missing_id() -> None:
    with pytest.raises(ValueError, match="anchor id 9"):
        load_anchor_layout("cage8").by_id(9)


def test_load_by_path(tmp_path: Path) -> None:
    file = tmp_path / "two.toml"
    file.write_text(GOOD)
    layout = load_anchor_layout(file)
    assert [a.position for a in layout.anchors] == [(0.0, 0.0, 0.25), (1.0, 0.0, 2.0)]


def test_unknown_name() -> None:
    with pytest.raises(FixtureError) as error:
        load_anchor_layout("nowhere")
    assert error.value.path == "fixtures/anchors/nowhere.toml"
    assert error.value.field == "file"
    assert "cage8" in error.value.reason


@pytest.mark.parametrize(("old", "new", "field"), [
    ("id = 1", "id = 0", "anchors[1].id"),
    ("id = 1", "id = 256", "anchors[1].id"),
    ("id = 1", "id = -1", "anchors[1].id"),
    ("id = 1", "id = true", "anchors[1].id"),
    ("id = 1", "id = 1.0", "anchors[1].id"),
    ("[1.0, 0.0, 2.0]", "[1.0, 0.0]", "anchors[1].position"),
    ("[1.0, 0.0, 2.0]", "[1.0, 0.0, 2.0, 3.0]", "anchors[1].position"),
    ("[1.0, 0.0, 2.0]", "[1.0, nan, 2.0]", "anchors[1].position[1]"),
    ("[1.0, 0.0, 2.0]", "[1.0, 0.0, inf]", "anchors[1].position[2]"),
    ("[1.0, 0.0, 2.0]", '[1.0, "0", 2.0]', "anchors[1].position[1]"),
    ("[1.0, 0.0, 2.0]", "[0.0, 0.0, 0.2501]", "anchors[1].position"),
    ("id = 1", "id = 1\nheight = 2.0", "anchors[1].height"),
    ('name = "two"', 'name = ""', "name"),
    ('name = "two"', 'name = "two"\nowner = "me"', "owner"),
    ('name = "two"\n', "", "name"),
    ("id = 1\n", "", "anchors[1].id"),
    ("position = [1.0, 0.0, 2.0]", "position = [1.0, 0.0, 2.0", "file"),
])
def test_broken_layout_names_the_field(tmp_path: Path, old: str, new: str, field: str) -> None:
    assert old in GOOD
    file = tmp_path / "broken.toml"
    file.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(FixtureError) as error:
        load_anchor_layout(file)
    assert error.value.field == field
    assert error.value.path == str(file)


def test_layout_without_anchors(tmp_path: Path) -> None:
    file = tmp_path / "empty.toml"
    file.write_text('name = "empty"\nanchors = []\n')
    with pytest.raises(FixtureError) as error:
        load_anchor_layout(file)
    assert error.value.field == "anchors"
