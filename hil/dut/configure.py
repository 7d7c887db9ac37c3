# SPDX-License-Identifier: GPL-3.0-or-later
"""Configuring a DUT for a scenario, in one place: HELLO (lockstep on SITL), formation-table upload,
params (fc.mode, fc.posSource, fc.p2pTxRate, fc.missingTimeout, fc.missingDrone, kalman.initial*,
kalman.resetEstimation, fc.formationControl), log blocks.

The formation law (:data:`ENGAGE_PARAM`) is switched on at :func:`law_on_s`: by the runner when
the plant engages (the scenario's ``swarm.engage_s``) as in the thesis's flights, where formation
control is enabled after take-off, so the DUT issues no setpoint while the bench holds it; here,
at configure time, when the plant never engages within the run. Writing 0 otherwise also stops a
law left on by an earlier run of the same DUT.

:func:`configure` works on any DUT offering the param and log primitives of :class:`Configurable`
(every cflib DUT does); a kind reached some other way implements :meth:`hil.dut.base.Dut.configure`
with the same steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from emulator.device import agent_name
from emulator.scenario import Scenario
from hil.dut.base import Configuration, DutInfo, DutLinkLostError, LogBlocks, LogCallback, Session

NO_MISSING = 255
"""fc.missingDrone when no drone is declared missing."""

ENGAGE_PARAM = "fc.formationControl"
"""The param switching the formation law on (1) or off (0)."""


class Configurable(Protocol):
    """The primitives :func:`configure` uses."""

    @property
    def info(self) -> DutInfo: ...

    def set_param(self, name: str, value: float) -> None: ...

    def has_log(self, name: str) -> bool: ...

    def start_log(self, block: str, period_ms: int, variables: Sequence[str],
                  callback: LogCallback) -> None: ...


def law_on_s(scenario: Scenario) -> float:
    """When the bench switches the DUT's formation law on: when the plant engages (``swarm.engage_s``,
    the take-off hold over), or at 0 (configure time) when the plant never engages within the run:
    the DUT is then held in place throughout and its law runs there (rates_p2p_vs_hybrid profiles
    its control rate)."""
    engage_s = scenario.swarm.engage_s
    return engage_s if engage_s < scenario.duration_s else 0.0


def scenario_params(scenario: Scenario) -> list[tuple[str, float]]:
    """The firmware params a run of ``scenario`` starts with, in the order they are written."""
    dut = scenario.dut
    tx_rate = scenario.p2p.rate_hz if scenario.p2p.policy == "rate" else 0.0
    return [
        ("fc.mode", 0 if dut.mode == "p2p" else 1),
        ("fc.posSource", 0 if dut.positioning == "uwb" else 1),
        ("fc.p2pTxRate", round(tx_rate)),
        ("fc.missingTimeout", round(dut.missing_timeout_s * 1000) if dut.ral else 0),
        ("fc.missingDrone", NO_MISSING),
        ("kalman.initialX", dut.start[0]),
        ("kalman.initialY", dut.start[1]),
        ("kalman.initialZ", dut.start[2]),
        ("kalman.resetEstimation", 1),
        (ENGAGE_PARAM, 0 if law_on_s(scenario) > 0.0 else 1),
    ]


def configure(dut: Configurable, session: Session, scenario: Scenario, table: bytes, blocks: LogBlocks,
              on_log: LogCallback) -> Configuration:
    """HELLO (the DUT's radio id must be the scenario's DUT agent's), the formation ``table``, the
    scenario's params, then ``blocks`` (each started with the variables the DUT has; a note per
    block lacking some). A refusal raises DutLinkLostError at t = 0."""
    hello = session.start()
    if hello.radio_id != scenario.dut.radio_id:
        raise DutLinkLostError(0.0, f"the DUT's radio id is {agent_name(hello.radio_id)}, the scenario's DUT "
                                    f"is {scenario.dut.name}")
    result = session.table(table)
    if result.status != 0:
        raise DutLinkLostError(0.0, f"the DUT rejected the formation table (status {result.status})")
    done = Configuration(scenario_params(scenario))
    for name, value in done.params:
        dut.set_param(name, value)
    for block, (period_ms, wanted) in blocks.items():
        have = [v for v in wanted if dut.has_log(v)]
        lacking = [v for v in wanted if v not in have]
        if lacking:
            done.notes.append(f"the DUT has no log variable {', '.join(lacking)}: "
                              "budgets needing it are INCONCLUSIVE")
        dut.start_log(block, period_ms, have, on_log)
    return done


__all__ = ["ENGAGE_PARAM", "NO_MISSING", "Configurable", "configure", "law_on_s", "scenario_params"]
