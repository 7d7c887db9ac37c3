# SPDX-License-Identifier: GPL-3.0-or-later
"""The bench-to-DUT link: link frames over the CRTP app channel (``firmware/LINK_FRAMES.md``).

``hil.link.frames`` is the codec (no cflib); ``hil.link.port`` says what the bench needs of a link;
``hil.link.cflib_transport`` carries the frames over a connected cflib ``Crazyflie`` (the only
module here that imports cflib). ``hil.link.formation_table`` encodes the TABLE frame's blob;
``hil.link.capacity`` checks that a run fits the packets/s of its DUT kind's link.
"""
