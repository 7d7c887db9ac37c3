# SPDX-License-Identifier: GPL-3.0-or-later
"""Scenario fixtures: every shipped scenario and variant loads; broken copies fail naming the field."""

import re
import tomllib
from pathlib import Path

import pytest

from emulator.errors import FixtureError
from emulator.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "fixtures" / "scenarios"
SHIPPED = sorted(p.stem for p in SCENARIOS.glob("*.toml"))


def test_the_four_scenarios_are_shipped() -> None:
    assert {"afc_converge", "ral_drift", "lps_static", "rates_p2p_vs_hybrid"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_scenario_and_variant_loads(name: str) -> None:
    base = load_scenario(name)
    assert base.name == name and base.variant is None
    for variant in base.variants:
        loaded = load_scenario(name, variant)
        assert loaded.variant == variant
        assert loaded.dut.index in loaded.present


def test_ral_drift_is_the_thesis_experiment() -> None:
    with_ral = load_scenario("ral_drift", "with_ral")
    without = load_scenario("ral_drift", "without_ral")
    assert with_ral.variants == ("with_ral", "without_ral", "hw_with_ral")
    hw = load_scenario("ral_drift", "hw_with_ral")  # a Crazyflie on the radio (firmware/LINK_FRAMES.md §7)
    assert hw.dut.ral and len(hw.anchors.anchors) == 4 and hw.p2p.rate_hz == 10.0
    assert with_ral.dut.index == 4 and with_ral.dut.name == "0x26"
    assert with_ral.dut.ral and not without.dut.ral
    assert with_ral.dut.missing_agent == 3 and with_ral.dut.missing_from_s == 37.0
    (drift,) = with_ral.events
    assert (drift.t_s, drift.agent, drift.kind, drift.velocity) == (37.0, 3, "drift", (0.1, 0.0, 0.0))
    assert with_ral.duration_s == 60.0 and with_ral.swarm.engage_s == 2.0
    targets = with_ral.formation.targets()
    for start, target in zip(with_ral.starts, targets, strict=True):
        assert abs(((start[0] - target[0]) ** 2 + (start[1] - target[1]) ** 2) ** 0.5 - 0.5) < 0.01


def test_size_variants_choose_the_dut_and_the_first_others() -> None:
    names = load_scenario("rates_p2p_vs_hybrid").variants
    sizes = {v: load_scenario("rates_p2p_vs_hybrid", v) for v in names}
    assert sizes["n1_p2p"].present == (3,) and sizes["n1_p2p"].emulated == ()
    assert sizes["n2_hybrid"].present == (0, 3) and sizes["n2_hybrid"].dut.mode == "hybrid"
    assert sizes["n4_p2p"].emulated == (0, 1, 2) and sizes["n4_p2p"].p2p.policy == "thesis"


def test_lps_static_moves_the_dut_over_four_positions() -> None:
    starts = {load_scenario("lps_static", f"p{k}").dut.start for k in range(1, 5)}
    assert len(starts) == 4


BASE = (SCENARIOS / "ral_drift.toml").read_text()

BROKEN = [
    ("seed = 20250537", "seed = -1", "seed"),
    ("duration_s = 60.0", 'duration_s = "long"', "duration_s"),
    ('anchors = "cage8"', 'anchors = "cage99"', "anchors"),
    ('formation = "five"', 'formation = "fivee"', "formation"),
    ('agent = "0x26"', 'agent = "0x99"', "dut.agent"),
    ('agent = "0x26"', "agent = 7", "dut.agent"),
    ('mode = "p2p"', 'mode = "tdma"', "dut.mode"),
    ("ral = false", 'ral = "no"', "dut.ral"),
    ('positioning = "uwb"', 'positioning = "gps"', "dut.positioning"),
    ("tau_s = 0.25", "tau_s = -0.25", "neighbours.tau_s"),
    ("dt_s = 0.005", "dt = 0.005", "neighbours.dt"),
    ('policy = "rate"', 'policy = "random"', "p2p.policy"),
    ("jitter_s = 0.002", "jitter_s = 0.02", "p2p.jitter_s"),
    ("max_drift_ppm = 10.0", "max_drift_ppm = -1.0", "clocks.max_drift_ppm"),
    ("[clocks]", "[clocks]\nbogus = 1", "clocks.bogus"),
    ("t_s = 37.0", "t_s = 61.0", "event[0].t_s"),
    ("agent = 3\n", "agent = 9\n", "event[0].agent"),
    ("agent = 3\n", "agent = 4\n", "event[0].agent"),
    ('kind = "drift"', 'kind = "explode"', "event[0].kind"),
    ("velocity = [0.1, 0.0, 0.0]", "velocity = [0.1, 0.0]", "event[0].velocity"),
    ("[p2p]", "[channel]\nloss_probability = 2.0\n\n[p2p]", "channel.loss_probability"),
    ("[p2p]", "[channel]\nrx_noise = 2.0\n\n[p2p]", "channel.rx_noise"),
    ("dut = { ral = false }", 'dut = { ral = false, mode = "fast" }', "variant.without_ral.dut.mode"),
    ("dut = { ral = false }", "dut = { ral = false, bogus = 1 }", "variant.without_ral.dut.bogus"),
    ("missing_from_s = 37.0", "missing_from_s = 99.0", "variant.with_ral.dut.missing_from_s"),
    ("[variant.without_ral]", "[variant.without_ral]\nseed = 3", "variant.without_ral.seed"),
    ('name = "ral_drift"', 'name = "ral_drift"\ncolour = "red"', "colour"),
    ("starts = [\n    [1.5, 0.0, 0.0],\n", "starts = [\n", "starts"),
    ("[1.5, 0.0, 0.0]", "[1.5, 0.0]", "starts[0]"),
]


@pytest.mark.parametrize(("old", "new", "field"), BROKEN, ids=[b[2] for b in BROKEN])
def test_broken_copies_fail_naming_the_field(tmp_path: Path, old: str, new: str, field: str) -> None:
    assert old in BASE
    broken = tmp_path / "broken.toml"
    broken.write_text(BASE.replace(old, new, 1))
    tomllib.loads(broken.read_text())  # still valid TOML: the schema must catch it
    with pytest.raises(FixtureError) as caught:
        load_scenario(broken)
    assert caught.value.field == field
    assert str(caught.value).startswith(f"{broken}: {field}:")


def test_unknown_variant_and_missing_file() -> None:
    with pytest.raises(FixtureError, match=re.escape("variant: no variant 'fast'")):
        load_scenario("ral_drift", "fast")
    with pytest.raises(FixtureError, match="no such scenarios fixture"):
        load_scenario("does_not_exist")
