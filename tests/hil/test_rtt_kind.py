# SPDX-License-Identifier: GPL-3.0-or-later
"""The rtt:// DUT kind (hil/dut/rtt_dut.py): its spec names OpenOCD's RTT server and the cflib URI
that carries params and logs, its link is RTT, and every shipped scenario fits that link."""

from __future__ import annotations

from pathlib import Path

import pytest

from emulator.scenario import load_scenario
from hil.dut.base import DutError, DutSetup
from hil.dut.registry import live_kind
from hil.dut.rtt_dut import RttDut, RttSpec
from hil.link import capacity as lc
from hil.runner import bench_log_blocks

ROOT = Path(__file__).resolve().parents[2]
SPEC = "rtt://127.0.0.1:9090?cflib=radio://0/80/2M/E7E7E7E726"


def test_the_spec_resolves_to_the_rtt_kind() -> None:
    kind = live_kind(SPEC)
    assert (kind.name, kind.provenance, set(kind.features), kind.link) == (
        "rtt", "crazyflie", {"live", "hardware"}, lc.RTT)
    dut = kind.open(SPEC, DutSetup(0x26, 1, Path("unused")))
    assert isinstance(dut, RttDut)
    assert dut.rtt == RttSpec("127.0.0.1", 9090, "radio://0/80/2M/E7E7E7E726")


@pytest.mark.parametrize("spec", ["rtt://127.0.0.1:9090", "rtt://127.0.0.1?cflib=usb://0",
                                  "rtt://:9090?cflib=usb://0", "rtt://127.0.0.1:port?cflib=usb://0"])
def test_a_spec_lacking_a_part_is_refused_saying_the_form(spec: str) -> None:
    with pytest.raises(DutError, match=r"is not rtt://<host>:<port>\?cflib=<cflib URI>"):
        RttSpec.parse(spec)


def _scenarios() -> list[tuple[str, str | None]]:
    out: list[tuple[str, str | None]] = []
    for path in sorted((ROOT / "fixtures" / "scenarios").glob("*.toml")):
        base = load_scenario(path.stem)
        out += [(path.stem, None), *((path.stem, v) for v in base.variants)]
    return out


def test_every_shipped_scenario_fits_the_debug_link() -> None:
    """The runner's need (real time: no ADVANCE or ACK; the bench's log blocks; the DUT's own P2P
    TX rate) against the RTT link's capacity, for every scenario and variant."""
    log_hz = sum(1000.0 / period for period, _ in bench_log_blocks(lockstep=False).values())
    misfits = []
    for name, variant in _scenarios():
        sc = load_scenario(name, variant)
        dut_tx_hz = sc.p2p.rate_hz if sc.p2p.policy == "rate" else lc.THESIS_P2P_HZ
        need = lc.needed(sc, lc.RTT, None, log_hz, dut_tx_hz)
        if need.fits is not True:
            misfits.append(f"{name}/{variant}: {need.describe()}")
    assert misfits == []
