# SPDX-License-Identifier: GPL-3.0-or-later
"""``python -m emulator dump`` as a user runs it: records, decoding, ordering, argument errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from emulator.codecs import decode_frame
from emulator.codecs.p2p import P2pFrame
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.device import DeviceId, agent_name

ROOT = Path(__file__).resolve().parents[2]


def _dump(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "emulator", "dump", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=False)


def test_dump_writes_decodable_frames_and_truth_every_10_ms(tmp_path: Path) -> None:
    out = tmp_path / "d.jsonl"
    done = _dump("--scenario", "ral_drift", "--variant", "with_ral", "--seconds", "0.3", "--receiver", "0x26",
                 "--out", str(out), "--seed", "7")
    assert done.returncode == 0, done.stderr
    records = [json.loads(line) for line in out.read_text().splitlines()]
    frames = [r for r in records if "hex" in r]
    truths = [r for r in records if "truth" in r]
    assert [t["t_ns"] for t in truths] == [k * 10_000_000 for k in range(31)]
    assert [r["t_ns"] for r in records] == sorted(r["t_ns"] for r in records)
    kinds = set()
    for record in frames:
        assert record["receiver"] == "0x26"
        assert 0 <= record["rx_ticks"] < 1 << 40
        body = decode_frame(bytes.fromhex(record["hex"])).body
        kinds.add(type(body))
        if isinstance(body, Tdoa3Packet):
            assert DeviceId.parse(record["sender"]).kind == "anchor"
        else:
            assert isinstance(body, P2pFrame) and record["sender"] == agent_name(body.sender_id)
    assert kinds == {Tdoa3Packet, P2pFrame}
    assert len(frames) > 100
    assert set(truths[0]["truth"]) == {"0x17", "0x18", "0x19", "0x20", "0x26"}
    assert truths[0]["anchors"]["3"] == [-2.0, 1.75, 0.25]
    again = tmp_path / "again.jsonl"
    _dump("--scenario", "ral_drift", "--variant", "with_ral", "--seconds", "0.3", "--receiver", "0x26",
          "--out", str(again), "--seed", "7")
    assert again.read_bytes() == out.read_bytes()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scenario", "nope", "--seconds", "1", "--receiver", "0x26"], "no such scenarios fixture"),
        (["--scenario", "ral_drift", "--seconds", "soon", "--receiver", "0x26"], "--seconds"),
        (["--scenario", "ral_drift", "--seconds", "-2", "--receiver", "0x26"], "--seconds"),
        (["--scenario", "ral_drift", "--seconds", "1", "--receiver", "0x99"], "observe"),
        (["--scenario", "ral_drift", "--variant", "fast", "--seconds", "1", "--receiver", "0x26"], "variant"),
        (["--scenario", "ral_drift", "--seconds", "1", "--receiver", "0x26", "--seed", "x"], "--seed"),
        (["--seconds", "1", "--receiver", "0x26"], "--scenario"),
    ],
)
def test_bad_arguments_exit_2_without_traceback(tmp_path: Path, args: list[str], message: str) -> None:
    done = _dump(*args, "--out", str(tmp_path / "x.jsonl"))
    assert done.returncode == 2
    assert message in done.stderr
    assert "Traceback" not in done.stderr


def test_unwritable_output_is_an_argument_error(tmp_path: Path) -> None:
    done = _dump("--scenario", "ral_drift", "--seconds", "0.02", "--receiver", "0x26", "--out",
                 str(tmp_path / "missing" / "x.jsonl"))
    assert done.returncode == 2 and "--out" in done.stderr and "Traceback" not in done.stderr
