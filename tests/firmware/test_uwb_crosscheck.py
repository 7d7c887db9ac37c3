# SPDX-License-Identifier: GPL-3.0-or-later
"""Cross-check Bitcraze's TDoA engine, as cf-sitl runs it, against the Python reference engine on
one emulated stream.

The emulated world (scenario ``lps_static``, seed 1, 5 s) gives the DUT's receptions. The same
stream goes line by line ("<rx_ticks40> <now_ms> <frame hex>") into ``build/fw/uwb/uwb-replay``
(the project's TDoA3 decoder and the tag's receive path on Bitcraze's tdoaEngine.c, compiled from
the pinned crazyflie-firmware: firmware/sitl/uwb/tdoa3_tag.h) and into
``emulator.tdoa_engine.TdoaEngine`` (written from docs/lps_tdoa3.md §4, the independent oracle).
Both use the same deterministic matching rules ("youngest", and "random" with its uint8 offset
incremented on every call), so they must produce the same
measurements: the same (Ar, An) pairs for the same receptions, in the same order, the same
distance differences as float32 values (uwb-replay prints them with %.9g, which round-trips a
float32 exactly), and the same counters. A last test checks how uwb-replay reports bad input.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pytest

from emulator.codecs import decode_frame
from emulator.codecs.p2p import P2pFrame
from emulator.codecs.p2p import encode_frame as encode_p2p
from emulator.codecs.tdoa3 import RemoteEntry, Tdoa3Packet
from emulator.codecs.tdoa3 import encode_frame as encode_tdoa3
from emulator.scenario import load_scenario
from emulator.tdoa_engine import TdoaEngine
from emulator.world import World

ROOT = Path(__file__).resolve().parents[2]
REPLAY = ROOT / "build" / "fw" / "uwb" / "uwb-replay"
SCENARIO = "lps_static"
SEED = 1
DURATION_S = 5.0



@dataclass(frozen=True)
class Measurement:
    line: int
    """1-based index of the reception in the stream."""
    anchor_ids: tuple[int, int]
    """(Ar, An)."""
    distance_diff: np.float32


@dataclass(frozen=True)
class Run:
    measurements: list[Measurement]
    stats: dict[str, int]


@pytest.fixture(scope="module")
def replay_binary() -> Path:
    """Build uwb-replay through its make rule (a no-op when it is up to date)."""
    result = subprocess.run(["make", "-s", str(REPLAY.relative_to(ROOT))], cwd=ROOT,
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, f"building uwb-replay failed:\n{result.stdout}{result.stderr}"
    return REPLAY


@pytest.fixture(scope="module")
def stream() -> list[tuple[int, int, bytes]]:
    """(rx_ticks, now_ms, frame) of every reception at the DUT; now_ms is the DUT's uptime tick."""
    if not (ROOT / "fixtures" / "scenarios" / f"{SCENARIO}.toml").exists():
        pytest.skip(f"fixtures/scenarios/{SCENARIO}.toml is not written yet")
    world = World(load_scenario(SCENARIO), seed=SEED)
    receptions = world.advance(DURATION_S)
    return [(rec.rx_ticks, int(rec.t_s * 1000.0), rec.frame) for rec in receptions]


def run_c(binary: Path, stream: list[tuple[int, int, bytes]], match: str) -> Run:
    text = "".join(f"{rx} {now} {frame.hex()}\n" for rx, now, frame in stream)
    result = subprocess.run([str(binary), "--match", match], input=text, capture_output=True,
                            text=True, check=False)
    assert result.returncode == 0, result.stderr
    measurements: list[Measurement] = []
    stats: dict[str, int] = {}
    for out_line in result.stdout.splitlines():
        kind, *fields = out_line.split()
        if kind == "meas":
            line, ar, an, dd = fields
            measurements.append(Measurement(int(line), (int(ar), int(an)), np.float32(float(dd))))
        elif kind == "stats":
            stats = {key: int(value) for key, value in (field.split("=") for field in fields)}
        else:
            pytest.fail(f"uwb-replay: unexpected output {out_line!r}")
    return Run(measurements, stats)


def run_python(stream: list[tuple[int, int, bytes]], match: Literal["random", "youngest"]) -> Run:
    engine = TdoaEngine(match=match)
    measurements: list[Measurement] = []
    other = 0
    for line, (rx, now, data) in enumerate(stream, start=1):
        frame = decode_frame(data)
        if not isinstance(frame.body, Tdoa3Packet):
            other += 1
        m = engine.process_frame(rx, frame, now)
        if m is not None:
            measurements.append(Measurement(line, m.anchor_ids, np.float32(m.distance_diff)))
    s = engine.stats
    stats = {"stRx": s.st_rx, "stEst": s.st_est, "stTime": s.st_time, "stFound": s.st_found,
             "stCc": s.st_cc, "stHit": s.st_hit, "stMiss": s.st_miss, "dropped": 0, "other": other}
    return Run(measurements, stats)


@pytest.mark.parametrize("match", ["youngest", "random"])
def test_c_engine_matches_python_engine(replay_binary: Path, stream: list[tuple[int, int, bytes]],
                                        match: Literal["random", "youngest"]) -> None:
    c = run_c(replay_binary, stream, match)
    py = run_python(stream, match)

    # The stream is worth comparing: most TDoA3 packets give a measurement.
    tdoa3_packets = py.stats["stRx"] - py.stats["other"]
    assert tdoa3_packets > 0
    assert len(py.measurements) > tdoa3_packets // 2

    assert c.stats == py.stats
    assert [m.line for m in c.measurements] == [m.line for m in py.measurements]
    assert [m.anchor_ids for m in c.measurements] == [m.anchor_ids for m in py.measurements]
    mismatched = [(cm, pm) for cm, pm in zip(c.measurements, py.measurements, strict=True)
                  if cm.distance_diff != pm.distance_diff]
    assert not mismatched, f"{len(mismatched)} distance differences differ, first: {mismatched[0]}"


def test_replay_names_bad_input_and_drops_malformed_frames(replay_binary: Path) -> None:
    bad = subprocess.run([str(replay_binary)], input="12 x 4142\n", capture_output=True, text=True,
                         check=False)
    assert bad.returncode == 2
    assert "line 1: now_ms" in bad.stderr
    odd = subprocess.run([str(replay_binary)], input="12 5 414\n", capture_output=True, text=True,
                         check=False)
    assert odd.returncode == 2
    assert "line 1: frame" in odd.stderr

    frame = encode_tdoa3(3, Tdoa3Packet(seq=1, tx_time=1000, remotes=(RemoteEntry(1, 2, 3, 40000),),
                                        position=(1.0, 2.0, 3.0)))
    p2p = encode_p2p(P2pFrame(0x26, (1.0, 2.0, 1.5)))
    text = f"100 1 {frame.hex()}\n200 2 {frame[:30].hex()}\n300 3 {p2p.hex()}\n"
    result = subprocess.run([str(replay_binary)], input=text, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        "drop 2 tdoa3.remotes",
        "stats stRx=3 stEst=0 stTime=0 stFound=0 stCc=0 stHit=0 stMiss=1 dropped=1 other=1",
    ]
