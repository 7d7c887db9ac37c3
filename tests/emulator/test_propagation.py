# SPDX-License-Identifier: GPL-3.0-or-later
"""The calibrated channel's effects, one by one: antenna patterns (seeded, smooth, sized, turned by
the attitude), distance-dependent and correlated noise, obstacles, capture, the receiver's
turnaround, the anchors' survey error, and the validation of their parameters."""

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from emulator.channel import NOISE_FREE, AirFrame, AirSpace, Channel, ChannelParams
from emulator.codecs import decode_frame
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.constants import METERS_PER_TICK
from emulator.errors import FixtureError
from emulator.propagation import MATERIALS, Obstacle, body_direction, crosses, detour_m
from emulator.scenario import load_scenario
from emulator.world import World

DEFAULT = ChannelParams()
REPO = Path(__file__).resolve().parents[2]
SHELF = Obstacle("shelf", (1.0, -1.0, 0.0), (1.2, 1.0, 2.0), "metal")


def _sphere(n: int = 2000) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(0)
    v = rng.standard_normal((n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return [(float(x), float(y), float(z)) for x, y, z in v]


def test_antenna_patterns_are_seeded_per_device_smooth_and_sized() -> None:
    pattern = Channel(DEFAULT, 1).device("0x26").pattern
    values = [pattern.bias_m(*u) for u in _sphere()]
    assert np.std(values) == pytest.approx(DEFAULT.pattern_bias_m, rel=0.1)
    assert abs(np.mean(values)) < 0.2 * DEFAULT.pattern_bias_m  # the constant part is the antenna delay's
    assert values == [Channel(DEFAULT, 1).device("0x26").pattern.bias_m(*u) for u in _sphere()]
    assert values != [Channel(DEFAULT, 2).device("0x26").pattern.bias_m(*u) for u in _sphere()]
    assert values != [Channel(DEFAULT, 1).device("A3").pattern.bias_m(*u) for u in _sphere()]
    # smooth: one degree of azimuth moves the bias by well under a millimetre per 0.035 m of spread
    step = math.radians(1.0)
    diffs = [abs(pattern.bias_m(math.cos(a + step), math.sin(a + step), 0.0)
                 - pattern.bias_m(math.cos(a), math.sin(a), 0.0)) for a in np.linspace(0, 6.2, 100)]
    assert max(diffs) < 0.003


def test_attitude_turns_the_link_into_the_body_frame() -> None:
    yaw90 = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))  # body x points to world y
    assert body_direction(yaw90, 0.0, 2.0, 0.0) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    assert body_direction(yaw90, 1.0, 0.0, 0.0) == pytest.approx((0.0, -1.0, 0.0), abs=1e-12)
    assert body_direction(None, 0.0, 0.0, -3.0) == (0.0, 0.0, -1.0)


def test_white_noise_grows_with_distance_and_the_correlated_error_is_ar1() -> None:
    channel = Channel(dataclasses.replace(DEFAULT, pattern_bias_m=0.0, antenna_delay_error_m=0.0), 3)
    tx, rx = channel.device("A0"), channel.device("0x26")
    _, near = channel.geometry.terms(tx, rx, ("0x26", "A0"), (0.0, 0.0, 0.0), (3.0, 0.0, 0.0), None, None)
    _, far = channel.geometry.terms(tx, rx, ("0x26", "A0"), (0.0, 0.0, 0.0), (6.0, 0.0, 0.0), None, None)
    assert near == pytest.approx(DEFAULT.rx_noise_ticks)
    assert far == pytest.approx(DEFAULT.rx_noise_ticks * math.sqrt(2.0))
    params = dataclasses.replace(NOISE_FREE, correlated_noise_ticks=4.0, correlation=0.9)
    link = Channel(params, 5).link("A1", "0x26")
    errors = np.array([link.error_ticks(0.0) for _ in range(20000)])
    assert np.std(errors) == pytest.approx(4.0, rel=0.15)
    assert np.corrcoef(errors[:-1], errors[1:])[0, 1] == pytest.approx(0.9, abs=0.02)


def test_a_link_crossing_an_obstacle_gets_its_materials_bias_and_noise() -> None:
    assert crosses(SHELF, (0.0, 0.0, 1.0), (2.0, 0.0, 1.0))
    assert not crosses(SHELF, (0.0, 0.0, 1.0), (2.0, 0.0, 4.0))  # over the top
    assert not crosses(SHELF, (0.0, 0.0, 1.0), (0.9, 0.5, 1.0))  # stops short
    params = dataclasses.replace(NOISE_FREE, rx_noise_ticks=5.0)
    channel = Channel(params, 7, (SHELF,))
    channel.link("A0", "A1")
    tx, rx = channel.device("A0"), channel.device("A1")
    start, over, through = (0.0, 0.0, 1.0), (2.0, 0.0, 4.0), (2.0, 0.0, 1.0)
    clear, clear_sigma = channel.geometry.terms(tx, rx, ("A0", "A1"), start, over, None, None)
    bias, sigma = channel.geometry.terms(tx, rx, ("A0", "A1"), start, through, None, None)
    metal = MATERIALS["metal"]
    assert clear == 0.0
    assert metal.bias_min_m <= bias * METERS_PER_TICK <= metal.bias_max_m
    expected = math.hypot(clear_sigma * METERS_PER_TICK, metal.sigma_m)
    assert sigma * METERS_PER_TICK == pytest.approx(expected, rel=0.05)
    # the same pair of devices gets the same draw both ways; another seed another one
    assert channel.geometry.terms(rx, tx, ("A0", "A1"), through, start, None, None)[0] == bias
    other = Channel(params, 8, (SHELF,))
    other.link("A0", "A1")
    assert other.geometry.terms(tx, rx, ("A0", "A1"), (0.0, 0.0, 1.0), (2.0, 0.0, 1.0), None, None)[0] != bias


