# SPDX-License-Identifier: GPL-3.0-or-later
"""Anchor layouts: where the Loco Positioning anchors are.

Only the geometry lives here: an anchor's radio behaviour (scheduling, ranging, packets) is the
world's. ``load_anchor_layout("cage8")`` reads ``fixtures/anchors/cage8.toml``; a path reads that file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from emulator.device import MAX_RADIO_ID
from emulator.errors import FixtureError
from emulator.fixture import check_keys, integer, read_fixture, text, vector
from emulator.types import Vec3


@dataclass(frozen=True)
class AnchorSpec:
    """One anchor: its id (0-255, as in its TDoA3 packets) and its position in metres (world frame)."""

    id: int
    position: Vec3


@dataclass(frozen=True)
class AnchorLayout:
    """A named set of anchors with unique ids and distinct positions."""

    name: str
    anchors: tuple[AnchorSpec, ...]

    def by_id(self, anchor_id: int) -> AnchorSpec:
        """The anchor with this id; ValueError naming the id if there is none."""
        for anchor in self.anchors:
            if anchor.id == anchor_id:
                return anchor
        raise ValueError(f"anchor id {anchor_id} is not in layout {self.name!r}")


def load_anchor_layout(name_or_path: str | Path) -> AnchorLayout:
    """Load ``fixtures/anchors/<name>.toml`` (or a path): FixtureError naming file and field on any fault."""
    path, data = read_fixture("anchors", name_or_path)
    check_keys(data, path, "", required=("name", "anchors"), optional=("source",))
    name = text(data["name"], path, "name")
    if "source" in data:
        text(data["source"], path, "source")
    items = data["anchors"]
    if not isinstance(items, list) or not items:
        raise FixtureError(path, "anchors", "must be a non-empty array of [[anchors]] tables")
    anchors: list[AnchorSpec] = []
    for k, item in enumerate(items):
        where = f"anchors[{k}]"
        if not isinstance(item, dict):
            raise FixtureError(path, where, "must be a table with id and position")
        check_keys(item, path, where, required=("id", "position"))
        anchor_id = integer(item["id"], path, f"{where}.id", 0, MAX_RADIO_ID)
        x, y, z = vector(item["position"], path, f"{where}.position", 3)
        for other in anchors:
            if other.id == anchor_id:
                raise FixtureError(path, f"{where}.id", f"duplicate anchor id {anchor_id}")
            if math.dist(other.position, (x, y, z)) < 1e-3:
                raise FixtureError(path, f"{where}.position", f"within 1 mm of anchor {other.id}")
        anchors.append(AnchorSpec(anchor_id, (x, y, z)))
    return AnchorLayout(name, tuple(anchors))


__all__ = ["AnchorLayout", "AnchorSpec", "load_anchor_layout"]
