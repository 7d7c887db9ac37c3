# SPDX-License-Identifier: GPL-3.0-or-later
"""``hil sitl``: cf-sitl with the bench's world and plant, in real time, for any cflib client."""
