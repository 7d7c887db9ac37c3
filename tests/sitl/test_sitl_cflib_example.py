# SPDX-License-Identifier: GPL-3.0-or-later
"""One of the examples that ship in the cflib 0.1.34 wheel, run unmodified against ``hil sitl``
(cf-sitl in real time behind the bench's CRTP proxy, docs/crtp_cflib.md §10):
examples/logging/basiclog_sync.py (SyncCrazyflie + SyncLogger, a 10 ms block of
stabilizer.roll/pitch/yaw for 10 s, URI from $CFLIB_URI). Its output is checked against the log
timestamps, never against wall-clock time."""

from __future__ import annotations

import ast
import itertools
import os
import re
import subprocess
import sys
from pathlib import Path

import cflib
import pytest

from hil.standalone.run import Standalone

EXAMPLE = Path(cflib.__file__).resolve().parent.parent / "examples" / "logging" / "basiclog_sync.py"
LINE = re.compile(r"^\[(\d+)\]\[[^\]]+\]: (\{.*\})$")  # [timestamp][log config]: {values}


def test_basiclog_sync_example(hil_sitl: Standalone, tmp_path: Path) -> None:
    if not EXAMPLE.is_file():
        pytest.fail(f"the cflib wheel's example {EXAMPLE} is missing")
    env = {**os.environ, "CFLIB_URI": hil_sitl.uri}
    done = subprocess.run([sys.executable, str(EXAMPLE)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    samples = [(int(m.group(1)), ast.literal_eval(m.group(2)))
               for m in (LINE.match(line) for line in done.stdout.splitlines()) if m]
    assert len(samples) > 100, done.stdout[-2000:]
    assert all(set(data) == {"stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw"} for _, data in samples)
    stamps = [ts for ts, _ in samples]
    assert all(b - a == 10 for a, b in itertools.pairwise(stamps))
    assert len(stamps) == (stamps[-1] - stamps[0]) // 10 + 1
    assert list((tmp_path / "cache").glob("*.json"))  # the example's TOC cache was written
