# SPDX-License-Identifier: GPL-3.0-or-later
"""The live view of a run (``hil run --live``): the recording streamed to Foxglove as it is written.

``publisher`` holds the ``LivePublisher``: a Foxglove WebSocket server (foxglove-sdk) fed by the
recorder's tap (``Recorder(..., tap=...)``, ``RunOptions.live``), with the recording's topics,
schemas and times (hil/recording/CONTRACT.md).
"""

from __future__ import annotations

from hil.live.publisher import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    LivePublisher,
    LiveStats,
    LiveViewError,
    is_loopback,
)

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "LivePublisher", "LiveStats", "LiveViewError", "is_loopback"]
