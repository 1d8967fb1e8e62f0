"""Obstacles in the plane: vertical prisms of which only the cross-section z = 0 matters.

Today a circle (a vertical cylinder). Lengths in metres. Nothing here knows about robots, plans or
scenario files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from arm_plan.errors import ScenarioError
from arm_plan.types import Vec2

__all__ = ["Obstacle"]


@dataclass(frozen=True)
class Obstacle:
    """A circle in the plane (a vertical cylinder in 3D).

    Attributes:
        center: ``(x, y)`` in metres.
        radius: metres, > 0.
    """

    center: Vec2
    radius: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ScenarioError(f"obstacle radius must be finite and > 0, got {self.radius!r}")
        if not all(math.isfinite(c) for c in self.center):
            raise ScenarioError(f"obstacle center must be finite, got {self.center!r}")
