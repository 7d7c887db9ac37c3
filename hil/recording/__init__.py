# SPDX-License-Identifier: GPL-3.0-or-later
"""MCAP recording of bench runs: the writer, the reader, crash recovery and trimming.

The recording contract (topics, types, times, metadata) is in ``hil/recording/CONTRACT.md``.
Modules: ``schema`` (the contract's names and protobuf types), ``writer`` (the ``Recorder``) with
``checks`` (its input checks) and ``clocks`` (bench time, DUT clock mapping), ``writer_process``
(the process that owns the file) and ``mcapfile`` (the MCAP file it writes), ``reader`` (the
``Recording`` API) on ``mcapscan`` (the MCAP chunk scanner), ``recover`` and ``trim``.
The names below are imported on first use, so that the recorder's writer process, which needs
only ``mcapfile`` and ``schema``, starts without the reader's numpy
(tests/hil/test_recording_writer_imports.py checks it). ``recover`` and ``trim`` are
not among them: a function named like its module would be shadowed by the module once imported;
import them from ``hil.recording.recover`` and ``hil.recording.trim``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hil.recording.clocks import RunClock
    from hil.recording.mcapfile import RecordInputError
    from hil.recording.mcapscan import RecordingError
    from hil.recording.reader import Recording
    from hil.recording.recover import RecoveryReport
    from hil.recording.trim import TrimReport
    from hil.recording.writer import Recorder, install_sigterm_handler

_HOMES = {
    "RecordInputError": "mcapfile",
    "Recorder": "writer",
    "Recording": "reader",
    "RecordingError": "mcapscan",
    "RecoveryReport": "recover",
    "RunClock": "clocks",
    "TrimReport": "trim",
    "install_sigterm_handler": "writer",
}

__all__ = [
    "RecordInputError",
    "Recorder",
    "Recording",
    "RecordingError",
    "RecoveryReport",
    "RunClock",
    "TrimReport",
    "install_sigterm_handler",
]


def __getattr__(name: str) -> object:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value
