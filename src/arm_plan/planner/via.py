"""A via point: where the planner inserts a knot around an obstacle (:class:`ViaPoint`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ViaPoint"]


@dataclass(frozen=True)
class ViaPoint:
    """A via point inserted around an obstacle.

    Attributes:
        position: ``(x, y)`` in metres, after any shift.
        tangent: where routing put it before any shift (the tangent intersection), metres.
        obstacle: index of the obstacle it goes around.
        segment: index of the scenario segment it was inserted into.
        side: +1 when the path passes left of the obstacle (seen along the segment), -1 right.
    """

    position: tuple[float, float]
    tangent: tuple[float, float]
    obstacle: int
    segment: int
    side: int
