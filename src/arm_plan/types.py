"""Type aliases shared across arm_plan (no runtime cost: numpy's typing only), and one helper.

- :data:`FloatArray`: a NumPy array of float64 (metres, seconds, radians: the value says which).
- :data:`Vec2`: a point or vector ``(x, y)`` in the plane (metres, m/s, ...).
- :data:`ElbowSign`: the sign of the second joint angle q2 (design.md section 2): ``1`` for
  q2 > 0 (counterclockwise about +z), ``-1`` for q2 < 0. A type checker refuses any other value.
- :func:`unique_sorted`: ``np.unique`` of a 1-d float array without importing ``numpy.ma``
  (NumPy 2's ``unique`` asks ``np.ma.is_masked``, and that import costs 10-30 ms at the start of
  ``arm-plan plan``).
"""

from __future__ import annotations

from typing import Literal, TypeAlias, TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = ["ElbowSign", "FloatArray", "Vec2", "unique_sorted"]

FloatArray: TypeAlias = NDArray[np.float64]
Vec2: TypeAlias = tuple[float, float]
ElbowSign: TypeAlias = Literal[1, -1]
ScalarT = TypeVar("ScalarT", bound=np.generic)


def unique_sorted(values: NDArray[ScalarT]) -> NDArray[ScalarT]:
    """The distinct values of ``values`` (any shape, flattened) in increasing order: the same array
    as ``np.unique(values)`` for integers and finite floats (sorted, then the first of each run of
    equal ones)."""
    ordered = np.sort(np.asarray(values).reshape(-1))
    if ordered.size == 0:
        return ordered
    keep = np.empty(ordered.size, dtype=bool)
    keep[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    out: NDArray[ScalarT] = ordered[keep]
    return out
