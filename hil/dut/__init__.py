# SPDX-License-Identifier: GPL-3.0-or-later
"""The drones under test: the interface (:mod:`hil.dut.base`), the table of kinds a ``--dut`` spec
resolves to (:mod:`hil.dut.registry`), the configure step (:mod:`hil.dut.configure`) and the kinds'
implementations: cf-sitl (``sitl``), any cflib URI, ``replay:<file.mcap>``, and ``none`` (the world
alone, :mod:`hil.dut.world_only`)."""
