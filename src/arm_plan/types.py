"""Type aliases shared across arm_plan (no runtime cost: numpy's typing only).

- :data:`FloatArray`: a NumPy array of float64 (metres, seconds, radians: the value says which).
- :data:`Vec2`: a point or vector ``(x, y)`` in the plane (metres, m/s, ...).
- :data:`ElbowSign`: the sign of the second joint angle q2 (design.md section 2): ``1`` for
  q2 > 0 (counterclockwise about +z), ``-1`` for q2 < 0. A type checker refuses any other value.
"""

from __future__ import annotations

from typing import Literal, TypeAlias

import numpy as np
from numpy.typing import NDArray

__all__ = ["ElbowSign", "FloatArray", "Vec2"]

FloatArray: TypeAlias = NDArray[np.float64]
Vec2: TypeAlias = tuple[float, float]
ElbowSign: TypeAlias = Literal[1, -1]
