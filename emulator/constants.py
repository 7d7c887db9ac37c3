# SPDX-License-Identifier: GPL-3.0-or-later
"""Physical and protocol constants (docs/lps_tdoa3.md §3)."""

from __future__ import annotations

from typing import Final

DW_TICK_HZ: Final = 499.2e6 * 128
"""DW1000 timestamp clock, 63.8976 GHz (LOCODECK_TS_FREQ)."""
SPEED_OF_LIGHT: Final = 299792458.0
"""m/s, as the Crazyflie firmware's SPEED_OF_LIGHT."""
METERS_PER_TICK: Final = SPEED_OF_LIGHT / DW_TICK_HZ
"""About 4.69 mm of light travel per tick."""
ANTENNA_DELAY_TICKS: Final = 154.6 * DW_TICK_HZ / SPEED_OF_LIGHT
"""LOCODECK_ANTENNA_DELAY, about 32951.36 ticks: left inside every ToF because both firmwares
write 0 into the antenna-delay registers."""
MASK32: Final = 0xFFFF_FFFF
"""On-air timestamps and every engine difference are 32-bit (wrap every 67.2 ms)."""
MASK40: Final = 0xFF_FFFF_FFFF
"""The DW1000 hardware counter is 40-bit (wraps every 17.2 s)."""
