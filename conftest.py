# SPDX-License-Identifier: GPL-3.0-or-later
"""Loads the bench's pytest plugin (options --dut, --record-dir, --seed, --hil-report, --scenario;
markers sitl, hardware, replay) and pytester, with which tests/hil/test_pytest_plugin.py runs the
plugin in a sub-session."""

pytest_plugins = ["hil.pytest_plugin", "pytester"]