def test_a_blocking_plate_leaves_the_reflected_path_metres_longer() -> None:
    plate = dataclasses.replace(SHELF, blocking=True, lo=(1.0, -1.5, 0.0), hi=(1.05, 1.5, 3.0))
    channel = Channel(NOISE_FREE, 1, (plate,))
    channel.link("A0", "0x26")
    tx, rx = channel.device("A0"), channel.device("0x26")
    bias, _ = channel.geometry.terms(tx, rx, ("0x26", "A0"), (0.0, 0.0, 1.5), (2.0, 0.0, 1.5), None, None)
    assert bias * METERS_PER_TICK == pytest.approx(detour_m(plate, (0.0, 0.0, 1.5), (2.0, 0.0, 1.5)))
    assert bias * METERS_PER_TICK > 1.0


def _frame(sender: str, start: float) -> AirFrame:
    return AirFrame(sender, start - 400e-6, start, start + 140e-6, start + 200e-6)


def test_capture_keeps_the_stronger_frame_only_where_it_is_much_stronger() -> None:
    where = {"A0": (0.0, 0.0, 0.0), "A1": (4.0, 0.0, 0.0), "near_a0": (0.5, 0.0, 0.0),
             "middle": (2.0, 0.0, 0.0)}

    def power(tx: str, rx: str) -> float:
        return -20.0 * math.log10(math.dist(where[tx], where[rx]))

    space = AirSpace(max_prop_s=1e-7, enabled=True, capture_db=6.0)
    a, b = _frame("A0", 0.0), _frame("A1", 100e-6)
    receivers = ("near_a0", "middle")
    space.add(a, receivers, lambda _tx, _rx: 0.0, power)
    space.add(b, receivers, lambda _tx, _rx: 0.0, power)
    assert "near_a0" not in a.lost and b.lost["near_a0"] == "collision"  # 17 dB stronger: captured
    assert a.lost["middle"] == b.lost["middle"] == "collision"  # equal power: both lost


def test_the_frame_a_receiver_locked_on_first_survives_a_later_one_that_is_not_stronger() -> None:
    where = {"A0": (0.0, 0.0, 0.0), "A1": (4.0, 0.0, 0.0), "near_a0": (0.5, 0.0, 0.0),
             "middle": (2.0, 0.0, 0.0), "near_a1": (3.5, 0.0, 0.0)}

    def power(tx: str, rx: str) -> float:
        return -20.0 * math.log10(math.dist(where[tx], where[rx]))

    space = AirSpace(max_prop_s=1e-7, enabled=True, capture_db=6.0, locked_db=0.0)
    a, b = _frame("A0", 0.0), _frame("A1", 100e-6)  # a's preamble first everywhere
    receivers = ("near_a0", "middle", "near_a1")
    space.add(a, receivers, lambda _tx, _rx: 0.0, power)
    space.add(b, receivers, lambda _tx, _rx: 0.0, power)
    assert "near_a0" not in a.lost and "middle" not in a.lost  # locked first, not weaker: kept
    assert b.lost["near_a0"] == b.lost["middle"] == "collision"  # the later frame is lost there
    assert "near_a1" not in b.lost and a.lost["near_a1"] == "collision"  # 17 dB stronger: captures


def test_the_turnaround_after_a_p2p_frame_is_its_own() -> None:
    sc = load_scenario("lps_static", "p1")
    params = dataclasses.replace(NOISE_FREE, rx_turnaround_s=0.0, p2p_rx_turnaround_s=0.0012)
    world = World(sc, channel=params)
    heard = world.advance(3.0)
    assert world.stats.losses["busy"] > 0
    after_p2p = [b.t_s - a.t_s for a, b in itertools.pairwise(heard) if a.frame[21] == 0xF1]
    after_tdoa3 = [b.t_s - a.t_s for a, b in itertools.pairwise(heard) if a.frame[21] != 0xF1]
    assert after_p2p and min(after_p2p) > 0.0012
    assert min(after_tdoa3) < 0.0012


