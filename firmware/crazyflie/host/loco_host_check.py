# SPDX-License-Identifier: GPL-3.0-or-later
"""Feed a scenario's frames to Bitcraze's Loco path on the host and check what it derives.

``python firmware/crazyflie/host/loco_host_check.py --binary <test_loco_host> --work <dir>``
writes the frames one receiver gets (``emulator dump``: lps_static, 3 s, 0x26 by default) for the
binary (tests/test_loco_host.c), runs it, and checks its records:

- every frame was injected (the fake DW1000's receiver was on each time);
- every TDoA3 packet reached Bitcraze's ``tdoaEngineProcessPacketFiltered`` with exactly the
  injected 40-bit RX stamp (CIR_PWR = 0, docs/crazyflie.md §4.2) and the packet's own TX stamp,
  from the right anchor;
- the TDoA measurements that reached ``estimatorEnqueue`` are, packet for packet, those of the
  emulator's reference engine (``emulator.tdoa_engine``, fed the same packets at the tag
  milliseconds the firmware saw): the same anchor pair, the distance difference within one tick.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from emulator.codecs import decode_frame
from emulator.codecs.tdoa3 import Tdoa3Packet
from emulator.constants import METERS_PER_TICK
from emulator.dump import dump
from emulator.scenario import load_scenario
from emulator.tdoa_engine import TdoaEngine
from emulator.world import World


@dataclass(frozen=True)
class Injected:
    """One frame of the dump, as the binary reads it."""

    t_ns: int
    rx_ticks: int
    data: bytes


@dataclass(frozen=True)
class Processed:
    """A ``P`` record: what the engine got for frame ``index``."""

    index: int
    anchor: int
    rx_ticks: int
    tx_ticks: int
    now_ms: int


def write_frames(scenario: str, seconds: float, receiver: str, work: Path) -> list[Injected]:
    """Run ``emulator dump`` in-process; the frames as the binary's input file ``frames.txt``."""
    world = World(load_scenario(scenario), observe=[receiver])
    jsonl = work / "dump.jsonl"
    with open(jsonl, "w", encoding="utf-8") as out:
        dump(world, seconds, out)
    frames: list[Injected] = []
    with open(jsonl, encoding="utf-8") as records:
        for line in records:
            record = json.loads(line)
            if "hex" in record:
                data = bytes.fromhex(record["hex"])
                frames.append(Injected(int(record["t_ns"]), int(record["rx_ticks"]), data))
    with open(work / "frames.txt", "w", encoding="utf-8") as out:
        for f in frames:
            out.write(f"{f.t_ns} {f.rx_ticks} {f.data.hex()}\n")
    return frames


def check(frames: list[Injected], output: str) -> list[str]:
    """The binary's records against the frames and the reference engine; the failures found."""
    errors: list[str] = []
    processed: list[Processed] = []
    measured: dict[int, tuple[int, int, float]] = {}
    injected = 0
    end = False
    for line in output.splitlines():
        kind, *fields = line.split()
        if kind == "F":
            injected += fields[1] == "1"
        elif kind == "P":
            index, anchor, rx, tx, ms = (int(v) for v in fields)
            processed.append(Processed(index, anchor, rx, tx, ms))
        elif kind == "M":
            if int(fields[0]) in measured:
                errors.append(f"frame {fields[0]}: two measurements")
            measured[int(fields[0])] = (int(fields[1]), int(fields[2]), float.fromhex(fields[3]))
        elif kind == "END":
            end = True
    if not end:
        errors.append("the binary did not finish")
    if injected != len(frames):
        errors.append(f"{len(frames) - injected} of {len(frames)} frames refused by the fake DW1000")

    engine = TdoaEngine()
    worst = 0.0
    expected_tdoa3 = 0
    seen = {p.index for p in processed}
    for index, f in enumerate(frames):
        frame = decode_frame(f.data)
        if isinstance(frame.body, Tdoa3Packet):
            expected_tdoa3 += 1
            if index not in seen:
                errors.append(f"frame {index}: TDoA3 packet never reached the engine")
    if len(processed) != expected_tdoa3:
        errors.append(f"{len(processed)} packets reached the engine, {expected_tdoa3} TDoA3 packets injected")
    for p in processed:
        f = frames[p.index]
        frame = decode_frame(f.data)
        body = frame.body
        if not isinstance(body, Tdoa3Packet):
            errors.append(f"frame {p.index}: not TDoA3, yet it reached the engine")
            continue
        if (p.anchor, p.rx_ticks, p.tx_ticks) != (frame.header.source_id, f.rx_ticks, body.tx_time):
            errors.append(f"frame {p.index}: engine got anchor {p.anchor} rx {p.rx_ticks} tx {p.tx_ticks}, "
                          f"injected anchor {frame.header.source_id} rx {f.rx_ticks} tx {body.tx_time}")
        reference = engine.process_frame(f.rx_ticks, frame, p.now_ms)
        firmware = measured.pop(p.index, None)
        if reference is None or firmware is None:
            if (reference is None) != (firmware is None):
                errors.append(f"frame {p.index}: reference {reference}, firmware {firmware}")
            continue
        ids = (firmware[0], firmware[1])
        if ids != reference.anchor_ids:
            errors.append(f"frame {p.index}: anchors {ids}, reference {reference.anchor_ids}")
        ticks = abs(firmware[2] - reference.distance_diff) / METERS_PER_TICK
        worst = max(worst, ticks)
        if ticks > 1.0:
            errors.append(f"frame {p.index}: distanceDiff {firmware[2]} vs reference "
                          f"{reference.distance_diff} ({ticks:.2f} ticks)")
    errors.extend(f"frame {index}: a measurement the reference engine did not make" for index in measured)
    if not errors:
        print(f"loco host: {len(frames)} frames, {injected} injected, {len(processed)} TDoA3 packets through "
              f"tdoaEngine with their injected stamps, {engine.stats.st_est} measurements as the reference "
              f"engine's (worst {worst:.3f} ticks)")
    return errors


def main() -> int:
    """Entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--binary", required=True, type=Path)
    parser.add_argument("--work", required=True, type=Path, help="directory for the frames and the records")
    parser.add_argument("--scenario", default="lps_static")
    parser.add_argument("--seconds", default=3.0, type=float)
    parser.add_argument("--receiver", default="0x26")
    args = parser.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    frames = write_frames(args.scenario, args.seconds, args.receiver, args.work)
    run = subprocess.run([str(args.binary), str(args.work / "frames.txt")], capture_output=True, text=True,
                         timeout=60 + 2 * args.seconds, check=False)
    (args.work / "records.txt").write_text(run.stdout, encoding="utf-8")
    (args.work / "console.txt").write_text(run.stderr, encoding="utf-8")
    errors = check(frames, run.stdout)
    if run.returncode != 0:
        errors.append(f"{args.binary} exited with {run.returncode} (console: {args.work / 'console.txt'})")
    if errors:
        print(f"loco host: {len(errors)} failure(s)", file=sys.stderr)
    for error in errors[:20]:
        print(f"  {error}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
