# SPDX-License-Identifier: GPL-3.0-or-later
"""The two value types the emulator and the bench share: ``FloatArray`` and ``Vec3``.

``FloatArray`` (a float64 numpy array) is named here for annotations only: this module imports no
numpy at run time, so the codecs and the link frames, which use ``Vec3``, stay free of it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeAlias

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

FloatArray: TypeAlias = "npt.NDArray[np.float64]"
"""A numpy array of float64, any shape."""
Vec3: TypeAlias = tuple[float, float, float]
"""A point or a velocity in three dimensions (world frame: x, y, z), metres or metres per second."""

__all__ = ["FloatArray", "Vec3"]
