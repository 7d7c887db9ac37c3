# SPDX-License-Identifier: GPL-3.0-or-later
"""`hil profile` (make profile) on two cells of the sweep, 2 drones in p2p and hybrid mode with 8
anchors and the thesis's P2P policy, 2 s measured after the warm-up, on 2 worker processes: the
outputs exist and the rate invariants of thesis §3.6.2 hold on the counters."""

from __future__ import annotations

import csv
import shlex
from pathlib import Path

import pytest

from hil.dut.sitl import build_id, build_sitl
from hil.profile import COLUMNS, ProfileOptions, ProfileResult, run_profile
from hil.recording import Recording

pytestmark = pytest.mark.sitl

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
UNITS = ("_hz", "_us", "_s")
LABELS = {"variant", "drones", "mode", "anchors", "p2p_policy", "link_problems"}
"""Columns without a physical unit: labels and counts."""


@pytest.fixture(scope="module")
def profile(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ProfileResult]:
    """Two cells, profiled on a user's cf-sitl (``--sitl-binary``): a wrapper that leaves a marker and
    runs the bench's build."""
    out = tmp_path_factory.mktemp("profile")
    mine = out / "my-cf-sitl"
    mine.write_text(f"#!/bin/sh\ntouch {shlex.quote(str(out / 'started'))}\n"
                    f"exec {shlex.quote(str(build_sitl()))} \"$@\"\n", encoding="utf-8")
    mine.chmod(0o755)
    options = ProfileOptions(out=out, duration_s=2.0, jobs=2, drones=[2], anchors=[8], policies=["thesis"],
                             sitl_binary=mine)
    return out, run_profile(options, None)


def rows_by_mode(out: Path) -> tuple[list[str], dict[str, dict[str, str]]]:
    with (out / "rates.csv").open(encoding="utf-8", newline="") as file:
        reader = csv.DictReader(file)
        rows = {row["mode"]: row for row in reader}
        return list(reader.fieldnames or []), rows


def test_the_cells_ran_on_the_users_cf_sitl(profile: tuple[Path, ProfileResult]) -> None:
    out, _ = profile
    assert (out / "started").exists()
    recordings = sorted((out / "recordings").glob("*.mcap"))
    assert len(recordings) == 2
    assert {Recording.open(p).provenance["firmware"] for p in recordings} == {build_id(out / "my-cf-sitl")}


def test_two_cells_ran(profile: tuple[Path, ProfileResult]) -> None:
    out, result = profile
    assert not result.failures
    assert sorted(r.variant for r in result.rows) == ["n2_hybrid_a8_thesis", "n2_p2p_a8_thesis"]
    assert all(r.link_problems == 0 and r.measured_s > 1.5 for r in result.rows)
    assert len(list((out / "recordings").glob("profile_n2_*_a8_thesis.mcap"))) == 2
    assert not list((out / "recordings").glob("*.png"))


def test_csv_header_names_units_and_has_a_row_per_cell(profile: tuple[Path, ProfileResult]) -> None:
    header, rows = rows_by_mode(profile[0])
    assert header == list(COLUMNS)
    assert {"control_rate_hz", "tdoa_rx_hz", "p2p_rx_hz", "p2p_norm_hz", "uwb_event_hz", "air_collision_hz",
            "lat_p99_us", "afc_mean_us"} <= set(header)
    assert all(name in LABELS or name.endswith(UNITS) for name in header)
    assert sorted(rows) == ["hybrid", "p2p"]


def test_p2p_mode_runs_the_law_once_per_p2p_frame(profile: tuple[Path, ProfileResult]) -> None:
    p2p = rows_by_mode(profile[0])[1]["p2p"]
    control, received = float(p2p["control_rate_hz"]), float(p2p["p2p_rx_hz"])
    assert received > 0.0
    assert control == pytest.approx(received, rel=0.02)
    assert float(p2p["p2p_norm_hz"]) == pytest.approx(received / 2)


def test_hybrid_mode_runs_the_law_more_often_than_p2p_frames(profile: tuple[Path, ProfileResult]) -> None:
    hybrid = rows_by_mode(profile[0])[1]["hybrid"]
    assert float(hybrid["control_rate_hz"]) > float(hybrid["p2p_rx_hz"]) > 0.0


def test_cpu_load_table_has_a_row_per_mode(profile: tuple[Path, ProfileResult]) -> None:
    text = (profile[0] / "cpu_load.md").read_text(encoding="utf-8")
    assert "168" in text and "one instruction per cycle" in text
    for mode in ("hybrid", "p2p"):
        (row,) = [line for line in text.splitlines() if line.startswith(f"| {mode} |")]
        assert row.rstrip(" |").endswith("%")


def test_figure_is_a_png(profile: tuple[Path, ProfileResult]) -> None:
    png = profile[0] / "fig_3_10.png"
    data = png.read_bytes()
    assert len(data) > len(PNG_SIGNATURE) and data.startswith(PNG_SIGNATURE)
