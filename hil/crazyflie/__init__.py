# SPDX-License-Identifier: GPL-3.0-or-later
"""The bench's Crazyflie app (firmware/crazyflie/) from the host: its size budget
(:mod:`hil.crazyflie.size`, ``make cf-app-size``) and flashing it (:mod:`hil.crazyflie.flash`,
``make cf-flash DUT=radio://…``)."""
