"""Obstacles in the plane: vertical prisms of which only the cross-section z = 0 matters.

Three kinds, one interface (:data:`Shape`):

- :class:`Obstacle`, a circle (a vertical cylinder): ``Obstacle(center, radius)``;
- :class:`Polygon`, a convex polygon (a vertical prism): ``Polygon(vertices)``, 3 or more
  vertices in either winding;
- :class:`Rectangle`, a rectangle (a vertical box): ``Rectangle(center, size, angle)``, a
  :class:`Polygon` whose vertices follow from its centre, size ``(w, h)`` along its own axes and
  angle (radians, counterclockwise).

Every shape gives :meth:`~Obstacle.signed_distance` (metres, negative inside: the planar signed
distance, exact), a reference point ``center`` (a circle's or rectangle's centre, a polygon's
vertex mean: always inside), ``scale`` (the radius about ``center`` of a circle holding the shape)
and :meth:`~Obstacle.translated`. Lengths in metres, angles in radians. Nothing here knows about
robots, plans or scenario files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.errors import ScenarioError
from arm_plan.types import FloatArray, Vec2

__all__ = ["Obstacle", "Polygon", "Rectangle", "Shape", "is_polygon", "polygon_signed_distance"]

#: Relative size (of the polygon's extent squared) below which a turn counts as straight.
_COLLINEAR = 1e-12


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

    kind = "circle"

    @property
    def scale(self) -> float:
        """The radius, metres."""
        return self.radius

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Planar signed distance in metres from ``points`` (..., 2) to the circle (negative inside)."""
        p = np.asarray(points, dtype=float)
        out: FloatArray = np.hypot(p[..., 0] - self.center[0], p[..., 1] - self.center[1]) - self.radius
        return out

    def describe(self) -> str:
        """E.g. ``"centre (10, 7), radius 1.5 m"`` (for messages)."""
        return f"centre ({self.center[0]:g}, {self.center[1]:g}), radius {self.radius:g} m"

    def translated(self, dx: float, dy: float) -> Obstacle:
        """The same circle moved by ``(dx, dy)`` metres."""
        return Obstacle((self.center[0] + dx, self.center[1] + dy), self.radius)


def _convex_ccw(vertices: FloatArray) -> FloatArray:
    """The strictly convex counterclockwise polygon of ``vertices`` (either winding; vertices on a
    straight edge dropped).

    Raises:
        ScenarioError: fewer than 3 vertices, non-finite, repeated, all on one line, not convex.
    """
    if vertices.ndim != 2 or vertices.shape[1] != 2 or vertices.shape[0] < 3:
        raise ScenarioError(f"a polygon needs 3 or more vertices [x, y], got {vertices.tolist()!r}")
    if not np.all(np.isfinite(vertices)):
        raise ScenarioError(f"polygon vertices must be finite, got {vertices.tolist()!r}")
    edges = np.roll(vertices, -1, axis=0) - vertices
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    extent = float(np.max(np.ptp(vertices, axis=0)))
    if np.any(lengths <= 1e-12 * max(extent, 1e-300)):
        i = int(np.flatnonzero(lengths <= 1e-12 * max(extent, 1e-300))[0])
        raise ScenarioError(f"polygon vertex {i} {tuple(vertices[i].tolist())} is repeated (vertices must be distinct)")
    cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    straight = np.abs(cross) <= _COLLINEAR * (lengths * np.roll(lengths, -1))
    if np.all(straight):
        raise ScenarioError("polygon vertices are all on one line (it has no area)")
    sign = float(np.sign(cross[~straight][0]))
    if np.any(np.sign(cross[~straight]) != sign):
        raise ScenarioError("polygon is not convex (give a non-convex obstacle as several convex polygons, which may overlap)")
    keep = np.roll(~straight, 1)  # vertex i + 1 is the corner between edges i and i + 1
    out = vertices[keep] if sign > 0 else vertices[keep][::-1]
    turning = np.arctan2(cross[~straight] * sign, np.einsum("ij,ij->i", edges, np.roll(edges, -1, axis=0))[~straight])
    if not abs(float(turning.sum()) - 2 * math.pi) < 1e-6:
        raise ScenarioError(
            "polygon is not convex: its edges cross each other (give a non-convex obstacle as several convex polygons, which may overlap)"
        )
    return np.ascontiguousarray(out, dtype=float)


def polygon_signed_distance(points: ArrayLike, ccw: FloatArray) -> FloatArray:
    """Planar signed distance in metres from ``points`` (..., 2) to the convex polygon ``ccw``
    (m, 2), counterclockwise: the distance to the nearest edge outside, minus the distance to the
    boundary inside."""
    p = np.asarray(points, dtype=float)
    flat = p.reshape(-1, 2)
    ax, ay = ccw[:, 0], ccw[:, 1]
    ex, ey = np.concatenate([ax[1:], ax[:1]]) - ax, np.concatenate([ay[1:], ay[:1]]) - ay
    length2 = ex * ex + ey * ey
    rx, ry = flat[:, 0:1] - ax, flat[:, 1:2] - ay  # (n, m)
    t = np.clip((rx * ex + ry * ey) / length2, 0.0, 1.0)
    gx, gy = rx - t * ex, ry - t * ey
    distance = np.sqrt(np.min(gx * gx + gy * gy, axis=1))
    depth = np.max((ey * rx - ex * ry) / np.sqrt(length2), axis=1)  # n_i . (p - a_i), n_i = (dy, -dx)/L
    out: FloatArray = np.where(depth <= 0, depth, distance).reshape(p.shape[:-1])
    return out


