"""Clearance profiles: every body's signed clearance to every obstacle at sampled times, and the
worst of them (:class:`ClearanceProfile`, :class:`Worst`, :func:`assert_clear`).

The results of :class:`arm_plan.clearance.engine.ClearanceEngine` (``profile``, ``profile_at``),
which also names them. Metres and seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from arm_plan.types import FloatArray

__all__ = ["ClearanceProfile", "Worst", "assert_clear"]


class Worst(NamedTuple):
    """Where a clearance is smallest.

    Attributes:
        time: seconds.
        body: a URDF link name or ``"tip"``.
        obstacle: index of the obstacle in the scenario.
        clearance: signed distance in metres.
        point: tip position ``(x, y)`` in metres at that time.
    """

    time: float
    body: str
    obstacle: int
    clearance: float
    point: tuple[float, float]


@dataclass(frozen=True)
class ClearanceProfile:
    """Clearances of every body to every obstacle at sampled times.

    Attributes:
        times: ``(n,)`` seconds.
        points: ``(n, 2)`` tip positions in metres.
        q: ``(n, N)`` joint angles in radians, or None for a point end-effector.
        bodies: body names, URDF links first, then ``"tip"``.
        clearances: ``(n, len(bodies), n_obstacles)`` signed distances in metres.
        elbow: the elbow sign held throughout, or None for a point.
    """

    times: FloatArray
    points: FloatArray
    q: FloatArray | None
    bodies: tuple[str, ...]
    clearances: FloatArray
    elbow: int | None = None

    @property
    def by_time(self) -> FloatArray:
        """``(n,)`` smallest clearance over all bodies and obstacles at each time, metres."""
        if self.clearances.shape[2] == 0:
            return np.full(self.times.shape, np.inf)
        return np.asarray(self.clearances.min(axis=(1, 2)), dtype=float)

    @property
    def min_clearance(self) -> float:
        """Smallest clearance over the whole profile in metres (``inf`` without obstacles)."""
        return float(self.by_time.min())

    def _worst_of(self, values: FloatArray, body_index: int | None = None) -> Worst | None:
        if values.size == 0:
            return None
        i, b, o = np.unravel_index(int(np.argmin(values)), values.shape)
        body = self.bodies[int(b) if body_index is None else int(body_index)]
        return Worst(float(self.times[i]), body, int(o), float(values[i, b, o]), (float(self.points[i, 0]), float(self.points[i, 1])))

    @property
    def worst(self) -> Worst | None:
        """The time, body and obstacle of the smallest clearance; None without obstacles."""
        return self._worst_of(self.clearances)

    def worst_per_body(self) -> dict[str, Worst | None]:
        """The smallest clearance of each body, with its time and obstacle."""
        return {name: self._worst_of(self.clearances[:, b : b + 1, :], b) for b, name in enumerate(self.bodies)}

    def is_clear(self, margin: float = 0.0) -> bool:
        """True when every clearance is greater than ``margin`` metres."""
        return self.min_clearance > margin


def assert_clear(profile: ClearanceProfile, margin: float = 0.0) -> None:
    """Pytest-friendly check that a profile stays more than ``margin`` metres from every obstacle.

    Raises:
        AssertionError: naming the worst time, body, obstacle, clearance and tip point.
    """
    worst = profile.worst
    if worst is not None and not worst.clearance > margin:
        raise AssertionError(
            f"clearance {worst.clearance:.9g} m is not above the margin {margin:g} m: body {worst.body!r} vs "
            f"obstacle {worst.obstacle} at t = {worst.time:.6g} s (tip at ({worst.point[0]:.6g}, {worst.point[1]:.6g}) m)"
        )
