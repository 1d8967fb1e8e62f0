"""The obstacles as the router sees them: discs for the tangent graph, clusters of touching ones.

A circle inflated by the clearance to keep is one disc; a convex polygon inflated by ``r`` is the
discs of radius ``r`` at its corners, their arcs limited to each corner's normal cone
(:class:`arm_plan.planner.graph.Polygons`). Two inflated obstacles whose planar gap (metres,
<= 0 when they overlap) is at most the sum of their inflations touch: no route passes between
them, and the router (:mod:`.routing`) treats each cluster of touching obstacles as one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.errors import PlanningError
from arm_plan.planner.graph import Polygons, segment_distances, segment_polygon_distances
from arm_plan.scenario import Obstacle, Shape
from arm_plan.types import FloatArray

__all__ = ["ObstacleField", "clusters_of", "planar_gap", "touching"]


@dataclass(frozen=True)
class ObstacleField:
    """The scenario's obstacles as discs for the graph: circles, then every polygon's corners.

    Attributes:
        centers, radii: ``(n, 2)``, ``(n,)`` the discs, metres (radii inflated).
        owner: ``(n,)`` the scenario obstacle of each disc.
        polygons: what the polygons add (:class:`.graph.Polygons`), their shapes in the order of
            ``shape_owner``.
        shape_owner: ``(p,)`` the scenario obstacle of each polygon shape.
        obstacles: the scenario's obstacles, and ``inflation`` per obstacle (metres).
    """

    centers: FloatArray
    radii: FloatArray
    owner: NDArray[np.intp]
    polygons: Polygons
    shape_owner: NDArray[np.intp]
    obstacles: tuple[Shape, ...]
    inflation: FloatArray

    @staticmethod
    def of(obstacles: Sequence[Shape], inflation: Sequence[float]) -> ObstacleField:
        inflated = np.asarray(inflation, dtype=float).reshape(-1)
        centers, radii, owner, winding, cones = [], [], [], [], []
        shapes: list[tuple[FloatArray, float]] = []
        shape_owner: list[int] = []
        for k, o in enumerate(obstacles):
            if isinstance(o, Obstacle):
                centers.append(np.asarray(o.center, dtype=float))
                radii.append(o.radius + inflated[k])
                owner.append(k)
                winding.append(np.asarray(o.center, dtype=float))
                cones.append((0.0, 4 * math.pi))
        for k, o in enumerate(obstacles):
            if isinstance(o, Obstacle):
                continue
            if not inflated[k] > 0:
                raise PlanningError(f"obstacle {k} is a polygon: routing around it needs an inflation > 0 (got {inflated[k]:g} m)")
            ccw = np.asarray(o.ccw, dtype=float)
            edges = np.roll(ccw, -1, axis=0) - ccw
            normal = np.arctan2(-edges[:, 0], edges[:, 1])  # outward normal of edge i (corner i -> i + 1)
            for i, corner in enumerate(ccw):
                centers.append(corner)
                radii.append(float(inflated[k]))
                owner.append(k)
                winding.append(np.asarray(o.center, dtype=float))
                cones.append((float(normal[i - 1]), float((normal[i] - normal[i - 1]) % (2 * math.pi))))
            shapes.append((ccw, float(inflated[k])))
            shape_owner.append(k)
        c = np.array(centers, dtype=float).reshape(-1, 2)
        polygons = Polygons(tuple(shapes), np.array(winding, dtype=float).reshape(-1, 2), np.array(cones, dtype=float).reshape(-1, 2))
        return ObstacleField(
            c, np.array(radii, dtype=float), np.array(owner, dtype=np.intp), polygons,
            np.array(shape_owner, dtype=np.intp), tuple(obstacles), inflated,
        )  # fmt: skip

    def near(self, a: FloatArray, b: FloatArray, tol: float) -> NDArray[np.bool_]:
        """``(M, obstacles)`` True where segment ``a[m] -> b[m]`` comes closer than allowed to an obstacle.

        The circles are measured in one vectorised call (each column's arithmetic is the one of
        a call with that centre alone), the polygons one by one."""
        out = np.zeros((a.shape[0], len(self.obstacles)), dtype=bool)
        circles = self.circles
        if circles.size:
            centres = np.array([self.obstacles[k].center for k in circles], dtype=float).reshape(-1, 2)
            radii = np.array([self.obstacles[k].scale for k in circles], dtype=float)
            gap = segment_distances(a, b, centres) - radii
            out[:, circles] = gap < self.inflation[circles] - tol
        for k, o in enumerate(self.obstacles):
            if not isinstance(o, Obstacle):
                out[:, k] = segment_polygon_distances(a, b, np.asarray(o.ccw, dtype=float)) < self.inflation[k] - tol
        return out

    @property
    def circles(self) -> NDArray[np.intp]:
        """Indices of the circular obstacles."""
        return np.array([k for k, o in enumerate(self.obstacles) if isinstance(o, Obstacle)], dtype=np.intp)


def planar_gap(first: Shape, second: Shape) -> float:
    """Planar distance in metres between two obstacles (<= 0 when they overlap)."""
    if isinstance(first, Obstacle) and isinstance(second, Obstacle):
        return float(np.hypot(first.center[0] - second.center[0], first.center[1] - second.center[1])) - first.radius - second.radius
    if isinstance(first, Obstacle) or isinstance(second, Obstacle):
        circle, other = (first, second) if isinstance(first, Obstacle) else (second, first)
        assert isinstance(circle, Obstacle)
        return float(other.signed_distance(circle.center)) - circle.radius
    p, q = np.asarray(first.ccw, dtype=float), np.asarray(second.ccw, dtype=float)
    return float(np.min(segment_polygon_distances(p, np.roll(p, -1, axis=0), q)))


def touching(field: ObstacleField) -> NDArray[np.bool_]:
    """``(k, k)`` True where two inflated obstacles touch or overlap (circle pairs vectorised,
    with :func:`planar_gap`'s arithmetic; pairs with a polygon one by one)."""
    n = len(field.obstacles)
    out = np.eye(n, dtype=bool)
    circles = field.circles
    if circles.size > 1:
        centres = np.array([field.obstacles[k].center for k in circles], dtype=float).reshape(-1, 2)
        radii = np.array([field.obstacles[k].scale for k in circles], dtype=float)
        first, second = np.triu_indices(circles.size, 1)
        gap = np.hypot(centres[first, 0] - centres[second, 0], centres[first, 1] - centres[second, 1]) - radii[first] - radii[second]
        hit = gap <= field.inflation[circles[first]] + field.inflation[circles[second]]
        out[circles[first], circles[second]] = out[circles[second], circles[first]] = hit
    polygons = [k for k, o in enumerate(field.obstacles) if not isinstance(o, Obstacle)]
    for i in polygons:
        for j in range(n):
            if j != i and (j > i or j not in polygons):  # each pair once
                out[i, j] = out[j, i] = planar_gap(field.obstacles[i], field.obstacles[j]) <= field.inflation[i] + field.inflation[j]
    return out


def clusters_of(field: ObstacleField) -> NDArray[np.intp]:
    """Cluster label of every obstacle: inflated obstacles that touch or overlap share one."""
    touch = touching(field)
    n = touch.shape[0]
    label = np.arange(n)
    changed = True
    while changed:
        merged = np.array([label[touch[i]].min() for i in range(n)]) if n else label
        changed = bool(np.any(merged != label))
        label = merged[merged]
    return label