@dataclass(frozen=True)
class Polygon:
    """A convex polygon in the plane (a vertical prism in 3D).

    Attributes:
        vertices: 3 or more ``(x, y)`` in metres, either winding, as given.
        ccw: ``(m, 2)`` the polygon's corners counterclockwise (vertices on a straight edge
            dropped), metres.
        center: the mean of ``ccw`` (inside the polygon), metres.
    """

    vertices: tuple[Vec2, ...]
    ccw: FloatArray = field(init=False, repr=False, compare=False)
    center: Vec2 = field(init=False)

    def __post_init__(self) -> None:
        ccw = _convex_ccw(np.asarray(self.vertices, dtype=float))
        ccw.setflags(write=False)
        object.__setattr__(self, "ccw", ccw)
        mean = ccw.mean(axis=0)
        object.__setattr__(self, "center", (float(mean[0]), float(mean[1])))

    kind = "polygon"

    @property
    def scale(self) -> float:
        """Largest distance from ``center`` to a corner, metres."""
        return float(np.max(np.hypot(self.ccw[:, 0] - self.center[0], self.ccw[:, 1] - self.center[1])))

    @property
    def depth(self) -> float:
        """An upper bound on how deep a point can be inside, metres: the polygon's smallest width
        across an edge (so ``signed_distance >= -depth`` everywhere)."""
        a, b = self.ccw, np.roll(self.ccw, -1, axis=0)
        ab = b - a
        normal = np.stack([ab[:, 1], -ab[:, 0]], axis=1) / np.hypot(ab[:, 0], ab[:, 1])[:, np.newaxis]
        widths = np.einsum("ij,ij->i", normal, a) - (self.ccw @ normal.T).min(axis=0)
        return float(widths.min())

    def outline(self, inflate: float = 0.0, per_corner: int = 8) -> FloatArray:
        """``(N, 2)`` the boundary of the polygon inflated by ``inflate`` metres, counterclockwise:
        the corners, or each corner's arc of radius ``inflate`` (``per_corner`` + 1 points) between
        the normals of its two edges (for drawing)."""
        if inflate <= 0:
            return np.array(self.ccw)
        edges = np.roll(self.ccw, -1, axis=0) - self.ccw
        normal = np.arctan2(-edges[:, 0], edges[:, 1])  # outward normal angle of edge i (vertex i -> i + 1)
        points = []
        for i, corner in enumerate(self.ccw):
            start, stop = normal[i - 1], normal[i]
            sweep = (stop - start) % (2 * math.pi)
            angles = start + sweep * np.linspace(0.0, 1.0, per_corner + 1)
            points.append(corner + inflate * np.stack([np.cos(angles), np.sin(angles)], axis=1))
        return np.vstack(points)

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Planar signed distance in metres from ``points`` (..., 2) to the polygon (negative inside)."""
        return polygon_signed_distance(points, self.ccw)

    def describe(self) -> str:
        """E.g. ``"a polygon of 5 vertices about (3, 4)"`` (for messages)."""
        return f"a polygon of {len(self.vertices)} vertices about ({self.center[0]:.6g}, {self.center[1]:.6g})"

    def translated(self, dx: float, dy: float) -> Polygon:
        """The same polygon moved by ``(dx, dy)`` metres."""
        return Polygon(tuple((x + dx, y + dy) for x, y in self.vertices))


def _rectangle_corners(center: Vec2, size: tuple[float, float], angle: float) -> tuple[Vec2, ...]:
    c, s = math.cos(angle), math.sin(angle)
    w, h = size[0] / 2, size[1] / 2
    return tuple((center[0] + c * x - s * y, center[1] + s * x + c * y) for x, y in ((-w, -h), (w, -h), (w, h), (-w, h)))


@dataclass(frozen=True)
class Rectangle(Polygon):
    """A rectangle in the plane (a vertical box in 3D): a :class:`Polygon` with four corners.

    Attributes:
        center: ``(x, y)`` in metres.
        size: ``(w, h)`` metres, > 0: width along the rectangle's own x, height along its y.
        angle: radians, counterclockwise from the world x axis to the rectangle's x.
    """

    vertices: tuple[Vec2, ...] = field(init=False)
    center: Vec2
    size: tuple[float, float]
    angle: float = 0.0

    def __post_init__(self) -> None:
        if len(self.size) != 2 or not all(math.isfinite(v) and v > 0 for v in self.size):
            raise ScenarioError(f"rectangle size must be two finite numbers > 0 metres, got {self.size!r}")
        if not all(math.isfinite(c) for c in self.center):
            raise ScenarioError(f"rectangle center must be finite, got {self.center!r}")
        if not math.isfinite(self.angle):
            raise ScenarioError(f"rectangle angle must be finite, got {self.angle!r}")
        center = self.center
        object.__setattr__(self, "vertices", _rectangle_corners(center, self.size, self.angle))
        super().__post_init__()
        object.__setattr__(self, "center", center)  # exactly as given (the corners' mean rounds)

    kind = "rectangle"

    def describe(self) -> str:
        """E.g. ``"a rectangle about (6, 2), size 4 x 0.5 m, angle 0.3 rad"`` (for messages)."""
        where = f"({self.center[0]:g}, {self.center[1]:g})"
        return f"a rectangle about {where}, size {self.size[0]:g} x {self.size[1]:g} m, angle {self.angle:g} rad"

    def translated(self, dx: float, dy: float) -> Rectangle:
        """The same rectangle moved by ``(dx, dy)`` metres."""
        return Rectangle((self.center[0] + dx, self.center[1] + dy), self.size, self.angle)


#: Any obstacle.
Shape: TypeAlias = Obstacle | Polygon


def is_polygon(obstacle: Shape) -> bool:
    """True for a polygon or rectangle, False for a circle."""
    return isinstance(obstacle, Polygon)