def test_the_world_counts_each_receivers_frames_by_kind_and_cause() -> None:
    world = World(load_scenario("lps_static", "p1"))
    world.advance(1.0)  # the counts include the anchors' warm-up, which returns no reception
    before = {kind: counts["received"] for kind, counts in world.stats.at[world.dut_name].items()}
    heard = world.advance(3.0)
    at = world.stats.at
    dut = {kind: counts["received"] - before[kind] for kind, counts in at[world.dut_name].items()}
    # Counted at the settle, returned by time: a frame or two of the horizon may fall on either side.
    assert abs(dut["p2p"] - sum(r.frame[21] == 0xF1 for r in heard)) <= 2
    assert abs(dut["tdoa3"] - sum(r.frame[21] != 0xF1 for r in heard)) <= 2
    losses = world.stats.losses
    total = {cause: sum(kinds[k][cause] for kinds in at.values() for k in kinds) for cause in losses}
    assert total == losses
    assert all(at[name]["tdoa3"]["received"] > 0 for name in ("A0", "A7"))


def test_a_receiver_that_delivered_a_frame_is_deaf_while_it_re_arms() -> None:
    sc = dataclasses.replace(load_scenario("lps_static", "p1"), present=(0,))
    deaf = World(sc, channel=dataclasses.replace(NOISE_FREE, rx_turnaround_s=0.0012))
    always = World(sc, channel=NOISE_FREE)
    heard, all_heard = deaf.advance(3.0), always.advance(3.0)
    assert deaf.stats.losses["busy"] > 0 and always.stats.losses["busy"] == 0
    gaps = [b.t_s - a.t_s for a, b in itertools.pairwise(heard)]
    assert min(gaps) > 0.0012
    assert len(heard) < 0.95 * len(all_heard)


def test_survey_error_is_in_the_broadcast_positions_only() -> None:
    sc = load_scenario("lps_static", "p1")
    params = dataclasses.replace(NOISE_FREE, survey_error_m=0.05)
    world = World(sc, channel=params)
    truth = {a.id: a.position for a in sc.anchors.anchors}
    assert world.truth().anchors == {f"A{i}": p for i, p in truth.items()}  # the ranging's truth
    broadcast: dict[int, tuple[float, float, float]] = {}
    for r in world.advance(1.0):
        frame = decode_frame(r.frame)
        if isinstance(frame.body, Tdoa3Packet) and frame.body.position is not None:
            broadcast[frame.header.source_id] = frame.body.position
    assert set(broadcast) == set(truth)
    offsets = [math.dist(broadcast[i], truth[i]) for i in truth]
    assert all(0.0 < d < 0.4 for d in offsets)
    assert np.sqrt(np.mean(np.square(offsets)) / 3) == pytest.approx(0.05, rel=0.6)
    exact = World(sc, channel=NOISE_FREE)
    same = [(r.t_s, r.rx_ticks) for r in exact.advance(1.0)]
    assert same == [(r.t_s, r.rx_ticks) for r in World(sc, channel=params).advance(1.0)]  # stamps: truth


def _scenario_with(tmp_path: Path, obstacle: str) -> Path:
    text = (REPO / "fixtures" / "scenarios" / "nlos_obstacle.toml").read_text(encoding="utf-8")
    head = text[:text.index("[[obstacle]]")]
    path = tmp_path / "obstacle.toml"
    path.write_text(head + "[[obstacle]]\n" + obstacle, encoding="utf-8")
    return path


def test_the_new_parameters_and_obstacles_are_validated_by_name(tmp_path: Path) -> None:
    with pytest.raises(FixtureError, match=r"channel\.correlation.*\[0, 1\)"):
        ChannelParams.from_table({"correlation": 1.0}, "x.toml")
    with pytest.raises(FixtureError, match=r"channel\.rx_turnaround_s.*within \[0, 0\.01\]"):
        ChannelParams.from_table({"rx_turnaround_s": 0.5}, "x.toml")
    with pytest.raises(FixtureError, match=r"channel\.pattern_bias_m"):
        ChannelParams.from_table({"pattern_bias_m": -0.1}, "x.toml")
    box = 'name = "s"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n'
    with pytest.raises(FixtureError, match=r"obstacle\[0\]\.material.*'metal'"):
        load_scenario(_scenario_with(tmp_path, box + 'material = "steel"\n'))
    with pytest.raises(FixtureError, match=r"obstacle\[0\]\.max.*above min.*y"):
        load_scenario(_scenario_with(tmp_path, 'name = "s"\nmin = [0, 2, 0]\nmax = [1, 1, 1]\n'
                                               'material = "wood"\n'))
    with pytest.raises(FixtureError, match=r"obstacle\[0\]\.x: unknown key"):
        load_scenario(_scenario_with(tmp_path, box + 'material = "wood"\nx = 1\n'))
    wood = load_scenario(_scenario_with(tmp_path, box + 'material = "wood"\n'))
    assert wood.obstacles[0].material == "wood"
    assert load_scenario("nlos_obstacle", "shelf").obstacles[0].material == "metal"
    assert load_scenario("nlos_obstacle", "plate").obstacles[0].blocking
