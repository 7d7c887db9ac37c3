# SPDX-License-Identifier: GPL-3.0-or-later
"""The recorder's writer process imports no numpy, matplotlib or budgets (hil/recording/__init__.py
and writer_process.py promise it: it starts in about 0.2 s and stays small beside the bench).

A real ``Recorder`` starts it (``python -m hil.recording.writer_process``, environment inherited)
and records every topic of the contract; with ``PYTHONPROFILEIMPORTTIME`` set, CPython reports on
the process's stderr every module it imports, at start-up and later, until it ends."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from test_recording_roundtrip import write_every_topic

from hil.recording.reader import Recording

FORBIDDEN = ("numpy", "matplotlib", "hil.budgets")
"""Packages the writer process must never import (each with its sub-modules)."""
IMPORTED = re.compile(r"^import time:\s+\d+ \|\s+\d+ \|\s+(\S+)\s*$", re.MULTILINE)
"""One line of CPython's -X importtime report: self us | cumulative us | module (indented by depth)."""


def test_writer_process_imports_no_numpy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                         capfd: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("PYTHONPROFILEIMPORTTIME", "1")  # read by the writer process's interpreter only
    path = tmp_path / "every.mcap"
    write_every_topic(path)
    modules = set(IMPORTED.findall(capfd.readouterr().err))
    # The report is the writer process's (it runs writer_process.py as __main__): what it does import.
    assert {"hil.recording.mcapfile", "hil.recording.schema", "mcap.writer", "zstandard"} <= modules
    assert "hil.recording.writer" not in modules  # the Recorder side stays in the bench process
    loaded = [f for f in FORBIDDEN if any(m == f or m.startswith(f"{f}.") for m in modules)]
    assert not loaded, f"the writer process imported {', '.join(loaded)}"
    assert Recording.open(path).message_count > 0  # it wrote the whole file
