# SPDX-License-Identifier: GPL-3.0-or-later
"""The emulated swarm: convergence, the DUT row, events at their virtual times, determinism."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from emulator.afc import leader_velocity, stress_velocities
from emulator.formation import Formation, check_formation, load_formation
from emulator.neighbours import AgentEvent, Swarm, SwarmParams


def at_altitude(f: Formation, xy: np.ndarray) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), f.altitude)])


def run(swarm: Swarm, until_s: float, period_s: float = 0.01, dut_position: np.ndarray | None = None) -> None:
    """Step the swarm and deliver every broadcast to every emulated agent each period (perfect hearing)."""
    t = 0.0
    steps = round(until_s / period_s)
    for k in range(1, steps + 1):
        t = k * period_s
        swarm.step_to(t)
        if dut_position is not None:
            swarm.set_dut_position(dut_position)
        n = len(swarm.formation.ids)
        sent = {i: swarm.broadcast(i, t) for i in swarm.emulated}
        if dut_position is not None:
            dut = next(i for i in range(n) if i not in swarm.emulated)
            sent[dut] = (float(dut_position[0]), float(dut_position[1]), float(dut_position[2]))
        for receiver in swarm.emulated:
            for sender, position in sent.items():
                if sender != receiver and position is not None:
                    swarm.hear(receiver, sender, position, t)


def test_five_without_dut_converges_to_targets() -> None:
    five = load_formation("five")
    rng = np.random.default_rng(2)
    starts = at_altitude(five, five.targets() + rng.uniform(-0.5, 0.5, size=(5, 2)))
    swarm = Swarm(five, starts, None, SwarmParams(), [], rng)
    assert swarm.emulated == (0, 1, 2, 3, 4)
    run(swarm, 120.0, period_s=0.02)
    end = swarm.positions()
    np.testing.assert_allclose(end[:, :2], five.targets(), atol=1e-3)  # slow mode: tau = 13.7 s
    np.testing.assert_allclose(end[:, 2], five.altitude, atol=1e-9)


def test_square_follower_converges_with_the_dut_held_at_its_target() -> None:
    square = load_formation("square4")
    targets = at_altitude(square, square.targets())
    starts = np.array([[-1.5, -1.2, 0.0], [1.6, -1.4, 0.0], [1.2, 1.5, 0.0], [0.3, -0.2, 0.0]])
    swarm = Swarm(square, starts, 0, SwarmParams(engage_s=2.0), [], np.random.default_rng(0))
    assert swarm.emulated == (1, 2, 3)
    run(swarm, 20.0, dut_position=targets[0])
    np.testing.assert_allclose(swarm.positions(), targets, atol=1e-2)
    np.testing.assert_array_equal(swarm.positions()[0], targets[0])  # the DUT row is never integrated


@pytest.mark.parametrize(("dut", "speed_limit"), [(None, None), (4, 0.05)])
def test_a_step_flies_the_commands_of_afc(dut: int | None, speed_limit: float | None) -> None:
    """The swarm evaluates the laws agent by agent: one step from rest must fly exactly the commands
    afc.leader_velocity and afc.stress_velocities give (followers on what they heard), the DUT none."""
    five = dataclasses.replace(load_formation("five"), speed_limit=speed_limit)
    rng = np.random.default_rng(5)
    starts = at_altitude(five, five.targets() + rng.uniform(-0.4, 0.4, size=(5, 2)))
    heard = starts + rng.uniform(-0.2, 0.2, size=(5, 3))
    params = SwarmParams(engage_s=0.0)
    swarm = Swarm(five, starts, dut, params, [], np.random.default_rng(0))
    for receiver in swarm.emulated:
        for sender in range(5):
            if sender != receiver:
                swarm.hear(receiver, sender, tuple(heard[sender]), 0.0)
    swarm.step_to(params.dt_s)

    goal = at_altitude(five, starts[:, :2])
    goal[list(five.leaders), :2] = five.leader_targets
    command = leader_velocity(starts, goal, params.leader_kp, params.leader_vmax)
    stress = five.weights.copy()
    np.fill_diagonal(stress, 0.0)
    law = stress_velocities(stress, starts[:, :2], np.broadcast_to(heard[None, :, :2], (5, 5, 2)), five.gain,
                            five.speed_limit)
    followers = [i for i in five.followers if i != dut]
    command[followers, :2] = law[followers]
    if dut is not None:
        command[dut] = 0.0
    if speed_limit is not None:
        assert np.linalg.norm(law[followers], axis=1).max() == pytest.approx(speed_limit)  # clamped
    lag = params.tau_s * (1.0 - math.exp(-params.dt_s / params.tau_s))
    np.testing.assert_allclose(swarm.positions(), starts + (params.dt_s - lag) * command, rtol=0, atol=1e-12)


def test_take_off_before_engage() -> None:
    square = load_formation("square4")
    starts = np.array([[-1.5, -1.2, 0.0], [1.6, -1.4, 0.0], [1.2, 1.5, 0.0], [0.3, -0.2, 0.0]])
    swarm = Swarm(square, starts, None, SwarmParams(engage_s=5.0), [], np.random.default_rng(0))
    run(swarm, 5.0)
    hover = swarm.positions()
    np.testing.assert_allclose(hover[:, :2], starts[:, :2], atol=1e-12)
    np.testing.assert_allclose(hover[:, 2], square.altitude, atol=1e-3)
    run_more = np.array(hover)
    swarm.step_to(6.0)
    assert np.linalg.norm(swarm.positions()[1, :2] - run_more[1, :2]) > 0.1  # leaders head for targets


def test_unheard_neighbours_do_not_pull() -> None:
    five = load_formation("five")
    starts = at_altitude(five, five.targets() + 0.3)
    swarm = Swarm(five, starts, None, SwarmParams(), [], np.random.default_rng(0))
    swarm.step_to(3.0)  # nobody hears anybody: followers stay, not dragged to the origin (bug 11)
    np.testing.assert_allclose(swarm.positions()[3:, :2], starts[3:, :2], atol=1e-12)


@pytest.mark.parametrize("tau_s", [0.0, 0.25])
@pytest.mark.parametrize("t_drift", [5.0, 5.0023])
def test_drift_starts_at_its_time(tau_s: float, t_drift: float) -> None:
    five = load_formation("five")
    starts = at_altitude(five, five.targets())
    velocity = (0.1, -0.05, 0.0)
    events = [AgentEvent(t_drift, 0, "drift", velocity)]
    swarm = Swarm(five, starts, None, SwarmParams(tau_s=tau_s), events, np.random.default_rng(0))
    swarm.step_to(t_drift)
    np.testing.assert_allclose(swarm.positions()[0], starts[0], atol=1e-12)

    def expected(t: float) -> np.ndarray:
        elapsed = t - t_drift
        lagged = elapsed - tau_s * (1.0 - math.exp(-elapsed / tau_s)) if tau_s else elapsed
        return np.asarray(starts[0] + np.array(velocity) * lagged)

    for t in (5.005, 5.5, 8.0):  # on the step grid the state is exact
        swarm.step_to(t)
        np.testing.assert_allclose(swarm.positions()[0], expected(t), atol=1e-12)
    swarm.step_to(8.0031)  # between grid points: extrapolated linearly from the last step
    tolerance = 1e-6 if tau_s else 1e-12
    np.testing.assert_allclose(swarm.positions()[0], expected(8.0031), atol=tolerance)
    assert swarm.broadcast(0, 8.0031) is not None  # a drifting agent keeps broadcasting


def test_silent_and_resume_at_their_times() -> None:
    square = load_formation("square4")
    starts = at_altitude(square, square.targets() + 1.0)
    events = [AgentEvent(3.0, 1, "silent"), AgentEvent(7.5, 1, "resume")]
    swarm = Swarm(square, starts, None, SwarmParams(engage_s=2.5), events, np.random.default_rng(0))
    swarm.step_to(2.999)
    assert swarm.broadcast(1, 2.999) is not None
    swarm.step_to(3.0)
    assert swarm.broadcast(1, 3.0) is None
    before = swarm.positions()[1].copy()
    swarm.step_to(7.499)
    assert swarm.broadcast(1, 7.499) is None
    assert np.linalg.norm(swarm.positions()[1] - before) > 0.1  # silent, still flying to its target
    swarm.step_to(7.5)
    heard = swarm.broadcast(1, 7.5)
    assert heard is not None
    np.testing.assert_allclose(heard, swarm.positions()[1], atol=1e-12)  # no estimate noise here
    assert swarm.broadcast(2, 5.0) is not None  # the others were never silent


def test_same_seed_same_run_other_seed_other_run() -> None:
    five = load_formation("five")
    starts = at_altitude(five, five.targets() + 0.2)
    params = SwarmParams(estimate_noise_m=0.05, engage_s=1.0)
    events = [AgentEvent(4.0, 3, "drift", (0.1, 0.0, 0.0))]

    def record(seed: int) -> list[tuple[float, float, float] | None]:
        swarm = Swarm(five, starts, 4, params, events, np.random.default_rng(seed))
        run(swarm, 6.0, dut_position=starts[4])
        return [swarm.broadcast(i, 6.0) for i in swarm.emulated]

    assert record(1) == record(1)
    assert record(1) != record(2)


def test_step_pattern_does_not_change_the_trajectory() -> None:
    five = load_formation("five")
    starts = at_altitude(five, five.targets() + 0.3)
    params = SwarmParams(estimate_noise_m=0.02, engage_s=0.5)
    events = [AgentEvent(1.2345, 3, "drift", (0.0, 0.1, 0.0))]
    swarms = [Swarm(five, starts, None, params, events, np.random.default_rng(9)) for _ in range(3)]
    for swarm, period in zip(swarms, (0.001, 0.0037, 0.5), strict=True):
        for k in range(1, round(2.0 / period) + 1):
            swarm.step_to(min(k * period, 2.0))
        swarm.step_to(2.0)
    np.testing.assert_allclose(swarms[0].positions(), swarms[1].positions(), atol=1e-12)
    np.testing.assert_allclose(swarms[0].positions(), swarms[2].positions(), atol=1e-12)


def test_estimate_error_statistics() -> None:
    square = load_formation("square4")
    starts = at_altitude(square, square.targets())
    # The Gauss-Markov step is exact for any step length, so a 50 ms step keeps this test short.
    params = SwarmParams(estimate_noise_m=0.05, estimate_tau_s=0.5, dt_s=0.05)
    swarm = Swarm(square, starts, None, params, [], np.random.default_rng(4))
    errors = []
    for k in range(1, 4001):
        t = k * 0.05
        swarm.step_to(t)
        sent = swarm.broadcast(0, t)
        assert sent is not None
        errors.append(np.array(sent) - swarm.positions()[0])
    samples = np.array(errors)
    assert samples.std() == pytest.approx(0.05, rel=0.15)
    # Gauss-Markov: correlation after 0.5 s (10 samples) about exp(-1).
    lagged = np.mean([np.corrcoef(samples[:-10, a], samples[10:, a])[0, 1] for a in range(3)])
    assert lagged == pytest.approx(math.exp(-1.0), abs=0.1)


def test_receptions_older_or_broken_are_not_used() -> None:
    five = load_formation("five")
    starts = at_altitude(five, five.targets())
    swarm = Swarm(five, starts, None, SwarmParams(), [], np.random.default_rng(0))
    for sender in range(5):
        if sender != 3:
            swarm.hear(3, sender, tuple(starts[sender]), 0.0)
    swarm.hear(3, 0, (5.0, 5.0, 1.5), -1.0)  # older than what 3 holds: ignored
    swarm.hear(3, 1, (math.nan, 0.0, 1.5), 0.5)
    assert swarm.rejected_receptions == 1
    swarm.step_to(2.0)
    np.testing.assert_allclose(swarm.positions()[3], starts[3], atol=1e-9)  # at equilibrium, stays


@pytest.mark.parametrize(("call", "match"), [
    (lambda s: s.step_to(-1.0), "before"),
    (lambda s: s.hear(0, 0, (0.0, 0.0, 0.0), 0.0), "sender"),
    (lambda s: s.hear(4, 1, (0.0, 0.0, 0.0), 0.0), "receiver"),
    (lambda s: s.hear(1, 7, (0.0, 0.0, 0.0), 0.0), "sender"),
    (lambda s: s.hear(1, 2, (0.0, 0.0), 0.0), "position"),
    (lambda s: s.broadcast(4, 0.0), "emulated"),
    (lambda s: s.set_dut_position((0.0, 0.0)), "position"),
])
def test_bad_calls_are_named(call: object, match: str) -> None:
    five = load_formation("five")
    swarm = Swarm(five, at_altitude(five, five.targets()), 4, SwarmParams(), [], np.random.default_rng(0))
    with pytest.raises(ValueError, match=match):
        call(swarm)  # type: ignore[operator]


def test_bad_construction_is_named() -> None:
    five = load_formation("five")
    starts = at_altitude(five, five.targets())
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="starts"):
        Swarm(five, starts[:4], None, SwarmParams(), [], rng)
    with pytest.raises(ValueError, match="dut_index"):
        Swarm(five, starts, 5, SwarmParams(), [], rng)
    with pytest.raises(ValueError, match=r"events\[0\].agent"):
        Swarm(five, starts, 4, SwarmParams(), [AgentEvent(1.0, 4, "silent")], rng)
    with pytest.raises(ValueError, match="no DUT"):
        Swarm(five, starts, None, SwarmParams(), [], rng).set_dut_position((0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="dt_s"):
        SwarmParams(dt_s=0.0)
    with pytest.raises(ValueError, match="tau_s"):
        SwarmParams(tau_s=-0.1)
    with pytest.raises(ValueError, match="kind"):
        AgentEvent(1.0, 0, "vanish")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="t_s"):
        AgentEvent(math.inf, 0, "silent")


def test_three_dimensional_formation_converges() -> None:
    corners = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (0.5, 2.0)])
    lifted = np.hstack([corners, np.ones((8, 1))])
    stress = np.eye(8) - lifted @ np.linalg.pinv(lifted)  # PSD, rank N - d - 1 = 4, complete graph
    leaders = (0, 3, 5, 6)  # a tetrahedron of corners: affinely spans R^3
    cube = Formation("cube", 3, tuple(range(0x40, 0x48)), leaders, corners, corners[list(leaders)] * 0.8,
                     stress, 1.0, gain=3.0)
    assert check_formation(cube) == []
    rng = np.random.default_rng(8)
    swarm = Swarm(cube, cube.targets() + rng.uniform(-0.3, 0.3, size=(8, 3)), None, SwarmParams(), [], rng)
    run(swarm, 30.0, period_s=0.02)
    np.testing.assert_allclose(swarm.positions(), cube.targets(), atol=1e-3)
    np.testing.assert_allclose(cube.targets(), corners * 0.8, atol=1e-12)


def test_estimate_error_wanders_about_a_constant_offset_of_each_agent() -> None:
    seven = load_formation("seven")
    starts = at_altitude(seven, seven.targets())
    params = SwarmParams(estimate_noise_m=0.01, estimate_tau_s=0.2, estimate_bias_m=0.05, dt_s=0.05)
    swarm = Swarm(seven, starts, None, params, [], np.random.default_rng(3))
    errors = []
    for k in range(1, 2001):
        swarm.step_to(k * 0.05)
        errors.append([np.array(swarm.broadcast(i, k * 0.05)) - swarm.positions()[i] for i in range(7)])
    samples = np.array(errors)  # time x agent x axis
    offsets = samples.mean(axis=0)
    assert offsets.std() == pytest.approx(0.05, rel=0.35)  # 21 draws of the offset
    assert (samples - offsets).std() == pytest.approx(0.01, rel=0.15)
    fixed = Swarm(seven, starts, None, SwarmParams(estimate_bias_m=0.05), [], np.random.default_rng(3))
    before = [np.array(fixed.broadcast(i, 0.0)) - fixed.positions()[i] for i in range(7)]
    fixed.step_to(1.0)
    after = [np.array(fixed.broadcast(i, 1.0)) - fixed.positions()[i] for i in range(7)]
    np.testing.assert_allclose(before, after, atol=1e-12)  # no fluctuation: the offset alone
