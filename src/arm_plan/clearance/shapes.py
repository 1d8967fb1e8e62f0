"""coal shapes of the obstacles, placed so that their signed distance to every body is the planar one.

Obstacles are vertical prisms of which only the plane z = 0 matters; every body is a coal shape
lying in z = 0 or a prism symmetric about it (:mod:`arm_plan.robot.shadows`). So:

- a circle is a ``coal.Sphere`` of its radius centred in z = 0 (against a shape in z = 0 the closest
  points, and the deepest penetration, lie in z = 0);
- a rectangle is a ``coal.Box`` and any other convex polygon a ``coal.Convex`` prism, both
  symmetric about z = 0 with half height ``H = 1 m +`` the polygon's diameter (the shadows'
  :func:`~arm_plan.robot.shadows.equivalent_shape`). Against a body in z = 0 or a prism symmetric
  about it, the separating distance is horizontal; penetrated, separating them vertically needs
  more than ``H``, which exceeds every planar penetration depth (at most the polygon's width), so
  the penetration depth is the planar one too. coal answers sphere-box in closed form and every
  other pair by GJK/EPA on the polytope (spheres and capsules as their centre point or segment
  swept by the radius), exact to the GJK tolerance: tests/clearance/test_shapes.py compares them with
  the analytic planar distance to 1e-9 m, penetration included.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from arm_plan.geometry.obstacles import Obstacle, Shape
from arm_plan.robot.shadows import Shadow, equivalent_shape
from arm_plan.types import FloatArray

__all__ = ["obstacle_shape"]


def obstacle_shape(obstacle: Shape) -> tuple[Any, FloatArray, FloatArray]:
    """The coal geometry of ``obstacle`` and its world placement (rotation 3 x 3, translation (3,),
    metres) measuring planar signed distances exactly against the bodies' shapes."""
    import coal

    if isinstance(obstacle, Obstacle):
        return coal.Sphere(float(obstacle.radius)), np.eye(3), np.array([obstacle.center[0], obstacle.center[1], 0.0])
    return equivalent_shape(Shadow("polygon", np.array(obstacle.ccw, dtype=float), 0.0))
